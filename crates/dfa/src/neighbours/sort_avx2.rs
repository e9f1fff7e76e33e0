//! The serial counting sort's vector parts with AVX2 (the x86-64-v3 build), where AVX-512 is
//! not used (`sort_avx512` in `neighbours.rs` otherwise): the cell coordinates of four
//! particles per vector and the inclusive scan of eight counts per vector. Integers and the
//! scalar path's own floating-point operations: the same keys, bounds and sums (tests
//! `the_inclusive_scan_is_the_running_sum` and the sort tests in `sort_tests.rs`). Without
//! AVX2 in the build both do nothing and leave everything to the scalar loops.

#[cfg(target_feature = "avx2")]
use std::arch::x86_64::*;

/// [`super::inclusive_scan`] of the whole blocks of eight: each block's prefix within its two
/// halves (lanes shifted up by one and two), the low half's total added to the high half, then
/// the sum so far; returns the first count left and the sum so far.
pub(super) fn blocks(v: &mut [u32]) -> (usize, u32) {
    #[cfg(target_feature = "avx2")]
    {
        let mut c0 = 0;
        // SAFETY: AVX2 is a compile-time feature here; each block reads and writes
        // c0..c0 + 8 <= v.len()
        unsafe {
            let last = _mm256_set1_epi32(7);
            let mut carry = _mm256_setzero_si256();
            while c0 + 8 <= v.len() {
                let p = v.as_mut_ptr().add(c0) as *mut __m256i;
                let mut x = _mm256_loadu_si256(p);
                x = _mm256_add_epi32(x, _mm256_slli_si256::<4>(x));
                x = _mm256_add_epi32(x, _mm256_slli_si256::<8>(x));
                // the low half's total (its lane 3) into every lane of the high half
                x = _mm256_add_epi32(x, _mm256_shuffle_epi32::<0xff>(_mm256_permute2x128_si256::<0x08>(x, x)));
                x = _mm256_add_epi32(x, carry);
                _mm256_storeu_si256(p, x);
                carry = _mm256_permutevar8x32_epi32(x, last);
                c0 += 8;
            }
            (c0, _mm_cvtsi128_si32(_mm256_castsi256_si128(carry)) as u32)
        }
    }
    #[cfg(not(target_feature = "avx2"))]
    {
        let _ = v;
        (0, 0)
    }
}

/// The window pass of the serial sort for the whole blocks of four particles: each one's cell
/// coordinates `cell_of(ic, v)` (the grid's rule, passed in: the same product and sum, and
/// floor) as `u32` bits into `ki` and `kj`, and their bounds `[imin, imax, jmin, jmax]`;
/// returns the first particle left and the bounds (`[i64::MAX, i64::MIN, i64::MAX, i64::MIN]`
/// for none). A block whose coordinates all lie in `i32` is converted in the vector (exact); a
/// block with one outside (or NaN) is done by `cell_of` itself, whose saturating conversion
/// has the rules for those.
pub(super) fn cells(ic: f64, x: &[f64], y: &[f64], ki: &mut [u32], kj: &mut [u32], cell_of: fn(f64, f64) -> i64) -> (usize, [i64; 4]) {
    let none = [i64::MAX, i64::MIN, i64::MAX, i64::MIN];
    #[cfg(target_feature = "avx2")]
    {
        let mut b = none;
        let n = x.len().min(y.len()).min(ki.len()).min(kj.len());
        let mut k = 0;
        // SAFETY: AVX2 is a compile-time feature here; the loads and stores touch k..k + 4 <= n
        // of every slice
        unsafe {
            let (icv, half) = (_mm256_set1_pd(ic), _mm256_set1_pd(0.5));
            let (lo, hi) = (_mm256_set1_pd(-2_147_483_648.0), _mm256_set1_pd(2_147_483_648.0));
            let (mut imin, mut imax) = (_mm_set1_epi32(i32::MAX), _mm_set1_epi32(i32::MIN));
            let (mut jmin, mut jmax) = (imin, imax);
            let cell = |v: __m256d| {
                let f = _mm256_floor_pd(_mm256_add_pd(_mm256_mul_pd(v, icv), half));
                // -2^31 <= f < 2^31 (ordered compares: NaN is out)
                let ok = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(f, lo), _mm256_cmp_pd::<_CMP_LT_OQ>(f, hi));
                (_mm256_cvttpd_epi32(f), _mm256_movemask_pd(ok))
            };
            while k + 4 <= n {
                let (i, oi) = cell(_mm256_loadu_pd(x.as_ptr().add(k)));
                let (j, oj) = cell(_mm256_loadu_pd(y.as_ptr().add(k)));
                if oi & oj == 0xf {
                    (imin, imax) = (_mm_min_epi32(imin, i), _mm_max_epi32(imax, i));
                    (jmin, jmax) = (_mm_min_epi32(jmin, j), _mm_max_epi32(jmax, j));
                    _mm_storeu_si128(ki.as_mut_ptr().add(k) as *mut __m128i, i);
                    _mm_storeu_si128(kj.as_mut_ptr().add(k) as *mut __m128i, j);
                } else {
                    for q in k..k + 4 {
                        let (i, j) = (cell_of(ic, x[q]), cell_of(ic, y[q]));
                        b = [b[0].min(i), b[1].max(i), b[2].min(j), b[3].max(j)];
                        (ki[q], kj[q]) = (i as u32, j as u32);
                    }
                }
                k += 4;
            }
            let lanes = |v: __m128i| {
                let mut a = [0i32; 4];
                _mm_storeu_si128(a.as_mut_ptr() as *mut __m128i, v);
                a.map(i64::from)
            };
            let (li, ui, lj, uj) = (lanes(imin), lanes(imax), lanes(jmin), lanes(jmax));
            for l in 0..4 {
                // the vector's identity (i32::MAX / MIN) is inside the i64 identity's range, so
                // it leaves a bound unchanged only where no vector block ran
                if li[l] <= ui[l] {
                    b = [b[0].min(li[l]), b[1].max(ui[l]), b[2].min(lj[l]), b[3].max(uj[l])];
                }
            }
            (k, b)
        }
    }
    #[cfg(not(target_feature = "avx2"))]
    {
        let _ = (ic, x, y, ki, kj, cell_of);
        (0, none)
    }
}
