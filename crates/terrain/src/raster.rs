//! Regular rasters with georeferencing (model.md §1).
//!
//! Convention: `data` is row-major with **row 0 at the south** (lowest y), so
//! cell `(i, j)` (column `i`, row `j`) has its centre at
//! `(xll + i * csz, yll + j * csz)`. Readers and writers flip rows as the file
//! format needs (ESRI ASCII and GeoTIFF store the northern row first).

/// Geometry of a regular grid. `xll`/`yll` are the coordinates of the
/// **centre** of the lower-left cell (com1DFA keeps this point fixed when it
/// remeshes).
#[derive(Clone, Debug, PartialEq)]
pub struct GridGeom {
    /// number of columns (x)
    pub ncols: usize,
    /// number of rows (y, row 0 south)
    pub nrows: usize,
    /// x of the centre of the lower-left cell \[m\]
    pub xll: f64,
    /// y of the centre of the lower-left cell \[m\]
    pub yll: f64,
    /// cell size \[m\]
    pub csz: f64,
}

impl GridGeom {
    /// A grid of `ncols` x `nrows` cells of size `csz` \[m\] whose lower-left cell centre is (`xll`, `yll`).
    pub fn new(ncols: usize, nrows: usize, xll: f64, yll: f64, csz: f64) -> Self {
        Self {
            ncols,
            nrows,
            xll,
            yll,
            csz,
        }
    }
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.ncols * self.nrows
    }
    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Row-major index of cell (column `i`, row `j`).
    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        j * self.ncols + i
    }
    /// Centre of cell (i, j) in world coordinates.
    #[inline]
    pub fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        (self.xll + i as f64 * self.csz, self.yll + j as f64 * self.csz)
    }
    /// x of the lower-left *corner* of the grid (ESRI `xllcorner`).
    pub fn xll_corner(&self) -> f64 {
        self.xll - 0.5 * self.csz
    }
    /// y of the lower-left *corner* of the grid (ESRI `yllcorner`).
    pub fn yll_corner(&self) -> f64 {
        self.yll - 0.5 * self.csz
    }
    /// Extent of the cell centres: (xmin, xmax, ymin, ymax).
    pub fn centre_extent(&self) -> (f64, f64, f64, f64) {
        (
            self.xll,
            self.xll + (self.ncols.saturating_sub(1)) as f64 * self.csz,
            self.yll,
            self.yll + (self.nrows.saturating_sub(1)) as f64 * self.csz,
        )
    }
    /// Index of the cell whose square contains (x, y), if inside the grid.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fi = ((x - self.xll) / self.csz + 0.5).floor();
        let fj = ((y - self.yll) / self.csz + 0.5).floor();
        if fi < 0.0 || fj < 0.0 || fi >= self.ncols as f64 || fj >= self.nrows as f64 {
            None
        } else {
            Some((fi as usize, fj as usize))
        }
    }
    /// The grid com1DFA remeshes to: same lower-left cell centre,
    /// `n_new = floor((n_old - 1) * csz_old / csz_new) + 1` cells per axis.
    pub fn remeshed(&self, csz_new: f64) -> GridGeom {
        let n = |n_old: usize| (((n_old as f64 - 1.0) * self.csz / csz_new) + 1e-9).floor() as usize + 1;
        GridGeom {
            ncols: n(self.ncols),
            nrows: n(self.nrows),
            xll: self.xll,
            yll: self.yll,
            csz: csz_new,
        }
    }
    /// Same cell size, origin and shape (to 1e-6 of a cell).
    pub fn same_as(&self, o: &GridGeom) -> bool {
        self.ncols == o.ncols
            && self.nrows == o.nrows
            && ((self.csz - o.csz) / self.csz).abs() < 1e-9
            && ((self.xll - o.xll) / self.csz).abs() < 1e-6
            && ((self.yll - o.yll) / self.csz).abs() < 1e-6
    }
}

/// Coordinate reference system, carried through unchanged (no reprojection).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Crs {
    /// WKT text of an ESRI `.prj` file, if one was found.
    pub wkt: Option<String>,
    /// GeoTIFF GeoKey tags, if the raster came from a GeoTIFF.
    pub geokeys: Option<GeoKeys>,
}

impl Crs {
    /// Neither a WKT nor GeoKeys is known.
    pub fn is_unknown(&self) -> bool {
        self.wkt.is_none() && self.geokeys.is_none()
    }
}

/// Raw GeoTIFF GeoKey tags (34735 directory, 34736 doubles, 34737 ascii),
/// copied through to GeoTIFF outputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GeoKeys {
    /// GeoKeyDirectoryTag (34735)
    pub directory: Vec<u16>,
    /// GeoDoubleParamsTag (34736)
    pub doubles: Vec<f64>,
    /// GeoAsciiParamsTag (34737)
    pub ascii: String,
}

/// A raster of values on a [`GridGeom`]. Missing values are `NaN` for floats.
#[derive(Clone, Debug, PartialEq)]
pub struct Raster<T> {
    /// the grid the values lie on
    pub geom: GridGeom,
    /// one value per cell, row-major, row 0 south
    pub data: Vec<T>,
}

impl<T: Copy> Raster<T> {
    /// A raster on `geom` with every cell `v`.
    pub fn filled(geom: GridGeom, v: T) -> Self {
        let n = geom.len();
        Self { geom, data: vec![v; n] }
    }
    /// Value of cell (column `i`, row `j`).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> T {
        self.data[self.geom.idx(i, j)]
    }
    /// Set cell (column `i`, row `j`) to `v`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: T) {
        let k = self.geom.idx(i, j);
        self.data[k] = v;
    }
    /// A raster on the same grid with `f` applied to every value.
    pub fn map<U: Copy>(&self, f: impl Fn(T) -> U) -> Raster<U> {
        Raster {
            geom: self.geom.clone(),
            data: self.data.iter().map(|&v| f(v)).collect(),
        }
    }
}

impl Raster<f64> {
    /// Largest finite value (`-inf` if none).
    pub fn max(&self) -> f64 {
        self.data
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max)
    }
    /// Count of cells with a value > `thr`.
    pub fn count_above(&self, thr: f64) -> usize {
        self.data.iter().filter(|v| **v > thr).count()
    }
    /// Whether some cell is nodata (not finite).
    pub fn has_nodata(&self) -> bool {
        self.data.iter().any(|v| !v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn remesh_matches_com1dfa_rule() {
        // avaKot: 439 x 517 cells of 4.997688906601 m -> 438 x 516 of 5 m
        let g = GridGeom::new(439, 517, 0.0, 0.0, 4.997688906601);
        let r = g.remeshed(5.0);
        assert_eq!((r.ncols, r.nrows), (438, 516));
        let g = GridGeom::new(101, 51, 0.0, 0.0, 5.0);
        assert_eq!(g.remeshed(5.0), g);
    }
    #[test]
    fn cell_of_rounds_to_nearest_centre() {
        let g = GridGeom::new(10, 5, 100.0, 200.0, 5.0);
        assert_eq!(g.cell_of(100.0, 200.0), Some((0, 0)));
        assert_eq!(g.cell_of(102.4, 202.6), Some((0, 1)));
        assert_eq!(g.cell_of(97.4, 200.0), None);
        assert_eq!(g.cell_of(147.4, 222.4), Some((9, 4)));
        assert_eq!(g.cell_of(147.6, 200.0), None);
    }
}
