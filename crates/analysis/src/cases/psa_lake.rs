//! Powder-snow set-up 2 (docs/psa.md): a lake at rest. A cloud of uniform excess density
//! (`S ∝ h`) with a level surface `η`, at rest, no entrainment, settling or drag: it must stay
//! at rest (`max |u| <= 1e-10 m/s`) with its height unchanged (`max |Δh| <= 1e-12` of the
//! largest depth) after 100 s — the well-balanced property of the scheme (docs/model.md §7.3).
//!
//! Terrain: a generated bowl with a wavy rim (an elliptic paraboloid plus a wave in x and a
//! three-fold wave around the centre, so the shoreline crosses slopes from 0 to ~25 deg), and,
//! from the cli, any DEM ([`psa_lake_on`], `lawine verify psa` passes avaKot's). On a DEM the
//! cells over nodata would absorb what flows in — not terrain, but a sink — so they are raised
//! to a wall 20 m above the lake's surface (the cloud grid's border stays an open outflow);
//! the surface is put at the 25th percentile of the valid elevations.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{psa_inviscid, r4};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_psa::{Cloud, CloudGrid};
use lawine_terrain::{GridGeom, Raster};
use serde_json::json;
use std::time::Instant;

/// max |u| after 100 s [m/s]
pub const PSA_LAKE_U_THRESHOLD: f64 = 1e-10;
/// max |Δh| after 100 s relative to the largest depth
pub const PSA_LAKE_DH_THRESHOLD: f64 = 1e-12;

const DRHO: f64 = 2.0;
const T_END: f64 = 100.0;

/// The bowl with a wavy rim (world coordinates = local, lower-left cell centre at 0).
fn bowl(n: usize, dx: f64) -> Raster<f64> {
    let geom = GridGeom::new(n, n, 0.0, 0.0, dx);
    let c = 0.5 * (n - 1) as f64 * dx;
    let mut r = Raster::filled(geom.clone(), 0.0);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = geom.centre(i, j);
            let (a, b) = (x - c, y - c);
            let phi = b.atan2(a);
            let rr = a.hypot(b) / c;
            let z = 1500.0 + (a * a + 0.5 * b * b) / 400.0 + 5.0 * (x / 70.0).sin() + 8.0 * rr * rr * (3.0 * phi).cos();
            r.set(i, j, z);
        }
    }
    r
}

