//! Release thickness and particle initialisation against AvaFrame com1DFA 2.1
//! (tests/data/release_com1dfa, see its README): thickness from the shapefile
//! attribute with two features of different thickness in one file, a second
//! release scenario in Inputs/REL, `relThFromFile = False` with `relTh`, the
//! three `massPerParticleDeterminationMethod`s and the three `initPartDistType`s.
//! com1DFA's initial mass and particle count (its log "Initialized particles.
//! MTot = ... kg, N particles") and its peak flow thickness are the reference.

mod common;
use common::*;
use lawine::run::{run_dir, SimOutput};
use lawine::RunOpts;
use std::path::Path;

const CASE: &str = "release_com1dfa";

fn data_file(name: &str) -> std::path::PathBuf {
    data(CASE).join(name)
}

struct Sim {
    scenario: String,
    pft: lawine_io::Raster<f64>,
    summary: serde_json::Value,
}

/// lawine runs of the case with `ini`; `both`: keep the second release scenario rel2.shp.
fn lawine_run(root: &Path, ini: &str, both: bool) -> Vec<Sim> {
    let d = root.join(ini.trim_end_matches(".ini"));
    copy_dir(&data(CASE).join("Inputs"), &d.join("Inputs"));
    if !both {
        for ext in ["shp", "shx", "dbf"] {
            std::fs::remove_file(d.join(format!("Inputs/REL/rel2.{ext}"))).unwrap();
        }
    }
    run_in(&d, &data_file(ini), &[]).iter().map(sim_of).collect()
}

fn sim_of(out: &SimOutput) -> Sim {
    Sim {
        scenario: out.summary["release_scenario"].as_str().unwrap().to_string(),
        pft: pft_of(out),
        summary: out.summary.clone(),
    }
}

fn reference(name: &str) -> lawine_io::Raster<f64> {
    read(&data_file(name))
}

/// One com1DFA 2.1 run (2026-12-15): initial mass [kg], particle count, peak flow thickness file.
struct Ref {
    mass: f64,
    n_part: f64,
    pft: &'static str,
}

/// lawine against com1DFA: mass within `mass_tol` (relative), particle count within 3 %,
/// IoU of pft > 0.1 m >= 0.95, max pft within 10 %.
fn check(case: &str, sim: &Sim, r: &Ref, mass_tol: f64) {
    let c = reference(r.pft);
    let (m, n) = (num(&sim.summary, "release_mass_kg"), num(&sim.summary, "particles_start"));
    let (j, mx_l, mx_c) = (footprint_iou(&c, &sim.pft), max(&sim.pft), max(&c));
    println!(
        "{case} / {}: mass lawine {m:.0} kg, com1DFA {:.0} kg ({:+.2} %); particles {n} / {} ({:+.1} %); IoU {j:.3}; max pft {mx_l:.2} / {mx_c:.2} m",
        sim.scenario,
        r.mass,
        100.0 * (m / r.mass - 1.0),
        r.n_part,
        100.0 * (n / r.n_part - 1.0)
    );
    assert!(
        (m / r.mass - 1.0).abs() < mass_tol,
        "{case}: release mass {m} kg, com1DFA {} kg",
        r.mass
    );
    assert!((n / r.n_part - 1.0).abs() < 0.03, "{case}: {n} particles, com1DFA {}", r.n_part);
    assert!(j >= 0.95, "{case}: IoU pft > 0.1 m {j}");
    assert!((mx_l / mx_c - 1.0).abs() < 0.1, "{case}: max pft lawine {mx_l} m, com1DFA {mx_c} m");
}

// With random placement the mass clipped at the polygon outlines is random: com1DFA's
// MPPDIR 500 kg case gives 2 715 462 kg with seed 12345 but 2 728 176 / 2 732 396 /
// 2 735 058 kg with seeds 1 / 2 / 3 (lawine: 2 731 512 .. 2 740 670 kg over seeds 1-6),
// so random cases get 2 %; uniform placement is deterministic and agrees to the kg.
const RANDOM_TOL: f64 = 0.02;

#[test]
fn thickness_from_the_shapefile_per_feature_and_several_scenarios() {
    let t = tempfile::tempdir().unwrap();
    let sims = lawine_run(t.path(), "default.ini", true);
    assert_eq!(sims.len(), 2, "two release scenarios (rel, rel2)");
    let get = |s: &str| sims.iter().find(|x| x.scenario == s).unwrap_or_else(|| panic!("no scenario {s}"));
    // measured 2026-12-15: rel 2745228 kg (-0.03 %), 2191 particles (+0.2 %), IoU 0.985, max pft 1.97 / 1.93 m;
    // rel2 609217 kg (-0.06 %), 493 (+0.2 %), IoU 0.974, max pft 1.39 / 1.27 m
    let rel = Ref {
        mass: 2_746_012.78,
        n_part: 2187.0,
        pft: "com1dfa_default_rel_pft.asc",
    };
    let rel2 = Ref {
        mass: 609_573.50,
        n_part: 492.0,
        pft: "com1dfa_default_rel2_pft.asc",
    };
    check("default", get("rel"), &rel, RANDOM_TOL);
    check("default", get("rel2"), &rel2, RANDOM_TOL);
    // each feature its own thickness: 1.0 m (4800 m2) and 1.5 m, slope-normal, on the 35 deg
    // plane; with one thickness for both the mass would differ by far more than the tolerance
    let m = num(&get("rel").summary, "release_mass_kg");
    let a_only = 200.0 * 1.0 * 80.0 * 60.0 / 35f64.to_radians().cos();
    assert!(m > a_only * 2.0 && m < a_only * 2.5, "rel: {m} kg (feature A alone {a_only} kg)");
    assert_eq!(
        num(&get("rel").summary, "mass_per_particle_kg"),
        1250.0,
        "MPPDH: rho * csz^2 * deltaTh"
    );
}

