//! The short fuzz run of `cargo test` for the cli's targets (docs/reliability.md,
//! "Fuzzing"): deterministic seeded byte mutations of `fuzz/corpus/probana/` and
//! `fuzz/corpus/check/` through the same target functions as libFuzzer (`lawine::fuzz`),
//! with the decoders' panic catch off ([`lawine_io::fuzz::mutation_harness`]).
//!
//! `cargo test --release -p lawine --test fuzz_harness -- --ignored write_seed_corpus`
//! writes the generated part of the seed corpus again.

use geo::{Coord, LineString, Polygon};
use lawine::fuzz::run;
use lawine_io::fuzz::{join_parts, mutation_harness};
use lawine_io::{AttrValue, Crs};
use std::path::{Path, PathBuf};

fn corpus_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(target)
}

fn harness(target: &str, n: usize) {
    mutation_harness(&corpus_dir(target), target, n, &|d| run(target, d).unwrap());
}

#[test]
fn fuzz_probana() {
    harness("probana", 2000);
}

#[test]
fn fuzz_check() {
    harness("check", 1000);
}

/// The generated avalanche directory the probana target sets its members up on, and the
/// scratch folder, are gone when the thread ends: test runs leave nothing behind.
#[test]
fn the_generated_avalanche_directory_is_removed_when_its_thread_ends() {
    let (ava, scratch, existed) = std::thread::spawn(|| {
        let ok = run(
            "probana",
            b"[PROBRUN]\nvarParList = relTh\nvariationType = percent\nvariationValue = 10\nnumberOfSteps = 2\nsamplingStrategy = 2\n",
        )
        .unwrap();
        assert!(ok, "the probana input was refused");
        let ava = lawine_io::fuzz::thread_folder(&std::env::temp_dir(), "lawine-fuzz-ava");
        let scratch = lawine_io::fuzz::scratch();
        let existed = ava.join("Inputs/dem.asc").is_file() && scratch.is_dir();
        (ava, scratch, existed)
    })
    .join()
    .unwrap();
    assert!(existed, "{} or {} was not made", ava.display(), scratch.display());
    assert!(!ava.exists(), "{} is left after its thread ended", ava.display());
    assert!(!scratch.exists(), "{} is left after its thread ended", scratch.display());
}

/// Inputs a wrong program would accept or take forever on: each must be refused at once.
#[test]
fn probana_targets_refuse_what_they_must() {
    let bad: &[&[u8]] = &[
        b"[GENERAL]\npeakVar = xyz\n",
        b"[PROBRUN]\nsamplingStrategy = 3\n",
        b"[PROBRUN]\nnSample = 0\n",
        b"[PROBRUN]\nvarParList = relTh\nvariationType = percent|range\nvariationValue = 10\n",
        b"[PROBRUN]\nvarParList = noSuchKey\nvariationType = percent\nvariationValue = 10\n",
        b"no section, no equals sign\n",
    ];
    for b in bad {
        assert!(!run("probana", b).unwrap(), "accepted {:?}", String::from_utf8_lossy(b));
    }
}

/// The probAna inputs found while writing the target that aborted lawine: file, text, the key the error names.
const REGRESSIONS: &[(&str, &str, &str)] = &[
    ("regression_nsample.ini", "[PROBRUN]\nnSample = 99999999999\n", "`nSample`"),
    (
        "regression_th_steps.ini",
        "[PROBRUN]\nvarParList = relTh\nvariationType = percent\nvariationValue = 10\nnumberOfSteps = 99999999999\nsamplingStrategy = 2\n",
        "`numberOfSteps`",
    ),
    (
        "regression_key_steps.ini",
        "[PROBRUN]\nvarParList = musamosat\nvariationType = range\nvariationValue = 0.01\nnumberOfSteps = 99999999999\nsamplingStrategy = 2\n",
        "`numberOfSteps`",
    ),
    (
        "regression_support.ini",
        "[PROBRUN]\nvarParList = relTh\nvariationType = normaldistribution\nvariationValue = 0.2\nnumberOfSteps = 2\nsamplingStrategy = 2\n[in1Data_computeFromDistribution_override]\nsupport = 99999999999\n",
        "CDF support",
    ),
];

