//! Parameter variations (com1DFA 2.1's `*Variation` keys, lists of values) and
//! `lawine ensemble` (probAna): names, summaries, bit-identical reference members, maps that
//! do not depend on `--jobs`, resumption, and bad input refused before any member runs.

use geo::{Coord, LineString, Polygon};
use lawine::ensemble::{ensemble, EnsembleOpts};
use lawine::run::run_dir;
use lawine::RunOpts;
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs};
use std::path::{Path, PathBuf};

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

/// An inclined plane with one release square (thickness 1 m, ci95 `ci` if given).
fn ava(root: &Path, ci: Option<f64>) -> PathBuf {
    let d = root.join("ava");
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    let dem = topo::inclined(300.0, 150.0, 5.0, 30.0);
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), &dem, &Crs::default()).unwrap();
    let mut attrs = vec![("thickness".to_string(), AttrValue::Number(1.0))];
    if let Some(c) = ci {
        attrs.push(("ci95".to_string(), AttrValue::Number(c)));
    }
    lawine_io::write_polygons(&d.join("Inputs/REL/rel.shp"), &[(square(40.0, 50.0, 40.0), attrs)], None).unwrap();
    d
}

fn opts(set: &[&str]) -> RunOpts {
    let mut s: Vec<String> = vec!["t_end=4".into()];
    s.extend(set.iter().map(|x| x.to_string()));
    RunOpts {
        quiet: true,
        no_report: true,
        set: s,
        ..Default::default()
    }
}

fn peak(dir: &Path, name: &str, res: &str) -> Vec<u8> {
    std::fs::read(dir.join("Outputs/lawine/peakFiles").join(format!("{name}_{res}.asc"))).unwrap()
}

#[test]
fn a_variation_with_the_reference_values_gives_the_plain_run_bit_for_bit() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), Some(0.3));
    let plain = run_dir(&d, &opts(&[])).unwrap();
    assert_eq!(plain.len(), 1);
    // relThPercentVariation = 50$3: factors 0.5, 1, 1.5 (com1DFA); x a list of two mu values
    let ini = t.path().join("var_com1DFACfg.ini");
    std::fs::write(&ini, "[GENERAL]\nrelThPercentVariation = 50$3\nmusamosatsmall = 0.22|0.3\n").unwrap();
    let mu_ref = lawine_dfa::Params::default().samosat_small.mu;
    std::fs::write(
        &ini,
        format!("[GENERAL]\nrelThPercentVariation = 50$3\nmusamosatsmall = {mu_ref}|0.3\n"),
    )
    .unwrap();
    let o = RunOpts {
        ini: Some(ini),
        ..opts(&[])
    };
    let outs = run_dir(&d, &o).unwrap();
    assert_eq!(outs.len(), 6);
    let mut names: Vec<&str> = outs.iter().map(|o| o.name.as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 6, "every member has its own name");
    assert!(!names.contains(&plain[0].name.as_str()));
    // member order: the first key varies slowest; members 2 and 3 have factor 1
    let reference = &outs[2];
    assert_eq!(reference.summary["variation"]["rel_th"]["factor"], 1.0);
    assert_eq!(reference.summary["variation"]["samosat_small.mu"], mu_ref);
    assert_eq!(reference.summary["configuration"]["variation"]["rel_th"]["factor"], 1.0);
    for res in ["ppr", "pft", "pfv"] {
        assert_eq!(peak(&d, &reference.name, res), peak(&d, &plain[0].name, res), "{res}");
    }
    let vol = |o: &lawine::run::SimOutput| o.summary["release_volume_m3"].as_f64().unwrap();
    // the released volume is what the particles carry (a whole number of them per cell)
    assert!(
        (vol(&outs[0]) / vol(reference) - 0.5).abs() < 0.06,
        "{}",
        vol(&outs[0]) / vol(reference)
    );
    assert!(
        (vol(&outs[4]) / vol(reference) - 1.5).abs() < 0.06,
        "{}",
        vol(&outs[4]) / vol(reference)
    );
    assert_ne!(peak(&d, &outs[3].name, "ppr"), peak(&d, &reference.name, "ppr"), "mu 0.3 differs");
    // lawine.toml keys: the same members under their lawine names
    std::fs::write(
        d.join("lawine.toml"),
        format!("rel_th_percent_variation = \"50$3\"\n[samosat_small]\nmu = [{mu_ref}, 0.3]\n"),
    )
    .unwrap();
    let again = run_dir(&d, &opts(&[])).unwrap();
    assert_eq!(
        again.iter().map(|o| &o.name).collect::<Vec<_>>(),
        outs.iter().map(|o| &o.name).collect::<Vec<_>>()
    );
}

