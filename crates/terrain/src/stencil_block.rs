//! Bilinear stencils of a block of points, lane by lane ([`StencilBlock`], which the block
//! projection fills: `projection.rs`), and the AVX2 helpers that compute and store four of
//! them at once with the same operations lane by lane as [`crate::Mesh::stencil`] (the same bits;
//! the projection's tests compare them).

#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
use crate::mesh::Mesh;
use crate::mesh::Stencil;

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

/// The stencils of four points per vector, shared with the block projection.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
pub(crate) mod avx2 {
    use super::{Mesh, StencilBlock};
    use std::arch::x86_64::*;

    /// Points per vector.
    pub(crate) const LANES: usize = 4;

    /// The cell indices `j0 * ncols + i0` can be computed in `i32`.
    pub(crate) fn fits(m: &Mesh) -> bool {
        m.ncols.checked_mul(m.nrows).is_some_and(|v| v <= i32::MAX as usize)
    }

    /// The stencils of four points as `Mesh::stencil` computes them, or of the origin where a
    /// point lies off the grid (as `Mesh::stencil_or_origin`): the inside mask, the cell
    /// column and row, the weights. Needs a grid of at least 2 x 2 cells that [`fits`].
    ///
    /// # Safety
    /// AVX2 is enabled.
    #[inline(always)]
    pub(crate) unsafe fn stencil4(m: &Mesh, x: __m256d, y: __m256d) -> (__m256d, __m128i, __m128i, [__m256d; 4]) {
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
