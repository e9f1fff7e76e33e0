//! The user experience of the `lawine` CLI (issue #6): init, topo, the
//! HTML report, exports, skip-on-rerun, --jobs, --check, progress output.
//! Small generated terrains (10 m cells) and short end times keep it fast.

use lawine::run::run_dir;
use lawine::topo_cmd::{ellipse, write_topo, TopoKind};
use lawine::RunOpts;
use lawine_io::AttrValue;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

fn opts(set: &[&str]) -> RunOpts {
    RunOpts {
        quiet: true,
        set: set.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    }
}

/// A hockey-stick avalanche directory with 10 m cells; `extra` adds a
/// second release scenario and ENT / RES areas.
fn hockey(root: &Path, extra: bool) -> PathBuf {
    let d = root.join("ava");
    write_topo(TopoKind::Hockey, &d, 10.0, 1.0).unwrap();
    if extra {
        let poly = |xc, yc, a, b, attrs: Vec<(String, AttrValue)>| (ellipse(xc, yc, a, b), attrs);
        lawine_io::write_polygons(
            &d.join("Inputs/REL/relB.shp"),
            &[poly(350.0, 200.0, 50.0, 50.0, vec![("thickness".into(), AttrValue::Number(0.8))])],
            None,
        )
        .unwrap();
        lawine_io::write_polygons(
            &d.join("Inputs/ENT/ent.shp"),
            &[poly(420.0, 300.0, 90.0, 150.0, vec![("thickness".into(), AttrValue::Number(0.3))])],
            None,
        )
        .unwrap();
        lawine_io::write_polygons(&d.join("Inputs/RES/res.shp"), &[poly(650.0, 300.0, 60.0, 120.0, vec![])], None).unwrap();
    }
    d
}

fn out(d: &Path) -> PathBuf {
    d.join("Outputs/lawine")
}

/// Every file under `dir` with its modification time.
fn mtimes(dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::metadata(&p).unwrap().modified().unwrap());
            }
        }
    }
    m
}

fn b64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a') as u32 + 26,
            b'0'..=b'9' => (c - b'0') as u32 + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {}", c as char),
        }
    };
    let b = s.trim_end_matches('=').as_bytes();
    let mut out = vec![];
    for ch in b.chunks(4) {
        let mut n = 0u32;
        for (k, &c) in ch.iter().enumerate() {
            n |= val(c) << (18 - 6 * k);
        }
        for k in 0..ch.len() - 1 {
            out.push((n >> (16 - 8 * k)) as u8);
        }
    }
    out
}

#[test]
fn init_creates_the_layout_and_never_overwrites() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("myAva");
    let made = lawine::init::init_dir(&d).unwrap();
    for sub in ["REL", "ENT", "RES", "SECREL", "DAM", "LINES", "POINTS", "RASTERS"] {
        assert!(d.join("Inputs").join(sub).is_dir(), "Inputs/{sub}");
    }
    let readme = std::fs::read_to_string(d.join("Inputs/README.md")).unwrap();
    for word in [
        "REL/",
        "ENT/",
        "RES/",
        "SECREL/",
        "DAM/",
        "LINES/",
        "POINTS/",
        "RASTERS/",
        "`thickness`",
        "slope-normal",
        "(m",
    ] {
        assert!(readme.contains(word), "README lacks {word}");
    }
    assert!(made.len() >= 10);
    // the lawine.toml template parses and changes nothing
    let cfg = lawine_io::config::ConfigBuilder::new()
        .toml_file(&d.join("lawine.toml"))
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(cfg.params, lawine_dfa::Params::default());
    // a second init keeps the user's edits
    std::fs::write(d.join("Inputs/README.md"), "mine").unwrap();
    assert!(lawine::init::init_dir(&d).unwrap().is_empty());
    assert_eq!(std::fs::read_to_string(d.join("Inputs/README.md")).unwrap(), "mine");
    // an empty layout fails the check with the fix in the message
    let rep = lawine::check::check_dir(&d, &opts(&[]));
    assert!(rep.problems.iter().any(|p| p.contains("no DEM found")), "{:?}", rep.problems);
    assert!(
        rep.problems.iter().any(|p| p.contains("no release shapefile")),
        "{:?}",
        rep.problems
    );
}

