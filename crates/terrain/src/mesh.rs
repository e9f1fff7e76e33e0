//! The computational mesh (model.md §1): elevations on cell centres, cell
//! normals, true cell areas, bilinear interpolation and the nodata mask.
//!
//! Coordinates are *local*: the centre of the lower-left cell is (0, 0), as
//! in com1DFA. `x_world = x + geom.xll`.

use crate::raster::{GridGeom, Raster};
use rayon::prelude::*;

/// Bilinear stencil of a point: lower-left corner cell (`i0`, `j0`) of the
/// square of four cell centres that contains the point, and the weights
/// `w = [w00, w10, w01, w11]` (x index first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stencil {
    /// column of the lower-left cell of the square
    pub i0: usize,
    /// row of the lower-left cell of the square
    pub j0: usize,
    /// bilinear weights `[w00, w10, w01, w11]` (sum 1)
    pub w: [f64; 4],
}

impl Stencil {
    /// The stencil's two cells of each row of the per-cell array `v`
    /// (one bounds check for the four).
    #[inline]
    pub fn rows<'a, T>(&self, ncols: usize, v: &'a [T]) -> (&'a [T], &'a [T]) {
        let k = self.j0 * ncols + self.i0;
        // one bounds check for both rows: the span from the first cell to the last
        let s = &v[k..k + ncols + 2];
        let (lo, hi) = s.split_at(ncols);
        (&lo[..2], &hi[..2])
    }
    /// The bilinear interpolation of the per-cell field `v` (`ncols` columns) at the point.
    #[inline]
    pub fn scalar(&self, ncols: usize, v: &[f64]) -> f64 {
        let (lo, hi) = self.rows(ncols, v);
        lo[0] * self.w[0] + lo[1] * self.w[1] + hi[0] * self.w[2] + hi[1] * self.w[3]
    }
    /// [`Stencil::scalar`] of four interleaved fields at once (one record of
    /// four per cell: four vector loads instead of sixteen scalar ones; each
    /// component is the same expression as `scalar`, so the same bits).
    /// With AVX one product and sum per record in vectors of four, also where a caller reads
    /// only some components (LLVM computed two of them from eight scalar products).
    #[inline(always)]
    pub fn interp4(&self, ncols: usize, v: &[[f64; 4]]) -> [f64; 4] {
        let (lo, hi) = self.rows(ncols, v);
        #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
        {
            use std::arch::x86_64::*;
            // SAFETY: the build has AVX (cfg above); each pointer is a whole `[f64; 4]`
            unsafe {
                let t = |r: &[f64; 4], w: f64| _mm256_mul_pd(_mm256_loadu_pd(r.as_ptr()), _mm256_set1_pd(w));
                let s = _mm256_add_pd(
                    _mm256_add_pd(_mm256_add_pd(t(&lo[0], self.w[0]), t(&lo[1], self.w[1])), t(&hi[0], self.w[2])),
                    t(&hi[1], self.w[3]),
                );
                let mut r = [0.0; 4];
                _mm256_storeu_pd(r.as_mut_ptr(), s);
                r
            }
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
        {
            let mut r = [0.0; 4];
            for c in 0..4 {
                r[c] = lo[0][c] * self.w[0] + lo[1][c] * self.w[1] + hi[0][c] * self.w[2] + hi[1][c] * self.w[3];
            }
            r
        }
    }
    /// `scalar` of a field that is 1 everywhere: `1 * w` is `w` exactly, so this
    /// is bit-identical to interpolating the ones.
    #[inline]
    pub fn weight_sum(&self) -> f64 {
        self.w[0] + self.w[1] + self.w[2] + self.w[3]
    }
    /// The four cell indices in weight order.
    #[inline]
    pub fn cells(&self, ncols: usize) -> [usize; 4] {
        let k = self.j0 * ncols + self.i0;
        [k, k + 1, k + ncols, k + ncols + 1]
    }
}

