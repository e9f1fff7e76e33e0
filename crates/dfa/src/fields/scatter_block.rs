//! The bilinear scatter of a band of particles ([`super::scatter`]) with AVX-512, eight
//! particles per vector for their stencils, or with AVX2 (the default x86-64-v3 build), four:
//! the grid coordinates, the cells, the four weights
//! and the four masses `m w_q` of eight (four) particles at once, then per particle its four cells'
//! sums (one vector product of `m w_q` and `(1, ux, uy, uz)` per cell, as the scalar path).
//! Every value is the same IEEE operation in the same order as `Mesh::stencil` and the scalar
//! scatter (truncation for the floor of a coordinate >= 0, exact conversions back), and each
//! cell takes its particles in their order: the same bits (test
//! `the_vector_scatter_is_the_scalar_one_bit_for_bit` in `scatter_tests.rs`, both kernels). Without travel
//! angles and row spans only (the solver's banded scatter); the other scatters, and the last
//! particles of a band, stay scalar.

use super::stencil_sums::add_stencil;
use crate::particles::ScatterCols;
use lawine_terrain::Mesh;
use std::arch::x86_64::*;

/// The four cells' sums ([`add_stencil`]) of the particles `k..k + L` of a vector block whose
/// bit is set in `on`, one by one in their order: lane `l`'s first cell `cell[l]` (of the whole
/// mesh, `acc` starting at cell `off`) and masses `m w_q` in `mw[q][l]`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_lanes<const L: usize>(
    acc: &mut [[f64; 4]],
    off: usize,
    nc: usize,
    p: &ScatterCols,
    k: usize,
    on: u32,
    cell: [usize; L],
    mw: &[[f64; L]; 4],
) {
    for l in 0..L {
        if on & (1 << l) != 0 {
            let u = [p.ux[k + l], p.uy[k + l], p.uz[k + l]];
            add_stencil(acc, cell[l] - off, nc, [mw[0][l], mw[1][l], mw[2][l], mw[3][l]], u);
        }
    }
}

/// The scatter of particles `range` into `acc` (the cells from `off` on), without travel
/// angles or row spans, in whole blocks of eight: returns the first particle left (for the
/// scalar scatter) and the box `[i0, i1, j0, j1]` of the cells reached (`None`: none).
///
/// # Safety
/// The CPU runs AVX-512 F, DQ, VL, BW and CD ([`crate::isa::avx512_available`]).
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
pub(super) unsafe fn scatter_range(
    mesh: &Mesh,
    p: ScatterCols,
    range: std::ops::Range<usize>,
    off: usize,
    acc: &mut [[f64; 4]],
) -> (usize, Option<[usize; 4]>) {
    assert!(range.end <= p.x.len() && range.end <= p.y.len() && range.end <= p.m.len());
    let nc = mesh.ncols;
    let (lxm, lym) = ((mesh.ncols as i64 as f64) - 1.0, (mesh.nrows as i64 as f64) - 1.0);
    let inv = _mm512_set1_pd(mesh.inv_csz);
    let (zero, one) = (_mm512_setzero_pd(), _mm512_set1_pd(1.0));
    let (vxm, vym) = (_mm512_set1_pd(lxm), _mm512_set1_pd(lym));
    let ncv = _mm512_set1_epi64(nc as i64);
    // the box over the lanes with a stencil
    let (mut imin, mut imax) = (_mm512_set1_epi64(i64::MAX), _mm512_set1_epi64(i64::MIN));
    let (mut jmin, mut jmax) = (imin, imax);
    let mut k = range.start;
    while k + 8 <= range.end {
        // SAFETY (the loads below): k + 8 <= range.end <= the columns' lengths (asserted above)
        let lx = _mm512_mul_pd(_mm512_loadu_pd(p.x.as_ptr().add(k)), inv);
        let ly = _mm512_mul_pd(_mm512_loadu_pd(p.y.as_ptr().add(k)), inv);
        // `Mesh::stencil`: 0 <= l < n - 1 in both (ordered compares: NaN has none)
        let on = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(lx, zero)
            & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(ly, zero)
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(lx, vxm)
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(ly, vym);
        let (ti, tj) = (_mm512_cvttpd_epi64(lx), _mm512_cvttpd_epi64(ly));
        let dx = _mm512_sub_pd(lx, _mm512_cvtepi64_pd(ti));
        let dy = _mm512_sub_pd(ly, _mm512_cvtepi64_pd(tj));
        let (ex, ey) = (_mm512_sub_pd(one, dx), _mm512_sub_pd(one, dy));
        let m = _mm512_loadu_pd(p.m.as_ptr().add(k));
        let w = [
            _mm512_mul_pd(ex, ey),
            _mm512_mul_pd(dx, ey),
            _mm512_mul_pd(ex, dy),
            _mm512_mul_pd(dx, dy),
        ];
        let mut mw = [[0.0f64; 8]; 4];
        for q in 0..4 {
            _mm512_storeu_pd(mw[q].as_mut_ptr(), _mm512_mul_pd(m, w[q]));
        }
        let mut cell = [0i64; 8];
        _mm512_storeu_epi64(cell.as_mut_ptr(), _mm512_add_epi64(_mm512_mullo_epi64(tj, ncv), ti));
        imin = _mm512_mask_min_epi64(imin, on, imin, ti);
        imax = _mm512_mask_max_epi64(imax, on, imax, ti);
        jmin = _mm512_mask_min_epi64(jmin, on, jmin, tj);
        jmax = _mm512_mask_max_epi64(jmax, on, jmax, tj);
        add_lanes(acc, off, nc, &p, k, on as u32, cell.map(|c| c as usize), &mw);
        k += 8;
    }
    let (i0, i1) = (_mm512_reduce_min_epi64(imin), _mm512_reduce_max_epi64(imax));
    let (j0, j1) = (_mm512_reduce_min_epi64(jmin), _mm512_reduce_max_epi64(jmax));
    (k, (i0 <= i1).then(|| [i0 as usize, i1 as usize + 2, j0 as usize, j1 as usize + 2]))
}

