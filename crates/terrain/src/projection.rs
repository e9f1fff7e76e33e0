//! The projection of points onto the terrain surface, SamosAT style (com1DFA
//! `reprojMethod = 2`, model.md §4.2 and §4.8): one point at a time
//! ([`Mesh::project_samos`]) and a block of points at once
//! ([`Mesh::project_samos_block`], into a [`ProjectedBlock`]), whose first iteration runs
//! four points per AVX2 vector where the build has AVX2 (the same operations lane by lane,
//! so the same bits as the portable path and as the point-by-point projection).

use crate::mesh::{Mesh, Stencil};
use crate::stencil_block::StencilBlock;

/// Points of a block projected onto the surface ([`Mesh::project_samos_block`]), lane by
/// lane (structure of arrays, so that the vector path stores whole vectors): lane `l` is
/// the projected `(x[l], y[l])` and its stencil `s.get(l)`, `None` where the point left the
/// grid ([`ProjectedBlock::get`]); and, where the vector path found them with the projection
/// (`known[l]`), the surface there ([`ProjectedBlock::surface`]).
#[derive(Clone, Debug)]
pub struct ProjectedBlock<const B: usize> {
    /// projected x \[m\], local
    pub x: [f64; B],
    /// projected y \[m\], local
    pub y: [f64; B],
    /// the stencils of the projected points
    pub s: StencilBlock<B>,
    /// `zs` and `nraw` hold lane `l`'s surface, on a stencil whose four cells hold data (else
    /// they are undefined)
    known: [bool; B],
    /// elevation at the projected point (`Mesh::elevation`)
    zs: [f64; B],
    /// the normal there before normalisation (`Mesh::normal_raw`), per component
    nraw: [[f64; B]; 3],
}

impl<const B: usize> Default for ProjectedBlock<B> {
    fn default() -> Self {
        ProjectedBlock {
            x: [0.0; B],
            y: [0.0; B],
            s: StencilBlock::default(),
            known: [false; B],
            zs: [0.0; B],
            nraw: [[0.0; B]; 3],
        }
    }
}

impl<const B: usize> ProjectedBlock<B> {
    /// The stencil of lane `l`, `None` where the point left the grid.
    #[inline(always)]
    pub fn stencil(&self, l: usize) -> Option<Stencil> {
        self.s.get(l)
    }

    /// Lane `l` as [`Mesh::project_samos`] returns it.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Option<(f64, f64, Stencil)> {
        self.stencil(l).map(|s| (self.x[l], self.y[l], s))
    }

    /// The surface at lane `l`'s projected point: its elevation and normal before
    /// normalisation (`Mesh::elevation_normal_raw`), `None` where the point left the grid or
    /// one of its stencil's cells holds no data (`Mesh::valid_stencil_at`). Kept from the
    /// projection where its vector path found them (the same expressions: the same bits),
    /// else read from `mesh` (the mesh that projected the block).
    #[inline(always)]
    pub fn surface(&self, mesh: &Mesh, l: usize) -> Option<(f64, [f64; 3])> {
        if !self.known[l] {
            return self.surface_from(mesh, l);
        }
        let kept = (self.zs[l], [self.nraw[0][l], self.nraw[1][l], self.nraw[2][l]]);
        let bits = |(z, n): (f64, [f64; 3])| (z.to_bits(), n.map(f64::to_bits));
        debug_assert!(self.surface_from(mesh, l).map(bits) == Some(bits(kept)));
        Some(kept)
    }

    /// [`ProjectedBlock::surface`] read from the mesh at lane `l`'s stencil.
    #[inline(always)]
    fn surface_from(&self, mesh: &Mesh, l: usize) -> Option<(f64, [f64; 3])> {
        self.stencil(l)
            .filter(|s| mesh.valid_stencil_at(s))
            .map(|s| mesh.elevation_normal_raw(&s))
    }

    /// Lane `l` from a [`Mesh::project_samos`] result (the caller checked that the
    /// mesh's indices fit in `u32`).
    #[inline(always)]
    fn set(&mut self, l: usize, p: Option<(f64, f64, Stencil)>) {
        if let Some((x, y, _)) = p {
            self.x[l] = x;
            self.y[l] = y;
        }
        self.s.set(l, p.map(|p| p.2));
        self.known[l] = false;
    }
}