/// The lake at rest on `grid` with the level surface `eta` (relative to `grid.b_ref`).
fn lake(name: &'static str, label: &str, grid: CloudGrid, eta: f64, dt: f64) -> Result<CaseOutput, CaseError> {
    let (nx, ny) = (grid.nx, grid.ny);
    let mut c = Cloud::new(grid, psa_inviscid());
    let mut h0 = vec![0.0; nx * ny];
    for (k, h0k) in h0.iter_mut().enumerate() {
        let h = (eta - c.grid.b[k]).max(0.0);
        if h > 0.0 && !c.grid.absorbing[k] {
            let st = c.cell_state(h, DRHO, [0.0, 0.0]);
            c.set_cell(k, st);
            *h0k = c.primitive(k).0;
        }
    }
    let wet = h0.iter().filter(|&&h| h > 0.0).count();
    if wet == 0 {
        return Err(CaseError::Analysis(format!("{name}: the level {eta} m leaves no cell wet")));
    }
    let depth = h0.iter().copied().fold(0.0, f64::max);
    let slope_max = (0..nx * ny)
        .filter(|&k| h0[k] > 0.0)
        .map(|k| c.grid.grad[k][0].hypot(c.grid.grad[k][1]).atan().to_degrees())
        .fold(0.0, f64::max);
    let start = Instant::now();
    let mut over_time = Vec::new();
    let f = lawine_psa::Forcing::new(nx, ny);
    while c.t < T_END - 1e-9 {
        c.step(dt.min(T_END - c.t), &f);
        let um = (0..nx * ny).map(|k| c.primitive(k).2).map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
        over_time.push((c.t, um.max(1e-20)));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (mut umax, mut dh): (f64, f64) = (0.0, 0.0);
    for (k, &h0k) in h0.iter().enumerate() {
        let (h, _, u) = c.primitive(k);
        umax = umax.max(u[0].hypot(u[1]));
        dh = dh.max((h - h0k).abs());
    }
    let records = vec![
        Record::new(name, "max_speed_after_100s_m_s", umax, Some(PSA_LAKE_U_THRESHOLD), None),
        Record::new(name, "max_dh_after_100s_rel_depth", dh / depth, Some(PSA_LAKE_DH_THRESHOLD), None),
        Record::new(name, "max_dh_after_100s_m", dh, None, None),
        Record::new(name, "max_shore_slope_deg", slope_max, None, None),
    ];
    // profile through the middle row
    let j = ny / 2;
    let row = |v: &dyn Fn(usize) -> f64| (0..nx).map(|i| (i as f64 * c.grid.dx, v(j * nx + i))).collect::<Vec<_>>();
    let p1 = Panel::new(&format!("{label}: middle row"), "x [m] (from the first cell)", "elevation [m]")
        .with(Series::new("terrain", row(&|k| c.grid.b[k]), COLORS[0], Style::Line))
        .with(Series::new(
            "cloud surface",
            row(&|k| {
                let h = c.primitive(k).0;
                if h > 0.0 {
                    c.grid.b[k] + h
                } else {
                    f64::NAN
                }
            }),
            COLORS[1],
            Style::Line,
        ));
    let mut p2 =
        Panel::new("largest speed over time", "t [s]", "max |u| [m/s]").with(Series::new("lawine", over_time, COLORS[1], Style::Line));
    p2.log_y = true;
    p2.hlines.push((PSA_LAKE_U_THRESHOLD, COLORS[3]));
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(&format!("lake at rest ({label}), drho = 2 kg/m3, 100 s"), vec![p1, p2], 2),
        )],
        details: json!({"grid": [nx, ny], "cell_m": c.grid.dx, "wet_cells": wet, "max_depth_m": depth,
                        "surface_m": eta + c.grid.b_ref, "dense_dt_s": dt, "wall_s": r4(wall_s)}),
    })
}

/// A lake at rest in a generated bowl with a wavy rim.
pub fn psa_lake(level: Level) -> Result<CaseOutput, CaseError> {
    let (n, dx) = match level {
        Level::Fast => (40, 15.0),
        Level::Full => (60, 10.0),
    };
    let dem = bowl(n, dx);
    let grid = CloudGrid::new(dem.geom.clone(), &dem.data, 9.81);
    let eta = 1540.0 - grid.b_ref;
    lake("psa_lake", "bowl with a wavy rim", grid, eta, 0.5)
}

/// A lake at rest over the DEM `dem` (nodata raised to a wall): the case `psa_lake_avakot` of
/// `lawine verify psa`, cloud cells of 20 m (Fast) or 10 m (Full).
pub fn psa_lake_on(dem: &Raster<f64>, level: Level) -> Result<CaseOutput, CaseError> {
    let csz: f64 = match level {
        Level::Fast => 20.0,
        Level::Full => 10.0,
    };
    let mut valid: Vec<f64> = dem.data.iter().copied().filter(|v| v.is_finite()).collect();
    if valid.is_empty() {
        return Err(CaseError::Analysis("psa_lake_on: the DEM has no valid cell".into()));
    }
    valid.sort_by(f64::total_cmp);
    let surface = valid[valid.len() / 4];
    let wall = surface + 20.0;
    let walled = dem.map(|v| if v.is_finite() { v } else { wall });
    let grid = CloudGrid::over_dem(&walled, csz.max(dem.geom.csz), 9.81);
    let eta = surface - grid.b_ref;
    lake("psa_lake_avakot", "DEM", grid, eta, 0.5)
}
