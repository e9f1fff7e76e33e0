//! Physics tests on generated terrain that pin the seed paper's claims
//! (Granig et al. 2015) and the basic invariants of the solver.

mod common;
use lawine_dfa::fields::Fields;
use lawine_dfa::neighbours::NeighbourGrid;
use lawine_dfa::params::{FrictionModel, MassPerParticleMethod, PressureMethod};
use lawine_dfa::particles::Particles;
use lawine_dfa::pressure;
use lawine_dfa::{Params, Scenario, SimResult, Simulation, StopReason};
use lawine_terrain::{topo, Mesh, Raster};

fn run(dem: &Raster<f64>, rel: Vec<f64>, p: Params) -> SimResult {
    let sc = Scenario::null(Mesh::new(dem), rel, p);
    Simulation::new(sc).expect("valid scenario").run(|_| {})
}

#[test]
fn isolated_particle_feels_no_sph_force_but_grid_pushes_it_to_its_cell_centre() {
    let dem = topo::flat(100.0, 100.0, 5.0);
    let mesh = Mesh::new(&dem);
    let mut p = Particles::default();
    // square of cell centres (10..15) x (10..15): its centre is (12.5, 12.5)
    let (x0, y0) = (11.0, 13.5);
    p.push(x0, y0, 1000.0, 1000.0, 1.0, 0);
    let mut fields = Fields::new(&mesh);
    fields.update(&mesh, &mut p, 200.0, None);
    // SPH
    let mut grid = NeighbourGrid::new(5.0);
    let mut perm = vec![];
    grid.sort(&p.x, &p.y, &mut perm);
    let g3 = vec![9.81];
    let n = vec![[0.0, 0.0, 1.0]];
    let inp = pressure::sph::SphInput {
        x: &p.x,
        y: &p.y,
        z: &p.z,
        ux: &p.ux,
        uy: &p.uy,
        uz: &p.uz,
        m: &p.m,
        g3: &g3,
        n: &n,
    };
    for opt in [1u8, 2, 3] {
        let f = pressure::particle::force(0, &inp, &grid, opt, 5.0, 0.001, 200.0, 1e-6);
        assert_eq!(f, [0.0, 0.0, 0.0], "sphOption {opt}");
    }
    // legacy grid: force towards (12.5, 12.5)
    let s = mesh.stencil(x0, y0).unwrap();
    let f = pressure::grid::force(p.m[0], 9.81, &s, mesh.csz, fields.ft_corners(&s));
    assert!(f[0] > 0.0 && f[1] < 0.0, "grid force {f:?} should point to the square centre");
    let to_centre = [12.5 - x0, 12.5 - y0];
    let cosang = (f[0] * to_centre[0] + f[1] * to_centre[1]) / ((f[0].hypot(f[1])) * to_centre[0].hypot(to_centre[1]));
    assert!(cosang > 0.5);
    // at the centre the grid force vanishes: a spurious equilibrium point
    let s = mesh.stencil(12.5, 12.5).unwrap();
    let mut pc = Particles::default();
    pc.push(12.5, 12.5, 1000.0, 1000.0, 1.0, 0);
    fields.update(&mesh, &mut pc, 200.0, None);
    let f = pressure::grid::force(pc.m[0], 9.81, &s, mesh.csz, fields.ft_corners(&s));
    assert!(f[0].abs() < 1e-9 && f[1].abs() < 1e-9);
}

fn single_particle_params(method: PressureMethod) -> Params {
    Params {
        pressure_method: method,
        frict_model: FrictionModel::Coulomb,
        mu_coulomb: 0.0,
        mass_per_particle_method: MassPerParticleMethod::MPPDIR,
        mass_per_part: 1.0e9,
        t_end: 2.0,
        stop_crit: 0.0,
        ..Params::default()
    }
}

