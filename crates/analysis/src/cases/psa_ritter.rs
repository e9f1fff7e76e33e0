//! Powder-snow set-up 1 (docs/psa.md): the dam break of a heavy layer of constant density on
//! flat ground against Ritter's solution with reduced gravity (`psa_reference::ritter`).
//!
//! No entrainment, settling, drag or dry rule: the cloud equations are the shallow-water
//! equations with `g' = g Δρ / ρ`. `h0 = 20 m`, `Δρ = 2 kg/m³`, a strip 3 cells wide (the side
//! borders are open outflows that see a mirrored state: no flux). Compared on the centre row
//! over the window `[-1.5 c0 t, 2.5 c0 t]` (fixed relative to the solution, not to the domain),
//! point values at cell centres.
//!
//! Front: the tip where `h -> 0` is smeared by any shock-capturing scheme, so the front is where
//! `h` falls below 5 % of `h0` on both profiles (exact: `2 c0 t - t sqrt(9 g' h_thr)`), linear
//! between cell centres; the 1 % and 0.1 mm fronts are reported beside it.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{psa_flat_grid, psa_inviscid, psa_run_to, r4};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::psa_reference::ritter::Ritter;
use crate::Record;
use lawine_psa::Cloud;
use serde_json::json;
use std::time::Instant;

/// L2 error of h (relative) at dx = h0/10
pub const PSA_RITTER_L2_THRESHOLD: f64 = 0.05;
/// front (h = 5 % h0) within this many cells of the exact one
pub const PSA_RITTER_FRONT_CELLS: f64 = 2.0;

const H0: f64 = 20.0;
const DRHO: f64 = 2.0;

/// One dam-break run: the centre-row profile and its figures.
struct RitterRun {
    dx: f64,
    l2: f64,
    /// (threshold [m], numerical front [m], exact front [m])
    fronts: Vec<(f64, f64, f64)>,
    profile: Vec<(f64, f64, f64)>,
    mass_rel: f64,
}

/// Outermost x where the profile (x ascending) exceeds `thr`, linear between samples.
fn front_of(prof: &[(f64, f64)], thr: f64) -> f64 {
    match prof.iter().rposition(|p| p.1 > thr) {
        None => f64::NAN,
        Some(i) if i + 1 == prof.len() => prof[i].0,
        Some(i) => {
            let (a, b) = (prof[i], prof[i + 1]);
            a.0 + (a.1 - thr) / (a.1 - b.1) * (b.0 - a.0)
        }
    }
}

fn run_ritter(dx: f64, t: f64) -> RitterRun {
    let r = Ritter::from_cloud(H0, DRHO, 1.0, 9.81);
    let c0 = r.c0();
    // domain: the tail and the front with a margin of 20 % (the front must not reach the border)
    let (xl, xr) = (-1.3 * c0 * t - 10.0, 2.3 * c0 * t + 10.0);
    let nl = (-xl / dx).ceil() as usize;
    let nx = nl + (xr / dx).ceil() as usize;
    let ny = 3;
    // cell faces at multiples of dx, the dam on a face: centres at (i - nl + 1/2) dx
    let x0 = -(nl as f64) * dx + 0.5 * dx;
    let mut c = Cloud::new(psa_flat_grid(nx, ny, x0, 0.0, dx), psa_inviscid());
    let st = c.cell_state(H0, DRHO, [0.0, 0.0]);
    for j in 0..ny {
        for i in 0..nl {
            c.set_cell(j * nx + i, st);
        }
    }
    let m0 = c.totals().0;
    psa_run_to(&mut c, t, 0.1);
    let m1 = c.totals().0;
    let profile: Vec<(f64, f64, f64)> = (0..nx)
        .map(|i| {
            let x = x0 + i as f64 * dx;
            (x, c.primitive(nx + i).0, r.h_u(x, t).0)
        })
        .collect();
    let (mut e2, mut n2) = (0.0, 0.0);
    for &(x, h, he) in &profile {
        if x >= -1.5 * c0 * t && x <= 2.5 * c0 * t {
            e2 += (h - he).powi(2);
            n2 += he * he;
        }
    }
    let num: Vec<(f64, f64)> = profile.iter().map(|p| (p.0, p.1)).collect();
    let fronts = [0.05 * H0, 0.01 * H0, 1e-4]
        .iter()
        .map(|&thr| (thr, front_of(&num, thr), 2.0 * c0 * t - t * (9.0 * r.g_reduced * thr).sqrt()))
        .collect();
    RitterRun {
        dx,
        l2: (e2 / n2).sqrt(),
        fronts,
        profile,
        mass_rel: (m1 - m0) / m0,
    }
}

