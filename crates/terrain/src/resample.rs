//! Bilinear resampling onto a new grid (model.md §1).

use crate::raster::{GridGeom, Raster};
use rayon::prelude::*;

/// Bilinear resampling of `src` at the cell centres of `dst`. A target cell
/// whose four source neighbours include nodata gets NaN; target centres
/// outside the source centres' extent are clamped onto its edge (the remeshed
/// grid never extends more than a fraction of a cell beyond).
pub fn bilinear(src: &Raster<f64>, dst: &GridGeom) -> Raster<f64> {
    let g = &src.geom;
    let mut out = Raster::filled(dst.clone(), f64::NAN);
    // row by row in parallel (every cell on its own)
    out.data.par_chunks_mut(dst.ncols.max(1)).enumerate().for_each(|(j, row)| {
        for (i, o) in row.iter_mut().enumerate() {
            let (x, y) = dst.centre(i, j);
            let lx = ((x - g.xll) / g.csz).clamp(0.0, (g.ncols - 1) as f64);
            let ly = ((y - g.yll) / g.csz).clamp(0.0, (g.nrows - 1) as f64);
            let i0 = (lx.floor() as usize).min(g.ncols.saturating_sub(2));
            let j0 = (ly.floor() as usize).min(g.nrows.saturating_sub(2));
            let (dx, dy) = (lx - i0 as f64, ly - j0 as f64);
            let i1 = (i0 + 1).min(g.ncols - 1);
            let j1 = (j0 + 1).min(g.nrows - 1);
            let v = src.get(i0, j0) * (1.0 - dx) * (1.0 - dy)
                + src.get(i1, j0) * dx * (1.0 - dy)
                + src.get(i0, j1) * (1.0 - dx) * dy
                + src.get(i1, j1) * dx * dy;
            *o = v;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn resampling_a_plane_is_exact() {
        let g = GridGeom::new(50, 40, 10.0, 20.0, 4.9977);
        let mut r = Raster::filled(g.clone(), 0.0);
        for j in 0..40 {
            for i in 0..50 {
                let (x, y) = g.centre(i, j);
                r.set(i, j, 3.0 * x - 2.0 * y);
            }
        }
        let d = g.remeshed(5.0);
        assert_eq!(d.ncols, 49);
        let o = bilinear(&r, &d);
        for j in 0..d.nrows {
            for i in 0..d.ncols {
                let (x, y) = d.centre(i, j);
                assert!((o.get(i, j) - (3.0 * x - 2.0 * y)).abs() < 1e-8);
            }
        }
    }
}