/// [`scatter_range`] four particles per vector with AVX2: their stencils by the terrain's
/// `stencil4` (the same operations as `Mesh::stencil` lane by lane; truncation and cells in
/// 32-bit lanes: a mesh has fewer than 2^31 cells, asserted), for blocks of four.
#[cfg(target_feature = "avx2")]
pub(super) fn scatter_range4(
    mesh: &Mesh,
    p: ScatterCols,
    range: std::ops::Range<usize>,
    off: usize,
    acc: &mut [[f64; 4]],
) -> (usize, Option<[usize; 4]>) {
    use lawine_terrain::stencil_block::avx2::{fits, stencil4};
    assert!(range.end <= p.x.len() && range.end <= p.y.len() && range.end <= p.m.len());
    assert!(fits(mesh), "a mesh of 2^31 cells or more");
    let nc = mesh.ncols;
    let mut k = range.start;
    // SAFETY: AVX2 is a compile-time feature here; the loads read k..k + 4 <= range.end, within
    // the columns (asserted above)
    unsafe {
        let ncv = _mm_set1_epi32(nc as i32);
        // the low halves of the four 64-bit lanes: a mask of 64-bit lanes as 32-bit lanes
        let halves = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
        // the box over the lanes with a stencil
        let (mut imin, mut imax) = (_mm_set1_epi32(i32::MAX), _mm_set1_epi32(i32::MIN));
        let (mut jmin, mut jmax) = (imin, imax);
        while k + 4 <= range.end {
            let (xv, yv) = (_mm256_loadu_pd(p.x.as_ptr().add(k)), _mm256_loadu_pd(p.y.as_ptr().add(k)));
            let (onv, ti, tj, w) = stencil4(mesh, xv, yv);
            let on = _mm256_movemask_pd(onv);
            let m = _mm256_loadu_pd(p.m.as_ptr().add(k));
            let mut mw = [[0.0f64; 4]; 4];
            for q in 0..4 {
                _mm256_storeu_pd(mw[q].as_mut_ptr(), _mm256_mul_pd(m, w[q]));
            }
            let mut cell = [0i32; 4];
            _mm_storeu_si128(cell.as_mut_ptr() as *mut __m128i, _mm_add_epi32(_mm_mullo_epi32(tj, ncv), ti));
            let on32 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(onv), halves));
            let pick = |old: __m128i, new: __m128i| {
                _mm_castps_si128(_mm_blendv_ps(_mm_castsi128_ps(old), _mm_castsi128_ps(new), _mm_castsi128_ps(on32)))
            };
            imin = pick(imin, _mm_min_epi32(imin, ti));
            imax = pick(imax, _mm_max_epi32(imax, ti));
            jmin = pick(jmin, _mm_min_epi32(jmin, tj));
            jmax = pick(jmax, _mm_max_epi32(jmax, tj));
            add_lanes(acc, off, nc, &p, k, on as u32, cell.map(|c| c as usize), &mw);
            k += 4;
        }
        let lanes = |v: __m128i| {
            let mut a = [0i32; 4];
            _mm_storeu_si128(a.as_mut_ptr() as *mut __m128i, v);
            a
        };
        let (i0, i1) = (lanes(imin).into_iter().min().unwrap(), lanes(imax).into_iter().max().unwrap());
        let (j0, j1) = (lanes(jmin).into_iter().min().unwrap(), lanes(jmax).into_iter().max().unwrap());
        (k, (i0 <= i1).then(|| [i0 as usize, i1 as usize + 2, j0 as usize, j1 as usize + 2]))
    }
}
