//! Fast variants of every `lawine verify` case (docs/verification.md):
//! coarse enough for seconds in the optimised test profile, each asserting
//! the thresholds that hold at that resolution. Where the fast variant is
//! com1DFA's own set-up (similarity 5 m) the bound is lawine's measured
//! level: the gap to com1DFA's figure is listed in docs/verification.md,
//! not hidden here.

use lawine_analysis::cases::{self, Level};

fn show(c: &cases::CaseOutput) {
    for r in &c.records {
        eprintln!(
            "{:<12} {:<40} {:>12.6} thr {:?} com1DFA {:?}",
            r.test, r.metric, r.value, r.threshold, r.com1dfa_value
        );
    }
}

fn get(c: &cases::CaseOutput, m: &str) -> f64 {
    c.value(m).unwrap_or_else(|| panic!("no figure {m}"))
}

#[test]
fn similarity_solution_5m_member() {
    let c = cases::similarity(Level::Fast).unwrap();
    show(&c);
    // at the field's own time com1DFA 2.1 reaches 0.0799 / 0.1458 / 0.0987 / 0.1957 here
    // (0.070 / 0.143 / 0.083 / 0.174 as simiSolTest reports them, the solution 0.1056 s later:
    // the `*_com1dfa_timing` figures); lawine measured 0.075 / 0.144 / 0.094 / 0.175
    // (0.065 / 0.131 / 0.078 / 0.156); the bounds are lawine's level plus a margin
    assert!(get(&c, "h_l2_rel_5m") < 0.080);
    assert!(get(&c, "h_lmax_rel_5m") < 0.16);
    assert!(get(&c, "hu_l2_rel_5m") < 0.10);
    assert!(get(&c, "hu_lmax_rel_5m") < 0.185);
    assert!(get(&c, "h_l2_rel_5m_com1dfa_timing") < 0.072);
    assert!(get(&c, "hu_l2_rel_5m_com1dfa_timing") < 0.085);
    // every figure carries com1DFA's threshold and value
    assert!(c.records.iter().all(|r| r.threshold.is_some() && r.com1dfa_value.is_some()));
}

#[test]
fn similarity_without_friction_is_far_off() {
    // the comparison can fail: the same run without basal friction slides away from the solution
    let r = cases::run_similarity_with(
        cases::SimiConfig {
            csz: 5.0,
            n_ppk0: 10.0,
            a_ppk: -0.5,
        },
        |p| p.mu_coulomb = 0.0,
    )
    .unwrap();
    assert!(r.h.l2 > 0.5 && r.momentum.l2 > 0.5, "{:?} {:?}", r.h, r.momentum);
}

#[test]
fn similarity_error_decreases_with_the_kernel_radius() {
    let c = cases::similarity_convergence(Level::Fast).unwrap();
    show(&c);
    assert!(get(&c, "order_h_l2_rk_nppk0_10") > 0.2);
    assert!(get(&c, "order_hu_l2_rk_nppk0_10") > 0.1);
}

#[test]
fn dam_break_5m() {
    let c = cases::dambreak(Level::Fast).unwrap();
    show(&c);
    // com1DFA reaches 0.146 at 3 m; lawine 0.136 at 5 m already (0.116 at 3 m)
    assert!(get(&c, "h_l2_rel") <= cases::DAM_COM1DFA_H_L2);
    assert!(get(&c, "hu_l2_rel") <= cases::DAM_COM1DFA_HU_L2);
    assert!(c.passed());
}

#[test]
fn energy_line_10m() {
    let c = cases::energy_line(Level::Fast).unwrap();
    show(&c);
    assert!(get(&c, "runout_angle_error_deg").abs() <= cases::EL_ANGLE_THRESHOLD);
    assert!((get(&c, "runout_angle_deg") - 0.4f64.atan().to_degrees()).abs() < 0.01);
    assert!(get(&c, "runout_s_error_m").abs() < 0.05);
    assert!(get(&c, "runout_z_error_m").abs() <= cases::EL_Z_THRESHOLD);
    assert!(get(&c, "rmse_velocity_altitude_m") < 0.01);
    assert_eq!(get(&c, "max_speed_at_end_m_s"), 0.0, "the run must end at rest");
}

#[test]
fn energy_line_detects_a_wrong_friction_law() {
    // a solver that applied a different friction coefficient (0.38 for 0.4) must be caught
    let c = cases::energy_line_with(Level::Fast, |p| p.mu_coulomb = 0.38).unwrap();
    assert!(get(&c, "runout_angle_error_deg").abs() > 0.5);
}

#[test]
fn flat_plane_pile_stays_without_drift_or_grid_pattern() {
    let c = cases::flat_plane(Level::Fast).unwrap();
    show(&c);
    assert!(get(&c, "max_speed_at_end_m_s") <= cases::FP_UMAX_THRESHOLD);
    assert!(get(&c, "centre_of_mass_drift_m") < 0.25);
    assert!(get(&c, "mean_particle_displacement_m") < 7.0);
    assert!(get(&c, "footprint_four_fold_anisotropy") < 0.015);
    assert!(get(&c, "flank_slope_over_mu") <= cases::FP_SLOPE_THRESHOLD);
}

#[test]
fn rotated_releases_in_a_bowl_coincide() {
    let c = cases::rotation(Level::Fast).unwrap();
    show(&c);
    for th in ["120", "225"] {
        assert!(get(&c, &format!("footprint_iou_{th}_vs_0")) >= cases::ROT_IOU_THRESHOLD);
        assert!(get(&c, &format!("runout_s_diff_{th}_vs_0_m")).abs() <= cases::ROT_S_THRESHOLD_FAST);
        assert!(get(&c, &format!("runout_angle_diff_{th}_vs_0_deg")).abs() <= cases::ROT_ANGLE_THRESHOLD);
    }
}
