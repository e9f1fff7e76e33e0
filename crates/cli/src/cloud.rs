//! The powder-snow part of a run's outputs (docs/model.md §7, docs/cli.md): the cloud's peak
//! files and logs (through `lawine_io::cloud_output`) and its figures for the summary JSON.

use crate::job::Ctx;
use anyhow::Result;
use lawine_coupling::CloudPart;
use lawine_dfa::{Scenario, SimResult};
use lawine_io::cloud_output;
use lawine_terrain::GridGeom;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Write the cloud's peak files and the coupled mass and energy logs; returns the peak files.
pub fn write_outputs(ctx: &Ctx, name: &str, mass: &Path, energy: &Path, r: &SimResult, cp: &CloudPart) -> Result<Vec<PathBuf>> {
    let t = ctx.terrain;
    let files = cloud_output::write_cloud_peak_files(&ctx.out_dir, name, &t.ext, &t.crs, &cp.cloud)?;
    cloud_output::write_coupled_mass_log(mass, r, &cp.log)?;
    cloud_output::write_coupled_energy_log(energy, r, &cp.log)?;
    Ok(files)
}

/// The release's centre of mass in world coordinates \[m\] (thickness-weighted cell centres).
fn release_centre(sc: &Scenario, geom: &GridGeom) -> (f64, f64) {
    let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
    for (k, &th) in sc.release_thickness.iter().enumerate() {
        if th > 0.0 {
            let (cx, cy) = geom.centre(k % geom.ncols, k / geom.ncols);
            w += th;
            x += th * cx;
            y += th * cy;
        }
    }
    if w > 0.0 {
        (x / w, y / w)
    } else {
        (geom.xll, geom.yll)
    }
}

/// The farthest horizontal distance from `c` of a cell where `reached` holds \[m\].
fn reach(geom: &GridGeom, c: (f64, f64), reached: impl Fn(usize) -> bool) -> f64 {
    let mut d: f64 = 0.0;
    for k in 0..geom.len() {
        if reached(k) {
            let (x, y) = geom.centre(k % geom.ncols, k / geom.ncols);
            d = d.max((x - c.0).hypot(y - c.1));
        }
    }
    d
}

/// The cloud's figures for the summary JSON. The front speed is the largest growth over 5 s of
/// the farthest distance from the release's centre of mass the cloud has reached; the runouts are the farthest horizontal distances
/// from the release's centre of mass that each part reached (dense: pft > 0; cloud: a peak
/// height above zero, i.e. a cell the dry rule kept at least once).
pub fn summary(sc: &Scenario, dem: &GridGeom, r: &SimResult, cp: &CloudPart) -> Value {
    let c = &cp.cloud;
    let b = c.budget;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let centre = release_centre(sc, dem);
    let dense_runout = reach(dem, centre, |k| r.fields.pft[k] > 0.0);
    let cloud_runout = reach(&c.grid.geom, centre, |k| c.peaks.h[k] > 0.0);
    let last = cp.log.last().copied().unwrap_or_default();
    let peak_mass = cp.log.iter().map(|l| l.snow).fold(0.0, f64::max);
    let worst = cp.log.iter().map(|l| l.snow_residual.abs()).fold(0.0, f64::max);
    let max_speed = cp.log.iter().map(|l| l.max_speed).fold(0.0, f64::max);
    let (front_speed, front_t) = cp.front_speed(5.0);
    // 99th percentiles over the cells the cloud reached (single cells over rock steps make the maxima)
    let p99 = |v: &[f64]| {
        let mut w: Vec<f64> = v.iter().zip(&c.peaks.h).filter(|(_, &h)| h > 0.0).map(|(&x, _)| x).collect();
        w.sort_by(f64::total_cmp);
        w.get(((w.len().max(1) - 1) as f64 * 0.99) as usize).copied().unwrap_or(0.0)
    };
    json!({
        "cell_size_m": c.grid.dx,
        "max_height_m": max(&c.peaks.h),
        "max_speed_ms": max_speed.max(max(&c.peaks.speed)),
        "front_speed_ms": front_speed,
        "front_speed_at_s": front_t,
        "height_p99_m": p99(&c.peaks.h),
        "speed_p99_ms": p99(&c.peaks.speed),
        "pressure_p99_kpa": p99(&c.peaks.pressure_kpa),
        "excess_density_p99_kgm3": p99(&c.peaks.drho),
        "max_pressure_kpa": max(&c.peaks.pressure_kpa),
        "max_excess_density_kgm3": max(&c.peaks.drho),
        "snow_suspended_kg": b.snow_in,
        "snow_suspended_share_of_release": if r.mass_initial > 0.0 { b.snow_in / r.mass_initial } else { 0.0 },
        "snow_in_cloud_max_kg": peak_mass,
        "snow_in_cloud_end_kg": last.snow,
        "snow_settled_kg": b.settled,
        "snow_dissipated_kg": b.dissipated_snow,
        "snow_lost_border_kg": b.lost_snow,
        "air_entrained_kg": b.air_entrained,
        "mixture_dissipated_kg": b.dissipated_mix,
        "dense_runout_m": dense_runout,
        "cloud_runout_m": cloud_runout,
        "runout_beyond_dense_m": cloud_runout - dense_runout,
        "peak_kinetic_energy_j": cp.stop.peak,
        "dense_stop_met_at_s": cp.dense_stopped_at,
        "worst_snow_budget_residual_kg": worst,
        "wall_time_s": cp.wall_s,
    })
}
