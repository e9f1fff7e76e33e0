//! Physical plausibility of the inputs (docs/cli.md, "Plausibility bounds"): the bounds on
//! elevations, cell sizes, grid size, release slope and thickness, the check of a DEM as read,
//! and the terrain slope at a cell that the release-slope warnings of `avadir.rs` use.

use crate::input_error::InputError;
use lawine_terrain::Raster;
use std::path::Path;

/// Lowest plausible elevation of a DEM cell \[m\] (the Dead Sea shore is at -430 m).
pub const MIN_ELEVATION: f64 = -500.0;
/// Highest plausible elevation of a DEM cell \[m\] (Mount Everest: 8 849 m).
pub const MAX_ELEVATION: f64 = 9000.0;
/// Smallest DEM cell size lawine accepts \[m\].
pub const MIN_CELL_SIZE: f64 = 0.1;
/// Largest DEM cell size lawine accepts \[m\].
pub const MAX_CELL_SIZE: f64 = 100.0;
/// Most cells of the computational grid (the DEM on the mesh of `mesh_cell_size`):
/// 5·10^7 cells, a 35 km x 35 km DEM at 5 m, some 8 GB for the solver's rasters.
pub const MAX_GRID_CELLS: usize = 50_000_000;
/// Slope over a release area above which lawine warns \[degrees\].
pub const MAX_RELEASE_SLOPE_DEG: f64 = 85.0;

/// The largest plausible release (and secondary release) thickness \[m\], also of a varied
/// one (docs/reliability.md, "Limits").
pub const MAX_RELEASE_THICKNESS: f64 = 50.0;

/// Physical plausibility of a DEM as read (docs/cli.md, "Bad input lawine
/// recognises"): cell size in [`MIN_CELL_SIZE`, `MAX_CELL_SIZE`], every
/// elevation in [`MIN_ELEVATION`, `MAX_ELEVATION`] (nodata cells aside).
pub fn check_dem_plausible(path: &Path, dem: &Raster<f64>) -> Result<(), InputError> {
    let g = &dem.geom;
    if !(MIN_CELL_SIZE..=MAX_CELL_SIZE).contains(&g.csz) {
        return Err(InputError::Other {
            path: path.into(),
            msg: format!(
                "cell size {} m is outside the plausible range {MIN_CELL_SIZE}..{MAX_CELL_SIZE} m — check the unit of the DEM (metres, a projected CRS) or resample it",
                short(g.csz)
            ),
        });
    }
    let bad = |v: f64| v.is_finite() && !(MIN_ELEVATION..=MAX_ELEVATION).contains(&v);
    if let Some(k) = dem.data.iter().position(|&v| bad(v)) {
        let n = dem.data.iter().filter(|&&v| bad(v)).count();
        let (i, j) = (k % g.ncols, k / g.ncols);
        let (x, y) = g.centre(i, j);
        return Err(InputError::Other {
            path: path.into(),
            msg: format!(
                "elevation {} m at row {}, column {} (from the top left, 1-based; x {x:.1}, y {y:.1}) is outside the plausible range {MIN_ELEVATION}..{MAX_ELEVATION} m ({n} such cell(s)) — fix the DEM there or declare the value as NODATA_value",
                short(dem.data[k]),
                g.nrows - j,
                i + 1
            ),
        });
    }
    Ok(())
}

/// A number as written by people: `1e30`, `-11000`, `0.05`.
pub(crate) fn short(v: f64) -> String {
    if v.abs() >= 1e7 || (v != 0.0 && v.abs() < 1e-4) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Steepest slope of the terrain at cell `k` \[degrees\] (central differences
/// where both neighbours are valid, else one-sided; `None` without any).
pub(crate) fn cell_slope_deg(dem: &Raster<f64>, k: usize) -> Option<f64> {
    let g = &dem.geom;
    let (i, j) = (k % g.ncols, k / g.ncols);
    let z = dem.data[k];
    if !z.is_finite() {
        return None;
    }
    let at = |ii: usize, jj: usize| Some(dem.data[g.idx(ii, jj)]).filter(|v| v.is_finite());
    let diff = |lo: Option<f64>, hi: Option<f64>| -> Option<f64> {
        match (lo, hi) {
            (Some(a), Some(b)) => Some((b - a) / (2.0 * g.csz)),
            (Some(a), None) => Some((z - a) / g.csz),
            (None, Some(b)) => Some((b - z) / g.csz),
            (None, None) => None,
        }
    };
    let dx = diff(
        i.checked_sub(1).and_then(|ii| at(ii, j)),
        (i + 1 < g.ncols).then(|| at(i + 1, j)).flatten(),
    );
    let dy = diff(
        j.checked_sub(1).and_then(|jj| at(i, jj)),
        (j + 1 < g.nrows).then(|| at(i, j + 1)).flatten(),
    );
    if dx.is_none() && dy.is_none() {
        return None;
    }
    Some(dx.unwrap_or(0.0).hypot(dy.unwrap_or(0.0)).atan().to_degrees())
}
