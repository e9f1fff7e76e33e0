//! Result files of one simulation (model.md §5), all written atomically.

use crate::atomic::write_atomic;
use crate::error::IoError;
use lawine_dfa::SimResult;
use lawine_terrain::{Crs, Raster};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Stable 64-bit FNV-1a hash, printed as 10 hex digits (the "config hash").
pub fn config_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{:016x}", h)[..10].to_string()
}

/// com1DFA-style simulation name
/// `<release>_<hash>_<D|C>_<S|M|L>_<simType>_dfa`.
pub fn sim_name(release: &str, hash: &str, changed: bool, friction: lawine_dfa::params::FrictionModel, sim_type: &str) -> String {
    use lawine_dfa::params::FrictionModel as F;
    let size = match friction {
        F::SamosATSmall => "S",
        F::SamosATMedium => "M",
        _ => "L",
    };
    format!("{release}_{hash}_{}_{size}_{sim_type}_dfa", if changed { "C" } else { "D" })
}

/// The peak files [`write_peak_files`] wrote, and with its `keep` (ESRI ASCII grids only) the
/// rasters a reader of those files gets (`ppr`, `pft`, `pfv`, each as [`read_asc`](crate::read_asc)
/// would return it, by [`crate::asc::values_as_written`]): what the report draws, not read back.
#[derive(Debug, Default)]
pub struct PeakFiles {
    /// every file written
    pub paths: Vec<PathBuf>,
    /// (result type, raster as read back), empty without `keep` or for GeoTIFF
    pub kept: Vec<(&'static str, Raster<f64>)>,
}

/// Write the peak rasters; returns the paths written (and with `keep` the rasters as written,
/// [`PeakFiles`]). Values are NaN (written as -9999) where the flow never reached.
pub fn write_peak_files(
    dir: &Path,
    name: &str,
    ext: &str,
    geom: &lawine_terrain::GridGeom,
    crs: &Crs,
    r: &SimResult,
    keep: bool,
) -> Result<PeakFiles, IoError> {
    let peak = dir.join("peakFiles");
    std::fs::create_dir_all(&peak).map_err(|cause| IoError::Write { path: peak.clone(), cause })?;
    let f = &r.fields;
    let reached = f.reached();
    // no result with a value that is not a finite number reaches a file (checked before any
    // file is written)
    for (res, v) in [("ppr", &f.ppr), ("pft", &f.pft), ("pfv", &f.pfv), ("dmDet", &f.dm_det)] {
        if let Some(k) = v.iter().zip(&reached).position(|(x, &r)| (r || res == "dmDet") && !x.is_finite()) {
            return Err(IoError::NonFinite {
                path: peak.join(format!("{name}_{res}.{ext}")),
                what: format!("{res} at cell (column {}, row {})", k % geom.ncols, k / geom.ncols),
            });
        }
    }
    let mk = |v: &[f64], scale: f64| Raster {
        geom: geom.clone(),
        data: v
            .iter()
            .zip(&reached)
            .map(|(&x, &reached)| if reached { x * scale } else { f64::NAN })
            .collect(),
    };
    let mut out = PeakFiles::default();
    let mut list = vec![("ppr", mk(&f.ppr, 1e-3)), ("pft", mk(&f.pft, 1.0)), ("pfv", mk(&f.pfv, 1.0))];
    if f.dm_det.iter().any(|&v| v != 0.0) {
        // detrained mass per cell [kg] (positive = deposited by detrainment)
        list.push((
            "dmDet",
            Raster {
                geom: geom.clone(),
                data: f.dm_det.iter().map(|&v| -v).collect(),
            },
        ));
    }
    // the files formatted and written side by side (each atomically); the first error wins
    type Written = (PathBuf, Option<(&'static str, Raster<f64>)>);
    let written: Vec<Result<Written, IoError>> = list
        .into_par_iter()
        .map(|(res, raster)| {
            let p = peak.join(format!("{name}_{res}.{ext}"));
            // what a reader of the file gets (ESRI ASCII: the values through their text)
            let keep = keep && res != "dmDet" && matches!(crate::RasterFormat::from_path(&p), Ok(crate::RasterFormat::Asc));
            crate::write_raster(&p, &raster, crs)?;
            // (the raster itself turned into those values: no second copy)
            let kept = keep.then(|| {
                let mut raster = raster;
                crate::asc::values_as_written(&mut raster.data);
                (res, raster)
            });
            Ok((p, kept))
        })
        .collect();
    for w in written {
        let (p, kept) = w?;
        out.paths.push(p);
        out.kept.extend(kept);
    }
    Ok(out)
}

/// `mass_<simName>.txt`: `time, current, entrained, detrained` per step.
pub fn write_mass_log(path: &Path, r: &SimResult) -> Result<(), IoError> {
    if let Some(m) = r
        .mass_log
        .iter()
        .find(|m| ![m.t, m.current, m.entrained, m.detrained].iter().all(|v| v.is_finite()))
    {
        return Err(IoError::NonFinite {
            path: path.into(),
            what: format!("the mass log at t = {}", m.t),
        });
    }
    let mut s = String::from("time, current, entrained, detrained\n");
    for m in &r.mass_log {
        let _ = writeln!(s, "{:.2},    {:.6},    {:.6},    {:.6}", m.t, m.current, m.entrained, m.detrained);
    }
    write_atomic(path, s.as_bytes())
}

/// Write any JSON value atomically. JSON has no NaN: serde writes a non-finite number as
/// `null`, so the caller checks its numbers ([`finite_or_err`]).
pub fn write_json(path: &Path, v: &serde_json::Value) -> Result<(), IoError> {
    let s = serde_json::to_string_pretty(v).unwrap_or_else(|_| "{}".into());
    write_atomic(path, s.as_bytes())
}

/// `Ok` when every value is a finite number, else the error naming `what` and the file.
pub fn finite_or_err(path: &Path, what: &str, values: &[f64]) -> Result<(), IoError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(IoError::NonFinite {
            path: path.into(),
            what: format!("{what} (value {k})"),
        }),
    }
}