/// Inputs found while writing the probana target: each aborted lawine (an allocation of
/// 800 GB failed); now each is refused with one line naming the file, the key and the bound.
/// They are in the corpus too (`fuzz/corpus/probana/regression_*`).
#[test]
fn probana_inputs_that_aborted_are_refused_with_one_line_naming_the_key() {
    let cfg = lawine_io::config::ConfigBuilder::new().build().unwrap();
    let t = tempfile::tempdir().unwrap();
    for (name, text, key) in REGRESSIONS {
        assert_eq!(
            std::fs::read_to_string(corpus_dir("probana").join(name)).unwrap(),
            *text,
            "fuzz/corpus/probana/{name} is this case"
        );
        let p = t.path().join("probAnaCfg.ini");
        std::fs::write(&p, text).unwrap();
        let pa = lawine::ensemble::ProbAna::from_ini(&p).unwrap();
        let e = format!("{:#}", pa.members(&cfg).unwrap_err());
        assert_eq!(e.lines().count(), 1, "{name}: {e}");
        assert!(e.contains("probAnaCfg.ini") && e.contains(key), "{name}: {e}");
        assert!(e.contains("10000") || e.contains("1000000"), "{name}: the bound is named: {e}");
        assert!(!run("probana", text.as_bytes()).unwrap(), "{name}");
    }
}

/// Found by libFuzzer (`probana`, 65 334 executions in, `fuzz/corpus/probana/regression_factor_1e20.ini`):
/// a relTh percent variation of 1e22 % made release thicknesses of 1e20 m, and the particle
/// count of a cell overflowed (a panic in the solver's set-up, an endless allocation without
/// overflow checks). A varied release thickness above 50 m is now refused like a plain one:
/// one line naming the shapefile, the feature and the variation, before any member runs.
#[test]
fn a_varied_release_thickness_above_50_m_is_refused_before_any_member_runs() {
    let crash = std::fs::read(corpus_dir("probana").join("regression_factor_1e20.ini")).unwrap();
    assert!(!run("probana", &crash).unwrap());
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("ava");
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    lawine_io::write_asc(
        &d.join("Inputs/dem.asc"),
        &lawine_terrain::topo::inclined(200.0, 100.0, 5.0, 30.0),
        &Crs::default(),
    )
    .unwrap();
    lawine_io::write_polygons(
        &d.join("Inputs/REL/rel.shp"),
        &[(square(30.0, 30.0, 30.0), vec![("thickness".to_string(), AttrValue::Number(1.0))])],
        None,
    )
    .unwrap();
    let pa = t.path().join("probAnaCfg.ini");
    // one at a time: factors 1 and 1 + 1e20 (the reference member is fine, the second is not)
    std::fs::write(
        &pa,
        "[PROBRUN]\nvarParList = relTh\nvariationType = percent\nvariationValue = +1e22\nnumberOfSteps = 2\nsamplingStrategy = 2\n",
    )
    .unwrap();
    let o = lawine::ensemble::EnsembleOpts {
        dir: d.clone(),
        probana: Some(pa),
        run: lawine::RunOpts {
            quiet: true,
            set: vec!["t_end=2".into()],
            ..Default::default()
        },
    };
    let Err(e) = lawine::ensemble::ensemble(&o) else {
        panic!("the ensemble ran")
    };
    let e = format!("{e:#}");
    assert_eq!(e.lines().count(), 1, "{e}");
    for w in ["rel.shp", "feature 0", "relTh", "above the plausible 50 m"] {
        assert!(e.contains(w), "`{w}` not in: {e}");
    }
    assert!(!d.join("Outputs").exists(), "nothing is written");
}

// ---- the generated part of the seed corpus ----

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

/// shp, shx, dbf of the shapefile `p` (absent parts empty).
fn shp3(p: &Path) -> [Vec<u8>; 3] {
    let read = |ext: &str| std::fs::read(p.with_extension(ext)).unwrap_or_default();
    [read("shp"), read("shx"), read("dbf")]
}

/// probAna settings in AvaFrame's probAnaCfg.ini layout (sections GENERAL, PROBRUN,
/// in1Data_computeFromDistribution_override, PLOT).
const PROBANA: &[(&str, &str)] = &[
    (
        "seed_ok_latin.ini",
        "### probability analysis settings\n\n[GENERAL]\n# result field and threshold\npeakVar = ppr\nunit = kPa\npeakLim = 1.0\nmodName = com1DFA\n\n[PROBRUN]\n# parameters to vary, separated by |\nvarParList = relTh|musamosat\nvariationType = rangefromci|percent\nvariationValue = ci95|30\nnumberOfSteps = 4|4\nsamplingStrategy = 1\nnSample = 6\nsampleMethod = latin\nsampleSeed = 12345\n\n[in1Data_computeFromDistribution_override]\nminMaxInterval = 95\nbuildType = ci95\nsupport = 10000\n\n[PLOT]\nname = probMap\n",
    ),
    (
        "seed_ok_one_at_a_time.ini",
        "[GENERAL]\npeakVar = pft\npeakLim = 0.5\n\n[PROBRUN]\nvarParList = relTh|entTh|musamosat\nvariationType = percent|range|range\nvariationValue = 20|0.1|0.05\nnumberOfSteps = 3|2|3\nsamplingStrategy = 2\n",
    ),
    (
        "seed_ok_normal.ini",
        "[GENERAL]\npeakVar = pfv\npeakLim = 2\n\n[PROBRUN]\nvarParList = relTh|musamosat\nvariationType = normaldistribution|normaldistribution\nvariationValue = 0.2|0.05\nnumberOfSteps = 3|3\nsamplingStrategy = 2\n\n[in1Data_computeFromDistribution_override]\nminMaxInterval = 90\nbuildType = std\nsupport = 500\n",
    ),
    (
        "seed_ok_ci.ini",
        "[GENERAL]\npeakVar = ppr\npeakLim = 3.0\n\n[PROBRUN]\nvarParList = relTh|entTh\nvariationType = rangefromci|rangefromci\nvariationValue = ci95|ci95\nnumberOfSteps = 3|3\nsamplingStrategy = 2\n",
    ),
    (
        "seed_ok_keys.ini",
        "[PROBRUN]\nvarParList = musamosatsmall|xsivoellmy\nvariationType = range|percent\nvariationValue = 0.02|10\nsamplingStrategy = 1\nnSample = 3\nsampleSeed = 7\n",
    ),
];