#[test]
fn single_particle_on_a_flat_plane_rests_with_sph_and_drifts_with_the_grid_method() {
    let dem = topo::flat(100.0, 100.0, 5.0);
    let mut rel = vec![0.0; dem.geom.len()];
    rel[dem.geom.idx(8, 8)] = 1.0;
    let a = run(&dem, rel.clone(), single_particle_params(PressureMethod::Sph));
    let b = run(&dem, rel, single_particle_params(PressureMethod::Grid));
    assert_eq!(a.particles.len(), 1);
    assert_eq!(b.particles.len(), 1);
    // same seed: both start at the same place; SPH leaves it exactly there
    assert_eq!(a.particles.s_xy[0], 0.0);
    assert_eq!(a.particles.ux[0], 0.0);
    // the grid method drives it about its square's centre (odd multiples of 2.5 m)
    assert!(b.particles.s_xy[0] > 1e-3, "grid method should move the lone particle");
}

#[test]
fn parabolic_slope_run_ends_by_the_stop_criterion_at_the_first_qualifying_step() {
    let dem = topo::parabola(1500.0, 300.0, 5.0, 400.0, 1000.0, 20.0);
    let rel = topo::disc_release(&dem, 100.0, 150.0, 30.0, 1.0);
    let p = Params {
        t_end: 400.0,
        ..Params::default()
    };
    let r = run(&dem, rel, p.clone());
    assert_eq!(r.stop_reason, StopReason::KineticEnergy);
    assert!(r.t_end < p.t_end);
    let mut peak: f64 = 0.0;
    let mut first = None;
    for (i, &ke) in r.ke_log.iter().enumerate() {
        peak = peak.max(ke);
        if ke <= p.stop_crit * peak {
            first = Some(i);
            break;
        }
    }
    assert_eq!(
        first,
        Some(r.ke_log.len() - 1),
        "stopped at step {} but the criterion was met first at {:?}",
        r.ke_log.len(),
        first
    );
    // mass is conserved: nothing left the DEM
    assert_eq!(r.mass_lost_border, 0.0);
    assert!(((r.mass_final - r.mass_initial) / r.mass_initial).abs() < 1e-12);
    // the avalanche moved down the track
    let reached_far = (0..dem.geom.ncols)
        .rev()
        .find(|&i| (0..dem.geom.nrows).any(|j| r.fields.pft[dem.geom.idx(i, j)] > 0.0))
        .unwrap();
    assert!(reached_far as f64 * 5.0 > 500.0, "runout only to x = {}", reached_far as f64 * 5.0);
}

fn rot90(r: &Raster<f64>) -> Raster<f64> {
    // old cell (i, j) -> new cell (nrows-1-j, i)
    let g = &r.geom;
    let ng = lawine_terrain::GridGeom::new(g.nrows, g.ncols, 0.0, 0.0, g.csz);
    let mut o = Raster::filled(ng, 0.0);
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            o.set(g.nrows - 1 - j, i, r.get(i, j));
        }
    }
    o
}

#[test]
fn rotating_dem_and_release_by_90_degrees_rotates_the_footprint() {
    let dem = topo::parabola(800.0, 300.0, 5.0, 250.0, 600.0, 15.0);
    let rel = topo::disc_release(&dem, 80.0, 150.0, 25.0, 1.0);
    let relr = Raster {
        geom: dem.geom.clone(),
        data: rel.clone(),
    };
    let a = run(&dem, rel, Params::default());
    let demr = rot90(&dem);
    let relr = rot90(&relr);
    let b = run(&demr, relr.data, Params::default());
    let pa = Raster {
        geom: dem.geom.clone(),
        data: a.fields.pft.clone(),
    };
    let pb = Raster {
        geom: demr.geom.clone(),
        data: b.fields.pft.clone(),
    };
    let pa_r = rot90(&pa);
    let (mut inter, mut uni) = (0usize, 0usize);
    for k in 0..pa_r.data.len() {
        let (x, y) = (pa_r.data[k] > 0.0, pb.data[k] > 0.0);
        inter += (x && y) as usize;
        uni += (x || y) as usize;
    }
    let iou = inter as f64 / uni as f64;
    assert!(iou >= 0.9, "IoU {iou}");
}