impl Mesh {
    /// Project a 3-D point onto the surface, SamosAT style (com1DFA
    /// `reprojMethod = 2`): move along the normal of the square by the
    /// elevation misfit, at most `iterations` times, stopping as soon as the
    /// point is back in the square it started in. Returns the new (x, y) and
    /// its stencil, or `None` if it left the grid.
    pub fn project_samos(&self, x: f64, y: f64, z: f64, iterations: usize) -> Option<(f64, f64, Stencil)> {
        let (mut xn, mut yn, mut zn) = (x, y, z);
        let mut s = self.stencil(xn, yn)?;
        let (i_start, j_start) = (s.i0, s.j0);
        for _ in 0..iterations {
            let zt = self.elevation(&s);
            let n = self.square_normal(&s);
            let d = (zt - zn) * n[2];
            xn += d * n[0];
            yn += d * n[1];
            zn += d * n[2];
            s = self.stencil(xn, yn)?;
            if s.i0 == i_start && s.j0 == j_start {
                break;
            }
        }
        Some((xn, yn, s))
    }

    /// The stencil of `stencil(x, y)` without a branch: `(inside, s)`, where `s` is that
    /// stencil when `inside` and the stencil of (0, 0) otherwise (the same arithmetic,
    /// so the same bits). Needs a grid of at least 2 x 2 cells.
    #[inline(always)]
    fn stencil_or_origin(&self, x: f64, y: f64) -> (bool, Stencil) {
        let lx = x * self.inv_csz;
        let ly = y * self.inv_csz;
        let (lxm, lym) = ((self.ncols as i64 as f64) - 1.0, (self.nrows as i64 as f64) - 1.0);
        // `&` not `&&`: no branch (NaN compares false)
        let inside = (lx >= 0.0) & (ly >= 0.0) & (lx < lxm) & (ly < lym);
        // (lx, ly) or (0, 0) by a bit mask (a `select` here compiles to a branch)
        let keep = (inside as u64).wrapping_neg();
        let (lx, ly) = (f64::from_bits(lx.to_bits() & keep), f64::from_bits(ly.to_bits() & keep));
        // SAFETY: 0 <= lx, ly < n - 1 < 2^53 (or 0), as in `stencil`
        let (ti, tj): (i64, i64) = unsafe { (lx.to_int_unchecked(), ly.to_int_unchecked()) };
        let dx = lx - ti as f64;
        let dy = ly - tj as f64;
        (
            inside,
            Stencil {
                i0: ti as usize,
                j0: tj as usize,
                w: [(1.0 - dx) * (1.0 - dy), dx * (1.0 - dy), (1.0 - dx) * dy, dx * dy],
            },
        )
    }

