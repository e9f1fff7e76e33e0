//! The cloud's grid (docs/model.md §7.1): a regular grid over the DEM with its own cell size,
//! the DEM resampled to it bilinearly with com1DFA's remeshing rule (the same lower-left cell
//! centre as the dense-flow mesh), the slope `∇b` by central differences and the effective
//! gravity `g_e = g cos²θ = g / (1 + |∇b|²)` per cell.

use lawine_terrain::{resample, GridGeom, Raster};

/// The cloud grid: geometry and terrain per cell.
#[derive(Clone, Debug)]
pub struct CloudGrid {
    /// world geometry (centre of the lower-left cell, cell size)
    pub geom: GridGeom,
    /// columns
    pub nx: usize,
    /// rows (row 0 at the south)
    pub ny: usize,
    /// cell size [m]
    pub dx: f64,
    /// terrain elevation relative to [`CloudGrid::b_ref`] [m] (filled over nodata)
    pub b: Vec<f64>,
    /// the elevation subtracted from `b` (the lowest valid one) [m]: keeps `h + b` exact to a
    /// smaller ulp
    pub b_ref: f64,
    /// ∂b/∂x, ∂b/∂y [-]
    pub grad: Vec<[f64; 2]>,
    /// effective gravity g cos²θ [m/s²]
    pub ge: Vec<f64>,
    /// cos θ of the terrain [-]
    pub cos_t: Vec<f64>,
    /// cells over nodata (or outside the DEM): whatever flows in leaves the grid
    pub absorbing: Vec<bool>,
    /// gravity g [m/s²]
    pub g: f64,
}

impl CloudGrid {
    /// A grid from elevations at its cell centres (NaN = nodata).
    pub fn new(geom: GridGeom, z: &[f64], g: f64) -> Self {
        let (nx, ny, dx) = (geom.ncols, geom.nrows, geom.csz);
        assert_eq!(z.len(), nx * ny, "elevation raster shape");
        let absorbing: Vec<bool> = z.iter().map(|v| !v.is_finite()).collect();
        let b_ref = z.iter().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
        let b_ref = if b_ref.is_finite() { b_ref } else { 0.0 };
        let mut b: Vec<f64> = z.iter().map(|v| if v.is_finite() { v - b_ref } else { f64::NAN }).collect();
        fill_nodata(&mut b, nx, ny);
        let mut grad = vec![[0.0; 2]; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let k = j * nx + i;
                let d = |a: Option<usize>, c: Option<usize>, k: usize| -> f64 {
                    let ok = |q: &Option<usize>| q.map(|q| !absorbing[q]).unwrap_or(false);
                    match (ok(&a).then(|| a.unwrap()), ok(&c).then(|| c.unwrap())) {
                        (Some(a), Some(c)) => (b[c] - b[a]) / (2.0 * dx),
                        (Some(a), None) => (b[k] - b[a]) / dx,
                        (None, Some(c)) => (b[c] - b[k]) / dx,
                        (None, None) => 0.0,
                    }
                };
                let gx = d((i > 0).then(|| k - 1), (i + 1 < nx).then(|| k + 1), k);
                let gy = d((j > 0).then(|| k - nx), (j + 1 < ny).then(|| k + nx), k);
                grad[k] = [gx, gy];
            }
        }
        let ge = grad.iter().map(|g2| g / (1.0 + g2[0] * g2[0] + g2[1] * g2[1])).collect();
        let cos_t = grad.iter().map(|g2| 1.0 / (1.0 + g2[0] * g2[0] + g2[1] * g2[1]).sqrt()).collect();
        CloudGrid {
            geom,
            nx,
            ny,
            dx,
            b,
            b_ref,
            grad,
            ge,
            cos_t,
            absorbing,
            g,
        }
    }

    /// The grid of cell size `cell_size` over a DEM (or the dense mesh's elevation raster):
    /// com1DFA's remeshing rule (same lower-left cell centre) and bilinear resampling.
    pub fn over_dem(dem: &Raster<f64>, cell_size: f64, g: f64) -> Self {
        let geom = dem.geom.remeshed(cell_size);
        let z = if geom.same_as(&dem.geom) {
            dem.clone()
        } else {
            resample::bilinear(dem, &geom)
        };
        Self::new(geom, &z.data, g)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True for a grid without cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Cell area (horizontal) [m²].
    pub fn area(&self) -> f64 {
        self.dx * self.dx
    }

    /// The cell holding the point at local coordinates (x, y) [m] from the lower-left cell centre.
    #[inline]
    pub fn cell_at_local(&self, x: f64, y: f64) -> Option<usize> {
        let fi = (x / self.dx + 0.5).floor();
        let fj = (y / self.dx + 0.5).floor();
        if fi < 0.0 || fj < 0.0 || fi >= self.nx as f64 || fj >= self.ny as f64 {
            None
        } else {
            Some(fj as usize * self.nx + fi as usize)
        }
    }

    /// True speed along the terrain squared for the horizontal velocity (u, v) in cell `k`:
    /// `|u|_t² = u² + v² + (u ∂b/∂x + v ∂b/∂y)²` [m²/s²].
    #[inline]
    pub fn speed_t2(&self, k: usize, u: f64, v: f64) -> f64 {
        let [gx, gy] = self.grad[k];
        let w = u * gx + v * gy;
        u * u + v * v + w * w
    }
}

