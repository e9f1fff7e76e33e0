//! Secondary release against AvaFrame com1DFA 2.1 (tests/data/secrel_com1dfa, see its
//! README): the same avalanche directory with `secRelArea = True` and `False`,
//! com1DFA's peak flow thickness, release time and masses as the reference. The
//! flow from the primary release must trigger the SECREL area in the same time
//! step, release the same (slope-normal) mass and reach as far as in com1DFA.

mod common;
use common::*;
use std::path::Path;

const CASE: &str = "secrel_com1dfa";

/// Peak flow thickness and summary of a lawine run of the case with `ini`.
fn lawine_run(root: &Path, ini: &str) -> (lawine_io::Raster<f64>, serde_json::Value) {
    let mut outs = run_case(CASE, &root.join(ini.trim_end_matches(".ini")), ini, &[]);
    assert_eq!(outs.len(), 1, "one release scenario");
    let out = outs.remove(0);
    (pft_of(&out), out.summary)
}

// com1DFA 2.1 log of the secRelArea = True run (2026-12-15):
//   "Initialized particles. MTot = 1568695.32 kg" (primary), "... MTot = 1869412.79 kg" (SECREL),
//   "Releasing secondary release area sec at t = 8.80 s", final "MTot = 3438108.108664 kg".
// com1DFA prints particles["t"] before it is advanced, i.e. the start of the step that
// ends at 8.9 s; lawine records the end of the step, so the same step is t = 8.9 s.
const C_T_SEC_END_OF_STEP: f64 = 8.9;
const C_MASS_SEC: f64 = 1_869_412.79;
const C_MASS_REL: f64 = 1_568_695.32;
const C_MASS_TOTAL: f64 = 3_438_108.11;
const DT: f64 = 0.1;

#[test]
fn a_secondary_release_is_triggered_and_released_as_in_com1dfa() {
    let t = tempfile::tempdir().unwrap();
    let (c_on, c_off) = (
        read(&data(CASE).join("com1dfa_secrel_pft.asc")),
        read(&data(CASE).join("com1dfa_nosecrel_pft.asc")),
    );
    let (l_on, s_on) = lawine_run(t.path(), "sec_on.ini");
    let (l_off, s_off) = lawine_run(t.path(), "sec_off.ini");
    assert_eq!((l_on.geom.ncols, l_on.geom.nrows), (c_on.geom.ncols, c_on.geom.nrows));

    // the release: one event, in the same time step, with the same mass
    let ev = s_on["secondary_releases"].as_array().expect("secondary_releases");
    assert_eq!(ev.len(), 1, "one secondary release: {ev:?}");
    assert_eq!(ev[0]["name"].as_str(), Some("sec"));
    let (t_sec, m_sec) = (num(&ev[0], "t"), num(&ev[0], "mass_kg"));
    let (m_rel, m_tot) = (num(&s_on, "release_mass_kg"), num(&s_on, "mass_final_kg"));
    println!(
        "secondary release: lawine t = {t_sec:.2} s, {m_sec:.0} kg; com1DFA t = {C_T_SEC_END_OF_STEP:.2} s (end of step), {C_MASS_SEC:.0} kg; \
         total mass lawine {m_tot:.0} kg, com1DFA {C_MASS_TOTAL:.0} kg"
    );
    // measured 2026-12-15: t 8.9 s (the same step), 1877958 kg (+0.46 %), total 3443602 kg (+0.16 %)
    assert!((t_sec - C_T_SEC_END_OF_STEP).abs() <= 2.0 * DT + 1e-6, "released at t = {t_sec} s");
    assert!(
        (m_sec / C_MASS_SEC - 1.0).abs() < 0.02,
        "secondary mass {m_sec} kg, com1DFA {C_MASS_SEC} kg"
    );
    assert!(
        (m_rel / C_MASS_REL - 1.0).abs() < 0.02,
        "release mass {m_rel} kg, com1DFA {C_MASS_REL} kg"
    );
    assert!(
        (m_tot / C_MASS_TOTAL - 1.0).abs() < 0.02,
        "total mass {m_tot} kg, com1DFA {C_MASS_TOTAL} kg"
    );
    // the thickness is slope-normal in both: rho * h * A / cos(35 deg) = 1.875e6 kg for the
    // 80 m x 120 m, 0.8 m area on the 35 deg plane (a vertical thickness would give 1.536e6 kg)
    let slope_normal = 200.0 * 0.8 * 80.0 * 120.0 / 35f64.to_radians().cos();
    assert!(
        (m_sec / slope_normal - 1.0).abs() < 0.02,
        "secondary mass {m_sec} kg, slope-normal {slope_normal} kg"
    );

    // secRelArea = False: the SECREL area is ignored
    let ev_off = s_off["secondary_releases"].as_array().map_or(0, |a| a.len());
    assert_eq!(ev_off, 0, "secRelArea = False released {ev_off} areas");
    assert!(num(&s_off, "mass_secondary_kg").abs() < 1e-9);

    // footprints, runouts and peak thickness
    let (fc_on, rc_on) = footprint(&c_on);
    let (fc_off, rc_off) = footprint(&c_off);
    let (fl_on, rl_on) = footprint(&l_on);
    let (fl_off, rl_off) = footprint(&l_off);
    let (iou_on, iou_off) = (iou(&fc_on, &fl_on), iou(&fc_off, &fl_off));
    println!(
        "IoU with the secondary release {iou_on:.3}, without {iou_off:.3}; runout com1DFA {rc_on} / {rc_off} m, lawine {rl_on} / {rl_off} m; \
         max pft com1DFA {:.2} m, lawine {:.2} m",
        max(&c_on),
        max(&l_on)
    );
    // measured 2026-12-15: IoU 0.991 / 0.977; runout 530 / 425 m (com1DFA), 530 / 420 m (lawine); max pft 3.84 / 3.81 m
    assert!(iou_on >= 0.95, "with the secondary release: IoU {iou_on}");
    assert!(iou_off >= 0.95, "without it: IoU {iou_off}");
    assert!(
        (rl_on - rc_on).abs() <= 10.0,
        "runout with the secondary release: lawine {rl_on} m, com1DFA {rc_on} m"
    );
    assert!(
        (rl_off - rc_off).abs() <= 10.0,
        "runout without it: lawine {rl_off} m, com1DFA {rc_off} m"
    );
    // the secondary release's effect: the avalanche runs about 100 m further, as in com1DFA
    assert!(
        rc_on > rc_off + 50.0 && rl_on > rl_off + 50.0,
        "runouts: com1DFA {rc_on} / {rc_off} m, lawine {rl_on} / {rl_off} m"
    );
    assert!(
        (max(&l_on) / max(&c_on) - 1.0).abs() < 0.1,
        "max pft lawine {} m, com1DFA {} m",
        max(&l_on),
        max(&c_on)
    );
}

