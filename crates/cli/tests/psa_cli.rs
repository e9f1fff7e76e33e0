//! `lawine run` with the powder-snow cloud (issue 15) on a generated path: the cloud's peak
//! files, logs, summary and report section; a re-run skips it; an out-of-range cloud key is
//! refused before anything is written; without the cloud nothing of it appears.

use lawine::run::run_dir;
use lawine::topo_cmd::{write_topo, TopoKind};
use lawine::RunOpts;
use std::path::Path;
use std::process::Command;

fn opts(set: &[&str]) -> RunOpts {
    RunOpts {
        quiet: true,
        set: set.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    }
}

fn parabola(root: &Path) -> std::path::PathBuf {
    let d = root.join("ava");
    write_topo(TopoKind::Parabola, &d, 10.0, 1.5).unwrap();
    d
}

#[test]
fn a_run_with_the_cloud_writes_its_files_summary_and_report() {
    let tmp = tempfile::tempdir().unwrap();
    let d = parabola(tmp.path());
    let outs = run_dir(&d, &opts(&["psa=true", "t_end=150"])).unwrap();
    assert_eq!(outs.len(), 1);
    let o = &outs[0];
    let out = d.join("Outputs/lawine");
    // the five cloud rasters beside the dense ones, in the DEM's format
    for res in ["ppr", "pft", "pfv", "pden", "dep"] {
        let f = o.peak_file("psa", res).unwrap_or_else(|| panic!("no psa {res} file"));
        assert!(f.exists(), "{}", f.display());
        assert!(f.file_name().unwrap().to_string_lossy().contains("_psa_"));
        let (r, _) = lawine_io::read_raster(&f).unwrap();
        assert!(r.data.iter().any(|v| v.is_finite() && *v > 0.0), "{res} is empty");
    }
    assert!(o.peak_file("dfa", "ppr").is_some());
    // the cloud's figures in the summary, the snow budget closed
    let p = &o.summary["psa"];
    let num = |k: &str| p[k].as_f64().unwrap_or_else(|| panic!("summary psa.{k}"));
    assert!(num("snow_suspended_kg") > 0.0 && num("max_height_m") > 1.0 && num("max_pressure_kpa") > 0.0);
    assert!(num("worst_snow_budget_residual_kg") <= 1e-9 * o.summary["release_mass_kg"].as_f64().unwrap());
    assert!(num("runout_beyond_dense_m").is_finite());
    // the logs gain the cloud's columns
    let mass = std::fs::read_to_string(out.join(format!("mass_{}.txt", o.name))).unwrap();
    assert!(mass.lines().next().unwrap().contains("cloud_snow, suspended, settled"));
    let energy = std::fs::read_to_string(out.join(format!("energy_{}.txt", o.name))).unwrap();
    assert!(energy.starts_with("time, kinetic_energy, cloud_kinetic_energy"));
    // the report shows the cloud and the larger of the two pressures
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Powder-snow cloud") && html.contains("larger peak pressure of both parts"));
    // a second run skips the complete simulation
    let again = run_dir(&d, &opts(&["psa=true", "t_end=150"])).unwrap();
    assert_eq!(again[0].summary["fingerprint"], o.summary["fingerprint"]);
}

#[test]
fn without_the_cloud_nothing_of_it_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let d = parabola(tmp.path());
    let outs = run_dir(&d, &opts(&["t_end=60"])).unwrap();
    let o = &outs[0];
    assert!(o.summary.get("psa").is_none());
    assert!(o.files.iter().all(|f| !f.to_string_lossy().contains("_psa_")));
    assert!(o.summary["configuration"]
        .as_object()
        .unwrap()
        .keys()
        .all(|k| !k.starts_with("psa")));
    let mass = std::fs::read_to_string(d.join(format!("Outputs/lawine/mass_{}.txt", o.name))).unwrap();
    assert_eq!(mass.lines().next().unwrap(), "time, current, entrained, detrained");
}

#[test]
fn a_cloud_key_out_of_range_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let d = parabola(tmp.path());
    for (kv, key) in [
        ("psa_cfl=1.5", "psa_cfl"),
        ("psa_settling_velocity=-0.2", "psa_settling_velocity"),
        ("psa_cell_size=2", "psa_cell_size"),
        ("psa_rho_inj=0", "psa_rho_inj"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_lawine"))
            .args(["run", d.to_str().unwrap(), "--set", "psa=true", "--set", kv])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
        assert_eq!(lines.len(), 1, "{err}");
        assert!(lines[0].contains(key) && lines[0].contains("must be"), "{err}");
        assert!(!d.join("Outputs").exists(), "{kv}: something was written");
    }
}

#[test]
fn verify_psa_fast_writes_seven_cases_with_their_plots() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("v");
    let o = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["verify", "psa", "--fast", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("verify.json")).unwrap()).unwrap();
    let recs = v.as_array().unwrap();
    for case in [
        "psa_ritter",
        "psa_lake",
        "psa_settling",
        "psa_inclined",
        "psa_radial",
        "psa_budget",
        "psa_joint_stop",
    ] {
        let with_threshold = recs.iter().filter(|r| r["test"] == case && !r["threshold"].is_null()).count();
        assert!(with_threshold > 0, "{case}: no figure with a threshold");
        assert_eq!(&std::fs::read(out.join(format!("{case}.png"))).unwrap()[1..4], b"PNG", "{case}");
    }
}