#[test]
#[ignore = "writes the seed corpus; run by hand"]
fn write_seed_corpus() {
    let put = |target: &str, name: &str, data: &[u8]| {
        let d = corpus_dir(target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), data).unwrap();
    };
    for (name, text) in PROBANA {
        put("probana", name, text.as_bytes());
    }
    for (name, text, _) in REGRESSIONS {
        put("probana", name, text.as_bytes());
    }
    // whole avalanche directories: DEM, release (thickness, ci95), lawine.toml, ENT, RES, .ini
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let dem = lawine_terrain::topo::inclined(120.0, 80.0, 5.0, 30.0);
    lawine_io::write_asc(&t.join("dem.asc"), &dem, &Crs::default()).unwrap();
    let dem_asc = std::fs::read(t.join("dem.asc")).unwrap();
    lawine_io::write_tif(&t.join("dem.tif"), &dem, &Crs::default()).unwrap();
    let dem_tif = std::fs::read(t.join("dem.tif")).unwrap();
    let attrs = |th: f64, ci: f64, name: &str| {
        vec![
            ("thickness".to_string(), AttrValue::Number(th)),
            ("ci95".to_string(), AttrValue::Number(ci)),
            ("name".to_string(), AttrValue::Text(name.into())),
        ]
    };
    lawine_io::write_polygons(&t.join("rel.shp"), &[(square(15.0, 20.0, 20.0), attrs(1.0, 0.3, "rel A"))], None).unwrap();
    lawine_io::write_polygons(&t.join("ent.shp"), &[(square(50.0, 15.0, 30.0), attrs(0.4, 0.1, "ent"))], None).unwrap();
    lawine_io::write_polygons(&t.join("res.shp"), &[(square(85.0, 25.0, 15.0), vec![])], None).unwrap();
    let [rs, rx, rd] = shp3(&t.join("rel.shp"));
    let [es, ex, ed] = shp3(&t.join("ent.shp"));
    let [ss, sx, sd] = shp3(&t.join("res.shp"));
    let e: &[u8] = b"";
    let toml: &[u8] = b"mesh_cell_size = 5.0\nt_end = 4.0\n";
    put(
        "check",
        "seed_ok_asc",
        &join_parts(&[&dem_asc, &rs, &rx, &rd, e, toml, e, e, e, e, e, e, e]),
    );
    put(
        "check",
        "seed_ok_tif_ent_res",
        &join_parts(&[&dem_tif, &rs, &rx, &rd, e, toml, &es, &ex, &ed, &ss, &sx, &sd, e]),
    );
    put(
        "check",
        "seed_ok_variation_ini",
        &join_parts(&[
            &dem_asc,
            &rs,
            &rx,
            &rd,
            e,
            b"sim_type_list = [\"null\", \"ent\"]\n",
            &es,
            &ex,
            &ed,
            e,
            e,
            e,
            b"[GENERAL]\nrelThPercentVariation = 50$3\nentThRangeFromCiVariation = ci95$2\nmusamosat = 0.15|0.2\nmeshCellSize = 5\n",
        ]),
    );
    // aborted lawine before the bound on variation steps (catalogue: `variation of more than 10 000 steps`)
    put(
        "check",
        "regression_variation_steps",
        &join_parts(&[
            &dem_asc,
            &rs,
            &rx,
            &rd,
            e,
            e,
            e,
            e,
            e,
            e,
            e,
            e,
            b"[GENERAL]\nrelThPercentVariation = 50$99999999999\n",
        ]),
    );
}