/// The SECREL polygon of the case with every edge moved `inset` m inwards (its
/// vertices then lie between cell centres).
fn shrink_secrel(d: &Path, inset: f64) {
    use geo::{Coord, LineString, Polygon};
    let shp = d.join("Inputs/SECREL/secrel.shp");
    let (feats, _) = lawine_io::read_polygons(&shp).unwrap();
    let f = &feats[0];
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in &f.polygon.0 {
        for c in p.exterior().coords() {
            (x0, x1, y0, y1) = (x0.min(c.x), x1.max(c.x), y0.min(c.y), y1.max(c.y));
        }
    }
    let (x0, x1, y0, y1) = (x0 + inset, x1 - inset, y0 + inset, y1 - inset);
    let c = |x, y| Coord { x, y };
    let poly = Polygon::new(LineString(vec![c(x0, y0), c(x0, y1), c(x1, y1), c(x1, y0), c(x0, y0)]), vec![]);
    let attrs: Vec<(String, lawine_io::AttrValue)> = f.attrs.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    lawine_io::write_polygons(&shp, &[(poly, attrs)], None).unwrap();
}

#[test]
fn the_trigger_area_and_the_thickness_switch_follow_com1dfa() {
    // com1DFA 2.1 (2026-12-15) with the edges moved 2.5 m inwards: its area raster (the
    // polygon widened by half a cell diagonal) keeps the 17 x 25 cells, and the area is
    // released in the same step as before (t = 8.9 s at the end of the step)
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("inset");
    copy_dir(&data(CASE).join("Inputs"), &d.join("Inputs"));
    shrink_secrel(&d, 2.5);
    let out = run_in(&d, &data(CASE).join("sec_on.ini"), &[]).remove(0);
    let ev = out.summary["secondary_releases"].as_array().unwrap().clone();
    assert_eq!(ev.len(), 1);
    let t_sec = num(&ev[0], "t");
    assert!(
        (t_sec - C_T_SEC_END_OF_STEP).abs() <= DT + 1e-6,
        "released at t = {t_sec} s (com1DFA 8.9 s)"
    );
    // com1DFA with secondaryRelThFromFile = False and secondaryRelTh = 0.5: every area
    // 0.5 m whatever its attribute says; it released 1 178 556 kg
    let set = ["secondary_rel_th_from_file=false", "secondary_rel_th=0.5"];
    let out = run_case(CASE, &t.path().join("fixed_th"), "sec_on.ini", &set).remove(0);
    let ev = out.summary["secondary_releases"].as_array().unwrap().clone();
    let m = num(&ev[0], "mass_kg");
    assert!(
        (m / 1_178_556.0 - 1.0).abs() < 0.02,
        "secondary mass {m} kg with a 0.5 m thickness (com1DFA 1178556 kg)"
    );
}