#[test]
fn ci95_range_and_normal_distribution_variations_use_the_attribute() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), Some(0.4));
    let ini = t.path().join("ci.ini");
    std::fs::write(&ini, "[GENERAL]\nrelThRangeFromCiVariation = ci95$3\n").unwrap();
    let outs = run_dir(
        &d,
        &RunOpts {
            ini: Some(ini.clone()),
            ..opts(&[])
        },
    )
    .unwrap();
    let vols: Vec<f64> = outs.iter().map(|o| o.summary["release_volume_m3"].as_f64().unwrap()).collect();
    assert!(
        (vols[0] / vols[1] - 0.6).abs() < 0.06 && (vols[2] / vols[1] - 1.4).abs() < 0.06,
        "{vols:?}"
    );
    std::fs::write(&ini, "[GENERAL]\nrelThDistVariation = normaldistribution$3$0.2$95$ci95$10000\n").unwrap();
    let outs = run_dir(
        &d,
        &RunOpts {
            ini: Some(ini),
            ..opts(&[])
        },
    )
    .unwrap();
    let vols: Vec<f64> = outs.iter().map(|o| o.summary["release_volume_m3"].as_f64().unwrap()).collect();
    // mean 1 m, ci95 0.4 m: the extremes of the central 95 % are 1 -+ 0.4 m
    assert!(
        (vols[1] / vols[2] - 1.0 / 1.4).abs() < 0.05 && (vols[0] / vols[2] - 0.6 / 1.4).abs() < 0.05,
        "{vols:?}"
    );
}

fn ens(d: &Path, probana: Option<PathBuf>, jobs: usize) -> Vec<lawine::run::SimOutput> {
    let o = EnsembleOpts {
        dir: d.to_path_buf(),
        probana,
        run: RunOpts {
            jobs,
            ..opts(&["t_end=8"])
        },
    };
    ensemble(&o).unwrap()
}