/// Terrain prepared for the solver.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// number of columns (x)
    pub ncols: usize,
    /// number of rows (y)
    pub nrows: usize,
    /// cell size \[m\]
    pub csz: f64,
    /// `1 / csz`: positions are turned into cell units by a multiplication
    /// (a division is 3-4 times the latency, on the critical path of every stencil).
    pub inv_csz: f64,
    /// World coordinates of the lower-left cell centre.
    pub xll: f64,
    /// y of the lower-left cell centre \[m\], world coordinates
    pub yll: f64,
    /// Elevation per cell (NaN = nodata), row 0 south.
    pub z: Vec<f64>,
    /// Non-normalised cell normals `(-dz/dx, -dz/dy, 1)`; interpolate, then
    /// normalise (the interpolated vector is the one com1DFA normalises).
    /// `nz` is 1 everywhere (`normal` relies on it).
    pub nx: Vec<f64>,
    /// y component of the non-normalised cell normals (see `nx`)
    pub ny: Vec<f64>,
    /// z component of the non-normalised cell normals: 1
    pub nz: Vec<f64>,
    /// `(z, nx, ny, out)` per cell, interleaved (a copy of `z`, `nx`, `ny` and
    /// of `out` as 1 / 0): the normal of a stencil in one interpolation
    /// ([`Mesh::normal_raw`]); the elevation and the nodata check of a stencil
    /// read the same two cache lines ([`Mesh::elevation`], [`Mesh::valid_stencil_at`]).
    pub zn: Vec<[f64; 4]>,
    /// True surface area of each cell `csz^2 / n_z` \[m2\].
    pub area: Vec<f64>,
    /// Cell is nodata ("out of DEM").
    pub out: Vec<bool>,
    /// Unit normal of each square of four cell centres (mean of its corner
    /// normals), indexed by its lower-left cell; used by the reprojection.
    pub sq_n: Vec<[f64; 3]>,
}

