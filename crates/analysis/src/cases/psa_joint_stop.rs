//! Powder-snow set-up 7 (docs/psa.md, docs/model.md §7.4): the joint stop. A coupled run in
//! which the dense flow meets its stop criterion while the cloud still runs on (the set-up of
//! `a_cloud_that_runs_on_keeps_the_run_going_until_it_stops_too` in
//! `crates/coupling/tests/coupled.rs`: the parabolic track, `stop_crit = 0.05`,
//! `psa_ew_max = 0.02`, `psa_settling_velocity = 0.1`). Figures:
//!
//! * `steps_after_first_joint_below`: the steps between the first step where both parts are
//!   below their fraction and the end (exact: 0);
//! * `dense_below_steps_before_end`: the steps between the dense flow's first step below its
//!   criterion and the end (at least 1: the cloud kept the run going);
//! * `cloud_ke_end_over_peak`: the cloud's kinetic energy at the end over its peak, at most
//!   `stop_crit`.
//!
//! Fast: a 10 m DEM (Full: 5 m).

use super::case::{CaseError, CaseOutput, Level};
use super::common::r4;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_coupling::Avalanche;
use lawine_dfa::{Params, Scenario, Simulation, StopReason};
use lawine_psa::PsaParams;
use lawine_terrain::{topo, Mesh};
use serde_json::json;
use std::time::Instant;

const STOP_CRIT: f64 = 0.05;

/// The run ends when both parts are below their threshold, not before.
pub fn psa_joint_stop(level: Level) -> Result<CaseOutput, CaseError> {
    let csz = match level {
        Level::Fast => 10.0,
        Level::Full => 5.0,
    };
    let dem = topo::parabola(2000.0, 400.0, csz, 500.0, 1200.0, 20.0);
    let rel = topo::disc_release(&dem, 150.0, 200.0, 40.0, 1.0);
    let p = Params {
        t_end: 400.0,
        stop_crit: STOP_CRIT,
        ..Params::default()
    };
    let sc = Scenario::null(Mesh::new(&dem), rel, p);
    let psa = PsaParams {
        psa: true,
        psa_ew_max: 0.02,
        psa_settling_velocity: 0.1,
        ..PsaParams::default()
    };
    let start = Instant::now();
    let mut av = Avalanche::new(Simulation::new(sc)?, &psa).map_err(|e| CaseError::Analysis(e.to_string()))?;
    let reason = loop {
        if let Some(r) = av.advance() {
            break r;
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    let cp = av.cloud.as_ref().ok_or_else(|| CaseError::Analysis("no cloud".into()))?;
    let log = &cp.log;
    let end = log.len() - 1;
    let first_both = log.iter().position(|r| r.dense_below && r.cloud_below).unwrap_or(usize::MAX);
    let off = if first_both == usize::MAX {
        f64::INFINITY
    } else {
        (end as f64 - first_both as f64).abs()
    };
    let first_dense = log.iter().position(|r| r.dense_below);
    let dense_before = first_dense.map(|k| (end - k) as f64).unwrap_or(f64::NAN);
    let peak = log.iter().map(|r| r.kinetic_energy).fold(0.0, f64::max);
    let ke_ratio = log[end].kinetic_energy / peak;
    let name = "psa_joint_stop";
    let records = vec![
        Record::new(name, "steps_after_first_joint_below", off, Some(0.0), None),
        Record::at_least(name, "dense_below_steps_before_end", dense_before, 1.0, None),
        Record::new(
            name,
            "dense_below_time_before_end_s",
            first_dense.map(|k| log[end].t - log[k].t).unwrap_or(f64::NAN),
            None,
            None,
        ),
        Record::new(name, "cloud_ke_end_over_peak", ke_ratio, Some(STOP_CRIT), None),
        Record::at_least(
            name,
            "stopped_by_kinetic_energy",
            f64::from(u8::from(reason == StopReason::KineticEnergy)),
            1.0,
            None,
        ),
    ];
    let mut p1 = Panel::new("kinetic energy of the cloud over its peak", "t [s]", "KE / max KE [-]").with(Series::new(
        "cloud",
        log.iter().map(|r| (r.t, (r.kinetic_energy / peak).max(1e-8))).collect(),
        COLORS[1],
        Style::Line,
    ));
    p1.log_y = true;
    p1.hlines.push((STOP_CRIT, COLORS[3]));
    if let Some(k) = first_dense {
        p1.vlines.push((log[k].t, COLORS[2]));
    }
    p1.vlines.push((log[end].t, COLORS[0]));
    let p2 = Panel::new("parts below their criterion", "t [s]", "below (1) or not (0)")
        .with(Series::new(
            "dense",
            log.iter().map(|r| (r.t, f64::from(u8::from(r.dense_below)))).collect(),
            COLORS[2],
            Style::Line,
        ))
        .with(Series::new(
            "cloud",
            log.iter().map(|r| (r.t, 0.5 * f64::from(u8::from(r.cloud_below)))).collect(),
            COLORS[1],
            Style::Line,
        ));
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                &format!("joint stop of both parts, stop_crit {STOP_CRIT}, DEM {csz} m"),
                vec![p1, p2],
                2,
            ),
        )],
        details: json!({"dem_m": csz, "steps": log.len(), "t_end_s": log[end].t, "reason": format!("{reason:?}"),
                        "dense_first_below_s": first_dense.map(|k| log[k].t), "cloud_peak_ke_j": peak, "wall_s": r4(wall_s)}),
    })
}