/// The one-pass step (no mass exchange) and the two-pass step give the same bits when the
/// second has nothing to exchange (an entrainable layer of zero thickness): the same forces,
/// pressure and position update, only run in one pass over the particles or in four.
#[test]
fn one_pass_and_two_pass_steps_agree() {
    let (dem, rel) = common::slope_case();
    let p = Params {
        t_end: 20.0,
        ..Params::default()
    };
    let one_pass = run(&dem, rel.clone(), p.clone());
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.entrainment_thickness = Some(vec![0.0; dem.geom.len()]);
    let two_pass = Simulation::new(sc).expect("valid scenario").run(|_| {});
    // fewer than 4 096 particles: the position sums are per 256 particles in both
    assert!(one_pass.n_particles_start < 4096 && one_pass.n_particles_start > 100);
    assert_eq!(one_pass.steps, two_pass.steps);
    assert_eq!(two_pass.mass_entrained, 0.0);
    assert!(one_pass.fields.pft == two_pass.fields.pft && one_pass.fields.pfv == two_pass.fields.pfv);
    assert!(one_pass.particles.x == two_pass.particles.x && one_pass.particles.uz == two_pass.particles.uz);
    assert_eq!(one_pass.ke_log, two_pass.ke_log);
}

/// sphOption 3 reads the neighbours' f64 positions, so its pressure cannot run inside the
/// position pass: without mass exchange it runs in the forces pass, with (nothing to
/// exchange here) in a stage of its own; both give the same bits. The other options run it
/// inside the position pass with mass exchange (`one_pass_and_two_pass_steps_agree`).
#[test]
fn sph_option_3_pressure_in_the_forces_pass_and_on_its_own_agree() {
    let (dem, rel) = common::slope_case();
    let p = Params {
        t_end: 10.0,
        sph_option: 3,
        ..Params::default()
    };
    let in_forces = run(&dem, rel.clone(), p.clone());
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.entrainment_thickness = Some(vec![0.0; dem.geom.len()]);
    let own_stage = Simulation::new(sc).expect("valid scenario").run(|_| {});
    assert!(in_forces.steps > 50);
    assert_eq!(in_forces.steps, own_stage.steps);
    assert!(in_forces.fields.pft == own_stage.fields.pft && in_forces.fields.pfv == own_stage.fields.pfv);
    assert!(in_forces.particles.x == own_stage.particles.x && in_forces.particles.uz == own_stage.particles.uz);
}

