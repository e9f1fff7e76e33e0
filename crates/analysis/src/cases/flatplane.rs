//! Flat plane: a pile at rest must stay at rest, without drift and without
//! a preferred grid direction.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{coulomb, plane_dem, r4};
use crate::norms;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_dfa::params::MassPerParticleMethod;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::Mesh;
use serde_json::json;
use std::time::Instant;

/// Relative amplitude of the 4-fold (grid-aligned or diagonal) mode of a
/// footprint's radius: `R(theta)` is the 95th percentile of the particle
/// distance from `centre` in 36 sectors of 10 deg; the figure is
/// `sqrt(C4^2 + S4^2) / mean R` of its Fourier coefficients. A disc gives
/// about 0, a square 0.05.
pub fn four_fold_anisotropy(x: &[f64], y: &[f64], centre: (f64, f64)) -> f64 {
    const NB: usize = 36;
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); NB];
    for (&px, &py) in x.iter().zip(y) {
        let (dx, dy) = (px - centre.0, py - centre.1);
        let th = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let b = ((th / std::f64::consts::TAU * NB as f64) as usize).min(NB - 1);
        bins[b].push(dx.hypot(dy));
    }
    let mut r = Vec::with_capacity(NB);
    for b in bins.iter_mut() {
        if b.is_empty() {
            return f64::NAN;
        }
        b.sort_by(f64::total_cmp);
        r.push(b[((b.len() as f64 - 1.0) * 0.95).round() as usize]);
    }
    let r0 = r.iter().sum::<f64>() / NB as f64;
    let (mut c4, mut s4) = (0.0, 0.0);
    for (k, rk) in r.iter().enumerate() {
        let th = (k as f64 + 0.5) / NB as f64 * std::f64::consts::TAU;
        c4 += rk * (4.0 * th).cos();
        s4 += rk * (4.0 * th).sin();
    }
    (2.0 / NB as f64) * c4.hypot(s4) / r0
}

