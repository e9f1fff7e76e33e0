//! Powder-snow set-up 6 (docs/psa.md, docs/model.md §7.5): the budgets of a coupled run with
//! every source active (suspension, injected air, entrainment, settling, drag, the dry rule,
//! border losses). On the generated parabolic track of `crates/coupling/tests/coupled.rs`
//! (`topo::parabola(2000, 400, csz, 500, 1200, 20)`, a disc release of 40 m radius, 1 m thick,
//! dense `Params { t_end: 200 s, .. }`, the cloud's defaults), every step:
//!
//! * snow of both parts: `max |snow_residual| / release mass` <= 1e-9;
//! * cloud mixture: `max |mix_residual| / (snow_in + air_entrained)` <= 1e-9.
//!
//! A second run with dense entrainment (a 0.3 m snow cover below the release,
//! `Scenario.entrainment_thickness`) and `psa_entrained_fraction = 0.3` checks the same with
//! entrained snow going straight into the cloud. Fast: a 10 m DEM and t_end 60 s.

use super::case::{CaseError, CaseOutput, Level};
use super::common::r4;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_coupling::Avalanche;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_psa::PsaParams;
use lawine_terrain::{topo, Mesh};
use serde_json::json;
use std::time::Instant;

/// both budgets, relative, every step
pub const PSA_BUDGET_THRESHOLD: f64 = 1e-9;

/// One coupled run's worst residuals and its log.
struct BudgetRun {
    snow: f64,
    mix: f64,
    steps: usize,
    t_end: f64,
    release: f64,
    suspended: f64,
    entrained: f64,
    settled: f64,
    /// (t, snow residual / release, mixture residual / scale)
    series: Vec<(f64, f64, f64)>,
}

fn budget_run(csz: f64, t_end: f64, entrainment: bool) -> Result<BudgetRun, CaseError> {
    let dem = topo::parabola(2000.0, 400.0, csz, 500.0, 1200.0, 20.0);
    let rel = topo::disc_release(&dem, 150.0, 200.0, 40.0, 1.0);
    let p = Params {
        t_end,
        ..Params::default()
    };
    let ent = entrainment.then(|| rel.iter().map(|&r| if r > 0.0 { 0.0 } else { 0.3 }).collect());
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.entrainment_thickness = ent;
    let psa = PsaParams {
        psa: true,
        psa_entrained_fraction: if entrainment { 0.3 } else { 0.0 },
        ..PsaParams::default()
    };
    let mut av = Avalanche::new(Simulation::new(sc)?, &psa).map_err(|e| CaseError::Analysis(e.to_string()))?;
    let mut steps = 0;
    while av.advance().is_none() {
        steps += 1;
    }
    let cp = av.cloud.as_ref().ok_or_else(|| CaseError::Analysis("no cloud".into()))?;
    let m0 = av.dense.mass_initial();
    let (mut snow, mut mix): (f64, f64) = (0.0, 0.0);
    let mut series = Vec::with_capacity(cp.log.len());
    for r in &cp.log {
        let s = r.snow_residual / m0;
        let m = r.mix_residual / (r.snow_in + r.air_entrained).max(1.0);
        snow = snow.max(s.abs());
        mix = mix.max(m.abs());
        series.push((r.t, s.abs().max(1e-18), m.abs().max(1e-18)));
    }
    let last = cp.log.last().copied().unwrap_or_default();
    Ok(BudgetRun {
        snow,
        mix,
        steps: steps + 1,
        t_end: av.t,
        release: m0,
        suspended: last.snow_in,
        entrained: av.dense.mass_entrained,
        settled: last.settled,
        series,
    })
}

/// The snow budget of both parts and the cloud's mixture budget on a coupled run.
pub fn psa_budget(level: Level) -> Result<CaseOutput, CaseError> {
    let (csz, t_end) = match level {
        Level::Fast => (10.0, 60.0),
        Level::Full => (5.0, 200.0),
    };
    let start = Instant::now();
    let plain = budget_run(csz, t_end, false)?;
    let ent = budget_run(csz, t_end, true)?;
    let wall_s = start.elapsed().as_secs_f64();
    let name = "psa_budget";
    let mut records = Vec::new();
    for (tag, r) in [("", &plain), ("_entrainment", &ent)] {
        records.push(Record::new(
            name,
            &format!("snow_residual_max_rel{tag}"),
            r.snow,
            Some(PSA_BUDGET_THRESHOLD),
            None,
        ));
        records.push(Record::new(
            name,
            &format!("mix_residual_max_rel{tag}"),
            r.mix,
            Some(PSA_BUDGET_THRESHOLD),
            None,
        ));
        records.push(Record::new(
            name,
            &format!("suspended_share_of_release{tag}"),
            r.suspended / r.release,
            None,
            None,
        ));
    }
    records.push(Record::at_least(
        name,
        "snow_suspended_kg",
        plain.suspended,
        1e-4 * plain.release,
        None,
    ));
    records.push(Record::at_least(name, "snow_entrained_kg_entrainment", ent.entrained, 1.0, None));
    let mut p1 = Panel::new("snow budget of both parts", "t [s]", "|residual| / release mass [-]")
        .with(Series::new(
            "all sources",
            plain.series.iter().map(|s| (s.0, s.1)).collect(),
            COLORS[1],
            Style::Line,
        ))
        .with(Series::new(
            "with entrainment",
            ent.series.iter().map(|s| (s.0, s.1)).collect(),
            COLORS[2],
            Style::Dashed,
        ));
    p1.log_y = true;
    p1.hlines.push((PSA_BUDGET_THRESHOLD, COLORS[3]));
    let mut p2 = Panel::new("cloud mixture budget", "t [s]", "|residual| / (snow in + air entrained) [-]")
        .with(Series::new(
            "all sources",
            plain.series.iter().map(|s| (s.0, s.2)).collect(),
            COLORS[1],
            Style::Line,
        ))
        .with(Series::new(
            "with entrainment",
            ent.series.iter().map(|s| (s.0, s.2)).collect(),
            COLORS[2],
            Style::Dashed,
        ));
    p2.log_y = true;
    p2.hlines.push((PSA_BUDGET_THRESHOLD, COLORS[3]));
    let d = |r: &BudgetRun| {
        json!({"steps": r.steps, "t_end_s": r.t_end, "release_kg": r.release, "suspended_kg": r.suspended,
               "entrained_kg": r.entrained, "settled_kg": r.settled, "snow_residual_max_rel": r.snow, "mix_residual_max_rel": r.mix})
    };
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                &format!("budgets of a coupled run, DEM {csz} m, every cloud source on"),
                vec![p1, p2],
                2,
            ),
        )],
        details: json!({"dem_m": csz, "t_end_s": t_end, "wall_s": r4(wall_s), "plain": d(&plain), "entrainment": d(&ent)}),
    })
}