/// After a step the particles' `h` is the thickness of the forces pass (before the
/// move); `refresh_particle_h` and the result give the current fields interpolated at
/// the current positions, bit for bit.
#[test]
fn particle_thickness_is_refreshed_for_readers_between_steps() {
    let (dem, rel) = common::slope_case();
    let p = Params {
        t_end: 6.0,
        ..Params::default()
    };
    let mut sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, p)).expect("valid scenario");
    let expected = |sim: &Simulation| -> Vec<f64> {
        let (m, pp) = (&sim.mesh, &sim.particles);
        (0..pp.len())
            .map(|k| m.stencil(pp.x[k], pp.y[k]).map_or(0.0, |s| sim.fields.ft_interp(&s)))
            .collect()
    };
    for _ in 0..20 {
        sim.advance();
    }
    // the particles moved since the forces pass: the stale values differ
    assert!(sim.particles.h != expected(&sim));
    sim.refresh_particle_h();
    let h = expected(&sim);
    assert!(h.iter().any(|&v| v > 0.0));
    assert!(sim.particles.h.iter().zip(&h).all(|(a, b)| a.to_bits() == b.to_bits()));
    // a second call keeps them; the result refreshes too
    sim.refresh_particle_h();
    assert!(sim.particles.h.iter().zip(&h).all(|(a, b)| a.to_bits() == b.to_bits()));
    sim.advance();
    let h = expected(&sim);
    let r = sim.into_result(StopReason::EndTime);
    assert!(r.particles.h.iter().zip(&h).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn mass_leaving_the_dem_is_accounted_for() {
    // a steep plane that ends: the avalanche flows out at x = len
    let dem = topo::inclined(300.0, 100.0, 5.0, 35.0);
    let rel = topo::disc_release(&dem, 200.0, 50.0, 20.0, 1.0);
    let p = Params {
        t_end: 60.0,
        frict_model: FrictionModel::Coulomb,
        mu_coulomb: 0.2,
        ..Params::default()
    };
    let r = run(&dem, rel, p);
    assert!(r.mass_lost_border > 0.0);
    let bal = r.mass_initial - r.mass_final - r.mass_lost_border;
    assert!(bal.abs() <= 1e-9 * r.mass_initial, "balance {bal}");
}

#[test]
fn entrainment_adds_exactly_what_the_cells_lose_and_never_more_than_they_hold() {
    let dem = topo::inclined(600.0, 150.0, 5.0, 32.0);
    let rel = topo::disc_release(&dem, 60.0, 75.0, 20.0, 1.0);
    // a thin entrainable layer everywhere: the cells run empty where the flow passes
    let ent = vec![0.05; dem.geom.len()];
    let p = Params {
        t_end: 25.0,
        ..Params::default()
    };
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.entrainment_thickness = Some(ent);
    let sim = Simulation::new(sc).unwrap();
    let before = sim.entrainable_mass_left();
    // run manually to read the snow left at the end
    let mut sim = sim;
    while sim.advance().is_none() {}
    let after = sim.entrainable_mass_left();
    let gained = sim.mass_entrained;
    assert!(gained > 0.0);
    assert!(
        ((before - after) - gained).abs() <= 1e-9 * before,
        "cells lost {} but particles gained {gained}",
        before - after
    );
    let m = sim.particles.total_mass();
    assert!((m - (sim.mass_initial() + gained - 0.0)).abs() <= 1e-9 * m || sim.particles.is_empty());
    // particles split as they grow: none is heavier than the split threshold allows after a step
    let mpp = sim.mass_per_part();
    assert!(sim.particles.m.iter().all(|&mk| mk <= 2.0 * 1.5 * mpp));
}

/// The largest x [m from the first column] that the flow reached.
fn runout_x(r: &SimResult, g: &lawine_terrain::GridGeom) -> f64 {
    (0..g.ncols)
        .rev()
        .find(|&i| (0..g.nrows).any(|j| r.fields.pft[g.idx(i, j)] > 0.0))
        .unwrap() as f64
        * g.csz
}

#[test]
fn a_forest_strip_with_detrainment_shortens_the_runout() {
    let dem = topo::parabola(1200.0, 200.0, 5.0, 300.0, 800.0, 10.0);
    let rel = topo::disc_release(&dem, 80.0, 100.0, 20.0, 1.0);
    let g = dem.geom.clone();
    let forest: Vec<bool> = (0..g.len())
        .map(|c| {
            let x = (c % g.ncols) as f64 * g.csz;
            (250.0..400.0).contains(&x)
        })
        .collect();
    let runout = |r: &SimResult| runout_x(r, &g);
    let a = run(&dem, rel.clone(), Params::default());
    let mut sc = Scenario::null(Mesh::new(&dem), rel, Params::default());
    sc.resistance = Some(forest);
    let b = Simulation::new(sc).unwrap().run(|_| {});
    assert!(b.mass_detrained < 0.0);
    // the dmDet field holds exactly the detrained mass, all of it inside the forest
    let field_sum: f64 = b.fields.dm_det.iter().sum();
    assert!((field_sum - b.mass_detrained).abs() <= 1e-9 * b.mass_initial);
    assert!((0..g.len()).all(|c| b.fields.dm_det[c] == 0.0 || (250.0..400.0).contains(&((c % g.ncols) as f64 * g.csz))));
    let bal = b.mass_initial + b.mass_detrained - b.mass_lost_border - b.mass_final;
    assert!(bal.abs() <= 1e-9 * b.mass_initial, "balance {bal}");
    assert!(runout(&b) < runout(&a), "forest runout {} vs open slope {}", runout(&b), runout(&a));
}

#[test]
fn without_detrainment_the_forest_resists_at_every_thickness() {
    // com1DFA: with detrainment = False the forest's thresholds are not used, the
    // resistance cResH acts wherever there is forest. forest_th_min = 100 m would keep it
    // off everywhere if the thresholds still applied.
    let dem = topo::parabola(1200.0, 200.0, 5.0, 300.0, 800.0, 10.0);
    let rel = topo::disc_release(&dem, 80.0, 100.0, 20.0, 1.0);
    let g = dem.geom.clone();
    let forest: Vec<bool> = (0..g.len())
        .map(|c| (250.0..400.0).contains(&((c % g.ncols) as f64 * g.csz)))
        .collect();
    let runout = |r: &SimResult| runout_x(r, &g);
    let p = Params {
        detrainment: false,
        c_res_h: 0.3,
        forest_th_min: 100.0,
        ..Params::default()
    };
    let open = run(&dem, rel.clone(), p.clone());
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.resistance = Some(forest);
    let b = Simulation::new(sc).unwrap().run(|_| {});
    assert_eq!(b.mass_detrained, 0.0, "no detrainment");
    assert!(
        runout(&b) + 20.0 < runout(&open),
        "forest runout {} vs open slope {}",
        runout(&b),
        runout(&open)
    );
}

fn dam_run(height: f64, slope_deg: f64) -> (SimResult, lawine_terrain::GridGeom) {
    let dem = topo::inclined(400.0, 150.0, 5.0, 30.0);
    let rel = topo::disc_release(&dem, 80.0, 75.0, 20.0, 1.0);
    let ground = |x: f64| 1000.0 - 30f64.to_radians().tan() * x;
    // line direction +y: its left side is -x, where the flow comes from (AvaFrame's convention)
    let line = lawine_dfa::dam::DamLine {
        name: "wall".into(),
        points: vec![[250.0, 5.0, ground(250.0) + height], [250.0, 145.0, ground(250.0) + height]],
        slope_deg,
        restitution: 1.0,
    };
    let mut sc = Scenario::null(
        Mesh::new(&dem),
        rel,
        Params {
            t_end: 40.0,
            ..Params::default()
        },
    );
    sc.dams = vec![line];
    let g = dem.geom.clone();
    (Simulation::new(sc).unwrap().run(|_| {}), g)
}

#[test]
fn a_high_dam_stops_every_particle_and_a_low_one_is_overflowed() {
    // com1DFA's wall: a steep face reflects, one flatter than 45 deg (or filled with snow
    // below that) lets the flow over
    let (high, g) = dam_run(15.0, 60.0);
    let downstream = |r: &SimResult| r.particles.x.iter().filter(|&&x| x > 250.0).count();
    assert_eq!(downstream(&high), 0, "no particle may pass a 15 m wall");
    let reached_below = (0..g.len()).any(|c| (c % g.ncols) as f64 * g.csz > 257.5 && high.fields.pft[c] > 0.0);
    assert!(!reached_below, "no flow below the wall");
    let (low, _) = dam_run(0.3, 30.0);
    assert!(downstream(&low) > 0, "a 0.3 m wall with a 30 deg face is overflowed");
}

#[test]
fn secondary_release_triggers_only_when_the_flow_arrives() {
    let dem = topo::inclined(500.0, 150.0, 5.0, 30.0);
    let g = dem.geom.clone();
    let rel = topo::disc_release(&dem, 60.0, 75.0, 20.0, 1.0);
    let area = |x0: f64, y0: f64| -> Vec<usize> {
        (0..g.len())
            .filter(|&c| {
                let (x, y) = g.centre(c % g.ncols, c / g.ncols);
                (x0..x0 + 30.0).contains(&x) && (y0..y0 + 30.0).contains(&y)
            })
            .collect()
    };
    let mut sc = Scenario::null(
        Mesh::new(&dem),
        rel,
        Params {
            t_end: 30.0,
            ..Params::default()
        },
    );
    sc.secondary = vec![
        lawine_dfa::SecondaryRelease {
            name: "on_path".into(),
            thickness: 1.0,
            cells: area(250.0, 60.0),
            polygon: None,
        },
        lawine_dfa::SecondaryRelease {
            name: "off_path".into(),
            thickness: 1.0,
            cells: area(250.0, 0.0 + 120.0),
            polygon: None,
        },
    ];
    // watch the first step at which flow is in the on-path area
    let mut sim = Simulation::new(sc).unwrap();
    let cells = area(250.0, 60.0);
    let mut first_flow = None;
    while sim.advance().is_none() {
        if first_flow.is_none() && cells.iter().any(|&c| sim.fields.ft_at(c) > 0.0 && sim.secondary_events.is_empty()) {
            first_flow = Some(sim.t);
        }
    }
    let ev = &sim.secondary_events;
    assert!(ev.iter().any(|e| e.name == "on_path"), "{ev:?}");
    assert!(
        !ev.iter().any(|e| e.name == "off_path"),
        "the area off the path must not release: {ev:?}"
    );
    let t_rel = ev[0].t;
    assert!(t_rel > 3.0, "released at {t_rel} s, before the flow could arrive");
    if let Some(tf) = first_flow {
        assert!((t_rel - tf).abs() < 0.11, "released at {t_rel}, flow arrived at {tf}");
    }
    // mass budget: initial + secondary = current + lost at the border
    let m = sim.particles.total_mass();
    assert!(sim.mass_secondary > 0.0);
    let bal = sim.mass_initial() + sim.mass_secondary - sim.mass_lost() - m;
    assert!(bal.abs() <= 1e-9 * m, "balance {bal}");
}

/// A steep plane that ends (the flow leaves at the border), entrainment everywhere, a forest
/// strip with detrainment and a secondary release on the path: every mass process at once.
fn all_processes_scenario() -> Scenario {
    let dem = topo::inclined(400.0, 150.0, 5.0, 35.0);
    let g = dem.geom.clone();
    let rel = topo::disc_release(&dem, 60.0, 75.0, 20.0, 1.0);
    let mut sc = Scenario::null(
        Mesh::new(&dem),
        rel,
        Params {
            t_end: 90.0,
            ..Params::default()
        },
    );
    sc.entrainment_thickness = Some(vec![0.2; g.len()]);
    sc.resistance = Some(
        (0..g.len())
            .map(|c| (300.0..360.0).contains(&((c % g.ncols) as f64 * g.csz)))
            .collect(),
    );
    let cells: Vec<usize> = (0..g.len())
        .filter(|&c| {
            let (x, y) = g.centre(c % g.ncols, c / g.ncols);
            (180.0..210.0).contains(&x) && (60.0..90.0).contains(&y)
        })
        .collect();
    sc.secondary = vec![lawine_dfa::SecondaryRelease {
        name: "s".into(),
        thickness: 0.8,
        cells,
        polygon: None,
    }];
    sc
}

/// With every mass process at once (entrainment and detrainment share the two-pass step's
/// buffers between its passes) the results do not depend on the threads.
#[test]
fn identical_results_for_one_and_three_threads_with_every_mass_process() {
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| Simulation::new(all_processes_scenario()).expect("valid scenario").run(|_| {}))
    };
    let (one, three) = (go(1), go(3));
    assert!(
        one.mass_entrained > 0.0 && one.mass_detrained < 0.0,
        "entrainment and detrainment must both act"
    );
    assert_eq!(one.steps, three.steps);
    assert_eq!(one.mass_entrained.to_bits(), three.mass_entrained.to_bits());
    assert_eq!(one.mass_detrained.to_bits(), three.mass_detrained.to_bits());
    assert!(one.fields.pft == three.fields.pft && one.fields.pfv == three.fields.pfv && one.fields.ppr == three.fields.ppr);
    assert!(one.particles.x == three.particles.x && one.particles.m == three.particles.m);
}

