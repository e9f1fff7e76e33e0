//! The per-particle kernels' AVX-512 copies (`lawine_dfa::isa`) give the same bits as the
//! AVX2 ones: whole simulations run both ways on generated terrain, with the one-pass step
//! (no mass exchange), the two-pass step (entrainment) and the position update with a dam.
//! On a processor without AVX-512 there is nothing to compare: the tests say so and pass.

mod common;
use lawine_dfa::{isa, Params, Scenario, SimResult, Simulation};
use lawine_terrain::{topo, Mesh};

/// `sc` run with the AVX-512 kernels and with the AVX2 ones; `None` (and a line on stderr)
/// where this processor has no AVX-512.
fn both_ways(sc: impl Fn() -> Scenario) -> Option<(SimResult, SimResult)> {
    if !isa::avx512_available() {
        eprintln!("skipped: this processor has no AVX-512, only the AVX2 kernels run");
        return None;
    }
    let go = |wide: bool| {
        let mut sim = Simulation::new(sc()).expect("valid scenario");
        sim.avx512 = wide;
        sim.run(|_| {})
    };
    Some((go(true), go(false)))
}

/// The same run to the bit: steps, masses, peak fields and every particle's state.
fn assert_same_bits(a: &SimResult, b: &SimResult) {
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.mass_entrained.to_bits(), b.mass_entrained.to_bits());
    assert_eq!(a.mass_final.to_bits(), b.mass_final.to_bits());
    assert!(a.fields.pft == b.fields.pft && a.fields.pfv == b.fields.pfv && a.fields.ppr == b.fields.ppr);
    let (p, q) = (&a.particles, &b.particles);
    assert!(p.x == q.x && p.y == q.y && p.z == q.z && p.m == q.m);
    assert!(p.ux == q.ux && p.uy == q.uy && p.uz == q.uz);
}

fn params() -> Params {
    Params {
        t_end: 20.0,
        ..Params::default()
    }
}

#[test]
fn avx512_and_avx2_kernels_agree_in_the_one_pass_step() {
    let (dem, rel) = common::slope_case();
    if let Some((a, b)) = both_ways(|| Scenario::null(Mesh::new(&dem), rel.clone(), params())) {
        assert!(a.n_particles_start > 100 && a.fields.pft.iter().any(|&h| h > 0.0));
        assert_same_bits(&a, &b);
    }
}

#[test]
fn avx512_and_avx2_kernels_agree_with_entrainment() {
    let (dem, rel) = common::slope_case();
    let sc = || {
        let mut sc = Scenario::null(Mesh::new(&dem), rel.clone(), params());
        sc.entrainment_thickness = Some(vec![0.2; dem.geom.len()]);
        sc
    };
    if let Some((a, b)) = both_ways(sc) {
        assert!(a.mass_entrained > 0.0, "the two-pass step must entrain");
        assert_same_bits(&a, &b);
    }
}

#[test]
fn avx512_and_avx2_kernels_agree_at_a_dam() {
    let dem = topo::inclined(400.0, 150.0, 5.0, 30.0);
    let rel = topo::disc_release(&dem, 80.0, 75.0, 20.0, 1.0);
    let z = |x: f64| 1000.0 - 30f64.to_radians().tan() * x + 4.0;
    let sc = || {
        let mut sc = Scenario::null(Mesh::new(&dem), rel.clone(), params());
        sc.dams = vec![lawine_dfa::dam::DamLine {
            name: "wall".into(),
            points: vec![[200.0, 5.0, z(200.0)], [200.0, 145.0, z(200.0)]],
            slope_deg: 60.0,
            restitution: 1.0,
        }];
        sc
    };
    if let Some((a, b)) = both_ways(sc) {
        assert!(a.particles.x.iter().any(|&x| x > 150.0), "the flow must reach the dam");
        assert_same_bits(&a, &b);
    }
}
