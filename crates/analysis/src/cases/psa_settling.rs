//! Powder-snow set-up 3 (docs/psa.md): a uniform cloud at rest on flat ground losing its snow
//! by settling, against the exact relation `h_a ln(S/S0) + (S - S0)/ρ_i = -w_s t`
//! (`psa_reference::settling`), the plain exponential `S0 exp(-w_s t/h0)` beside it.
//!
//! `h0 = 50 m`, `Δρ = 2 kg/m³`, `w_s = 0.3 m/s`, no entrainment; the cloud fills the whole grid
//! (open borders see a mirrored state: it stays uniform and at rest).

use super::case::{CaseError, CaseOutput, Level};
use super::common::{psa_flat_grid, r4};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::psa_reference::settling::Settling;
use crate::Record;
use lawine_psa::{Cloud, Forcing, PsaParams};
use serde_json::json;
use std::time::Instant;

/// S(t) against the exact relation (relative)
pub const PSA_SETTLING_THRESHOLD: f64 = 1e-6;

/// A settling cloud against the exact implicit solution.
pub fn psa_settling(level: Level) -> Result<CaseOutput, CaseError> {
    let (n, dt): (usize, f64) = match level {
        Level::Fast => (5, 0.5),
        Level::Full => (11, 0.1),
    };
    let refr = Settling::default();
    let p = PsaParams {
        psa: true,
        psa_ew_max: 0.0,
        psa_settling_velocity: refr.w_s,
        ..PsaParams::default()
    };
    let mut c = Cloud::new(psa_flat_grid(n, n, 0.0, 0.0, 10.0), p);
    let st = c.cell_state(refr.h0, refr.delta_rho0, [0.0, 0.0]);
    for k in 0..n * n {
        c.set_cell(k, st);
    }
    let centre = (n / 2) * n + n / 2;
    let start = Instant::now();
    let f = Forcing::new(n, n);
    let times = [10.0, 25.0, 50.0, 100.0, 150.0, 200.0];
    let mut rows = Vec::new(); // (t, S, exact, exponential)
    let mut series = vec![(0.0, st[1], refr.s0(), refr.s0())];
    for &ts in &times {
        while c.t < ts - 1e-9 {
            c.step(dt.min(ts - c.t), &f);
            let t = c.t;
            series.push((t, c.state[centre][1], refr.s_at(t), refr.s_exponential(t)));
        }
        rows.push((c.t, c.state[centre][1], refr.s_at(c.t), refr.s_exponential(c.t)));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let umax = (0..n * n).map(|k| c.primitive(k).2).map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
    let spread = (0..n * n).map(|k| (c.state[k][1] - c.state[centre][1]).abs()).fold(0.0, f64::max) / c.state[centre][1];
    let err = rows.iter().map(|r| ((r.1 - r.2) / r.2).abs()).fold(0.0, f64::max);
    let err_exp = rows.iter().map(|r| ((r.3 - r.2) / r.2).abs()).fold(0.0, f64::max);
    let name = "psa_settling";
    let mut records = vec![
        Record::new(name, "s_rel_err_max_to_200s", err, Some(PSA_SETTLING_THRESHOLD), None),
        Record::new(name, "exponential_rel_err_max_to_200s", err_exp, None, None),
    ];
    for r in &rows {
        records.push(Record::new(
            name,
            &format!("s_rel_err_{}s", r.0.round()),
            (r.1 - r.2) / r.2,
            None,
            None,
        ));
    }
    records.push(Record::new(name, "max_speed_m_s", umax, Some(1e-10), None));
    records.push(Record::new(name, "s_spread_over_cells_rel", spread, Some(1e-12), None));
    let pick = |f: fn(&(f64, f64, f64, f64)) -> f64| series.iter().map(|r| (r.0, f(r))).collect::<Vec<_>>();
    let p1 = Panel::new("suspended snow S (centre cell)", "t [s]", "S [kg/m2]")
        .with(Series::new("exact relation", pick(|r| r.2), COLORS[0], Style::Line))
        .with(Series::new("plain exponential", pick(|r| r.3), COLORS[2], Style::Dashed))
        .with(Series::new("lawine cloud", pick(|r| r.1), COLORS[1], Style::Points));
    let mut p2 = Panel::new("relative difference to the exact relation", "t [s]", "|S - S_exact| / S_exact [-]")
        .with(Series::new(
            "lawine",
            series.iter().skip(1).map(|r| (r.0, ((r.1 - r.2) / r.2).abs().max(1e-17))).collect(),
            COLORS[1],
            Style::Line,
        ))
        .with(Series::new(
            "plain exponential",
            series.iter().skip(1).map(|r| (r.0, ((r.3 - r.2) / r.2).abs().max(1e-17))).collect(),
            COLORS[2],
            Style::Dashed,
        ));
    p2.log_y = true;
    p2.hlines.push((PSA_SETTLING_THRESHOLD, COLORS[3]));
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                "settling of a uniform cloud, h0 = 50 m, drho = 2 kg/m3, w_s = 0.3 m/s",
                vec![p1, p2],
                2,
            ),
        )],
        details: json!({"grid": [n, n], "dense_dt_s": dt, "wall_s": r4(wall_s), "s0_kg_m2": refr.s0(),
                        "samples": rows.iter().map(|r| json!({"t_s": r.0, "lawine": r.1, "exact": r.2, "exponential": r.3})).collect::<Vec<_>>()}),
    })
}
