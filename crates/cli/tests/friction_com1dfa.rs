//! Friction laws other than the default samosAT against AvaFrame com1DFA 2.1
//! (tests/data/friction_com1dfa, see its README): one avalanche directory, one
//! `.ini` per law with non-default coefficients, com1DFA's peak flow thickness
//! and its maxima / stop time as the reference. Each law must give the same
//! footprint, runout, speeds, pressures and stop time as com1DFA's.

mod common;
use common::*;
use std::path::Path;

const CASE: &str = "friction_com1dfa";

/// Peak flow thickness and summary of a lawine run of the case `law` (`law.ini`).
fn lawine_run(root: &Path, law: &str) -> (lawine_io::Raster<f64>, serde_json::Value) {
    let mut outs = run_case(CASE, &root.join(law), &format!("{law}.ini"), &[]);
    assert_eq!(outs.len(), 1, "one release scenario");
    let out = outs.remove(0);
    (pft_of(&out), out.summary)
}

/// com1DFA 2.1's figures of one law: max pfv [m/s], max ppr [kPa], stop time [s].
struct Reference {
    law: &'static str,
    model: &'static str,
    pfv: f64,
    ppr: f64,
    t_stop: f64,
}

/// Compare the lawine run of `r.law` with com1DFA's; returns both pft rasters.
fn compare(r: &Reference) -> (lawine_io::Raster<f64>, lawine_io::Raster<f64>) {
    let t = tempfile::tempdir().unwrap();
    let c = read(&data(CASE).join(format!("com1dfa_{}_pft.asc", r.law)));
    let (l, s) = lawine_run(t.path(), r.law);
    assert_eq!((l.geom.ncols, l.geom.nrows), (c.geom.ncols, c.geom.nrows));
    assert_eq!(s["friction_model"].as_str(), Some(r.model), "{}: friction model used", r.law);
    let ((fc, rc), (fl, rl)) = (footprint(&c), footprint(&l));
    let i = iou(&fc, &fl);
    let (pfv, ppr, ts) = (
        s["max_pfv_ms"].as_f64().unwrap(),
        s["max_ppr_kpa"].as_f64().unwrap(),
        s["simulated_time_s"].as_f64().unwrap(),
    );
    println!(
        "{}: IoU {i:.3}, runout {rc} / {rl} m, max pft {:.3} / {:.3} m, pfv {:.2} / {pfv:.2} m/s, ppr {:.1} / {ppr:.1} kPa, stop {:.1} / {ts:.1} s (com1DFA / lawine)",
        r.law,
        max(&c),
        max(&l),
        r.pfv,
        r.ppr,
        r.t_stop
    );
    assert!(i >= 0.95, "{}: IoU {i}", r.law);
    assert!((rl - rc).abs() <= 10.0, "{}: runout lawine {rl} m, com1DFA {rc} m", r.law);
    // the largest thickness sits in the release area or the deposit and varies with the
    // random particle seeding (com1DFA alone: 1.61-1.76 m over three seeds for samosATMedium)
    assert!(
        (max(&l) / max(&c) - 1.0).abs() <= 0.25,
        "{}: max pft lawine {}, com1DFA {}",
        r.law,
        max(&l),
        max(&c)
    );
    assert!(
        (pfv / r.pfv - 1.0).abs() <= 0.06,
        "{}: max pfv lawine {pfv}, com1DFA {}",
        r.law,
        r.pfv
    );
    assert!(
        (ppr / r.ppr - 1.0).abs() <= 0.12,
        "{}: max ppr lawine {ppr}, com1DFA {}",
        r.law,
        r.ppr
    );
    assert!(
        (ts / r.t_stop - 1.0).abs() <= 0.10,
        "{}: stop at {ts} s, com1DFA {} s",
        r.law,
        r.t_stop
    );
    (c, l)
}

// measured 2026-12-15 (com1DFA / lawine): see the README for every figure
#[test]
fn voellmy() {
    // IoU 0.985, runout 430 / 430 m, pfv 22.03 / 22.08, ppr 97.1 / 97.5, stop 42.2 / 41.8 s
    compare(&Reference {
        law: "voellmy",
        model: "Voellmy",
        pfv: 22.03,
        ppr: 97.1,
        t_stop: 42.2,
    });
}