#[test]
fn mass_budget_closes_at_every_step_with_all_processes_active() {
    let sc = all_processes_scenario();
    let mut sim = Simulation::new(sc).unwrap();
    let m0 = sim.mass_initial();
    let mut worst: f64 = 0.0;
    while sim.advance().is_none() {
        let m = sim.particles.total_mass();
        let bal = m0 + sim.mass_entrained + sim.mass_secondary + sim.mass_detrained - sim.mass_lost() - m;
        worst = worst.max((bal / m0).abs());
    }
    assert!(
        sim.mass_entrained > 0.0 && sim.mass_detrained < 0.0 && sim.mass_secondary > 0.0 && sim.mass_lost() > 0.0,
        "all processes must be active: ent {} det {} sec {} lost {} t {}",
        sim.mass_entrained,
        sim.mass_detrained,
        sim.mass_secondary,
        sim.mass_lost(),
        sim.t
    );
    assert!(worst <= 1e-9, "worst relative imbalance {worst}");
}

#[test]
fn split_and_merge_keeps_mass_and_adapts_the_particle_count() {
    let dem = topo::parabola(800.0, 200.0, 5.0, 250.0, 600.0, 10.0);
    let rel = topo::disc_release(&dem, 80.0, 100.0, 25.0, 1.0);
    let p = Params {
        split_option: 1,
        t_end: 60.0,
        ..Params::default()
    };
    let r = run(&dem, rel.clone(), p);
    assert!(((r.mass_final - r.mass_initial) / r.mass_initial).abs() < 1e-12);
    assert_ne!(
        r.n_particles_end, r.n_particles_start,
        "spreading flow must be split (and deposits merged)"
    );
    let r0 = run(
        &dem,
        rel,
        Params {
            t_end: 60.0,
            ..Params::default()
        },
    );
    assert_eq!(
        r0.n_particles_end, r0.n_particles_start,
        "splitOption 0 without entrainment keeps the count"
    );
}