#[test]
fn one_thickness_from_the_ini() {
    // relThFromFile = False, relTh = 1.5: both features 1.5 m (com1DFA 3 311 133 kg, not 2 746 013 kg)
    // measured 2026-12-15: 3327483 kg (+0.49 %), 2652 particles (+0.5 %), IoU 0.992, max pft 2.02 / 1.97 m
    let t = tempfile::tempdir().unwrap();
    let sims = lawine_run(t.path(), "relth15.ini", false);
    let r = Ref {
        mass: 3_311_133.35,
        n_part: 2640.0,
        pft: "com1dfa_relth15_pft.asc",
    };
    check("relThFromFile = False", &sims[0], &r, RANDOM_TOL);
}

#[test]
fn mass_per_particle_methods() {
    let t = tempfile::tempdir().unwrap();
    // MPPDIR massPerPart = 500 and MPPDH deltaTh = 0.1 (rho 200 * 5 m * 5 m * 0.1 m = 500 kg)
    // give the same particles in com1DFA: 2 715 462 kg, 5435 particles
    // measured 2026-12-15 (both): 2743506 kg (+1.03 %), 5483 particles (+0.9 %), IoU 0.991, max pft 1.78 / 1.75 m
    let r = Ref {
        mass: 2_715_461.78,
        n_part: 5435.0,
        pft: "com1dfa_mppdir_pft.asc",
    };
    for ini in ["mppdir.ini", "mppdh.ini"] {
        let sims = lawine_run(t.path(), ini, false);
        assert_eq!(num(&sims[0].summary, "mass_per_particle_kg"), 500.0, "{ini}");
        check(ini, &sims[0], &r, RANDOM_TOL);
    }
    // MPPKR nPPK0 = 20: nPPK = 20 per kernel circle (sphKernelRadius 5 m = sphKR0), m = rho A_part h
    // measured 2026-12-15: 2737696 kg (+0.17 %), 2823 particles (+0.1 %), IoU 0.989, max pft 1.91 / 1.81 m
    let sims = lawine_run(t.path(), "mppkr.ini", false);
    let mpp = num(&sims[0].summary, "mass_per_particle_kg");
    let expect = 200.0 * std::f64::consts::PI * 25.0 * 1.5 / 20.0;
    assert!(
        (mpp / expect - 1.0).abs() < 1e-9,
        "MPPKR mass per particle {mpp} kg, expected {expect} kg"
    );
    let r = Ref {
        mass: 2_733_135.32,
        n_part: 2819.0,
        pft: "com1dfa_mppkr_pft.asc",
    };
    check("MPPKR", &sims[0], &r, RANDOM_TOL);
}

#[test]
fn particle_distribution_types() {
    let t = tempfile::tempdir().unwrap();
    // uniform: deterministic, the same particles as com1DFA (measured 2026-12-15: 2790148 kg, 3347
    // particles, both exact; IoU 0.999, max pft 1.58 / 1.55 m)
    let sims = lawine_run(t.path(), "uniform.ini", false);
    let r = Ref {
        mass: 2_790_148.40,
        n_part: 3347.0,
        pft: "com1dfa_uniform_pft.asc",
    };
    check("uniform", &sims[0], &r, 1e-3);
    assert_eq!(
        num(&sims[0].summary, "particles_start"),
        3347.0,
        "uniform: com1DFA's particle count"
    );
    // semirandom (measured 2026-12-15: 2721649 kg (-0.31 %), 3247 particles (-0.4 %), IoU 0.991, max pft 1.68 / 1.64 m)
    let sims = lawine_run(t.path(), "semirandom.ini", false);
    let r = Ref {
        mass: 2_730_127.01,
        n_part: 3259.0,
        pft: "com1dfa_semirandom_pft.asc",
    };
    check("semirandom", &sims[0], &r, RANDOM_TOL);
}

#[test]
fn a_thickness_raster_in_rel_is_a_release_scenario() {
    // com1DFA 2.1 takes a raster in Inputs/REL as the release scenario itself and puts
    // particles in every cell with a thickness > 0, not clipped to any outline
    // (raster/relth.asc; com1DFA 2026-12-15: MTot 1961174.15 kg, 1577 particles in 357 cells)
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("raster");
    copy_dir(&data(CASE).join("Inputs"), &d.join("Inputs"));
    for f in std::fs::read_dir(d.join("Inputs/REL")).unwrap() {
        std::fs::remove_file(f.unwrap().path()).unwrap();
    }
    std::fs::copy(data_file("raster/relth.asc"), d.join("Inputs/REL/relth.asc")).unwrap();
    let sim = sim_of(&run_in(&d, &data_file("default.ini"), &[])[0]);
    assert_eq!(sim.scenario, "relth");
    // the mass is the raster's, cell by cell: no outline clips it, so no seed noise
    check(
        "raster",
        &sim,
        &Ref {
            mass: 1_961_174.15,
            n_part: 1577.0,
            pft: "com1dfa_raster_pft.asc",
        },
        0.001,
    );
    // shapefiles and rasters together in REL: refused, as by com1DFA
    std::fs::copy(data_file("Inputs/REL/rel.shp"), d.join("Inputs/REL/rel.shp")).unwrap();
    let opts = RunOpts {
        ini: Some(data_file("default.ini")),
        quiet: true,
        ..Default::default()
    };
    let Err(e) = run_dir(&d, &opts) else {
        panic!("a REL folder with a shapefile and a raster was accepted")
    };
    assert!(format!("{e:#}").contains("both release shapefiles and release rasters"), "{e:#}");
}