#[test]
fn coulomb() {
    // IoU 0.991, runout 510 / 510 m, pfv 40.01 / 39.98, ppr 320.2 / 319.7, stop 27.0 / 27.0 s
    compare(&Reference {
        law: "coulomb",
        model: "Coulomb",
        pfv: 40.01,
        ppr: 320.2,
        t_stop: 27.0,
    });
}

#[test]
fn voellmy_min_shear() {
    // IoU 0.977, runout 370 / 370 m, pfv 17.46 / 18.02, ppr 61.0 / 65.0, stop 27.3 / 27.2 s
    compare(&Reference {
        law: "voellmyminshear",
        model: "VoellmyMinShear",
        pfv: 17.46,
        ppr: 61.0,
        t_stop: 27.3,
    });
}

#[test]
fn coulomb_min_shear() {
    // IoU 0.976, runout 425 / 425 m, pfv 26.64 / 27.65, ppr 141.9 / 152.9, stop 26.9 / 26.6 s
    compare(&Reference {
        law: "coulombminshear",
        model: "CoulombMinShear",
        pfv: 26.64,
        ppr: 141.9,
        t_stop: 26.9,
    });
}

#[test]
fn samosat_small() {
    // IoU 0.986, runout 410 / 410 m, pfv 20.31 / 20.78, ppr 82.5 / 86.4, stop 56.8 / 57.8 s
    compare(&Reference {
        law: "samosatsmall",
        model: "samosATSmall",
        pfv: 20.31,
        ppr: 82.5,
        t_stop: 56.8,
    });
}

#[test]
fn samosat_medium_with_every_coefficient_set() {
    // IoU 0.975, runout 375 / 375 m, pfv 16.45 / 16.88, ppr 54.1 / 57.0, stop 76.0 / 76.0 s
    compare(&Reference {
        law: "samosatmedium",
        model: "samosATMedium",
        pfv: 16.45,
        ppr: 54.1,
        t_stop: 76.0,
    });
}

/// mu steps from 0.2 to 0.45 at x = 250 m, xi from 2000 (south, y < 100 m) to
/// 500 m/s2 (north): the northern half stops earlier. Rows read upside down
/// would mirror the footprint (IoU 0.90 instead of 0.98).
#[test]
fn spatial_voellmy_rasters_in_the_right_orientation() {
    // measured 2026-12-15 (com1DFA / lawine): IoU 0.985, runout 395 / 395 m, pfv 24.30 / 24.31,
    // ppr 118.0 / 118.2, stop 47.1 / 46.7 s (mu and xi of the particle's nearest cell, as com1DFA)
    let (c, l) = compare(&Reference {
        law: "spatialvoellmy",
        model: "spatialVoellmy",
        pfv: 24.30,
        ppr: 118.0,
        t_stop: 47.1,
    });
    let g = &c.geom;
    let half = |r: &lawine_io::Raster<f64>, north: bool| {
        // the row at y = 100 m is in neither half
        let y = |k: usize| (k / g.ncols) as f64 * g.csz;
        (0..g.len())
            .filter(|&k| r.data[k] > 0.1 && (y(k) - 100.0).abs() > 1.0 && (y(k) > 100.0) == north)
            .count()
    };
    let mirrored = |r: &lawine_io::Raster<f64>| -> Vec<bool> {
        (0..g.len())
            .map(|k| r.data[(g.nrows - 1 - k / g.ncols) * g.ncols + k % g.ncols] > 0.1)
            .collect()
    };
    let (cs, cn, ls, ln) = (half(&c, false), half(&c, true), half(&l, false), half(&l, true));
    println!("cells south / north of y = 100 m: com1DFA {cs} / {cn}, lawine {ls} / {ln}");
    // measured: com1DFA 804 / 731, lawine 810 / 720
    assert!(cs > cn + 40 && ls > ln + 40, "the low-xi north half must stop earlier");
    let (fc, fl) = (footprint(&c).0, footprint(&l).0);
    assert!(
        iou(&fc, &fl) > iou(&fc, &mirrored(&l)) + 0.04,
        "lawine's footprint fits com1DFA's better than its mirror image"
    );
}
