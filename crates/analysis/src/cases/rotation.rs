//! Rotation: the same release at three angles in a bowl must give the same
//! results rotated back.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{energy_line_params, mass_path, polygon, r4};
use crate::energyline;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_dfa::{Scenario, Simulation};
use lawine_terrain::{topo, Mesh};
use serde_json::json;
use std::time::Instant;

/// Bilinear sample of a cell-centred field at local coordinates; 0 outside.
fn sample(ncols: usize, nrows: usize, csz: f64, v: &[f64], x: f64, y: f64) -> f64 {
    let (lx, ly) = (x / csz, y / csz);
    let (fx, fy) = (lx.floor(), ly.floor());
    if fx < 0.0 || fy < 0.0 || fx + 1.0 >= ncols as f64 || fy + 1.0 >= nrows as f64 {
        return 0.0;
    }
    let (i, j) = (fx as usize, fy as usize);
    let (dx, dy) = (lx - fx, ly - fy);
    let k = j * ncols + i;
    v[k] * (1.0 - dx) * (1.0 - dy) + v[k + 1] * dx * (1.0 - dy) + v[k + ncols] * (1.0 - dx) * dy + v[k + ncols + 1] * dx * dy
}

/// Release rectangle (world corners) at angle `theta_deg` around the bowl centre.
fn rotated_release(c: (f64, f64), r0: f64, half_radial: f64, half_tangential: f64, theta_deg: f64) -> Vec<(f64, f64)> {
    let (s, co) = theta_deg.to_radians().sin_cos();
    [
        (-half_radial, -half_tangential),
        (half_radial, -half_tangential),
        (half_radial, half_tangential),
        (-half_radial, half_tangential),
    ]
    .iter()
    .map(|&(a, b)| {
        let (u, v) = (r0 + a, b);
        (c.0 + u * co - v * s, c.1 + u * s + v * co)
    })
    .collect()
}

