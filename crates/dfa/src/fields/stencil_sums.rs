//! The sums one particle adds to the four cells of its bilinear stencil (the scatter,
//! model.md §4.10), shared by the scalar scatter (`fields.rs`) and the AVX-512 one
//! (`fields/scatter_block.rs`). Depends on nothing else of the crate.

/// Add `mw_q (1, ux, uy, uz)` to the four cells of the stencil whose first cell is `acc[b]`
/// (the cells `b`, `b + 1`, `b + nc`, `b + nc + 1`, in the order of the weights; `mw_q = m w_q`),
/// each component `mw_q u_c` as the one-by-one expression. With AVX one product of `mw_q` and
/// the vector `(1, ux, uy, uz)` per cell (`mw_q 1` is `mw_q` exactly: the same bits), where
/// LLVM assembled each cell's four sums from scalar products.
#[inline(always)]
pub(super) fn add_stencil(acc: &mut [[f64; 4]], b: usize, nc: usize, mw: [f64; 4], [ux, uy, uz]: [f64; 3]) {
    // the two rows of the stencil as slices of two cells (three bounds checks, not four)
    let (lo, hi) = acc.split_at_mut(b + nc);
    let (lo, hi) = (&mut lo[b..b + 2], &mut hi[..2]);
    let [a0, a1] = lo else { unreachable!() };
    let [a2, a3] = hi else { unreachable!() };
    let cells = [a0, a1, a2, a3];
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use std::arch::x86_64::*;
        // SAFETY: the build has AVX (cfg above); each pointer is a whole `[f64; 4]`
        unsafe {
            let u = _mm256_setr_pd(1.0, ux, uy, uz);
            for (q, a) in cells.into_iter().enumerate() {
                let p = a.as_mut_ptr();
                let v = _mm256_mul_pd(_mm256_set1_pd(mw[q]), u);
                _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), v));
            }
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    for (q, a) in cells.into_iter().enumerate() {
        a[0] += mw[q];
        a[1] += mw[q] * ux;
        a[2] += mw[q] * uy;
        a[3] += mw[q] * uz;
    }
}