#[test]
fn a_speed_beyond_the_guard_ends_the_run_as_blown_up_with_where_and_when() {
    let dem = topo::inclined(1500.0, 400.0, 5.0, 35.0);
    let rel = topo::disc_release(&dem, 150.0, 200.0, 30.0, 1.0);
    let mut sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, Params::default())).unwrap();
    // nothing this slow is an avalanche: the guard at 8 m/s must trip within seconds
    sim.speed_guard = 8.0;
    let reason = loop {
        if let Some(r) = sim.advance() {
            break r;
        }
    };
    assert_eq!(reason, StopReason::BlowUp);
    let b = sim.blow_up().expect("where it blew up").clone();
    assert!(b.speed > 8.0 && b.speed < 30.0, "{b:?}");
    assert_eq!(b.step, sim.step);
    // the position is the fastest particle's, in world coordinates, on the DEM
    let g = &dem.geom;
    assert!(
        b.x >= g.xll && b.x <= g.xll + 1500.0 && b.y >= g.yll && b.y <= g.yll + 400.0,
        "{b:?}"
    );
    let msg = b.message();
    assert!(msg.contains("blew up after step") && msg.contains("likely causes"), "{msg}");
    let r = sim.into_result(reason);
    assert_eq!(r.blow_up, Some(b));
    // the default guard lets the same avalanche run
    let rel = topo::disc_release(&dem, 150.0, 200.0, 30.0, 1.0);
    let mut ok = Simulation::new(Scenario::null(
        Mesh::new(&dem),
        rel,
        Params {
            t_end: 20.0,
            ..Params::default()
        },
    ))
    .unwrap();
    let reason = loop {
        if let Some(r) = ok.advance() {
            break r;
        }
    };
    assert_ne!(reason, StopReason::BlowUp);
}

