//! Powder-snow set-up 5 (docs/psa.md): the collapse of a cylinder of heavy cloud on flat
//! ground (constant density, no sources, no drag, no dry rule) against a fine 1-D axisymmetric
//! solution (`psa_reference::radial::RadialCollapse`, 4000 cells on [0, 4 r0]).
//!
//! `r0 = 100 m`, `h0 = 20 m`, `Δρ = 2 kg/m³`, compared at `t = 0.6 r0 / c0` (threshold) and at
//! `t = r0 / c0` (reported): at `r0 / c0` the head of the inward rarefaction reaches the axis,
//! where the axisymmetric solution has a cusp that 40-80 cells across the cylinder smooth out
//! (the error there is concentrated within ~20 m of the centre, a resolution figure, not
//! anisotropy). The cylinder is put on
//! the grid as exact cell averages (16 x 16 sub-samples per cell), centred on a cell corner so
//! that the grid's eight-fold symmetry is the problem's. Cells of 5 m (Fast: 40 across the
//! cylinder) or 2.5 m (Full: 80).
//!
//! * `h_l2_rel_rays`: `h` interpolated bilinearly along the rays 0, 22.5, 45, 67.5 and 90 deg at
//!   half-cell spacing out to 1.2 times the reference front, against the reference (linear in
//!   r), the relative L2 error over all samples.
//! * Front anisotropy: along 72 rays (every 5 deg) the front radius is the outermost radius
//!   where the bilinear `h` falls to 1 % of `h0`; the four-fold anisotropy is the amplitude of
//!   the 4th Fourier mode of that radius relative to its mean (as `four_fold_anisotropy` for
//!   the dense flat plane), `(max - min)/mean` over the 0/45/90 deg rays beside it.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{psa_flat_grid, psa_inviscid, psa_run_to, r4};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::psa_reference::radial::{RadialCollapse, RadialSnapshot};
use crate::Record;
use lawine_psa::Cloud;
use serde_json::json;
use std::f64::consts::PI;
use std::time::Instant;

/// L2 error of h along the rays (relative)
pub const PSA_RADIAL_L2_THRESHOLD: f64 = 0.05;
/// four-fold anisotropy of the front
pub const PSA_RADIAL_ANISO_THRESHOLD: f64 = 0.01;

const R0: f64 = 100.0;
const H0: f64 = 20.0;
const DRHO: f64 = 2.0;
/// the compared time in units of `r0 / c0`: before the inward rarefaction reaches the axis
const T_COMPARE: f64 = 0.6;

/// Bilinear h at local (x, y) from the cell centres (0 outside).
fn h_at(c: &Cloud, x: f64, y: f64) -> f64 {
    let dx = c.grid.dx;
    let (nx, ny) = (c.grid.nx, c.grid.ny);
    let (sx, sy) = (x / dx, y / dx);
    let (i, j) = (sx.floor(), sy.floor());
    if i < 0.0 || j < 0.0 || i + 1.0 >= nx as f64 || j + 1.0 >= ny as f64 {
        return 0.0;
    }
    let (wx, wy) = (sx - i, sy - j);
    let (i, j) = (i as usize, j as usize);
    let h = |i: usize, j: usize| c.primitive(j * nx + i).0;
    (1.0 - wy) * ((1.0 - wx) * h(i, j) + wx * h(i + 1, j)) + wy * ((1.0 - wx) * h(i, j + 1) + wx * h(i + 1, j + 1))
}

/// The comparison at one time.
struct RadialEval {
    t: f64,
    l2: f64,
    ray_l2: Vec<f64>,
    profiles: Vec<Vec<(f64, f64)>>,
    fronts: Vec<f64>,
    front_ref: f64,
    mean: f64,
    aniso: f64,
    spread: f64,
    f3: [f64; 3],
    reference: Vec<(f64, f64)>,
}

const RAYS: [f64; 5] = [0.0, 22.5, 45.0, 67.5, 90.0];

