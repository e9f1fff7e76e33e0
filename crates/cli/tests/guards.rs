//! Numerical guards (issue 17 item 3): a simulation that blows up (here: faster than a lowered
//! `--speed-guard`) ends with a one-line error naming the step, the position and the likely
//! causes, writes no result but a summary saying how it ended, and the other simulations of
//! the run go on; no value that is not a finite number reaches a raster or a log.

use lawine::topo_cmd::{ellipse, write_topo, TopoKind};
use lawine_io::AttrValue;
use std::process::Command;

#[test]
fn a_blown_up_simulation_fails_alone_and_says_where_and_when() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ava");
    write_topo(TopoKind::Parabola, &d, 10.0, 1.5).unwrap();
    // a second release at rest in the flat runout: it never gets fast
    lawine_io::write_polygons(
        &d.join("Inputs/REL/relFlat.shp"),
        &[(
            ellipse(2200.0, 300.0, 40.0, 40.0),
            vec![("thickness".into(), AttrValue::Number(0.5))],
        )],
        None,
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args([
            "run",
            d.to_str().unwrap(),
            "--speed-guard",
            "15",
            "--set",
            "t_end=60",
            "--no-report",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    let e = errors[0];
    assert!(
        e.contains("relParabola") && e.contains("blew up after step") && e.contains("x = ") && e.contains("likely causes"),
        "{e}"
    );
    // the blown-up simulation: a summary that says so, no peak file
    let outd = d.join("Outputs/lawine");
    let summaries: Vec<serde_json::Value> = std::fs::read_dir(&outd)
        .unwrap()
        .filter_map(|f| f.ok())
        .filter(|f| f.file_name().to_string_lossy().ends_with("_summary.json"))
        .map(|f| serde_json::from_str(&std::fs::read_to_string(f.path()).unwrap()).unwrap())
        .collect();
    assert_eq!(summaries.len(), 2);
    let failed = summaries.iter().find(|s| s["release_scenario"] == "relParabola").unwrap();
    assert_eq!(failed["status"], "failed");
    assert_eq!(failed["stop_reason"], "blow_up");
    assert!(failed["blow_up"]["speed"].as_f64().unwrap() > 15.0);
    let peak = outd.join("peakFiles");
    let names: Vec<String> = std::fs::read_dir(&peak)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with("relParabola")), "{names:?}");
    // the other one went on and finished
    let ok = summaries.iter().find(|s| s["release_scenario"] == "relFlat").unwrap();
    assert_eq!(ok["status"], "ok");
    assert!(
        names.iter().any(|n| n.starts_with("relFlat") && n.ends_with("_ppr.asc")),
        "{names:?}"
    );
    // a re-run without the lowered guard redoes the failed one (its summary has no fingerprint)
    let again = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["run", d.to_str().unwrap(), "--set", "t_end=60", "--no-report"])
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&again.stdout),
        String::from_utf8_lossy(&again.stderr)
    );
    let so = format!(
        "{}{}",
        String::from_utf8_lossy(&again.stdout),
        String::from_utf8_lossy(&again.stderr)
    );
    assert!(so.contains("skipping relFlat") && !so.contains("skipping relParabola"), "{so}");
}

#[test]
fn a_speed_guard_that_is_not_a_speed_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("ava");
    write_topo(TopoKind::Flat, &d, 10.0, 1.0).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["run", d.to_str().unwrap(), "--speed-guard=-3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--speed-guard") && err.contains("above 0"), "{err}");
    assert!(!d.join("Outputs").exists());
}