#[test]
fn a_release_needing_more_particles_than_the_bound_is_refused_before_any_is_placed() {
    // a thickness of 1e12 m over a few cells would need ~1e14 particles: the count would
    // overflow and the memory run out; the estimate refuses it at once
    let dem = topo::inclined(200.0, 100.0, 5.0, 30.0);
    let mut rel = vec![0.0; dem.data.len()];
    for c in rel.iter_mut().take(5) {
        *c = 1e12;
    }
    let mesh = Mesh::new(&dem);
    let p = Params::default();
    let est = lawine_dfa::init::particle_estimate(&mesh, &rel, &p);
    assert!(est > lawine_dfa::init::MAX_PARTICLES, "{est}");
    let e = Simulation::new(Scenario::null(mesh, rel.clone(), p.clone()))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("particles") && e.contains("5e7") && e.contains("mass per particle"),
        "{e}"
    );
    // a plain release: the estimate is within a few per cent of what is placed
    let mut ok = vec![0.0; dem.data.len()];
    for c in ok.iter_mut().skip(2 * 40).take(10) {
        *c = 1.0;
    }
    let mesh = Mesh::new(&dem);
    let est = lawine_dfa::init::particle_estimate(&mesh, &ok, &p);
    let sim = Simulation::new(Scenario::null(mesh, ok, p)).unwrap();
    let n = sim.particles.len() as f64;
    assert!((est - n).abs() <= 0.25 * n + 2.0, "estimate {est}, placed {n}");
}

