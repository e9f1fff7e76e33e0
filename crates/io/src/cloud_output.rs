//! Result files of the powder-snow cloud (docs/model.md §7): its peak rasters beside the dense
//! ones, with AvaFrame's model-type field `psa` instead of `dfa`
//! (`<rel>_<hash>_<D|C>_<S|M|L>_<simType>_psa_{ppr,pft,pfv,pden,dep}`), on the cloud's grid
//! in the DEM's format and CRS, and the mass and energy logs with the cloud's columns. All
//! written atomically.

use crate::atomic::write_atomic;
use crate::error::IoError;
use lawine_coupling::CloudRecord;
use lawine_dfa::SimResult;
use lawine_psa::Cloud;
use lawine_terrain::{Crs, Raster};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The cloud's simulation name: the dense one with `_psa` for its trailing `_dfa`.
pub fn cloud_name(dense_name: &str) -> String {
    match dense_name.strip_suffix("_dfa") {
        Some(s) => format!("{s}_psa"),
        None => format!("{dense_name}_psa"),
    }
}

/// Write the cloud's peak rasters into `dir/peakFiles/`: peak dynamic pressure \[kPa\], height
/// \[m\], speed along the terrain \[m/s\], excess density \[kg/m³\] (NaN, written as -9999, where the
/// cloud never was) and the settled snow \[kg/m²\] (NaN where none settled).
pub fn write_cloud_peak_files(dir: &Path, dense_name: &str, ext: &str, crs: &Crs, cloud: &Cloud) -> Result<Vec<PathBuf>, IoError> {
    let peak = dir.join("peakFiles");
    std::fs::create_dir_all(&peak).map_err(|cause| IoError::Write { path: peak.clone(), cause })?;
    let geom = cloud.grid.geom.clone();
    let pk = &cloud.peaks;
    let mk = |v: &[f64]| Raster {
        geom: geom.clone(),
        data: v.iter().zip(&pk.h).map(|(&x, &h)| if h > 0.0 { x } else { f64::NAN }).collect(),
    };
    let dep = Raster {
        geom: geom.clone(),
        data: cloud.deposit.iter().map(|&d| if d > 0.0 { d } else { f64::NAN }).collect(),
    };
    let name = cloud_name(dense_name);
    for (res, v) in [
        ("ppr", &pk.pressure_kpa),
        ("pft", &pk.h),
        ("pfv", &pk.speed),
        ("pden", &pk.drho),
        ("dep", &cloud.deposit),
    ] {
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(IoError::NonFinite {
                path: peak.join(format!("{name}_{res}.{ext}")),
                what: format!("{res} at cell (column {}, row {})", k % geom.ncols, k / geom.ncols),
            });
        }
    }
    let list = vec![
        ("ppr", mk(&pk.pressure_kpa)),
        ("pft", mk(&pk.h)),
        ("pfv", mk(&pk.speed)),
        ("pden", mk(&pk.drho)),
        ("dep", dep),
    ];
    let written: Vec<Result<PathBuf, IoError>> = list
        .into_par_iter()
        .map(|(res, raster)| {
            let p = peak.join(format!("{name}_{res}.{ext}"));
            crate::write_raster(&p, &raster, crs).map(|()| p)
        })
        .collect();
    written.into_iter().collect()
}

/// `mass_<simName>.txt` of a coupled run: the dense columns (`time, current, entrained,
/// detrained`) and the cloud's (`cloud_mass, cloud_snow, suspended, settled, dissipated,
/// cloud_lost, snow_residual`, kg; suspended and after cumulative). Steps after the dense
/// flow left the DEM have zeros in its columns.
pub fn write_coupled_mass_log(path: &Path, r: &SimResult, log: &[CloudRecord]) -> Result<(), IoError> {
    for c in log {
        crate::output::finite_or_err(
            path,
            &format!("the cloud's mass log at t = {}", c.t),
            &[c.mass, c.snow, c.snow_in, c.settled, c.dissipated, c.lost, c.snow_residual],
        )?;
    }
    let mut s = String::from(
        "time, current, entrained, detrained, cloud_mass, cloud_snow, suspended, settled, dissipated, cloud_lost, snow_residual\n",
    );
    for (k, c) in log.iter().enumerate() {
        let (cur, ent, det) = r
            .mass_log
            .get(k)
            .map(|m| (m.current, m.entrained, m.detrained))
            .unwrap_or((0.0, 0.0, 0.0));
        let _ = writeln!(
            s,
            "{:.2},    {:.6},    {:.6},    {:.6},    {:.6},    {:.6},    {:.6},    {:.6},    {:.6},    {:.6},    {:.3e}",
            c.t, cur, ent, det, c.mass, c.snow, c.snow_in, c.settled, c.dissipated, c.lost, c.snow_residual
        );
    }
    write_atomic(path, s.as_bytes())
}

/// `energy_<simName>.txt` of a coupled run: `time, kinetic_energy, cloud_kinetic_energy` \[s, J, J\].
pub fn write_coupled_energy_log(path: &Path, r: &SimResult, log: &[CloudRecord]) -> Result<(), IoError> {
    let mut s = String::from("time, kinetic_energy, cloud_kinetic_energy\n");
    for (k, c) in log.iter().enumerate() {
        let ke = r.ke_log.get(k).copied().unwrap_or(0.0);
        let _ = writeln!(s, "{:.4}, {:.6e}, {:.6e}", c.t, ke, c.kinetic_energy);
    }
    write_atomic(path, s.as_bytes())
}