fn maps(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d.join("Outputs/lawine/probability"))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn ensemble_maps_do_not_depend_on_jobs_and_a_second_run_skips_every_member() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), Some(0.3));
    let pa = t.path().join("probAnaCfg.ini");
    std::fs::write(
        &pa,
        "[GENERAL]\npeakVar = ppr\npeakLim = 1.0\n[PROBRUN]\nvarParList = relTh|musamosatsmall\nvariationType = rangefromci|percent\nvariationValue = ci95|30\nsamplingStrategy = 1\nvarParType = float|float\nnSample = 5\nsampleMethod = latin\nsampleSeed = 12345\n[PLOT]\nlevels = 0.95\n",
    )
    .unwrap();
    let outs = ens(&d, Some(pa.clone()), 1);
    assert_eq!(outs.len(), 5);
    let one = maps(&d);
    let names: Vec<&str> = one.iter().map(|(n, _)| n.as_str()).collect();
    for want in [
        "rel_null_prob_ppr_lim1.asc",
        "rel_null_ppr_mean.asc",
        "rel_null_ppr_min.asc",
        "rel_null_ppr_max.asc",
        "rel_null_ppr_p05.asc",
        "rel_null_ppr_p95.asc",
    ] {
        assert!(names.contains(&want), "{want} in {names:?}");
    }
    let prob = lawine_io::read_raster(&d.join("Outputs/lawine/probability/rel_null_prob_ppr_lim1.asc"))
        .unwrap()
        .0;
    assert!(prob.data.iter().all(|&p| (0.0..=1.0).contains(&p)));
    let (ones, parts) = (
        prob.data.iter().filter(|&&p| p == 1.0).count(),
        prob.data.iter().filter(|&&p| p > 0.0 && p < 1.0).count(),
    );
    assert!(ones > 0 && parts > 0, "{ones} cells with P = 1, {parts} with 0 < P < 1");
    // the members vary: relTh within 1 -+ 0.3 m
    for o in &outs {
        let v = o.summary["release_volume_m3"].as_f64().unwrap() / 1600.0;
        assert!(v > 0.6 && v < 1.5, "{v}"); // ~1600 m² rasterised, whole particles per cell
    }
    // a second run: every member is complete, nothing is redone, the maps are the same
    let again = ens(&d, Some(pa.clone()), 2);
    assert!(again
        .iter()
        .zip(&outs)
        .all(|(a, b)| a.name == b.name && a.summary["wall_time_s"] == b.summary["wall_time_s"]));
    assert_eq!(maps(&d), one);
    // from scratch with two jobs: the same maps bit for bit
    std::fs::remove_dir_all(d.join("Outputs")).unwrap();
    ens(&d, Some(pa), 2);
    assert_eq!(maps(&d), one);
}

#[test]
fn one_at_a_time_from_the_probana_table_of_lawine_toml() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), None);
    std::fs::write(
        d.join("lawine.toml"),
        "[probana]\nvar_par_list = [\"relTh\", \"samosat_small.mu\"]\nvariation_type = [\"percent\", \"range\"]\nvariation_value = [\"20\", \"0.05\"]\nnumber_of_steps = [3, 2]\nsampling_strategy = 2\npeak_var = \"pft\"\npeak_lim = 0.1\n",
    )
    .unwrap();
    let outs = ens(&d, None, 2);
    assert_eq!(outs.len(), 5);
    assert_eq!(outs[0].summary["variation"]["rel_th"]["factor"], 0.8);
    let mu = lawine_dfa::Params::default().samosat_small.mu;
    assert_eq!(outs[4].summary["variation"]["samosat_small.mu"], mu + 0.05);
    assert!(d.join("Outputs/lawine/probability/rel_null_prob_pft_lim0.1.asc").is_file());
}

/// The error of `f`, one line, with no member run.
fn refused(d: &Path, e: anyhow::Result<Vec<lawine::run::SimOutput>>) -> String {
    let e = match e {
        Ok(_) => panic!("expected an error"),
        Err(e) => format!("{e:#}"),
    };
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert!(!d.join("Outputs/lawine/peakFiles").exists(), "no member may run before: {e}");
    e
}