impl Mesh {
    /// Build from a DEM that is already on the computational grid.
    ///
    /// Normals: for every square of four neighbouring cell centres the normal
    /// of the two diagonals' cross product (com1DFA `methodMeshNormal = 1`);
    /// a cell's normal is the mean of the (up to four) valid squares that
    /// touch its centre, so edge rows/columns use one-sided differences.
    pub fn new(dem: &Raster<f64>) -> Self {
        let g = &dem.geom;
        let (nc, nr, csz) = (g.ncols, g.nrows, g.csz);
        let z = dem.data.clone();
        // square normals, (nc-1) x (nr-1)
        let sq = |i: usize, j: usize| -> Option<(f64, f64)> {
            let a = z[j * nc + i];
            let b = z[j * nc + i + 1];
            let c = z[(j + 1) * nc + i];
            let d = z[(j + 1) * nc + i + 1];
            if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
                return None;
            }
            // dz/dx and dz/dy of the square from its diagonals
            let dzdx = ((b - c) + (d - a)) / (2.0 * csz);
            let dzdy = ((d - a) - (b - c)) / (2.0 * csz);
            Some((dzdx, dzdy))
        };
        let n = nc * nr;
        let mut nx = vec![0.0; n];
        let mut ny = vec![0.0; n];
        let nz = vec![1.0; n];
        let mut area = vec![csz * csz; n];
        let out: Vec<bool> = z.iter().map(|v| !v.is_finite()).collect();
        // row by row in parallel (every cell on its own: the same values on any thread count)
        type Row<'a> = (usize, ((&'a mut [f64], &'a mut [f64]), &'a mut [f64]));
        let row = |(j, ((nx, ny), area)): Row| {
            for i in 0..nc {
                let mut sx = 0.0;
                let mut sy = 0.0;
                let mut cnt = 0.0;
                for (di, dj) in [(0usize, 0usize), (1, 0), (0, 1), (1, 1)] {
                    // square with lower-left corner (i - di, j - dj)
                    if i < di || j < dj {
                        continue;
                    }
                    let (si, sj) = (i - di, j - dj);
                    if si + 1 >= nc || sj + 1 >= nr {
                        continue;
                    }
                    if let Some((gx, gy)) = sq(si, sj) {
                        sx += gx;
                        sy += gy;
                        cnt += 1.0;
                    }
                }
                if cnt > 0.0 {
                    nx[i] = -sx / cnt;
                    ny[i] = -sy / cnt;
                }
                let norm = (nx[i] * nx[i] + ny[i] * ny[i] + 1.0).sqrt();
                area[i] = csz * csz * norm;
            }
        };
        nx.par_chunks_mut(nc.max(1))
            .zip(ny.par_chunks_mut(nc.max(1)))
            .zip(area.par_chunks_mut(nc.max(1)))
            .enumerate()
            .for_each(row);
        let zn = (0..n)
            .into_par_iter()
            .map(|c| [z[c], nx[c], ny[c], if out[c] { 1.0 } else { 0.0 }])
            .collect();
        let mut m = Mesh {
            ncols: nc,
            nrows: nr,
            csz,
            inv_csz: 1.0 / csz,
            xll: g.xll,
            yll: g.yll,
            z,
            nx,
            ny,
            zn,
            nz,
            area,
            out,
            sq_n: vec![],
        };
        let mut sq_n = vec![[0.0, 0.0, 1.0]; n];
        sq_n.par_chunks_mut(nc.max(1))
            .enumerate()
            .take(nr.saturating_sub(1))
            .for_each(|(j, r)| {
                for (i, v) in r.iter_mut().enumerate().take(nc.saturating_sub(1)) {
                    let q = Stencil {
                        i0: i,
                        j0: j,
                        w: [0.25; 4],
                    };
                    *v = m.normal(&q);
                }
            });
        m.sq_n = sq_n;
        m
    }

    /// Heap bytes held by the mesh's per-cell arrays.
    pub fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        (self.z.capacity() + self.nx.capacity() + self.ny.capacity() + self.nz.capacity() + self.area.capacity() + 4 * self.zn.capacity())
            * f
            + self.out.capacity()
            + self.sq_n.capacity() * 3 * f
    }

    /// The grid geometry of the mesh (world coordinates of the lower-left cell centre).
    pub fn geom(&self) -> GridGeom {
        GridGeom::new(self.ncols, self.nrows, self.xll, self.yll, self.csz)
    }

    /// Bilinear stencil at local (x, y); `None` outside `[0, (n-1) csz)`
    /// (the square must lie inside the grid).
    #[inline]
    pub fn stencil(&self, x: f64, y: f64) -> Option<Stencil> {
        let lx = x * self.inv_csz;
        let ly = y * self.inv_csz;
        // floor(l) + 1 < n  <=>  l < n - 1 for l >= 0 (n - 1 is an integer); NaN is rejected
        // (usize -> i64 -> f64 is one conversion instruction; usize -> f64 is several)
        let (lxm, lym) = ((self.ncols as i64 as f64) - 1.0, (self.nrows as i64 as f64) - 1.0);
        if !(lx >= 0.0 && ly >= 0.0 && lx < lxm && ly < lym) {
            return None;
        }
        // SAFETY: 0 <= lx, ly < n - 1 < 2^53, so the truncation is exact and in range;
        // for l >= 0 it is floor (the same values as the saturating `as` casts)
        let (ti, tj): (i64, i64) = unsafe { (lx.to_int_unchecked(), ly.to_int_unchecked()) };
        let (i0, j0) = (ti as usize, tj as usize);
        let dx = lx - ti as f64;
        let dy = ly - tj as f64;
        Some(Stencil {
            i0,
            j0,
            w: [(1.0 - dx) * (1.0 - dy), dx * (1.0 - dy), (1.0 - dx) * dy, dx * dy],
        })
    }

    /// Stencil if the point is inside the grid and none of the four corner
    /// cells is nodata.
    #[inline]
    pub fn valid_stencil(&self, x: f64, y: f64) -> Option<Stencil> {
        let s = self.stencil(x, y)?;
        self.valid_stencil_at(&s).then_some(s)
    }

    /// None of the stencil's four cells is nodata (`out`, read from `zn`).
    #[inline]
    pub fn valid_stencil_at(&self, s: &Stencil) -> bool {
        let (lo, hi) = s.rows(self.ncols, &self.zn);
        lo[0][3] + lo[1][3] + hi[0][3] + hi[1][3] == 0.0
    }

    /// Elevation at a stencil: `Stencil::scalar` of `z` (the same expression,
    /// the same bits), read from `zn`.
    #[inline]
    pub fn elevation(&self, s: &Stencil) -> f64 {
        let (lo, hi) = s.rows(self.ncols, &self.zn);
        lo[0][0] * s.w[0] + lo[1][0] * s.w[1] + hi[0][0] * s.w[2] + hi[1][0] * s.w[3]
    }

    /// Unit normal interpolated at a stencil.
    #[inline]
    pub fn normal(&self, s: &Stencil) -> [f64; 3] {
        normalize(self.normal_raw(s))
    }

    /// The interpolated normal before normalisation (`normal` is
    /// `normalize(normal_raw)`): lets a caller normalise many at once.
    /// One interpolation of the interleaved `zn`.
    #[inline]
    pub fn normal_raw(&self, s: &Stencil) -> [f64; 3] {
        let [_, nx, ny, _] = s.interp4(self.ncols, &self.zn);
        [nx, ny, s.weight_sum()]
    }

    /// [`Mesh::elevation`] and [`Mesh::normal_raw`] at a stencil from one interpolation of
    /// the interleaved `zn` (its first component is `elevation`'s expression: the same bits).
    #[inline]
    pub fn elevation_normal_raw(&self, s: &Stencil) -> (f64, [f64; 3]) {
        let [z, nx, ny, _] = s.interp4(self.ncols, &self.zn);
        (z, [nx, ny, s.weight_sum()])
    }

    /// Unit normal of the square (mean of its four corner normals).
    #[inline]
    pub fn square_normal(&self, s: &Stencil) -> [f64; 3] {
        self.sq_n[s.j0 * self.ncols + s.i0]
    }

    /// Local coordinates of a world point.
    #[inline]
    pub fn to_local(&self, xw: f64, yw: f64) -> (f64, f64) {
        (xw - self.xll, yw - self.yll)
    }
}

