//! Dams against AvaFrame com1DFA 2.1 (tests/data/dam_com1dfa, see its README): the
//! same avalanche directory with and without the dam, com1DFA's peak flow
//! thickness as the reference. A dam drawn the AvaFrame way (upstream face on
//! the left of the line) must hold the flow as com1DFA's does.

use lawine::run::run_dir;
use lawine::RunOpts;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/dam_com1dfa")
}

fn copy_dir(from: &Path, to: &Path) {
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

/// Peak flow thickness of a lawine run of the case with `ini`.
fn lawine_pft(root: &Path, ini: &str) -> lawine_io::Raster<f64> {
    let d = root.join(ini.trim_end_matches(".ini"));
    copy_dir(&data().join("Inputs"), &d.join("Inputs"));
    let opts = RunOpts {
        ini: Some(data().join(ini)),
        quiet: true,
        no_report: true,
        ..Default::default()
    };
    let outs = run_dir(&d, &opts).unwrap();
    let pft = outs[0].files.iter().find(|f| f.to_string_lossy().ends_with("_pft.asc")).unwrap();
    lawine_io::read_raster(pft).unwrap().0
}

/// Cells with pft > 0.1 m, and those of them downstream of the dam (x > 375 m).
fn footprint(r: &lawine_io::Raster<f64>) -> (Vec<bool>, usize) {
    let g = &r.geom;
    let fp: Vec<bool> = r.data.iter().map(|v| v.is_finite() && *v > 0.1).collect();
    let behind = (0..g.len()).filter(|&c| fp[c] && (c % g.ncols) as f64 * g.csz > 375.0).count();
    (fp, behind)
}

fn iou(a: &[bool], b: &[bool]) -> f64 {
    let i = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let u = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    i as f64 / u.max(1) as f64
}

#[test]
fn a_dam_holds_the_flow_as_in_com1dfa() {
    let t = tempfile::tempdir().unwrap();
    let (c_on, _) = lawine_io::read_raster(&data().join("com1dfa_dam_pft.asc")).unwrap();
    let (c_off, _) = lawine_io::read_raster(&data().join("com1dfa_nodam_pft.asc")).unwrap();
    let (l_on, l_off) = (lawine_pft(t.path(), "dam_on.ini"), lawine_pft(t.path(), "dam_off.ini"));
    assert_eq!((l_on.geom.ncols, l_on.geom.nrows), (c_on.geom.ncols, c_on.geom.nrows));
    let (fc_on, bc_on) = footprint(&c_on);
    let (fc_off, bc_off) = footprint(&c_off);
    let (fl_on, bl_on) = footprint(&l_on);
    let (fl_off, bl_off) = footprint(&l_off);
    let (iou_on, iou_off) = (iou(&fc_on, &fl_on), iou(&fc_off, &fl_off));
    println!("IoU with dam {iou_on:.3}, without {iou_off:.3}; cells behind the dam: com1DFA {bc_on} / {bc_off}, lawine {bl_on} / {bl_off}");
    // measured 2026-12-15: IoU 0.982 with the dam, 0.977 without; behind the dam 20 / 160 (com1DFA), 23 / 152 (lawine)
    assert!(iou_off >= 0.95, "without the dam: IoU {iou_off}");
    assert!(iou_on >= 0.95, "with the dam: IoU {iou_on}");
    // the dam's effect: most of the flow that passed x = 375 m is held back, as in com1DFA
    assert!(bc_off > 100 && bl_off > 100, "the flow reaches beyond the dam line without the dam");
    assert!(bl_on * 4 < bl_off, "lawine: {bl_on} cells behind the dam, {bl_off} without it");
    assert!(bl_on.abs_diff(bc_on) <= 15, "cells behind the dam: lawine {bl_on}, com1DFA {bc_on}");
}