/// Nodata elevations take the mean of their valid neighbours, repeated until none is left
/// (only so that fluxes next to them see finite numbers: those cells absorb what enters).
fn fill_nodata(b: &mut [f64], nx: usize, ny: usize) {
    if b.iter().all(|v| v.is_finite()) {
        return;
    }
    if b.iter().all(|v| !v.is_finite()) {
        b.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    loop {
        let prev = b.to_vec();
        let mut left = 0;
        for j in 0..ny {
            for i in 0..nx {
                let k = j * nx + i;
                if prev[k].is_finite() {
                    continue;
                }
                let mut s = 0.0;
                let mut n = 0;
                for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (a, c) = (i as i64 + di, j as i64 + dj);
                    if a >= 0 && c >= 0 && (a as usize) < nx && (c as usize) < ny {
                        let v = prev[c as usize * nx + a as usize];
                        if v.is_finite() {
                            s += v;
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    b[k] = s / n as f64;
                } else {
                    left += 1;
                }
            }
        }
        if left == 0 {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_and_effective_gravity_of_a_plane() {
        let geom = GridGeom::new(20, 10, 0.0, 0.0, 10.0);
        let t = 30f64.to_radians().tan();
        let z: Vec<f64> = (0..200).map(|k| 1000.0 - t * (k % 20) as f64 * 10.0).collect();
        let g = CloudGrid::new(geom, &z, 9.81);
        for k in 0..200 {
            assert!((g.grad[k][0] + t).abs() < 1e-12);
            assert!(g.grad[k][1].abs() < 1e-12);
            let c2 = 30f64.to_radians().cos().powi(2);
            assert!((g.ge[k] - 9.81 * c2).abs() < 1e-12);
        }
        // true speed along the slope: u / cos θ
        let v = g.speed_t2(5, 3.0, 0.0).sqrt();
        assert!((v - 3.0 / 30f64.to_radians().cos()).abs() < 1e-12);
    }

    #[test]
    fn nodata_cells_absorb_and_get_finite_elevations() {
        let geom = GridGeom::new(4, 3, 0.0, 0.0, 10.0);
        let mut z = vec![5.0; 12];
        z[5] = f64::NAN;
        z[6] = f64::NAN;
        let g = CloudGrid::new(geom, &z, 9.81);
        assert!(g.absorbing[5] && g.absorbing[6] && !g.absorbing[0]);
        assert!(g.b.iter().all(|v| v.is_finite() && v.abs() < 1e-12));
        assert_eq!(g.cell_at_local(10.0, 10.0), Some(5));
        assert_eq!(g.cell_at_local(-6.0, 0.0), None);
    }
}