/// The reprojection methods (`reprojMethodForce`, `reprojMethodPosition`; model.md §4.2 and
/// §4.8): on an inclined plane without lateral pressure every velocity lies in the plane, so a
/// point the step moves stays on it and the vertical projection (0) and the SamosAT one (2) give
/// the same flow to rounding (the lateral pressure of sphOption 1 is horizontal: it lifts the
/// new position off the plane, and the two projections put it back at different places); on a
/// curved track the vertical end point of the forces changes the flow a little (the option
/// reaches the step) and the peak fields by a few percent at most.
#[test]
fn reprojection_methods_agree_on_a_plane_and_differ_a_little_on_a_curve() {
    let with = |dem: &Raster<f64>, rel: &[f64], force: u8, position: u8, pressure: PressureMethod| {
        let p = Params {
            t_end: 20.0,
            reproj_method_force: force,
            reproj_method_position: position,
            pressure_method: pressure,
            ..Params::default()
        };
        run(dem, rel.to_vec(), p)
    };
    let plane = topo::inclined(600.0, 200.0, 5.0, 30.0);
    let rel = topo::disc_release(&plane, 100.0, 100.0, 25.0, 1.0);
    // the largest difference in position of a particle (by id: the order of the arrays follows
    // the neighbour sort)
    let moved = |a: &SimResult, b: &SimResult| {
        let at = |r: &SimResult| {
            let mut v: Vec<(u32, f64, f64)> = (0..r.particles.x.len())
                .map(|k| (r.particles.id[k], r.particles.x[k], r.particles.y[k]))
                .collect();
            v.sort_by_key(|t| t.0);
            v
        };
        let (va, vb) = (at(a), at(b));
        assert_eq!(va.len(), vb.len(), "as many particles");
        va.iter()
            .zip(&vb)
            .map(|(p, q)| {
                assert_eq!(p.0, q.0);
                (p.1 - q.1).abs().max((p.2 - q.2).abs())
            })
            .fold(0.0, f64::max)
    };
    let (a, b) = (
        with(&plane, &rel, 2, 2, PressureMethod::None),
        with(&plane, &rel, 0, 0, PressureMethod::None),
    );
    let dx = moved(&a, &b);
    let xmax = a.particles.x.iter().copied().fold(0.0, f64::max);
    assert!(dx < 1e-6, "the plane: positions differ by {dx} m");
    assert!(xmax > 200.0, "the flow moved down the plane: front at {xmax} m");
    let track = topo::parabola(1500.0, 300.0, 5.0, 400.0, 1000.0, 20.0);
    let rel = topo::disc_release(&track, 100.0, 150.0, 30.0, 1.0);
    let sph = PressureMethod::Sph;
    let (a, c) = (with(&track, &rel, 2, 2, sph), with(&track, &rel, 0, 2, sph));
    let dx = moved(&a, &c);
    assert!(
        dx > 1e-5,
        "the curved track: the vertical end point changes the flow ({dx} m; 0 if the option were ignored)"
    );
    let peak = |r: &SimResult| r.fields.pft.iter().copied().fold(0.0, f64::max);
    let (pa, pc) = (peak(&a), peak(&c));
    assert!((pa - pc).abs() < 0.05 * pa, "max pft {pa} against {pc} m");
}