/// Euclidean length of `v`.
#[inline]
pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// `v / |v|`, or the zero vector for `v = 0`.
#[inline]
pub fn normalize(v: [f64; 3]) -> [f64; 3] {
    let n = norm(v);
    if n > 0.0 {
        // one division (the three products are independent of each other)
        let r = 1.0 / n;
        [v[0] * r, v[1] * r, v[2] * r]
    } else {
        [0.0, 0.0, 0.0]
    }
}

/// Dot product `a . b`.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a x b`.
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(nc: usize, nr: usize, csz: f64, sx: f64, sy: f64) -> Raster<f64> {
        let g = GridGeom::new(nc, nr, 1000.0, 2000.0, csz);
        let mut r = Raster::filled(g, 0.0);
        for j in 0..nr {
            for i in 0..nc {
                r.set(i, j, 100.0 + sx * i as f64 * csz + sy * j as f64 * csz);
            }
        }
        r
    }

    #[test]
    fn plane_normals_and_area_are_exact_everywhere() {
        let m = Mesh::new(&plane(7, 5, 5.0, -0.5, 0.25));
        let exp = normalize([0.5, -0.25, 1.0]);
        for j in 0..5 {
            for i in 0..7 {
                let k = j * 7 + i;
                let n = normalize([m.nx[k], m.ny[k], m.nz[k]]);
                for c in 0..3 {
                    assert!((n[c] - exp[c]).abs() < 1e-12, "cell {i},{j}");
                }
                assert!((m.area[k] - 25.0 / exp[2]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn bilinear_reproduces_plane_and_rejects_outside() {
        let m = Mesh::new(&plane(7, 5, 5.0, -0.5, 0.25));
        let s = m.stencil(12.3, 7.7).unwrap();
        assert_eq!((s.i0, s.j0), (2, 1));
        assert!((s.w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((m.elevation(&s) - (100.0 - 0.5 * 12.3 + 0.25 * 7.7)).abs() < 1e-9);
        assert!(m.stencil(-0.01, 1.0).is_none());
        assert!(m.stencil(30.0, 1.0).is_none()); // (ncols-1)*csz = 30 is outside
        assert!(m.stencil(29.99, 19.99).is_some());
    }

    /// The elevation and the nodata check read from `zn` agree with `z` and `out`
    /// (bit for bit) at every stencil of a DEM with a nodata hole.
    #[test]
    fn elevation_and_nodata_from_the_interleaved_record_match_z_and_out() {
        let mut dem = plane(9, 8, 5.0, -0.5, 0.25);
        for (k, v) in dem.data.iter_mut().enumerate() {
            *v += (k as f64 * 0.37).sin();
        }
        dem.data[3 * 9 + 4] = f64::NAN;
        let m = Mesh::new(&dem);
        let mut invalid = 0;
        for q in 0..400 {
            let (x, y) = ((q % 20) as f64 * 1.99, (q / 20) as f64 * 1.74);
            let Some(s) = m.stencil(x, y) else { continue };
            let c = s.cells(m.ncols);
            let valid = !(m.out[c[0]] || m.out[c[1]] || m.out[c[2]] || m.out[c[3]]);
            assert_eq!(m.valid_stencil_at(&s), valid, "at ({x}, {y})");
            assert_eq!(m.valid_stencil(x, y).is_some(), valid);
            invalid += usize::from(!valid);
            if valid {
                assert_eq!(m.elevation(&s).to_bits(), s.scalar(m.ncols, &m.z).to_bits());
            }
        }
        assert!(invalid > 0, "the hole is seen");
    }

    #[test]
    fn interleaved_interpolation_is_the_scalar_one_component_by_component() {
        // records of four unrelated fields (magnitudes far apart, signs mixed), a NaN in one
        let mut dem = plane(9, 8, 5.0, -0.5, 0.25);
        for (k, v) in dem.data.iter_mut().enumerate() {
            *v += (k as f64 * 0.37).sin();
        }
        let m = Mesh::new(&dem);
        let n = m.ncols * m.nrows;
        let comp = |c: usize| -> Vec<f64> {
            (0..n)
                .map(|k| match c {
                    0 => 1e3 * (k as f64 * 0.11).cos(),
                    1 => -1e-4 * k as f64,
                    2 => (k as f64 * 0.7).sin() * 3.0,
                    _ if k == 20 => f64::NAN,
                    _ => 1e8 + k as f64 * 0.5,
                })
                .collect()
        };
        let f: Vec<Vec<f64>> = (0..4).map(comp).collect();
        let rec: Vec<[f64; 4]> = (0..n).map(|k| [f[0][k], f[1][k], f[2][k], f[3][k]]).collect();
        let mut seen = 0;
        for q in 0..400 {
            let (x, y) = ((q % 20) as f64 * 1.99 + 0.013, (q / 20) as f64 * 1.74 + 0.007);
            let Some(s) = m.stencil(x, y) else { continue };
            let r = s.interp4(m.ncols, &rec);
            for c in 0..4 {
                assert_eq!(r[c].to_bits(), s.scalar(m.ncols, &f[c]).to_bits(), "component {c} at ({x}, {y})");
            }
            // the normal's two components from the mesh's own records, as `normal_raw` reads them
            let [_, nx, ny, _] = s.interp4(m.ncols, &m.zn);
            assert_eq!(
                [nx.to_bits(), ny.to_bits()],
                [s.scalar(m.ncols, &m.nx).to_bits(), s.scalar(m.ncols, &m.ny).to_bits()]
            );
            seen += 1;
        }
        assert!(seen > 100);
    }

    #[test]
    fn samos_projection_lands_on_plane() {
        let m = Mesh::new(&plane(20, 20, 5.0, -0.6, 0.0));
        let (x, y, _s) = m.project_samos(40.0, 40.0, 100.0 - 0.6 * 40.0 + 3.0, 5).unwrap();
        // one step along the unit normal by the vertical misfit times n_z
        let n = normalize([0.6, 0.0, 1.0]);
        assert!((x - (40.0 - 3.0 * n[2] * n[0])).abs() < 1e-9, "x = {x}");
        assert!((y - 40.0).abs() < 1e-12);
    }
}
