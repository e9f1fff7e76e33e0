//! Bilinear stencils of a block of points, lane by lane ([`StencilBlock`], which the block
//! projection fills: `projection.rs`, and [`Mesh::stencils`]), and the AVX2 helpers that
//! compute and store four of them at once with the same operations lane by lane as
//! [`crate::Mesh::stencil`] (the same bits; the projection's tests and this file's compare
//! them), also used by the solver's scatter.

use crate::mesh::{Mesh, Stencil};

/// Stencils of a block of points, lane by lane (structure of arrays, so that the vector
/// path stores whole vectors): lane `l` is `Stencil { i0, j0, w }` where `inside[l]`, `None`
/// where the point lies off the grid ([`StencilBlock::get`]).
#[derive(Clone, Debug)]
pub struct StencilBlock<const B: usize> {
    /// stencil column (`Stencil::i0`)
    pub i0: [u32; B],
    /// stencil row (`Stencil::j0`)
    pub j0: [u32; B],
    /// stencil weights (`Stencil::w`), weight first
    pub w: [[f64; B]; 4],
    /// the point lies on the grid
    pub inside: [bool; B],
}

impl<const B: usize> Default for StencilBlock<B> {
    fn default() -> Self {
        StencilBlock {
            i0: [0; B],
            j0: [0; B],
            w: [[0.0; B]; 4],
            inside: [false; B],
        }
    }
}

impl<const B: usize> StencilBlock<B> {
    /// The stencil of lane `l`, `None` off the grid.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Option<Stencil> {
        self.inside[l].then(|| Stencil {
            i0: self.i0[l] as usize,
            j0: self.j0[l] as usize,
            w: [self.w[0][l], self.w[1][l], self.w[2][l], self.w[3][l]],
        })
    }

    /// Lane `l` from a stencil (the caller checked that the mesh's indices fit in `u32`).
    #[inline(always)]
    pub(crate) fn set(&mut self, l: usize, s: Option<Stencil>) {
        self.inside[l] = s.is_some();
        if let Some(s) = s {
            self.i0[l] = s.i0 as u32;
            self.j0[l] = s.j0 as u32;
            for c in 0..4 {
                self.w[c][l] = s.w[c];
            }
        }
    }
}

impl Mesh {
    /// The stencils of the points `(x[l], y[l])` into lanes `0..x.len()` of `out` (at most `B`
    /// points), each [`Mesh::stencil`] of its point (the same bits), four per vector where the
    /// build has AVX2.
    #[inline]
    pub fn stencils<const B: usize>(&self, x: &[f64], y: &[f64], out: &mut StencilBlock<B>) {
        let n = x.len();
        assert!(n <= B && y.len() == n, "stencils of {n} points into a block of {B}");
        #[allow(unused_mut)]
        let mut l = 0;
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        if avx2::fits(self) {
            use std::arch::x86_64::_mm256_loadu_pd;
            while l + avx2::LANES <= n {
                // SAFETY: AVX2 is enabled for this build; the loads read lanes l..l + 4 <= n of
                // `x` and `y`, the stores lanes l..l + 4 <= B of `out`
                unsafe {
                    let (xv, yv) = (_mm256_loadu_pd(x.as_ptr().add(l)), _mm256_loadu_pd(y.as_ptr().add(l)));
                    let (inside, ti, tj, w) = avx2::stencil4(self, xv, yv);
                    avx2::store4(out, l, inside, ti, tj, w);
                }
                l += avx2::LANES;
            }
        }
        for q in l..n {
            out.set(q, self.stencil(x[q], y[q]));
        }
    }
}

/// The stencils of four points per vector, shared by the block projection, [`Mesh::stencils`]
/// and the solver's scatter (`lawine-dfa`'s `fields/scatter_block.rs`).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
pub mod avx2 {
    use super::{Mesh, StencilBlock};
    use std::arch::x86_64::*;

    /// Points per vector.
    pub const LANES: usize = 4;