    /// [`Mesh::project_samos`] of the points `(x, y, z)[..n]` at once into `out` (lanes
    /// `..n`; the others are left undefined), the same results bit for bit: the first
    /// iteration of every point runs without a branch (four points per vector with AVX2, in
    /// three passes over the block, so that the dependent chains of consecutive points
    /// overlap); a point that does not end in its starting square (or leaves the grid) is
    /// redone by `project_samos` (a few percent of the points).
    pub fn project_samos_block<const B: usize>(
        &self,
        x: &[f64; B],
        y: &[f64; B],
        z: &[f64; B],
        n: usize,
        iterations: usize,
        out: &mut ProjectedBlock<B>,
    ) {
        let n = n.min(B);
        let nc = self.ncols;
        assert!(
            u32::try_from(nc).is_ok() && u32::try_from(self.nrows).is_ok(),
            "the grid's indices fit in u32"
        );
        if iterations == 0 || nc < 2 || self.nrows < 2 {
            for l in 0..n {
                out.set(l, self.project_samos(x[l], y[l], z[l], iterations));
            }
            return;
        }
        // the stencils below lie inside the grid: the loads need no bounds checks
        assert!(self.zn.len() == nc * self.nrows && self.sq_n.len() == nc * self.nrows);
        let mut ok = [false; B];
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        if B.is_multiple_of(avx2::LANES) && avx2::fits(self) {
            // SAFETY: AVX2 is enabled for this build; `B` is a multiple of four; the mesh's
            // arrays were checked above and by `fits`
            unsafe { avx2::first_iterations(self, [x, y, z], n, out, &mut ok) };
            self.redo(x, y, z, n, iterations, out, &ok);
            return;
        }
        for l in 0..n {
            let (in0, s) = self.stencil_or_origin(x[l], y[l]);
            let k = s.j0 * nc + s.i0;
            // SAFETY: i0 <= ncols - 2 and j0 <= nrows - 2 (`stencil_or_origin`), so
            // k + ncols + 1 < ncols * nrows, the length of both arrays (asserted above)
            let (zc, nv) = unsafe {
                let z = |q: usize| self.zn.get_unchecked(q)[0];
                ([z(k), z(k + 1), z(k + nc), z(k + nc + 1)], *self.sq_n.get_unchecked(k))
            };
            // `elevation` (the same expression)
            let zt = zc[0] * s.w[0] + zc[1] * s.w[1] + zc[2] * s.w[2] + zc[3] * s.w[3];
            debug_assert!(zt.to_bits() == self.elevation(&s).to_bits() && nv == self.square_normal(&s));
            let d = (zt - z[l]) * nv[2];
            let (xn, yn) = (x[l] + d * nv[0], y[l] + d * nv[1]);
            let (in1, t) = self.stencil_or_origin(xn, yn);
            ok[l] = in0 & in1 & (t.i0 == s.i0) & (t.j0 == s.j0);
            out.set(l, Some((xn, yn, t)));
        }
        self.redo(x, y, z, n, iterations, out, &ok);
    }

    /// The points `(x, y)[..n]` projected vertically onto the surface (com1DFA `reprojMethod =
    /// 0`): each keeps its x and y and gets the stencil there (`None` off the grid), into `out`
    /// (lanes `..n`), as [`Mesh::project_samos_block`] leaves its results.
    pub fn project_vertical_block<const B: usize>(&self, x: &[f64; B], y: &[f64; B], n: usize, out: &mut ProjectedBlock<B>) {
        for l in 0..n.min(B) {
            out.set(l, self.stencil(x[l], y[l]).map(|s| (x[l], y[l], s)));
        }
    }

    /// The points of the block not `ok` after the first iteration, by `project_samos`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn redo<const B: usize>(
        &self,
        x: &[f64; B],
        y: &[f64; B],
        z: &[f64; B],
        n: usize,
        iterations: usize,
        out: &mut ProjectedBlock<B>,
        ok: &[bool; B],
    ) {
        for l in 0..n {
            if !ok[l] {
                out.set(l, self.project_samos(x[l], y[l], z[l], iterations));
            }
        }
    }
}