#[test]
fn bad_variations_are_refused_before_any_member_runs() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), None);
    let pa = t.path().join("probAnaCfg.ini");
    let probana = |body: &str| {
        std::fs::write(&pa, body).unwrap();
        let o = EnsembleOpts {
            dir: d.clone(),
            probana: Some(pa.clone()),
            run: opts(&[]),
        };
        refused(&d, ensemble(&o))
    };
    // an unknown parameter in varParList
    let e = probana(
        "[PROBRUN]\nvarParList = relTh|frobnicate\nvariationType = percent|percent\nvariationValue = 10|10\nvarParType = float|float\n",
    );
    assert!(
        e.contains("varParList") && e.contains("frobnicate") && e.contains("probAnaCfg.ini"),
        "{e}"
    );
    // an unknown variationType
    let e = probana("[PROBRUN]\nvarParList = relTh\nvariationType = wobble\nvariationValue = 10\nvarParType = float\n");
    assert!(
        e.contains("variationType") && e.contains("wobble") && e.contains("probAnaCfg.ini"),
        "{e}"
    );
    // a ci95 variation without the attribute: names the shapefile
    let e = probana("[PROBRUN]\nvarParList = relTh\nvariationType = rangefromci\nvariationValue = ci95\nvarParType = float\nnSample = 3\n");
    assert!(e.contains("rel.shp") && e.contains("ci95"), "{e}");
    // a variation that makes a thickness negative
    let e = probana("[PROBRUN]\nvarParList = relTh\nvariationType = range\nvariationValue = 1.5\nvarParType = float\nnSample = 4\n");
    assert!(e.contains("relTh") && e.contains("not positive"), "{e}");
    // the same through `lawine run` and the .ini keys
    let ini = t.path().join("x.ini");
    std::fs::write(&ini, "[GENERAL]\nrelThRangeVariation = 2$3\n").unwrap();
    let e = refused(
        &d,
        run_dir(
            &d,
            &RunOpts {
                ini: Some(ini.clone()),
                ..opts(&[])
            },
        ),
    );
    assert!(e.contains("relTh") && e.contains("not positive") && e.contains("rel.shp"), "{e}");
    // `lawine run --check` finds it too, once
    let rep = lawine::check::check_dir(
        &d,
        &RunOpts {
            ini: Some(ini.clone()),
            ..opts(&[])
        },
    );
    assert_eq!(
        rep.problems.iter().filter(|p| p.contains("not positive")).count(),
        1,
        "{:?}",
        rep.problems
    );
    std::fs::write(&ini, "[GENERAL]\nrelThRangeFromCiVariation = ci95$3\n").unwrap();
    let e = refused(
        &d,
        run_dir(
            &d,
            &RunOpts {
                ini: Some(ini.clone()),
                ..opts(&[])
            },
        ),
    );
    assert!(e.contains("ci95") && e.contains("rel.shp"), "{e}");
    std::fs::write(&ini, "[GENERAL]\nrelThPercentVariation = 50\n").unwrap();
    let e = refused(
        &d,
        run_dir(
            &d,
            &RunOpts {
                ini: Some(ini),
                ..opts(&[])
            },
        ),
    );
    assert!(e.contains("relThPercentVariation") && e.contains("x.ini"), "{e}");
}