    /// The 4 x 4 transpose of four vectors of four f64: lane `l` of vector `c` of the result
    /// is lane `c` of vector `l` of `r` (four records of four components into one vector per
    /// component, the points in the lanes, and back). Register moves only: no rounding.
    #[inline(always)]
    pub fn transpose4(r: [__m256d; 4]) -> [__m256d; 4] {
        // SAFETY: AVX2 is enabled for this build (the cfg of this module); register operations only
        unsafe {
            let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
            let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ]
        }
    }

    /// The cell indices `j0 * ncols + i0` can be computed in `i32`.
    pub fn fits(m: &Mesh) -> bool {
        m.ncols.checked_mul(m.nrows).is_some_and(|v| v <= i32::MAX as usize)
    }

    /// The stencils of four points as `Mesh::stencil` computes them, or of the origin where a
    /// point lies off the grid (as `Mesh::stencil_or_origin`): the inside mask, the cell
    /// column and row, the weights. Needs a grid that [`fits`] (and of at least 2 x 2 cells
    /// to read the mesh at the origin's stencil).
    ///
    /// # Safety
    /// AVX2 is enabled.
    #[inline(always)]
    pub unsafe fn stencil4(m: &Mesh, x: __m256d, y: __m256d) -> (__m256d, __m128i, __m128i, [__m256d; 4]) {
        // SAFETY: AVX2 is enabled for this build (the caller's contract)
        unsafe {
            let inv = _mm256_set1_pd(m.inv_csz);
            let (lx, ly) = (_mm256_mul_pd(x, inv), _mm256_mul_pd(y, inv));
            let lxm = _mm256_set1_pd((m.ncols as i64 as f64) - 1.0);
            let lym = _mm256_set1_pd((m.nrows as i64 as f64) - 1.0);
            let zero = _mm256_setzero_pd();
            let inside = _mm256_and_pd(
                _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(lx, zero), _mm256_cmp_pd::<_CMP_GE_OQ>(ly, zero)),
                _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(lx, lxm), _mm256_cmp_pd::<_CMP_LT_OQ>(ly, lym)),
            );
            let (lx, ly) = (_mm256_and_pd(lx, inside), _mm256_and_pd(ly, inside));
            // 0 <= l < n - 1 < 2^31: truncation is floor, and back to f64 exact (-0 -> +0,
            // as the scalar path's integer round trip)
            let (ti, tj) = (_mm256_cvttpd_epi32(lx), _mm256_cvttpd_epi32(ly));
            let dx = _mm256_sub_pd(lx, _mm256_cvtepi32_pd(ti));
            let dy = _mm256_sub_pd(ly, _mm256_cvtepi32_pd(tj));
            let one = _mm256_set1_pd(1.0);
            let (ux, uy) = (_mm256_sub_pd(one, dx), _mm256_sub_pd(one, dy));
            let w = [
                _mm256_mul_pd(ux, uy),
                _mm256_mul_pd(dx, uy),
                _mm256_mul_pd(ux, dy),
                _mm256_mul_pd(dx, dy),
            ];
            (inside, ti, tj, w)
        }
    }

    /// Four stencils into lanes `l0..l0 + 4` of `out` (`inside` as a vector mask).
    ///
    /// # Safety
    /// AVX2 is enabled; `l0 + 4 <= B`.
    #[inline(always)]
    pub(crate) unsafe fn store4<const B: usize>(
        out: &mut StencilBlock<B>,
        l0: usize,
        inside: __m256d,
        i0: __m128i,
        j0: __m128i,
        w: [__m256d; 4],
    ) {
        debug_assert!(l0 + LANES <= B);
        // SAFETY: the stores write lanes `l0..l0 + 4 <= B` of `out`'s arrays
        unsafe {
            _mm_storeu_si128(out.i0.as_mut_ptr().add(l0) as *mut __m128i, i0);
            _mm_storeu_si128(out.j0.as_mut_ptr().add(l0) as *mut __m128i, j0);
            for c in 0..4 {
                _mm256_storeu_pd(out.w[c].as_mut_ptr().add(l0), w[c]);
            }
            let bits = _mm256_movemask_pd(inside);
            for q in 0..LANES {
                out.inside[l0 + q] = bits & (1 << q) != 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{topo, Mesh};

    /// `Mesh::stencils` is `Mesh::stencil` lane by lane, bit for bit: points inside, on the
    /// last valid column and row, just outside each edge, far off, NaN and infinite; blocks of
    /// every length up to eight (the vector part and its rest).
    #[test]
    fn the_block_stencils_are_the_meshs_lane_by_lane() {
        let mesh = Mesh::new(&topo::flat(60.0, 40.0, 5.0));
        let (w, h) = ((mesh.ncols - 1) as f64 * mesh.csz, (mesh.nrows - 1) as f64 * mesh.csz);
        let mut s = 0x853c_49e6_748f_ea9b_u64;
        let mut r = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pts: Vec<(f64, f64)> = (0..40).map(|_| (r() * (w + 10.0) - 5.0, r() * (h + 10.0) - 5.0)).collect();
        let eps = 1e-9;
        pts.extend([
            (0.0, 0.0),
            (w - eps, h - eps),
            (w, 1.0),
            (1.0, h),
            (-eps, 1.0),
            (1.0, -eps),
            (1e12, 1.0),
            (f64::NAN, 1.0),
            (1.0, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NAN),
            (12.5, 7.5),
            (-0.0, 3.0),
        ]);
        let mut inside = 0;
        for len in 0..=8 {
            for start in (0..pts.len().saturating_sub(len)).step_by(3) {
                let (x, y): (Vec<f64>, Vec<f64>) = pts[start..start + len].iter().copied().unzip();
                let mut out = super::StencilBlock::<8>::default();
                mesh.stencils(&x, &y, &mut out);
                for l in 0..len {
                    let (got, want) = (out.get(l), mesh.stencil(x[l], y[l]));
                    let key = |s: Option<crate::Stencil>| s.map(|s| (s.i0, s.j0, s.w.map(f64::to_bits)));
                    assert_eq!(key(got), key(want), "point ({}, {}), lane {l} of {len}", x[l], y[l]);
                    inside += want.is_some() as usize;
                }
            }
        }
        assert!(inside > 300, "most points lie on the grid: {inside}");
    }
}