fn evaluate(c: &Cloud, centre: f64, snap: &RadialSnapshot) -> RadialEval {
    let dx = c.grid.dx;
    let thr = 0.01 * H0;
    let front_ref = snap.front_radius(thr);
    // h along the rays
    let r_end = 1.2 * front_ref;
    let ns = (r_end / (0.5 * dx)) as usize;
    let (mut e2, mut n2) = (0.0, 0.0);
    let mut ray_l2 = Vec::new();
    let mut profiles = Vec::new();
    for &deg in &RAYS {
        let (s, co) = deg.to_radians().sin_cos();
        let (mut re2, mut rn2) = (0.0, 0.0);
        let mut prof = Vec::with_capacity(ns);
        for k in 0..=ns {
            let r = k as f64 * 0.5 * dx;
            let h = h_at(c, centre + r * co, centre + r * s);
            let he = snap.h_at(r);
            re2 += (h - he).powi(2);
            rn2 += he * he;
            prof.push((r, h));
        }
        e2 += re2;
        n2 += rn2;
        ray_l2.push((re2 / rn2).sqrt());
        profiles.push(prof);
    }
    // the front along 72 rays: the outermost crossing of h = 1 % h0, searched inwards
    let front_along = |deg: f64| -> f64 {
        let (s, co) = deg.to_radians().sin_cos();
        let step = 0.1 * dx;
        let mut r = 1.5 * r_end;
        let mut prev = h_at(c, centre + r * co, centre + r * s);
        while r > 0.0 {
            let rn = r - step;
            let h = h_at(c, centre + rn * co, centre + rn * s);
            if h > thr {
                return rn + (h - thr) / (h - prev) * step;
            }
            prev = h;
            r = rn;
        }
        0.0
    };
    let nr = 72;
    let fronts: Vec<f64> = (0..nr).map(|k| front_along(k as f64 * 360.0 / nr as f64)).collect();
    let mean = fronts.iter().sum::<f64>() / nr as f64;
    let (mut c4, mut s4) = (0.0, 0.0);
    for (k, rk) in fronts.iter().enumerate() {
        let th = k as f64 * 2.0 * PI / nr as f64;
        c4 += rk * (4.0 * th).cos();
        s4 += rk * (4.0 * th).sin();
    }
    let aniso = (2.0 / nr as f64) * c4.hypot(s4) / mean;
    let f3 = [front_along(0.0), front_along(45.0), front_along(90.0)];
    let spread = (f3.iter().copied().fold(f64::MIN, f64::max) - f3.iter().copied().fold(f64::MAX, f64::min)) / mean;
    let reference = snap
        .r
        .iter()
        .zip(&snap.h)
        .filter(|p| *p.0 <= r_end)
        .map(|(&r, &h)| (r, h))
        .collect();
    RadialEval {
        t: snap.t,
        l2: (e2 / n2).sqrt(),
        ray_l2,
        profiles,
        fronts,
        front_ref,
        mean,
        aniso,
        spread,
        f3,
        reference,
    }
}