#[test]
fn every_topo_kind_is_valid_and_runs() {
    let t = tempfile::tempdir().unwrap();
    for kind in [
        TopoKind::Inclined,
        TopoKind::Parabola,
        TopoKind::Helix,
        TopoKind::Bowl,
        TopoKind::Flat,
        TopoKind::Hockey,
        TopoKind::Pyramid,
    ] {
        let d = t.path().join(kind.name());
        write_topo(kind, &d, 10.0, 1.0).unwrap();
        let rep = lawine::check::check_dir(&d, &opts(&[]));
        assert!(rep.problems.is_empty(), "{}: {:?}", kind.name(), rep.problems);
        let mut o = opts(&["t_end=3"]);
        o.no_report = true;
        let outs = run_dir(&d, &o).unwrap();
        assert_eq!(outs.len(), 1);
        let s = &outs[0].summary;
        assert!(s["particles_start"].as_u64().unwrap() > 10, "{}: {s}", kind.name());
        if kind != TopoKind::Flat {
            assert!(s["max_pfv_ms"].as_f64().unwrap() > 1.0, "{} does not flow: {s}", kind.name());
        }
    }
    // a second DEM is refused with the fix named
    let e = write_topo(TopoKind::Bowl, &t.path().join("hockey"), 10.0, 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another DEM") && e.contains("--out"), "{e}");
}

#[test]
fn report_is_self_contained_with_a_section_per_simulation() {
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), true);
    let outs = run_dir(&d, &opts(&["t_end=6"])).unwrap();
    // 2 release scenarios x (null, entres)
    assert_eq!(outs.len(), 4);
    let html = std::fs::read_to_string(out(&d).join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<section class=\"sim\"").count(), 4);
    for o in &outs {
        assert!(html.contains(&format!("id=\"sim-{}\"", o.name)), "no section for {}", o.name);
        assert!(html.contains(&format!("href=\"#sim-{}\"", o.name)), "index lacks {}", o.name);
    }
    // nothing external: every src/href is a data URI or an anchor
    for attr in ["src=\"", "href=\"", "url("] {
        for (k, _) in html.match_indices(attr) {
            let rest = &html[k + attr.len()..];
            assert!(
                rest.starts_with("data:") || rest.starts_with('#'),
                "external reference: {}",
                &rest[..rest.len().min(60)]
            );
        }
    }
    assert!(!html.contains("<script"), "no scripts");
    // 3 maps per simulation, each a decodable PNG of a reasonable size
    let mut n = 0;
    for (k, _) in html.match_indices("data:image/png;base64,") {
        let rest = &html[k + 22..];
        let b64 = &rest[..rest.find('"').unwrap()];
        let bytes = b64_decode(b64);
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert!(info.width >= 300 && info.height >= 150, "{}x{}", info.width, info.height);
        // not blank: many colours
        let mut colours: Vec<&[u8]> = buf.chunks(3).collect();
        colours.sort();
        colours.dedup();
        assert!(colours.len() > 50, "{} colours", colours.len());
        n += 1;
    }
    assert_eq!(n, 12);
    // mass and energy charts, summary tables, units on the colour bars (in the PNG) and captions
    assert_eq!(html.matches("<svg class=\"chart\"").count(), 8);
    assert_eq!(html.matches("<table class=\"summary\"").count(), 4);
    assert!(html.contains("1 kPa contour"));
    assert!(html.contains("entrained, cumulative"));
    assert!(out(&d).join("plots").read_dir().unwrap().count() == 12);
}