/// The first iteration of [`Mesh::project_samos_block`], four points per vector: the same
/// operations as `stencil_or_origin`, the elevation and the move, lane by lane (products and
/// sums in the same order, no fused multiply-add; the cell indices by truncation to `i32`
/// and back, as the scalar path's `i64`), so the same bits.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{Mesh, ProjectedBlock};
    pub(super) use crate::stencil_block::avx2::{fits, LANES};
    use crate::stencil_block::avx2::{stencil4, store4, transpose4};
    use std::arch::x86_64::*;

    /// The first iteration of the points `..n` of the block (and of the lanes after them up
    /// to the next multiple of four, not used) into `out`, `ok` where the point stayed in its
    /// square on the grid. Three passes over the block's groups of four points: (1) the
    /// stencils, (2) the four cells' records, the elevation and the move, (3) the moved
    /// points' stencils and the surface there. A group's work is one chain of dependent
    /// loads and arithmetic (~100 cycles); done group after group, the waiting operations of
    /// about one group filled the processor's queues and the next group's chain started late
    /// (~1 instruction per cycle). Three shorter chains per group let the chains of several
    /// groups run at once (`cargo bench -p lawine-dfa --bench stages -- project_samos_block`:
    /// about -25 %; docs/performance.md round 30). Between the passes the values wait in `out`'s own
    /// arrays (the first stencils in `out.s`, overwritten by pass 3) and on the stack.
    ///
    /// # Safety
    /// AVX2 is enabled; `B` is a multiple of four; `m.zn` and `m.sq_n` hold `ncols * nrows`
    /// cells, `ncols, nrows >= 2` and [`fits`]`(m)`.
    #[inline(always)]
    pub(super) unsafe fn first_iterations<const B: usize>(
        m: &Mesh,
        [x, y, z]: [&[f64; B]; 3],
        n: usize,
        out: &mut ProjectedBlock<B>,
        ok: &mut [bool; B],
    ) {
        debug_assert!(B.is_multiple_of(LANES) && n <= B);
        // SAFETY: every load and store reads and writes lanes `l0..l0 + 4 <= B` (`l0 < n <=
        // B`, both multiples of four at `l0`); every cell read lies in the grid: the
        // stencil's cell is (0, 0) off the grid and has i0 <= ncols - 2, j0 <= nrows - 2 on
        // it, so `k + ncols + 1 < ncols * nrows` (the length of `zn` and `sq_n`), and `k`
        // fits in i32 ([`fits`]); pass 3 reads of `cells` only the lanes pass 2 wrote
        unsafe {
            let nc = m.ncols;
            let (zn, sq) = (m.zn.as_ptr(), m.sq_n.as_ptr());
            // the first stencils' cell indices and inside masks (bits per group, at its first lane)
            let (mut ks, mut in0) = ([0i32; B], [0i32; B]);
            // the four cells' (z, nx, ny) per lane, [cell][component][lane], from pass 2 to pass 3
            let mut cells = std::mem::MaybeUninit::<[[[f64; B]; 3]; 4]>::uninit();
            let cbase = cells.as_mut_ptr() as *mut f64;
            let cell_at = |cell: usize, comp: usize, l0: usize| cbase.add((cell * 3 + comp) * B + l0);
            // (1) the stencils of the points
            let mut l0 = 0;
            while l0 < n {
                let (xv, yv) = (_mm256_loadu_pd(x.as_ptr().add(l0)), _mm256_loadu_pd(y.as_ptr().add(l0)));
                let (inside, ti, tj, w) = stencil4(m, xv, yv);
                let k = _mm_add_epi32(_mm_mullo_epi32(tj, _mm_set1_epi32(nc as i32)), ti);
                _mm_storeu_si128(ks.as_mut_ptr().add(l0) as *mut __m128i, k);
                in0[l0] = _mm256_movemask_pd(inside);
                _mm_storeu_si128(out.s.i0.as_mut_ptr().add(l0) as *mut __m128i, ti);
                _mm_storeu_si128(out.s.j0.as_mut_ptr().add(l0) as *mut __m128i, tj);
                for c in 0..4 {
                    _mm256_storeu_pd(out.s.w[c].as_mut_ptr().add(l0), w[c]);
                }
                l0 += LANES;
            }
            // (2) `elevation`: z of the four cells (`zn[k][0]`), summed in order; and the
            // square's unit normal (`sq_n[k]`); the move along it. Scalar loads put together,
            // not gathers: gathers are slow on some CPUs (Zen 1-2; Intel with the gather data
            // sampling mitigation). The four cells' records `(z, nx, ny, out)` of the four
            // points are loaded whole and turned into one vector per component and cell (the
            // points in the lanes): the elevation here, and the surface at the projected point
            // in pass 3 (for the points that stay in their square, whose stencil reads the
            // same four cells)
            let mut l0 = 0;
            while l0 < n {
                let ku: [usize; LANES] = std::array::from_fn(|q| ks[l0 + q] as usize);
                let rec = |o: usize| transpose4(ku.map(|k| _mm256_loadu_pd((*zn.add(k + o)).as_ptr())));
                let recs = [rec(0), rec(1), rec(nc), rec(nc + 1)];
                let w: [__m256d; 4] = std::array::from_fn(|c| _mm256_loadu_pd(out.s.w[c].as_ptr().add(l0)));
                let zc = recs.map(|c| c[0]);
                let zt = weighted(zc, w);
                let n4 = |c: usize| _mm256_set_pd((*sq.add(ku[3]))[c], (*sq.add(ku[2]))[c], (*sq.add(ku[1]))[c], (*sq.add(ku[0]))[c]);
                let (n0, n1, n2) = (n4(0), n4(1), n4(2));
                let d = _mm256_mul_pd(_mm256_sub_pd(zt, _mm256_loadu_pd(z.as_ptr().add(l0))), n2);
                let xn = _mm256_add_pd(_mm256_loadu_pd(x.as_ptr().add(l0)), _mm256_mul_pd(d, n0));
                let yn = _mm256_add_pd(_mm256_loadu_pd(y.as_ptr().add(l0)), _mm256_mul_pd(d, n1));
                _mm256_storeu_pd(out.x.as_mut_ptr().add(l0), xn);
                _mm256_storeu_pd(out.y.as_mut_ptr().add(l0), yn);
                for (cell, r) in recs.iter().enumerate() {
                    for comp in 0..3 {
                        _mm256_storeu_pd(cell_at(cell, comp, l0), r[comp]);
                    }
                }
                l0 += LANES;
            }
            // (3) the moved points' stencils, whether they stayed in their square, and the
            // surface at the projected point, right where they did (the same cells):
            // `interp4`'s sum per component ([`weighted`]) and the weights' sum in the same
            // order (`weight_sum`). Those four cells hold data: a nodata
            // cell's elevation is not finite (`Mesh::new`), which makes `zt`, the move and the
            // point not finite, so that such a point is redone, never kept
            let mut l0 = 0;
            while l0 < n {
                let (xn, yn) = (_mm256_loadu_pd(out.x.as_ptr().add(l0)), _mm256_loadu_pd(out.y.as_ptr().add(l0)));
                let (in1, si, sj, sw) = stencil4(m, xn, yn);
                let ti = _mm_loadu_si128(out.s.i0.as_ptr().add(l0) as *const __m128i);
                let tj = _mm_loadu_si128(out.s.j0.as_ptr().add(l0) as *const __m128i);
                let same = _mm_and_si128(_mm_cmpeq_epi32(si, ti), _mm_cmpeq_epi32(sj, tj));
                let bits = in0[l0] & _mm256_movemask_pd(in1) & _mm_movemask_ps(_mm_castsi128_ps(same));
                store4(&mut out.s, l0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), si, sj, sw);
                let interp = |comp: usize| weighted(std::array::from_fn(|cell| _mm256_loadu_pd(cell_at(cell, comp, l0))), sw);
                _mm256_storeu_pd(out.zs.as_mut_ptr().add(l0), interp(0));
                _mm256_storeu_pd(out.nraw[0].as_mut_ptr().add(l0), interp(1));
                _mm256_storeu_pd(out.nraw[1].as_mut_ptr().add(l0), interp(2));
                let wsum = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(sw[0], sw[1]), sw[2]), sw[3]);
                _mm256_storeu_pd(out.nraw[2].as_mut_ptr().add(l0), wsum);
                for q in 0..LANES {
                    ok[l0 + q] = bits & (1 << q) != 0;
                    out.known[l0 + q] = ok[l0 + q];
                }
                l0 += LANES;
            }
        }
    }

    /// The four cells' values `c` weighted by the stencil's `w`, lane by lane, as `elevation`
    /// and `interp4` sum them: ((c0 w0 + c1 w1) + c2 w2) + c3 w3 (no fused multiply-add).
    #[inline(always)]
    fn weighted(c: [__m256d; 4], w: [__m256d; 4]) -> __m256d {
        // SAFETY: AVX2 is enabled for this build (the cfg of this module); register operations only
        unsafe {
            _mm256_add_pd(
                _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(c[0], w[0]), _mm256_mul_pd(c[1], w[1])),
                    _mm256_mul_pd(c[2], w[2]),
                ),
                _mm256_mul_pd(c[3], w[3]),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{GridGeom, Raster};

    /// A rough inclined surface (points leave their square and iterate).
    fn rough(nc: usize, nr: usize) -> Mesh {
        let g = GridGeom::new(nc, nr, 1000.0, 2000.0, 5.0);
        let mut dem = Raster::filled(g, 0.0);
        for j in 0..nr {
            for i in 0..nc {
                let k = j * nc + i;
                dem.set(i, j, 100.0 - 3.0 * i as f64 + 1.5 * j as f64 + 4.0 * (k as f64 * 0.61).sin());
            }
        }
        Mesh::new(&dem)
    }

    /// The block projection gives the bits of `project_samos` point by point: on a rough
    /// surface (points that leave their square and iterate), off the grid, at NaN and at
    /// -0, with 0, 1 and 5 iterations, and for partial blocks.
    #[test]
    fn block_projection_matches_the_scalar_one() {
        let m = rough(23, 17);
        let mut st = 11u64;
        let mut r = || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut moved, mut off) = (0, 0);
        for round in 0..200 {
            let (mut x, mut y, mut z) = ([0.0; 32], [0.0; 32], [0.0; 32]);
            for l in 0..32 {
                x[l] = -10.0 + 130.0 * r();
                y[l] = -10.0 + 100.0 * r();
                z[l] = 60.0 + 40.0 * r();
            }
            x[round % 32] = f64::NAN;
            (x[(round + 5) % 32], y[(round + 9) % 32]) = (-0.0, -0.0);
            // on the surface at y = -0: the move is -0 too (the normal leans to -y here),
            // so the projected y stays -0 (the weights' signed zeros are compared)
            let l = (round + 9) % 32;
            if let Some(s) = m.stencil(x[l], y[l]) {
                z[l] = m.elevation(&s);
            }
            z[(round + 3) % 32] = f64::NAN;
            let n = [32, 13, 1, 30][round % 4];
            for its in [0, 1, 5] {
                let mut out = ProjectedBlock::<32>::default();
                m.project_samos_block(&x, &y, &z, n, its, &mut out);
                for l in 0..n {
                    let want = m.project_samos(x[l], y[l], z[l], its);
                    let bits =
                        |o: Option<(f64, f64, Stencil)>| o.map(|(a, b, s)| (a.to_bits(), b.to_bits(), s.i0, s.j0, s.w.map(f64::to_bits)));
                    assert_eq!(bits(out.get(l)), bits(want), "point {l} of round {round}, {its} iterations");
                    if its == 5 {
                        match (want, m.stencil(x[l], y[l])) {
                            (Some((_, _, s)), Some(s0)) if (s.i0, s.j0) != (s0.i0, s0.j0) => moved += 1,
                            (None, _) => off += 1,
                            _ => {}
                        }
                    }
                }
            }
        }
        assert!(
            moved > 50 && off > 200,
            "both fallbacks are exercised: {moved} moved, {off} off the grid"
        );
    }

    /// The vertical projection keeps each point's x and y and gives the stencil there, `None`
    /// off the grid; the SamosAT projection of a point on the surface moves it by no more than
    /// rounding, so both agree there, and off the surface they differ.
    #[test]
    fn vertical_projection_keeps_x_and_y() {
        let m = rough(23, 17);
        let (mut x, mut y, mut z) = ([0.0; 32], [0.0; 32], [0.0; 32]);
        for l in 0..32 {
            (x[l], y[l]) = (-7.0 + 4.1 * l as f64, 3.0 + 2.9 * l as f64);
            z[l] = m.stencil(x[l], y[l]).map_or(0.0, |s| m.elevation(&s));
        }
        let (mut v, mut sam) = (ProjectedBlock::<32>::default(), ProjectedBlock::<32>::default());
        m.project_vertical_block(&x, &y, 30, &mut v);
        m.project_samos_block(&x, &y, &z, 30, 5, &mut sam);
        let (mut on, mut off) = (0, 0);
        for l in 0..30 {
            match m.stencil(x[l], y[l]) {
                Some(s) => {
                    on += 1;
                    assert_eq!(v.get(l), Some((x[l], y[l], s)), "point {l}");
                    let (xs, ys, _) = sam.get(l).expect("on the surface and on the grid");
                    assert!((xs - x[l]).abs() < 1e-9 && (ys - y[l]).abs() < 1e-9, "point {l}: {xs} {ys}");
                }
                None => {
                    off += 1;
                    assert!(v.get(l).is_none(), "point {l} off the grid");
                }
            }
        }
        assert!(on > 10 && off > 3, "{on} on, {off} off the grid");
        // a point 5 m above the rough surface: the SamosAT projection moves it, the vertical one not
        let l = 12;
        z[l] += 5.0;
        m.project_samos_block(&x, &y, &z, 30, 5, &mut sam);
        let (xs, ys, _) = sam.get(l).unwrap();
        assert!((xs - x[l]).abs() + (ys - y[l]).abs() > 1e-3, "moved along the normal");
    }

    /// The surface kept from the projection (`ProjectedBlock::surface`) is, bit for bit, the
    /// elevation and raw normal that the mesh gives at the projected stencil where it is valid,
    /// and `None` where the point left the grid or a cell of its stencil holds no data: on a
    /// rough surface with nodata cells, for lanes kept by the vector path and for lanes redone.
    #[test]
    fn the_kept_surface_is_the_meshs_at_the_projected_point() {
        let g = GridGeom::new(23, 17, 1000.0, 2000.0, 5.0);
        let mut dem = Raster::filled(g, 0.0);
        for j in 0..17 {
            for i in 0..23 {
                let k = j * 23 + i;
                let v = if k % 29 == 7 {
                    f64::NAN
                } else {
                    100.0 - 3.0 * i as f64 + 1.5 * j as f64 + 4.0 * (k as f64 * 0.61).sin()
                };
                dem.set(i, j, v);
            }
        }
        let m = Mesh::new(&dem);
        let mut st = 5u64;
        let mut r = || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut kept, mut invalid, mut off, mut redone) = (0usize, 0, 0, 0usize);
        for _ in 0..200 {
            let (mut x, mut y, mut z) = ([0.0; 32], [0.0; 32], [0.0; 32]);
            for l in 0..32 {
                (x[l], y[l]) = (-5.0 + 120.0 * r(), -5.0 + 90.0 * r());
                z[l] = 60.0 + 40.0 * r();
            }
            for its in [1, 5] {
                let mut out = ProjectedBlock::<32>::default();
                m.project_samos_block(&x, &y, &z, 32, its, &mut out);
                for l in 0..32 {
                    let want = out.stencil(l).filter(|s| m.valid_stencil_at(s)).map(|s| m.elevation_normal_raw(&s));
                    let bits = |v: Option<(f64, [f64; 3])>| v.map(|(z, n)| (z.to_bits(), n.map(f64::to_bits)));
                    assert_eq!(bits(out.surface(&m, l)), bits(want), "lane {l}, {its} iterations");
                    kept += out.known[l] as usize;
                    redone += !out.known[l] as usize;
                    match (out.stencil(l), want) {
                        (None, _) => off += 1,
                        (Some(_), None) => invalid += 1,
                        _ => {}
                    }
                }
            }
        }
        // (a square with a nodata cell moves the point by NaN: such points are redone, and
        // the kept lanes are valid ones)
        // (without AVX2 nothing is kept: the portable path redoes every point)
        if cfg!(all(target_arch = "x86_64", target_feature = "avx2")) {
            assert!(kept > 1000, "{kept} kept");
        } else {
            assert_eq!(kept, 0, "kept without AVX2");
        }
        assert!(
            redone > 1000 && off > 50 && invalid > 50,
            "{redone} redone, {off} off the grid, {invalid} on a nodata cell"
        );
    }

    /// A block size that is not a multiple of the vector (the portable path) gives the same.
    #[test]
    fn odd_blocks_take_the_portable_path_with_the_same_bits() {
        let m = rough(11, 9);
        let (mut x, mut y, mut z) = ([0.0; 7], [0.0; 7], [0.0; 7]);
        for l in 0..7 {
            (x[l], y[l], z[l]) = (3.0 + 6.5 * l as f64, 40.0 - 4.0 * l as f64, 70.0 + l as f64);
        }
        let mut out = ProjectedBlock::<7>::default();
        m.project_samos_block(&x, &y, &z, 7, 5, &mut out);
        for l in 0..7 {
            assert_eq!(out.get(l), m.project_samos(x[l], y[l], z[l], 5), "point {l}");
        }
    }
}