/// Dam break of a heavy cloud layer against Ritter's solution, with the observed order of
/// convergence over dx = 4, 2, 1 m.
pub fn psa_ritter(level: Level) -> Result<CaseOutput, CaseError> {
    let t = match level {
        Level::Fast => 6.0,
        Level::Full => 12.0,
    };
    let start = Instant::now();
    let runs: Vec<RitterRun> = [4.0, 2.0, 1.0].iter().map(|&dx| run_ritter(dx, t)).collect();
    let wall_s = start.elapsed().as_secs_f64();
    let main = &runs[1];
    let order = |a: &RitterRun, b: &RitterRun| (a.l2 / b.l2).ln() / (a.dx / b.dx).ln();
    let (o1, o2) = (order(&runs[0], &runs[1]), order(&runs[1], &runs[2]));
    let fit = (runs[0].l2 / runs[2].l2).ln() / 4f64.ln();
    let name = "psa_ritter";
    let mut records = vec![Record::new(name, "h_l2_rel_dx2m", main.l2, Some(PSA_RITTER_L2_THRESHOLD), None)];
    let labels = ["5pct", "1pct", "0.1mm"];
    for (k, &(_, xf, xe)) in main.fronts.iter().enumerate() {
        let thr = (k == 0).then_some(PSA_RITTER_FRONT_CELLS);
        records.push(Record::new(
            name,
            &format!("front_{}_offset_cells_dx2m", labels[k]),
            (xf - xe) / main.dx,
            thr,
            None,
        ));
    }
    for r in &runs {
        records.push(Record::new(name, &format!("h_l2_rel_dx{}m", r.dx), r.l2, None, None));
    }
    records.push(Record::new(name, "order_h_l2_4_2_1m", fit, None, None));
    records.push(Record::new(name, "mass_change_rel", main.mass_rel, Some(1e-12), None));
    let r = Ritter::from_cloud(H0, DRHO, 1.0, 9.81);
    let pts = |k: usize| {
        main.profile
            .iter()
            .map(|p| (p.0, if k == 1 { p.1 } else { p.2 }))
            .collect::<Vec<_>>()
    };
    let mut p1 = Panel::new(&format!("cloud height at t = {t} s, dx = 2 m"), "x [m]", "h [m]")
        .with(Series::new("Ritter (exact)", pts(2), COLORS[0], Style::Line))
        .with(Series::new("lawine cloud", pts(1), COLORS[1], Style::Dashed));
    p1.vlines.push((r.front(t), COLORS[3]));
    p1.vlines.push((r.tail(t), COLORS[3]));
    let mut p2 = Panel::new("h L2 error against dx", "dx [m]", "relative L2 error [-]")
        .with(Series::new(
            "lawine",
            runs.iter().map(|r| (r.dx, r.l2)).collect(),
            COLORS[1],
            Style::Line,
        ))
        .with(Series::new(
            "first order",
            runs.iter().map(|q| (q.dx, runs[2].l2 * q.dx / runs[2].dx)).collect(),
            COLORS[2],
            Style::Dashed,
        ));
    p2.log_x = true;
    p2.log_y = true;
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                "dam break of a heavy cloud layer (Ritter), h0 = 20 m, drho = 2 kg/m3",
                vec![p1, p2],
                2,
            ),
        )],
        details: json!({"t_s": t, "h0_m": H0, "delta_rho": DRHO, "c0_m_s": r.c0(), "wall_s": r4(wall_s),
                        "runs": runs.iter().map(|q| json!({"dx_m": q.dx, "h_l2_rel": q.l2,
                            "fronts_m": q.fronts.iter().map(|f| json!({"h_thr_m": f.0, "lawine": f.1, "exact": f.2})).collect::<Vec<_>>(),
                            "mass_change_rel": q.mass_rel})).collect::<Vec<_>>(),
                        "order_pairs": [o1, o2]}),
    })
}
