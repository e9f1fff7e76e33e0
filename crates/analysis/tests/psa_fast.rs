//! Fast variants of the powder-snow cases of `lawine verify psa` (docs/verification.md): each
//! runs in seconds in the optimised test profile and must meet every threshold it records.

use lawine_analysis::cases::{self, Level};

fn run(name: &str) -> cases::CaseOutput {
    let t = std::time::Instant::now();
    let c = cases::run_case(name, Level::Fast).unwrap_or_else(|e| panic!("{name}: {e}"));
    for r in &c.records {
        eprintln!(
            "{:<16} {:<44} {:>14.6e} thr {:?} {}",
            r.test,
            r.metric,
            r.value,
            r.threshold,
            if r.passed() { "" } else { "FAIL" }
        );
    }
    eprintln!("{name}: {:.1} s", t.elapsed().as_secs_f64());
    assert!(c.passed(), "{name} misses a threshold");
    c
}

#[test]
fn psa_ritter_fast() {
    run("psa_ritter");
}

#[test]
fn psa_lake_fast() {
    run("psa_lake");
}

#[test]
fn psa_settling_fast() {
    run("psa_settling");
}

/// The inclined current on 10, 20 and 30 degrees: a steady body within 3 % of the steady ODE
/// of the same equations (speed and height), and a front that moves.
#[test]
fn psa_inclined_fast() {
    let c = cases::run_case("psa_inclined", Level::Fast).unwrap();
    for r in &c.records {
        eprintln!("{:<16} {:<44} {:>14.6e} thr {:?}", r.test, r.metric, r.value, r.threshold);
    }
    for deg in [10, 20, 30] {
        let v = |m: &str| c.value(&format!("{m}_{deg}deg")).unwrap();
        assert!(v("unsteadiness_last_25s") < 1e-3, "{deg} deg: the body is not steady");
        assert!(v("front_speed_over_b13") > 1.0, "{deg} deg: no front speed");
    }
    assert!(c.passed(), "{:?}", c.records.iter().filter(|r| !r.passed()).collect::<Vec<_>>());
}

#[test]
fn psa_radial_fast() {
    run("psa_radial");
}

#[test]
fn psa_budget_fast() {
    run("psa_budget");
}

#[test]
fn psa_joint_stop_fast() {
    run("psa_joint_stop");
}
