//! Dams against AvaFrame com1DFA 2.1 (tests/data/dam_com1dfa, see its README): the
//! same avalanche directory with and without the dam, com1DFA's peak flow
//! thickness as the reference. A dam drawn the AvaFrame way (upstream face on
//! the left of the line) must hold the flow as com1DFA's does.

mod common;
use common::*;
use std::path::Path;

const CASE: &str = "dam_com1dfa";

/// Peak flow thickness of a lawine run of the case with `ini`.
fn lawine_pft(root: &Path, ini: &str) -> lawine_io::Raster<f64> {
    pft_of(&run_case(CASE, &root.join(ini.trim_end_matches(".ini")), ini, &[])[0])
}

#[test]
fn a_dam_holds_the_flow_as_in_com1dfa() {
    let t = tempfile::tempdir().unwrap();
    let (c_on, c_off) = (
        read(&data(CASE).join("com1dfa_dam_pft.asc")),
        read(&data(CASE).join("com1dfa_nodam_pft.asc")),
    );
    let (l_on, l_off) = (lawine_pft(t.path(), "dam_on.ini"), lawine_pft(t.path(), "dam_off.ini"));
    assert_eq!((l_on.geom.ncols, l_on.geom.nrows), (c_on.geom.ncols, c_on.geom.nrows));
    // footprint cells downstream of the dam (x > 375 m)
    let (bc_on, bc_off, bl_on, bl_off) = (
        beyond(&c_on, 375.0),
        beyond(&c_off, 375.0),
        beyond(&l_on, 375.0),
        beyond(&l_off, 375.0),
    );
    let (iou_on, iou_off) = (footprint_iou(&c_on, &l_on), footprint_iou(&c_off, &l_off));
    println!("IoU with dam {iou_on:.3}, without {iou_off:.3}; cells behind the dam: com1DFA {bc_on} / {bc_off}, lawine {bl_on} / {bl_off}");
    // measured 2026-12-15: IoU 0.982 with the dam, 0.977 without; behind the dam 20 / 160 (com1DFA), 23 / 152 (lawine)
    assert!(iou_off >= 0.95, "without the dam: IoU {iou_off}");
    assert!(iou_on >= 0.95, "with the dam: IoU {iou_on}");
    // the dam's effect: most of the flow that passed x = 375 m is held back, as in com1DFA
    assert!(bc_off > 100 && bl_off > 100, "the flow reaches beyond the dam line without the dam");
    assert!(bl_on * 4 < bl_off, "lawine: {bl_on} cells behind the dam, {bl_off} without it");
    assert!(bl_on.abs_diff(bc_on) <= 15, "cells behind the dam: lawine {bl_on}, com1DFA {bc_on}");
}
