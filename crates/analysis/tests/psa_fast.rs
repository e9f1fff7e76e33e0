//! Fast variants of the powder-snow cases of `lawine verify psa` (docs/verification.md): each
//! runs in seconds in the optimised test profile and must meet every threshold it records.

use lawine_analysis::cases::{self, Level};

fn run(name: &str) -> cases::CaseOutput {
    let t = std::time::Instant::now();
    let c = cases::run_case(name, Level::Fast).unwrap_or_else(|e| panic!("{name}: {e}"));
    for r in &c.records {
        eprintln!("{:<16} {:<44} {:>14.6e} thr {:?} {}", r.test, r.metric, r.value, r.threshold, if r.passed() { "" } else { "FAIL" });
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

#[test]
fn psa_inclined_fast() {
    run("psa_inclined");
}
