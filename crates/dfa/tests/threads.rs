//! The results do not depend on the number of threads: one against two threads on the
//! one-pass step, on the two-pass step (entrainment), and on flows large enough for every
//! parallel pass, whose two-thread split moves from step to step (`balance.rs`).

mod common;
use lawine_dfa::{Params, Scenario, SimResult, Simulation};
use lawine_terrain::{topo, Mesh, Raster};

/// The run of `rel` on `dem` for `t_end` seconds (entrainable snow `ent` m thick where given)
/// on a pool of `threads` threads.
fn run_on(threads: usize, dem: &Raster<f64>, rel: &[f64], t_end: f64, ent: Option<f64>) -> SimResult {
    let p = Params {
        t_end,
        ..Params::default()
    };
    let mut sc = Scenario::null(Mesh::new(dem), rel.to_vec(), p);
    sc.entrainment_thickness = ent.map(|e| vec![e; dem.geom.len()]);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| Simulation::new(sc).expect("valid scenario").run(|_| {}))
}

/// The same steps, peak fields, particles and entrained mass, bit for bit.
fn assert_same_bits(one: &SimResult, two: &SimResult, what: &str) {
    assert_eq!(one.steps, two.steps, "{what}");
    assert_eq!(one.mass_entrained.to_bits(), two.mass_entrained.to_bits(), "{what}");
    assert!(
        one.fields.pft == two.fields.pft && one.fields.pfv == two.fields.pfv && one.fields.ppr == two.fields.ppr,
        "{what}"
    );
    assert!(one.particles.x == two.particles.x && one.particles.ux == two.particles.ux, "{what}");
}

#[test]
fn identical_results_for_one_and_two_threads() {
    let (dem, rel) = common::slope_case();
    assert_same_bits(
        &run_on(1, &dem, &rel, 20.0, None),
        &run_on(2, &dem, &rel, 20.0, None),
        "one-pass step",
    );
}

/// With entrainment (the two-pass step: forces, mass exchange, pressure, position) the
/// results do not depend on the threads either.
#[test]
fn identical_results_for_one_and_two_threads_with_entrainment() {
    let (dem, rel) = common::slope_case();
    let one = run_on(1, &dem, &rel, 20.0, Some(0.1));
    assert!(one.mass_entrained > 0.0);
    assert_same_bits(&one, &run_on(2, &dem, &rel, 20.0, Some(0.1)), "two-pass step");
}

/// On two threads the particle passes and each phase of the pair sums run as two runs of
/// chunks whose boundary moves from step to step with the two sides' times (`balance.rs`): on a
/// flow of a few thousand particles (many chunks, the pair sums in parallel), with and without
/// entrainment, the results are still the bits of one thread.
#[test]
fn identical_results_for_one_and_two_threads_with_balanced_passes() {
    let dem = topo::parabola(600.0, 200.0, 5.0, 200.0, 450.0, 10.0);
    let rel = topo::disc_release(&dem, 60.0, 100.0, 45.0, 1.5);
    for ent in [None, Some(0.1)] {
        let one = run_on(1, &dem, &rel, 8.0, ent);
        assert!(
            one.particles.x.len() > 1500,
            "{} particles: too few for the parallel passes",
            one.particles.x.len()
        );
        assert!(one.steps > 20);
        assert_same_bits(&one, &run_on(2, &dem, &rel, 8.0, ent), &format!("entrainment {ent:?}"));
    }
}
