//! Dam break on a 22 deg incline with Coulomb friction (Faccanoni &
//! Mangeney 2012), compared with the exact Riemann solution.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{advance_to, coulomb, dt_of, error_panel, plane_dem, polygon, r4, release_in_box};
use crate::dambreak::DamBreak;
use crate::norms::{self, RelErrors};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_dfa::params::MassPerParticleMethod;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::Mesh;
use serde_json::json;
use std::time::Instant;

/// com1DFA 2.1 (docs/verification.md), 3 m mesh and kernel
pub const DAM_COM1DFA_H_L2: f64 = 0.146;
/// the comparison domain of AvaFrame's damBreak_com1DFACfg.ini
const DAM_X_END: f64 = 220.0;
const DAM_Y: f64 = 50.0;
const DAM_X_BACK: f64 = -120.0;
const DAM_T: f64 = 5.0;

/// Dam break on a 22 deg incline (Faccanoni & Mangeney 2012).
pub fn dambreak(level: Level) -> Result<CaseOutput, CaseError> {
    let db = DamBreak::default();
    let phi = db.slope_deg.to_radians();
    let csz = match level {
        Level::Fast => 5.0,
        Level::Full => 3.0,
    };
    // release: x in [-120, 0] (horizontal), the whole width of the comparison domain
    let dem = plane_dem(-250.0, 300.0, -110.0, 110.0, csz, db.slope_deg);
    let g = dem.geom.clone();
    let rel = release_in_box(&g, DAM_X_BACK, 0.0, -DAM_Y, DAM_Y, db.h0);
    let poly = polygon(&[(DAM_X_BACK, -DAM_Y), (0.0, -DAM_Y), (0.0, DAM_Y), (DAM_X_BACK, DAM_Y)]);
    let p = Params {
        sph_option: 2,
        visc_option: 0,
        mass_per_particle_method: MassPerParticleMethod::MPPKR,
        n_ppk0: 25.0,
        a_ppk: -1.5,
        sph_kr0: 5.0,
        threshold_mass_split: 10.0,
        mesh_cell_size: csz,
        sph_kernel_radius: csz,
        c_max: 0.01,
        ..coulomb(db.friction_deg.to_radians().tan())
    };
    let dt = dt_of(&p);
    let p = Params {
        t_end: DAM_T + 0.5 * dt,
        ..p
    };
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.release_polygons = Some(vec![poly]);
    let start = Instant::now();
    let mut sim = Simulation::new(sc)?;
    let n_particles = sim.particles.len();
    // comparison window (com1DFA getDamExtend: rounded indices, end exclusive)
    let col = |x: f64| (((x - g.xll) / csz).round().max(0.0) as usize).min(g.ncols);
    let row = |y: f64| (((y - g.yll) / csz).round().max(0.0) as usize).min(g.nrows);
    let eval = |sim: &Simulation| -> (RelErrors, RelErrors, f64) {
        let t = sim.t;
        let xm = db.x_middle(t, DAM_X_BACK / phi.cos()) * phi.cos();
        let (c0, c1, r0, r1) = (col(xm), col(DAM_X_END), row(-DAM_Y), row(DAM_Y));
        let cur = sim.fields.current();
        let f = &cur;
        let (mut hn, mut hr, mut mn, mut mr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for j in r0..r1 {
            for i in c0..c1 {
                let k = g.idx(i, j);
                let (x, _) = g.centre(i, j);
                let (h, u) = db.h_u(x / phi.cos(), t);
                let un = f.v[0][k] * phi.cos() - f.v[2][k] * phi.sin();
                hn.push(f.ft[k]);
                hr.push(h);
                mn.push(f.ft[k] * un);
                mr.push(h * u);
            }
        }
        (norms::rel_errors_scalar(&hn, &hr), norms::rel_errors_scalar(&mn, &mr), xm)
    };
    let mut over_time = Vec::new();
    for k in 1..=5 {
        let t = k as f64 * DAM_T / 5.0;
        if !advance_to(&mut sim, t, dt) {
            return Err(CaseError::Analysis(format!("dam break run ended before t = {t} s")));
        }
        let (eh, em, _) = eval(&sim);
        over_time.push([sim.t, eh.l2, eh.lmax, em.l2, em.lmax]);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (eh, em, xm) = eval(&sim);
    let t = sim.t;
    // profile along the centre line
    let cur = sim.fields.current();
    let f = &cur;
    let j0 = row(0.0).min(g.nrows - 1);
    let prof: Vec<[f64; 5]> = (0..g.ncols)
        .map(|i| {
            let k = g.idx(i, j0);
            let (x, _) = g.centre(i, j0);
            let (h, u) = db.h_u(x / phi.cos(), t);
            let un = if f.ft[k] > 0.0 {
                f.v[0][k] * phi.cos() - f.v[2][k] * phi.sin()
            } else {
                0.0
            };
            [x, f.ft[k], h, un, u]
        })
        .collect();
    let c = |a: usize, b: usize| prof.iter().map(|r| (r[a], r[b])).collect::<Vec<_>>();
    let mut p1 = Panel::new(&format!("flow thickness at y = 0, t = {t:.2} s"), "x [m] (horizontal)", "h [m]")
        .with(Series::new("exact", c(0, 2), COLORS[0], Style::Line))
        .with(Series::new("lawine", c(0, 1), COLORS[1], Style::Dashed));
    p1.vlines.push((xm, COLORS[3]));
    p1.vlines.push((DAM_X_END, COLORS[3]));
    let p2 = Panel::new("velocity along the slope at y = 0", "x [m] (horizontal)", "u [m/s]")
        .with(Series::new("exact", c(0, 4), COLORS[0], Style::Line))
        .with(Series::new("lawine", c(0, 3), COLORS[1], Style::Dashed));
    let p3 = error_panel("relative error over time (comparison window)", &over_time);
    let records = vec![
        Record::new("dambreak", "h_l2_rel", eh.l2, Some(DAM_COM1DFA_H_L2), Some(DAM_COM1DFA_H_L2)),
        Record::new("dambreak", "h_lmax_rel", eh.lmax, None, None),
        // com1DFA's momentum error is no physics anchor (docs/verification.md), but no looser than it
        Record::new("dambreak", "hu_l2_rel", em.l2, Some(DAM_COM1DFA_HU_L2), Some(DAM_COM1DFA_HU_L2)),
        Record::new("dambreak", "hu_lmax_rel", em.lmax, None, None),
    ];
    Ok(CaseOutput {
        name: "dambreak",
        records,
        figures: vec![(
            "dambreak".into(),
            Figure::new(
                &format!("dam break (Faccanoni & Mangeney 2012), mesh = kernel {csz} m, {n_particles} particles"),
                vec![p1, p2, p3],
                2,
            ),
        )],
        details: json!({"mesh_m": csz, "n_particles": n_particles, "steps": sim.step, "wall_s": r4(wall_s),
                        "t_s": t, "x_middle_m": xm, "errors_over_time": over_time}),
    })
}

/// com1DFA 2.1's dam-break momentum error (docs/verification.md: not a usable anchor)
pub const DAM_COM1DFA_HU_L2: f64 = 1.13;
