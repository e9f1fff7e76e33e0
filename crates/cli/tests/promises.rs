//! The promises of docs/reliability.md that need a real process: a run
//! killed with SIGKILL and started again gives the outputs of an
//! uninterrupted run; two runs on one directory at once do no harm.

use geo::{Coord, LineString, Polygon};
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

fn ava(root: &Path, name: &str) -> PathBuf {
    let d = root.join(name);
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    let dem = topo::inclined(600.0, 150.0, 5.0, 30.0);
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), &dem, &Crs::default()).unwrap();
    let f = vec![(square(40.0, 50.0, 50.0), vec![("thickness".to_string(), AttrValue::Number(1.0))])];
    lawine_io::write_polygons(&d.join("Inputs/REL/rel.shp"), &f, None).unwrap();
    std::fs::write(d.join("lawine.toml"), "t_end = 20.0\nsim_type_list = [\"null\"]\n").unwrap();
    d
}

fn lawine(d: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lawine"));
    c.args(["run", "-q", "--no-report"]).arg(d);
    c
}

/// The outputs that do not depend on the wall clock: rasters and logs, by name (hidden temporary files left by a kill aside).
fn outputs(d: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut dirs = vec![d.join("Outputs/lawine")];
    while let Some(x) = dirs.pop() {
        for e in std::fs::read_dir(&x).unwrap().filter_map(|e| e.ok()) {
            let p = e.path();
            let name = p.strip_prefix(d).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                dirs.push(p);
            } else if !e.file_name().to_string_lossy().starts_with('.') && !name.ends_with(".json") {
                m.insert(name, std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

#[test]
fn a_run_killed_and_started_again_gives_the_outputs_of_a_plain_run() {
    let t = tempfile::tempdir().unwrap();
    let plain = ava(t.path(), "plain");
    let t0 = std::time::Instant::now();
    assert!(lawine(&plain).status().unwrap().success());
    let full_ms = t0.elapsed().as_millis() as u64;
    let want = outputs(&plain);
    assert!(want.keys().any(|k| k.ends_with("_ppr.asc")), "{:?}", want.keys());
    eprintln!("a plain run takes {full_ms} ms");
    // killed while reading, in the time loop, while writing
    for (k, wait_ms) in [full_ms / 10, full_ms / 2, full_ms * 9 / 10].into_iter().enumerate() {
        let d = ava(t.path(), &format!("killed{k}"));
        let mut child = lawine(&d).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(wait_ms));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        assert!(
            lawine(&d).status().unwrap().success(),
            "the run after the kill at {wait_ms} ms failed"
        );
        assert_eq!(outputs(&d), want, "outputs after a kill at {wait_ms} ms differ from a plain run's");
    }
}

#[test]
fn two_runs_on_one_directory_at_once_do_no_harm() {
    let t = tempfile::tempdir().unwrap();
    let plain = ava(t.path(), "plain");
    assert!(lawine(&plain).status().unwrap().success());
    let d = ava(t.path(), "twice");
    let a = lawine(&d).spawn().unwrap();
    let b = lawine(&d).spawn().unwrap();
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success());
    assert_eq!(outputs(&d), outputs(&plain));
}