/// Flat plane: a pile of 4 m with flanks of slope mu = 0.1 must stay at
/// rest (friction balances the pressure gradient), without drift and
/// without a preferred grid direction.
pub fn flat_plane(level: Level) -> Result<CaseOutput, CaseError> {
    let (h0, dx_flat, slope, mu) = (4.0, 20.0, 0.1, 0.1);
    let (csz, delta_th, t_end) = match level {
        Level::Fast => (5.0, 0.2, 20.0),
        Level::Full => (5.0, 0.05, 30.0),
    };
    let dem = plane_dem(-200.0, 200.0, -200.0, 200.0, csz, 0.0);
    let g = dem.geom.clone();
    let mut rel = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            rel[g.idx(i, j)] = (h0 - (x.hypot(y) - dx_flat) * slope).clamp(0.0, h0);
        }
    }
    let p = Params {
        sph_option: 2,
        visc_option: 0,
        mass_per_particle_method: MassPerParticleMethod::MPPDH,
        delta_th,
        mesh_cell_size: csz,
        ..coulomb(mu)
    };
    let p = Params { t_end, ..p };
    let start = Instant::now();
    let mut sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, p))?;
    let n_particles = sim.particles.len();
    let (ox, oy) = (g.xll, g.yll);
    let x_start: Vec<f64> = sim.particles.x.clone();
    let y_start: Vec<f64> = sim.particles.y.clone();
    let ids_start: Vec<u32> = sim.particles.id.clone();
    let com = |s: &Simulation| {
        let pp = &s.particles;
        let m: f64 = pp.m.iter().sum();
        let cx = (0..pp.len()).map(|k| pp.m[k] * pp.x[k]).sum::<f64>() / m + ox;
        let cy = (0..pp.len()).map(|k| pp.m[k] * pp.y[k]).sum::<f64>() / m + oy;
        (cx, cy)
    };
    let c0 = com(&sim);
    let ft_peak_start = sim.fields.current().ft.iter().copied().fold(0.0, f64::max);
    let mut umax_t = Vec::new();
    while sim.advance().is_none() {
        if sim.step % 10 == 0 {
            let pp = &sim.particles;
            let u = (0..pp.len())
                .map(|k| (pp.ux[k].powi(2) + pp.uy[k].powi(2)).sqrt())
                .fold(0.0, f64::max);
            umax_t.push((sim.t, u));
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let c1 = com(&sim);
    let pp = &sim.particles;
    let umax = (0..pp.len())
        .map(|k| (pp.ux[k].powi(2) + pp.uy[k].powi(2) + pp.uz[k].powi(2)).sqrt())
        .fold(0.0, f64::max);
    // displacement per particle (ids are stable, order is not)
    let mut start_of = std::collections::HashMap::with_capacity(ids_start.len());
    for (k, id) in ids_start.iter().enumerate() {
        start_of.insert(*id, k);
    }
    let mut disp = 0.0;
    for k in 0..pp.len() {
        if let Some(&s) = start_of.get(&pp.id[k]) {
            disp += (pp.x[k] - x_start[s]).hypot(pp.y[k] - y_start[s]);
        }
    }
    let mean_disp = disp / pp.len().max(1) as f64;
    let drift = (c1.0 - c0.0).hypot(c1.1 - c0.1);
    let ft_peak_end = sim.fields.current().ft.iter().copied().fold(0.0, f64::max);
    let xs: Vec<f64> = pp.x.iter().map(|v| v + ox).collect();
    let ys: Vec<f64> = pp.y.iter().map(|v| v + oy).collect();
    let aniso = four_fold_anisotropy(&xs, &ys, c0);
    // radial profile of the final thickness (5 m bins) and the flank slope
    let nb = 40;
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0.0; nb];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            let r = (x - c0.0).hypot(y - c0.1);
            let b = (r / 5.0) as usize;
            if b < nb {
                sum[b] += sim.fields.ft_at(g.idx(i, j));
                cnt[b] += 1.0;
            }
        }
    }
    let prof: Vec<(f64, f64)> = (0..nb)
        .filter(|&b| cnt[b] > 0.0)
        .map(|b| ((b as f64 + 0.5) * 5.0, sum[b] / cnt[b]))
        .collect();
    // flank: where the initial pile sloped and the profile is well inside the flow
    let flank: Vec<(f64, f64)> = prof.iter().copied().filter(|&(r, h)| r > dx_flat + 5.0 && h > 0.5).collect();
    let flank_slope = norms::linear_fit(&flank).map(|(a, _)| -a).unwrap_or(f64::NAN);
    let records = vec![
        Record::new("flatplane", "max_speed_at_end_m_s", umax, Some(FP_UMAX_THRESHOLD), Some(9e-11)),
        Record::new("flatplane", "centre_of_mass_drift_m", drift, Some(FP_DRIFT_THRESHOLD), None),
        Record::new("flatplane", "mean_particle_displacement_m", mean_disp, Some(2.5), Some(2.5)),
        Record::new("flatplane", "footprint_four_fold_anisotropy", aniso, Some(FP_ANISO_THRESHOLD), None),
        Record::new("flatplane", "flank_slope_over_mu", flank_slope / mu, Some(FP_SLOPE_THRESHOLD), None),
        Record::new("flatplane", "peak_thickness_start_m", ft_peak_start, None, Some(4.36)),
        Record::new("flatplane", "peak_thickness_end_m", ft_peak_end, None, Some(4.02)),
    ];
    let init: Vec<(f64, f64)> = (0..80)
        .map(|k| k as f64)
        .map(|r| (r, (h0 - (r - dx_flat) * slope).clamp(0.0, h0)))
        .collect();
    let p1 = Panel::new("radial thickness profile at the end", "r [m]", "h [m]")
        .with(Series::new("released", init, COLORS[0], Style::Line))
        .with(Series::new("lawine (mean over rings)", prof.clone(), COLORS[1], Style::Dashed));
    let mut p2 = Panel::new("maximum particle speed", "t [s]", "max |u| [m/s]").with(Series::new(
        "lawine",
        umax_t.iter().map(|&(t, u)| (t, u.max(1e-12))).collect(),
        COLORS[1],
        Style::Line,
    ));
    p2.log_y = true;
    Ok(CaseOutput {
        name: "flatplane",
        records,
        figures: vec![(
            "flatplane".into(),
            Figure::new(&format!("flat plane pile, mu = {mu}, {n_particles} particles"), vec![p1, p2], 2),
        )],
        details: json!({"mesh_m": csz, "delta_th_m": delta_th, "n_particles": n_particles, "steps": sim.step, "t_end_s": sim.t,
                        "wall_s": r4(wall_s), "centre_start": [c0.0, c0.1], "centre_end": [c1.0, c1.1],
                        "flank_slope": flank_slope, "radial_profile": prof}),
    })
}

/// largest particle speed at the end of the flat-plane run \[m/s\]
pub const FP_UMAX_THRESHOLD: f64 = 1e-6;
/// largest drift of the centre of mass \[m\]
pub const FP_DRIFT_THRESHOLD: f64 = 0.1;
/// largest four-fold anisotropy of the footprint ([`four_fold_anisotropy`]) [-]
pub const FP_ANISO_THRESHOLD: f64 = 0.01;
/// the flanks at rest may not be steeper than friction holds (slope / mu)
pub const FP_SLOPE_THRESHOLD: f64 = 1.05;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anisotropy_tells_a_square_from_a_disc() {
        let n = 200;
        let (mut xs, mut ys, mut xd, mut yd) = (vec![], vec![], vec![], vec![]);
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64 - 99.5, j as f64 - 99.5);
                xs.push(x);
                ys.push(y);
                if x.hypot(y) < 100.0 {
                    xd.push(x);
                    yd.push(y);
                }
            }
        }
        let sq = four_fold_anisotropy(&xs, &ys, (0.0, 0.0));
        let di = four_fold_anisotropy(&xd, &yd, (0.0, 0.0));
        assert!(sq > 0.04, "square {sq}");
        assert!(di < 0.005, "disc {di}");
    }
}
