//! Helpers of the comparisons with com1DFA 2.1 (`*_com1dfa.rs`): the committed
//! case data, a copy of its inputs to run in, and the footprint figures.
#![allow(dead_code)] // each test file uses a part

use lawine::run::{run_dir, SimOutput};
use lawine::RunOpts;
use std::path::{Path, PathBuf};

/// `tests/data/<case>` of this crate.
pub fn data(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(case)
}

pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let q = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &q);
        } else {
            std::fs::copy(&p, &q).unwrap();
        }
    }
}

/// Copy `case`'s inputs to `dir` and run lawine there with the case's `ini` and `set` overrides.
pub fn run_case(case: &str, dir: &Path, ini: &str, set: &[&str]) -> Vec<SimOutput> {
    copy_dir(&data(case).join("Inputs"), &dir.join("Inputs"));
    run_in(dir, &data(case).join(ini), set)
}

/// Run lawine on the avalanche directory `dir` with `ini` and `set` overrides, quietly, without report.
pub fn run_in(dir: &Path, ini: &Path, set: &[&str]) -> Vec<SimOutput> {
    let opts = RunOpts {
        ini: Some(ini.to_path_buf()),
        set: set.iter().map(|s| s.to_string()).collect(),
        quiet: true,
        no_report: true,
        ..Default::default()
    };
    run_dir(dir, &opts).unwrap()
}

/// The peak flow thickness a run wrote.
pub fn pft_of(out: &SimOutput) -> lawine_io::Raster<f64> {
    let pft = out.files.iter().find(|f| f.to_string_lossy().ends_with("_pft.asc")).unwrap();
    lawine_io::read_raster(pft).unwrap().0
}

pub fn read(path: &Path) -> lawine_io::Raster<f64> {
    lawine_io::read_raster(path).unwrap().0
}

/// Cells with pft > 0.1 m and the runout: the largest x [m from the DEM's first column] among them.
pub fn footprint(r: &lawine_io::Raster<f64>) -> (Vec<bool>, f64) {
    let g = &r.geom;
    let fp: Vec<bool> = r.data.iter().map(|v| v.is_finite() && *v > 0.1).collect();
    let runout = (0..g.len())
        .filter(|&c| fp[c])
        .map(|c| (c % g.ncols) as f64 * g.csz)
        .fold(f64::NAN, f64::max);
    (fp, runout)
}

/// Footprint cells beyond `x` [m from the DEM's first column].
pub fn beyond(r: &lawine_io::Raster<f64>, x: f64) -> usize {
    let (fp, _) = footprint(r);
    (0..fp.len())
        .filter(|&c| fp[c] && (c % r.geom.ncols) as f64 * r.geom.csz > x)
        .count()
}

pub fn iou(a: &[bool], b: &[bool]) -> f64 {
    assert_eq!(a.len(), b.len(), "rasters of different sizes");
    let i = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let u = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    i as f64 / u.max(1) as f64
}

/// IoU of the two footprints (pft > 0.1 m).
pub fn footprint_iou(a: &lawine_io::Raster<f64>, b: &lawine_io::Raster<f64>) -> f64 {
    iou(&footprint(a).0, &footprint(b).0)
}

pub fn max(r: &lawine_io::Raster<f64>) -> f64 {
    r.data.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max)
}

pub fn num(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("no number `{k}` in {v}"))
}