/// Rotation: the same release at 0, 120 and 225 deg in a bowl; results
/// rotated back must coincide (footprint IoU; runout of the mass-averaged
/// path). com1DFA's set-up: Coulomb mu = 0.45, no lateral pressure, no
/// curvature terms, run to rest.
pub fn rotation(level: Level) -> Result<CaseOutput, CaseError> {
    let mu = 0.45;
    let csz = match level {
        Level::Fast => 10.0,
        Level::Full => 5.0,
    };
    let size = 1000.0;
    let dem = topo::bowl(size, csz, 250.0, 500.0);
    let g = dem.geom.clone();
    let c = (size / 2.0, size / 2.0);
    let (r0, hr, ht) = (380.0, 20.0, 60.0);
    let p = energy_line_params(csz, mu);
    let angles = [0.0, 120.0, 225.0];
    let mut runs = Vec::new();
    let start = Instant::now();
    for &th in &angles {
        let corners = rotated_release(c, r0, hr, ht, th);
        let mut rel = vec![0.0; g.len()];
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let (x, y) = g.centre(i, j);
                let (dx, dy) = (x - c.0, y - c.1);
                let (s, co) = th.to_radians().sin_cos();
                let (u, v) = (dx * co + dy * s - r0, -dx * s + dy * co);
                if u.abs() <= hr + csz && v.abs() <= ht + csz {
                    rel[g.idx(i, j)] = 1.0;
                }
            }
        }
        let mut sc = Scenario::null(Mesh::new(&dem), rel, p.clone());
        sc.release_polygons = Some(vec![polygon(&corners)]);
        let mut sim = Simulation::new(sc)?;
        let path = mass_path(&mut sim, 2.0, p.t_end);
        let e = energyline::analyse(&path, mu, p.grav_acc, 4.0 * csz);
        runs.push((th, sim.fields.pft.clone(), e, sim.particles.len(), path));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let thr = 0.1;
    let s_thr = match level {
        Level::Fast => ROT_S_THRESHOLD_FAST,
        Level::Full => ROT_S_THRESHOLD,
    };
    let (nc, nr) = (g.ncols, g.nrows);
    let reference = &runs[0].1;
    let mut records = Vec::new();
    let mut details = Vec::new();
    let e0 = runs[0].2;
    for (th, pft, e, n, _) in runs.iter().skip(1) {
        // rotate back: the cell p of the reference corresponds to R(theta) p in this run
        let (s, co) = th.to_radians().sin_cos();
        let (mut inter, mut uni) = (0usize, 0usize);
        for j in 0..nr {
            for i in 0..nc {
                let (x, y) = ((i as f64) * csz - c.0, (j as f64) * csz - c.1);
                let (qx, qy) = (c.0 + x * co - y * s, c.1 + x * s + y * co);
                let b = sample(nc, nr, csz, pft, qx, qy) > thr;
                let a = reference[j * nc + i] > thr;
                inter += (a && b) as usize;
                uni += (a || b) as usize;
            }
        }
        let iou = if uni > 0 { inter as f64 / uni as f64 } else { 0.0 };
        records.push(Record::at_least(
            "rotation",
            &format!("footprint_iou_{th}_vs_0"),
            iou,
            ROT_IOU_THRESHOLD,
            None,
        ));
        if let (Some(a), Some(b)) = (e0, e) {
            records.push(Record::new(
                "rotation",
                &format!("runout_s_diff_{th}_vs_0_m"),
                b.s_end - a.s_end,
                Some(s_thr),
                None,
            ));
            records.push(Record::new(
                "rotation",
                &format!("runout_angle_diff_{th}_vs_0_deg"),
                b.runout_angle_deg - a.runout_angle_deg,
                Some(ROT_ANGLE_THRESHOLD),
                None,
            ));
        } else {
            records.push(Record::new(
                "rotation",
                &format!("runout_s_diff_{th}_vs_0_m"),
                f64::NAN,
                Some(s_thr),
                None,
            ));
        }
        details.push(json!({"angle_deg": th, "n_particles": n, "iou": iou, "energy_line": e}));
    }
    if let Some(a) = e0 {
        records.push(Record::new(
            "rotation",
            "runout_angle_error_0_deg",
            a.runout_angle_error,
            Some(ROT_ANGLE_THRESHOLD),
            None,
        ));
    }
    // plot: mass-averaged paths, rotated back, in the bowl plane
    let mut p1 = Panel::new("mass-averaged paths rotated back to 0 deg", "x [m]", "y [m]");
    let mut p2 = Panel::new("profiles of the mass-averaged paths", "s [m]", "z [m]");
    for (k, (th, _, _, _, path)) in runs.iter().enumerate() {
        let (s, co) = (-th.to_radians()).sin_cos();
        let pts = path
            .iter()
            .map(|q| {
                let (x, y) = (q.x - c.0, q.y - c.1);
                (x * co - y * s, x * s + y * co)
            })
            .collect();
        let st = if k == 0 { Style::Line } else { Style::Dashed };
        p1.series.push(Series::new(&format!("{th} deg"), pts, COLORS[k], st));
        p2.series.push(Series::new(
            &format!("{th} deg"),
            path.iter().map(|q| (q.s, q.z)).collect(),
            COLORS[k],
            st,
        ));
    }
    Ok(CaseOutput {
        name: "rotation",
        records,
        figures: vec![(
            "rotation".into(),
            Figure::new(&format!("rotation test in a bowl, mesh {csz} m, mu = {mu}"), vec![p1, p2], 2),
        )],
        details: json!({"mesh_m": csz, "footprint_pft_threshold_m": thr, "wall_s": r4(wall_s),
                        "reference_energy_line": e0, "rotated": details}),
    })
}

/// smallest footprint IoU of a rotated run against the 0 deg run [-]
pub const ROT_IOU_THRESHOLD: f64 = 0.9;
/// largest runout difference along the path against the 0 deg run \[m\]
pub const ROT_S_THRESHOLD: f64 = 1.0;
/// on the 10 m mesh of the fast variant
pub const ROT_S_THRESHOLD_FAST: f64 = 5.0;
/// largest runout-angle difference (against the 0 deg run, and to alpha) \[deg\]
pub const ROT_ANGLE_THRESHOLD: f64 = 0.01;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_release_keeps_its_shape() {
        let a = rotated_release((0.0, 0.0), 100.0, 10.0, 30.0, 0.0);
        let b = rotated_release((0.0, 0.0), 100.0, 10.0, 30.0, 90.0);
        for (p, q) in a.iter().zip(&b) {
            assert!((q.0 + p.1).abs() < 1e-9 && (q.1 - p.0).abs() < 1e-9);
        }
    }
}