#[test]
fn rerun_skips_complete_simulations_and_force_redoes_them() {
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), false);
    let o = opts(&["t_end=4"]);
    let first = run_dir(&d, &o).unwrap();
    let peak_and_logs = |m: &BTreeMap<PathBuf, SystemTime>| -> BTreeMap<PathBuf, SystemTime> {
        m.iter()
            .filter(|(p, _)| !p.ends_with("report.html") && !p.parent().unwrap().ends_with("plots"))
            .map(|(p, t)| (p.clone(), *t))
            .collect()
    };
    let before = peak_and_logs(&mtimes(&out(&d)));
    assert!(before.len() >= 6, "{before:?}");
    // no temporary file left behind
    assert!(
        before.keys().all(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.')),
        "{before:?}"
    );
    let maps = || -> BTreeMap<PathBuf, Vec<u8>> {
        mtimes(&out(&d).join("plots"))
            .into_keys()
            .map(|p| (p.clone(), std::fs::read(&p).unwrap()))
            .collect()
    };
    let maps_fresh = maps();
    std::thread::sleep(std::time::Duration::from_millis(30));
    let second = run_dir(&d, &o).unwrap();
    assert_eq!(peak_and_logs(&mtimes(&out(&d))), before, "a complete simulation was redone");
    assert_eq!(first[0].name, second[0].name);
    assert_eq!(first[0].files, second[0].files);
    // the report's maps: from the rasters the first run kept, from the files the second read
    // (it skipped the simulation): the same pictures
    assert_eq!(first[0].peaks.len(), 3, "a fresh run keeps ppr, pft and pfv for its report");
    assert!(second[0].peaks.is_empty());
    assert_eq!(maps_fresh.len(), 3);
    assert!(
        maps() == maps_fresh,
        "the maps drawn from the kept rasters differ from those drawn from the files"
    );
    // --force redoes it
    let mut f = o.clone();
    f.force = true;
    run_dir(&d, &f).unwrap();
    let after = peak_and_logs(&mtimes(&out(&d)));
    assert_eq!(after.keys().collect::<Vec<_>>(), before.keys().collect::<Vec<_>>());
    assert!(after.iter().all(|(p, t)| *t > before[p]), "--force must rewrite every output");
    // an interrupted run leaves no summary: the simulation is redone
    let summary = first[0]
        .files
        .iter()
        .find(|p| p.to_string_lossy().ends_with("_summary.json"))
        .unwrap()
        .clone();
    std::fs::remove_file(&summary).unwrap();
    let t0 = mtimes(&out(&d));
    std::thread::sleep(std::time::Duration::from_millis(30));
    run_dir(&d, &o).unwrap();
    assert!(summary.is_file());
    let peak = first[0].files.iter().find(|p| p.to_string_lossy().contains("_ppr.")).unwrap();
    assert!(mtimes(&out(&d))[peak] > t0[peak], "no summary: must run again");
    // a changed input redoes it too (same name: the configuration did not change)
    let t1 = mtimes(&out(&d));
    std::thread::sleep(std::time::Duration::from_millis(30));
    lawine_io::write_polygons(
        &d.join("Inputs/REL/relHockey.shp"),
        &[(
            ellipse(200.0, 300.0, 60.0, 100.0),
            vec![("thickness".into(), AttrValue::Number(0.9))],
        )],
        None,
    )
    .unwrap();
    let third = run_dir(&d, &o).unwrap();
    assert_eq!(third[0].name, first[0].name);
    assert!(mtimes(&out(&d))[peak] > t1[peak], "a changed release must run again");
    assert!(third[0].summary["release_volume_m3"].as_f64().unwrap() < 0.95 * first[0].summary["release_volume_m3"].as_f64().unwrap());
}