#[test]
fn a_job_run_alone_is_the_member_of_the_whole_ensemble_bit_for_bit() {
    // the contract of a distributed ensemble (lawine.dask): the plan lists every job after
    // checking every input, and job k run alone writes what the whole ensemble writes for it
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), Some(0.3));
    let alone = t.path().join("alone");
    std::fs::create_dir_all(&alone).unwrap();
    let d2 = ava(&alone, Some(0.3));
    let pa = t.path().join("probAnaCfg.ini");
    std::fs::write(
        &pa,
        "[GENERAL]\npeakVar = pft\npeakLim = 0.2\n[PROBRUN]\nvarParList = relTh|musamosatsmall\nvariationType = rangefromci|percent\nvariationValue = ci95|30\nsamplingStrategy = 1\nvarParType = float|float\nnSample = 4\nsampleMethod = latin\nsampleSeed = 3\n",
    )
    .unwrap();
    let whole = ens(&d, Some(pa.clone()), 1);
    let o = |dir: &Path| EnsembleOpts {
        dir: dir.to_path_buf(),
        probana: Some(pa.clone()),
        run: opts(&["t_end=8"]),
    };
    let plan = lawine::ensemble::ensemble_plan(&o(&d2)).unwrap();
    assert_eq!(plan.jobs.len(), 4);
    assert!(plan.jobs.iter().all(|j| j.release == "rel" && j.sim_type == "null"));
    assert_eq!((plan.peak_var.as_str(), plan.peak_lim), ("pft", 0.2));
    assert!(!d2.join("Outputs/lawine/peakFiles").exists(), "the plan runs nothing");
    // jobs 2 and 0 alone, out of order
    let mut fields = vec![];
    for k in [2, 0] {
        let (out, r, _, ext) = lawine::ensemble::ensemble_job(&o(&d2), k).unwrap();
        assert_eq!(out.name, whole[k].name);
        assert_eq!(ext, "asc");
        assert_eq!(peak(&d2, &out.name, "pft"), peak(&d, &whole[k].name, "pft"));
        assert_eq!(peak(&d2, &out.name, "ppr"), peak(&d, &whole[k].name, "ppr"));
        let (mine, _) = lawine_io::read_raster(&d.join("Outputs/lawine/peakFiles").join(format!("{}_pft.asc", whole[k].name))).unwrap();
        assert_eq!(r.data.len(), mine.data.len());
        assert!(r.data.iter().zip(&mine.data).all(|(a, b)| a.to_bits() == b.to_bits()));
        fields.push(r.data);
    }
    // only the two jobs ran
    let summaries = std::fs::read_dir(d2.join("Outputs/lawine"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with("_summary.json"))
        .count();
    assert_eq!(summaries, 2);
    // a job the run does not have
    let e = lawine::ensemble::ensemble_job(&o(&d2), 4).err().unwrap().to_string();
    assert!(e.contains("there is no job 4") && e.contains("4 job(s)"), "{e}");
    // a bad member is refused by the plan, before anything runs
    let bad = t.path().join("bad.ini");
    std::fs::write(
        &bad,
        "[PROBRUN]\nvarParList = relTh\nvariationType = range\nvariationValue = 5\nnSample = 3\n",
    )
    .unwrap();
    let d3 = ava(&t.path().join("three"), Some(0.3));
    let e = lawine::ensemble::ensemble_plan(&EnsembleOpts {
        probana: Some(bad),
        ..o(&d3)
    })
    .err()
    .unwrap();
    assert_eq!(format!("{e:#}").lines().count(), 1);
    assert!(!d3.join("Outputs/lawine/peakFiles").exists());
}

#[test]
fn the_report_of_a_large_ensemble_shows_every_member_in_its_index_and_the_first_ones_in_full() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path(), Some(0.3));
    let pa = t.path().join("probAnaCfg.ini");
    let n = lawine::report::MAX_SECTIONS + 3;
    std::fs::write(
        &pa,
        format!("[GENERAL]\npeakVar = ppr\npeakLim = 1.0\n[PROBRUN]\nvarParList = relTh\nvariationType = rangefromci\nvariationValue = ci95\nsamplingStrategy = 1\nnSample = {n}\nsampleMethod = latin\nsampleSeed = 5\n"),
    )
    .unwrap();
    let o = EnsembleOpts {
        dir: d.clone(),
        probana: Some(pa),
        run: RunOpts {
            no_report: false,
            jobs: 2,
            ..opts(&["t_end=2"])
        },
    };
    let outs = ensemble(&o).unwrap();
    assert_eq!(outs.len(), n);
    let html = std::fs::read_to_string(d.join("Outputs/lawine/report.html")).unwrap();
    // every member has its line in the index, the first MAX_SECTIONS their own section
    for (k, out) in outs.iter().enumerate() {
        let shown = out.name.replace('_', "_<wbr>");
        assert!(
            html.contains(&format!("<td>{shown}</td>")) || html.contains(&format!(">{shown}</a></td>")),
            "{k}"
        );
        let section = html.contains(&format!("<h2>{}</h2>", out.name));
        assert_eq!(section, k < lawine::report::MAX_SECTIONS, "member {k}");
    }
    assert_eq!(
        html.matches("<section class=\"sim\" id=\"sim-").count(),
        lawine::report::MAX_SECTIONS
    );
    assert!(html.contains("the other 3 are in the index"));
    assert!(html.contains("id=\"probability\""));
}