/// The cylinder's collapse on the cloud grid against the axisymmetric reference.
pub fn psa_radial(level: Level) -> Result<CaseOutput, CaseError> {
    let dx = match level {
        Level::Fast => 5.0,
        Level::Full => 2.5,
    };
    let gp = 9.81 * DRHO / (1.0 + DRHO);
    let refp = RadialCollapse::new(R0, H0, gp);
    let t1 = R0 / refp.c0();
    let times = [T_COMPARE * t1, t1];
    let start = Instant::now();
    let snaps = refp
        .solve(&times)
        .map_err(|e| CaseError::Analysis(format!("radial reference: {e}")))?;
    let ref_s = start.elapsed().as_secs_f64();
    // grid: half-width 4 r0, centre on the corner between the four middle cells
    let half = (4.0 * R0 / dx).round() as usize;
    let n = 2 * half;
    let centre = (half as f64 - 0.5) * dx; // local coordinates from the lower-left cell centre
    let mut c = Cloud::new(psa_flat_grid(n, n, 0.0, 0.0, dx), psa_inviscid());
    const SUB: usize = 16;
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * dx - centre, j as f64 * dx - centre);
            let r = x.hypot(y);
            if r > R0 + dx || r < R0 - 2.0 * dx {
                if r < R0 {
                    let st = c.cell_state(H0, DRHO, [0.0, 0.0]);
                    c.set_cell(j * n + i, st);
                }
                continue;
            }
            let mut inside = 0;
            for a in 0..SUB {
                for b in 0..SUB {
                    let px = x + ((a as f64 + 0.5) / SUB as f64 - 0.5) * dx;
                    let py = y + ((b as f64 + 0.5) / SUB as f64 - 0.5) * dx;
                    if px.hypot(py) < R0 {
                        inside += 1;
                    }
                }
            }
            if inside > 0 {
                let st = c.cell_state(H0 * inside as f64 / (SUB * SUB) as f64, DRHO, [0.0, 0.0]);
                c.set_cell(j * n + i, st);
            }
        }
    }
    let t2 = Instant::now();
    let mut evals = Vec::new();
    for snap in &snaps {
        psa_run_to(&mut c, snap.t, 0.5);
        evals.push(evaluate(&c, centre, snap));
    }
    let cloud_s = t2.elapsed().as_secs_f64();
    let (e, e1) = (&evals[0], &evals[1]);
    let name = "psa_radial";
    let mut records = vec![
        Record::new(name, "h_l2_rel_rays", e.l2, Some(PSA_RADIAL_L2_THRESHOLD), None),
        Record::new(name, "front_four_fold_anisotropy", e.aniso, Some(PSA_RADIAL_ANISO_THRESHOLD), None),
        Record::new(
            name,
            "front_four_fold_anisotropy_t_r0_c0",
            e1.aniso,
            Some(PSA_RADIAL_ANISO_THRESHOLD),
            None,
        ),
        Record::new(name, "h_l2_rel_rays_t_r0_c0", e1.l2, None, None),
        Record::new(name, "front_spread_0_45_90deg_rel", e.spread, None, None),
        Record::new(name, "front_spread_0_45_90deg_rel_t_r0_c0", e1.spread, None, None),
        Record::new(name, "front_mean_over_reference", e.mean / e.front_ref, None, None),
        Record::new(name, "front_mean_over_reference_t_r0_c0", e1.mean / e1.front_ref, None, None),
        Record::new(name, "cells_across_cylinder", 2.0 * R0 / dx, None, None),
    ];
    for (deg, l2) in RAYS.iter().zip(&e.ray_l2) {
        records.push(Record::new(name, &format!("h_l2_rel_ray_{deg}deg"), *l2, None, None));
    }
    let mut panels = Vec::new();
    for ev in &evals {
        let mut p1 = Panel::new(&format!("h along the rays at t = {:.2} s", ev.t), "r [m]", "h [m]").with(Series::new(
            "1-D axisymmetric reference",
            ev.reference.clone(),
            COLORS[0],
            Style::Line,
        ));
        for (k, prof) in ev.profiles.iter().enumerate().step_by(2) {
            p1 = p1.with(Series::new(
                &format!("lawine {} deg", RAYS[k]),
                prof.clone(),
                COLORS[1 + k / 2],
                Style::Dashed,
            ));
        }
        p1.vlines.push((ev.front_ref, COLORS[3]));
        let mut p2 = Panel::new(
            &format!("front radius (h = 1 % h0) by direction, t = {:.2} s", ev.t),
            "direction [deg]",
            "r_front [m]",
        )
        .with(Series::new(
            "lawine",
            ev.fronts.iter().enumerate().map(|(k, &r)| (k as f64 * 5.0, r)).collect(),
            COLORS[1],
            Style::Line,
        ));
        p2.hlines.push((ev.front_ref, COLORS[0]));
        panels.push(p1);
        panels.push(p2);
    }
    let (m_end, _) = c.totals();
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                &format!("collapse of a cloud cylinder, r0 = 100 m, h0 = 20 m, dx = {dx} m"),
                panels,
                2,
            ),
        )],
        details: json!({"dx_m": dx, "grid": [n, n], "times_s": times, "reference_cells": refp.cells,
                        "evaluations": evals.iter().map(|ev| json!({"t_s": ev.t, "h_l2_rel_rays": ev.l2, "front_reference_m": ev.front_ref,
                            "front_mean_m": ev.mean, "fronts_0_45_90_m": ev.f3, "anisotropy": ev.aniso})).collect::<Vec<_>>(),
                        "mass_kg": m_end, "wall_s": r4(ref_s + cloud_s), "reference_s": r4(ref_s), "cloud_s": r4(cloud_s)}),
    })
}