#[test]
fn parallel_jobs_and_exports_give_the_results_of_a_plain_run() {
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), true);
    let read = |outs: &[lawine::run::SimOutput]| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<(String, Vec<u8>)> = outs
            .iter()
            .flat_map(|o| o.files.iter())
            .filter(|p| {
                let n = p.file_name().unwrap().to_string_lossy().into_owned();
                p.parent().unwrap().ends_with("peakFiles") || n.starts_with("mass_") || n.starts_with("energy_")
            })
            .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(p).unwrap()))
            .collect();
        v.sort();
        v
    };
    let mut o = opts(&["t_end=5"]);
    o.no_report = true;
    let serial_outs = run_dir(&d, &o).unwrap();
    let serial = read(&serial_outs);
    assert_eq!(serial.len(), 4 * 5);
    let mut par = o.clone();
    par.jobs = 3;
    par.force = true;
    let parallel_outs = run_dir(&d, &par).unwrap();
    // same order as a serial run
    let names: Vec<&String> = parallel_outs.iter().map(|o| &o.name).collect();
    assert_eq!(
        names,
        serial_outs.iter().map(|o| &o.name).collect::<Vec<_>>(),
        "outputs in release x sim type order"
    );
    assert!(read(&parallel_outs) == serial, "--jobs 3 changed the results");
    // exports step the solver by hand: same results, plus the time steps and particles
    let mut ex = o.clone();
    ex.force = true;
    ex.t_steps = Some("0:2".into());
    ex.particles = true;
    let outs = run_dir(&d, &ex).unwrap();
    assert!(read(&outs) == serial, "--t-steps changed the results");
    let o0 = &outs[0];
    let ts = out(&d).join("timeSteps");
    for res in ["FT", "FV", "P", "FM"] {
        for tt in ["t0.00", "t2.00", "t4.00"] {
            let p = ts.join(format!("{}_{res}_{tt}.asc", o0.name));
            assert!(p.is_file(), "{}", p.display());
            assert!(o0.files.contains(&p), "summary lists {}", p.display());
        }
    }
    // FM sums to the flowing mass at t = 0
    let (fm, _) = lawine_io::read_raster(&ts.join(format!("{}_FM_t0.00.asc", o0.name))).unwrap();
    let m0 = o0.summary["release_mass_kg"].as_f64().unwrap();
    assert!((fm.data.iter().sum::<f64>() / m0 - 1.0).abs() < 1e-3);
    // the final state too (t = 5)
    let final_t = lawine::export::time_tag(o0.summary["simulated_time_s"].as_f64().unwrap());
    assert!(ts.join(format!("{}_FT_{final_t}.asc", o0.name)).is_file());
    // particles: CSV rows = VTK points = particles at the end
    let pd = out(&d).join("particles");
    let csv = std::fs::read_to_string(pd.join(format!("{}_{final_t}.csv", o0.name))).unwrap();
    let rows = csv.lines().count() - 1;
    assert_eq!(rows as u64, o0.summary["particles_end"].as_u64().unwrap());
    let vtp = std::fs::read_to_string(pd.join(format!("{}_{final_t}.vtp", o0.name))).unwrap();
    let doc = roxmltree::Document::parse(&vtp).unwrap();
    assert_eq!(doc.root_element().attribute("type"), Some("PolyData"));
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    assert_eq!(piece.attribute("NumberOfPoints").unwrap().parse::<usize>().unwrap(), rows);
    let arrays: Vec<roxmltree::Node> = doc.descendants().filter(|n| n.has_tag_name("DataArray")).collect();
    let count = |name: Option<&str>, comps: usize| {
        let a = arrays
            .iter()
            .find(|a| a.attribute("Name") == name && a.parent().is_some_and(|p| name.is_some() || p.has_tag_name("Points")))
            .unwrap_or_else(|| panic!("no array {name:?}"));
        let n = a.text().unwrap().split_whitespace().count();
        assert_eq!(n, rows * comps, "{name:?}");
    };
    count(None, 3);
    for (name, comps) in [
        ("velocity", 3),
        ("mass", 1),
        ("thickness", 1),
        ("id", 1),
        ("connectivity", 1),
        ("offsets", 1),
    ] {
        count(Some(name), comps);
    }
    let xyz: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .skip(2)
        .take(3)
        .map(|s| s.parse().unwrap())
        .collect();
    assert!(xyz[0] > 0.0 && xyz[1] > 0.0 && xyz[2] > 50.0, "world coordinates: {xyz:?}");
}

#[test]
fn geotiff_outputs_are_deflate_compressed() {
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), false);
    let asc = d.join("Inputs/hockey.asc");
    let (dem, crs) = lawine_io::read_raster(&asc).unwrap();
    lawine_io::write_tif(&d.join("Inputs/hockey.tif"), &dem, &crs).unwrap();
    std::fs::remove_file(&asc).unwrap();
    let mut o = opts(&["t_end=3"]);
    o.t_steps = Some("1".into());
    o.no_report = true;
    let outs = run_dir(&d, &o).unwrap();
    let tifs: Vec<&PathBuf> = outs[0].files.iter().filter(|p| p.extension().is_some_and(|e| e == "tif")).collect();
    assert_eq!(tifs.len(), 3 + 4 * 2, "{tifs:?}"); // peak files + FT/FV/P/FM at t=1 and at the end
    for p in tifs {
        let mut dec = tiff::decoder::Decoder::new(std::fs::File::open(p).unwrap()).unwrap();
        let c = dec.get_tag_u32(tiff::tags::Tag::Compression).unwrap();
        assert!(c == 8 || c == 32946, "{}: compression {c}", p.display());
    }
}

