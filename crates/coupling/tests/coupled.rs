//! The coupled avalanche on generated terrain: the snow budget of both parts closes every step,
//! the joint stop waits for the cloud, results do not depend on the threads, and `psa = false`
//! is the dense simulation itself.

use lawine_coupling::Avalanche;
use lawine_dfa::{Params, Scenario, Simulation, StopReason};
use lawine_psa::PsaParams;
use lawine_terrain::{topo, Mesh};

fn scenario() -> Scenario {
    scenario_stopping_at(Params::default().stop_crit)
}

fn scenario_stopping_at(stop_crit: f64) -> Scenario {
    let dem = topo::parabola(2000.0, 400.0, 5.0, 500.0, 1200.0, 20.0);
    let rel = topo::disc_release(&dem, 150.0, 200.0, 40.0, 1.0);
    let p = Params {
        t_end: 200.0,
        stop_crit,
        ..Params::default()
    };
    Scenario::null(Mesh::new(&dem), rel, p)
}

fn coupled(psa: PsaParams) -> (Avalanche, StopReason, usize) {
    coupled_in(scenario(), psa)
}

fn coupled_in(sc: Scenario, psa: PsaParams) -> (Avalanche, StopReason, usize) {
    let sim = Simulation::new(sc).unwrap();
    let mut av = Avalanche::new(sim, &psa).unwrap();
    let mut steps = 0;
    loop {
        steps += 1;
        if let Some(r) = av.advance() {
            return (av, r, steps);
        }
    }
}

fn on() -> PsaParams {
    PsaParams {
        psa: true,
        ..PsaParams::default()
    }
}

#[test]
fn budgets_close_every_step_and_the_stop_waits_for_the_cloud() {
    let (av, reason, steps) = coupled(on());
    let cp = av.cloud.as_ref().unwrap();
    let m0 = av.dense.mass_initial();
    let mut worst: f64 = 0.0;
    for r in &cp.log {
        worst = worst.max(r.snow_residual.abs() / m0);
        let scale = (r.snow_in + r.air_entrained).max(1.0);
        assert!(
            r.mix_residual.abs() <= 1e-9 * scale,
            "t {}: mixture residual {}",
            r.t,
            r.mix_residual
        );
    }
    let last = cp.log.last().unwrap();
    println!(
        "steps {steps}, stop {reason:?} at {:.1} s, suspended {:.0} kg ({:.2} % of the release), settled {:.0} kg, worst snow residual {worst:e}",
        av.t,
        last.snow_in,
        100.0 * last.snow_in / m0,
        last.settled
    );
    assert!(worst <= 1e-9, "snow budget residual {worst:e} of the release mass");
    assert!(
        last.snow_in > 1e-4 * m0,
        "the dense flow suspended almost nothing: {}",
        last.snow_in
    );
    assert_eq!(reason, StopReason::KineticEnergy);
    // the joint criterion: the run ends at the first step where both parts are below
    let both: Vec<bool> = cp.log.iter().map(|r| r.dense_below && r.cloud_below).collect();
    assert_eq!(both.iter().position(|&b| b), Some(both.len() - 1));
}

#[test]
fn a_cloud_that_runs_on_keeps_the_run_going_until_it_stops_too() {
    // with stop_crit = 5 % the dense flow meets its criterion while the cloud, whose kinetic
    // energy peaks later, still moves fast
    let psa = PsaParams {
        psa_ew_max: 0.02,
        psa_settling_velocity: 0.1,
        ..on()
    };
    let (av, reason, _) = coupled_in(scenario_stopping_at(0.05), psa);
    let cp = av.cloud.as_ref().unwrap();
    let dense_alone = {
        let mut s = Simulation::new(scenario_stopping_at(0.05)).unwrap();
        while s.advance().is_none() {}
        s.t
    };
    let log = &cp.log;
    let first_dense = log.iter().position(|r| r.dense_below).expect("the dense flow met its criterion");
    let stop = log.len() - 1;
    println!(
        "dense alone stops at {dense_alone:.1} s; coupled: dense below first at {:.1} s, run ends at {:.1} s ({reason:?})",
        log[first_dense].t, log[stop].t
    );
    assert_eq!(reason, StopReason::KineticEnergy);
    // the dense flow (a little lighter than alone) met its criterion about when it would alone;
    // the cloud kept the run going for a while
    assert!(
        (log[first_dense].t - dense_alone).abs() < 5.0,
        "{} vs {dense_alone}",
        log[first_dense].t
    );
    assert!(stop > first_dense + 50, "the cloud stopped almost with the dense flow");
    assert!(log[first_dense..stop].iter().any(|r| !r.cloud_below));
    // exact: the end is the first step with both below, and there the cloud is below its fraction
    assert!(log[..stop].iter().all(|r| !(r.dense_below && r.cloud_below)));
    let peak = log.iter().map(|r| r.kinetic_energy).fold(0.0, f64::max);
    assert!(log[stop].kinetic_energy <= cp.stop.fraction * peak);
    assert!(log[stop].kinetic_energy > 0.0);
}

#[test]
fn results_do_not_depend_on_the_threads() {
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| {
            let sim = Simulation::new(scenario()).unwrap();
            let mut av = Avalanche::new(sim, &on()).unwrap();
            for _ in 0..300 {
                if av.advance().is_some() {
                    break;
                }
            }
            let c = &av.cloud.as_ref().unwrap().cloud;
            (c.state.clone(), c.peaks.h.clone(), c.deposit.clone(), av.dense.particles.m.clone())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0 == b.0 && a.1 == b.1 && a.2 == b.2 && a.3 == b.3, "1 and 2 threads differ");
    assert!(a.1.iter().any(|&h| h > 0.0));
}

#[test]
fn without_the_cloud_the_avalanche_is_the_dense_simulation() {
    let mut plain = Simulation::new(scenario()).unwrap();
    let (av, reason, _) = coupled(PsaParams::default());
    let r2 = loop {
        if let Some(r) = plain.advance() {
            break r;
        }
    };
    assert_eq!(reason, r2);
    assert_eq!(av.dense.t, plain.t);
    assert_eq!(av.dense.particles.m, plain.particles.m);
    assert_eq!(av.dense.particles.x, plain.particles.x);
}

#[test]
fn an_out_of_range_key_is_refused_before_anything_runs() {
    let sim = Simulation::new(scenario()).unwrap();
    let bad = PsaParams {
        psa_cell_size: 2.0,
        ..on()
    };
    let e = Avalanche::new(sim, &bad).err().expect("refused");
    assert_eq!(e.key, "psa_cell_size");
}

#[test]
fn a_cloud_that_is_not_a_finite_number_ends_the_run_as_blown_up() {
    let sim = Simulation::new(scenario()).unwrap();
    let mut av = Avalanche::new(sim, &on()).unwrap();
    for _ in 0..150 {
        assert!(av.advance().is_none());
    }
    // a NaN forced into a wet cell of the cloud
    let cp = av.cloud.as_mut().unwrap();
    let k = (0..cp.cloud.state.len()).find(|&k| cp.cloud.state[k][0] > 0.0).expect("a wet cell");
    cp.cloud.state[k] = [f64::NAN; 4];
    let reason = av.advance();
    assert_eq!(reason, Some(StopReason::BlowUp));
    let b = av.cloud.as_ref().unwrap().blow_up.clone().expect("where");
    assert_eq!(b.part, "cloud");
    assert!(
        b.message().contains("the cloud flow blew up") && b.what.contains("not a finite number"),
        "{}",
        b.message()
    );
}