#[test]
fn t_steps_can_be_set_like_any_key() {
    // documented as a configuration key: `--set t_steps=...` must work as in lawine.toml
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), false);
    let mut o = opts(&["t_end=3", "t_steps=[1, 2]"]);
    o.no_report = true;
    let outs = run_dir(&d, &o).unwrap();
    let ts: Vec<String> = outs[0]
        .files
        .iter()
        .filter(|p| p.to_string_lossy().contains("_FT_t"))
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in ["_FT_t1.00.", "_FT_t2.00."] {
        assert!(ts.iter().any(|n| n.contains(want)), "no {want} in {ts:?}");
    }
    // the --t-steps flag wins over --set
    let t2 = tempfile::tempdir().unwrap();
    let d2 = hockey(t2.path(), false);
    let mut o = opts(&["t_end=3", "t_steps=1"]);
    o.no_report = true;
    o.t_steps = Some("2".into());
    let outs = run_dir(&d2, &o).unwrap();
    let ft: Vec<String> = outs[0]
        .files
        .iter()
        .filter(|p| p.to_string_lossy().contains("_FT_t"))
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(
        ft.iter().any(|n| n.contains("_FT_t2.00.")) && !ft.iter().any(|n| n.contains("_FT_t1.00.")),
        "{ft:?}"
    );
}

#[test]
fn check_lists_every_problem_at_once_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let d = hockey(t.path(), false);
    // feature 0: no thickness; feature 1: far outside the DEM
    lawine_io::write_polygons(
        &d.join("Inputs/REL/relHockey.shp"),
        &[
            (ellipse(200.0, 300.0, 60.0, 100.0), vec![("thickness".into(), AttrValue::Null)]),
            (
                ellipse(90_000.0, 300.0, 60.0, 100.0),
                vec![("thickness".into(), AttrValue::Number(1.0))],
            ),
        ],
        None,
    )
    .unwrap();
    let rep = lawine::check::check_dir(&d, &opts(&["no_such_key=1"]));
    let all = rep.problems.join("\n");
    assert!(rep.problems.len() >= 3, "{all}");
    assert!(all.contains("feature 0") && all.contains("thickness"), "{all}");
    assert!(all.contains("feature 1") && all.contains("outside the DEM"), "{all}");
    assert!(all.contains("no_such_key"), "{all}");
    assert!(
        rep.problems.iter().filter(|p| p.contains("relHockey")).all(|p| p.contains(" — ")),
        "each problem says how to fix it: {all}"
    );
    // the binary: exit code 1, every problem printed, nothing written
    let r = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["run", "--check"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("problem 1:") && err.contains("problem 2:"), "{err}");
    assert!(err.contains("error:") && err.contains("2 problem(s)"), "{err}");
    assert!(!d.join("Outputs").exists());
    // fixed: the check passes and says what would run
    write_topo(TopoKind::Hockey, &d, 10.0, 1.0).unwrap();
    let rep = lawine::check::check_dir(&d, &opts(&[]));
    assert!(rep.problems.is_empty(), "{:?}", rep.problems);
    assert_eq!(rep.plan.len(), 1);
    assert!(!d.join("Outputs").exists());
}

#[test]
fn the_binary_without_a_terminal_prints_plain_lines_and_the_report_path() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("b");
    let bin = env!("CARGO_BIN_EXE_lawine");
    let r = Command::new(bin)
        .args(["topo", "bowl", "--cell-size", "10", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("lawine run"));
    let r = Command::new(bin).args(["run", "--set", "t_end=3"]).arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(
        !err.contains('\r') && !err.contains('\u{1b}'),
        "no progress bar without a terminal: {err:?}"
    );
    assert!(err.contains("running relBowl") && err.contains("report: "), "{err}");
    assert!(d.join("Outputs/lawine/report.html").is_file());
    // --quiet prints nothing
    let r = Command::new(bin)
        .args(["run", "--quiet", "--force", "--set", "t_end=3"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(r.status.success());
    assert_eq!(String::from_utf8_lossy(&r.stderr), "");
    // errors: one line, what / where / how to fix
    let r = Command::new(bin).args(["run", "--t-steps", "x:1"]).arg(&d).output().unwrap();
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.starts_with("error: --t-steps") && err.contains(" — ") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn demo_prints_where_to_look_and_is_quick() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("demo");
    let t0 = std::time::Instant::now();
    let r = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["demo", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    let report = d.join("Outputs/lawine/report.html");
    assert!(report.is_file());
    assert!(stdout.contains("open the report:") && stdout.contains("report.html"), "{stdout}");
    assert!(stdout.contains("_ppr.asc"), "{stdout}");
    assert!(secs < 30.0, "the demo took {secs:.1} s");
}
