//! AVX2 version of [`super::portable`]: the same operations lane by lane (the same fused
//! multiply-adds), so it gives the same bits.

use super::lanes::{Bands, Kernel32, Sums, LANES};
use crate::pressure::sph::SphPoints32;
use std::arch::x86_64::*;

/// Lane masks: row `c` has the lanes `< c` on (`c` = 0 ..= 8).
const TAIL: [[i32; LANES]; LANES + 1] = {
    let mut t = [[0i32; LANES]; LANES + 1];
    let mut r = 0;
    while r <= LANES {
        let mut l = 0;
        while l < r {
            t[r][l] = -1;
            l += 1;
        }
        r += 1;
    }
    t
};

/// Eight f32 from `ptr` (the lanes of `mask` only, the others 0).
///
/// # Safety
/// Every lane read (all eight without a mask) lies inside one live allocation.
#[inline(always)]
unsafe fn load8(ptr: *const f32, mask: Option<__m256i>) -> __m256 {
    // SAFETY: by the caller's contract; unaligned (masked) loads
    unsafe {
        match mask {
            None => _mm256_loadu_ps(ptr),
            Some(m) => _mm256_maskload_ps(ptr, m),
        }
    }
}

/// Eight f32 to `ptr` (the lanes of `mask` only).
///
/// # Safety
/// As for [`load8`], and no other reference to those lanes is live.
#[inline(always)]
unsafe fn store8(ptr: *mut f32, mask: Option<__m256i>, v: __m256) {
    // SAFETY: by the caller's contract; unaligned (masked) stores
    unsafe {
        match mask {
            None => _mm256_storeu_ps(ptr, v),
            Some(m) => _mm256_maskstore_ps(ptr, m, v),
        }
    }
}

/// [`super::first_of`], eight candidates at a time (the same comparisons; the caller
/// checked `to <= x.len()`).
#[inline(always)]
pub(super) fn first_of<const RIGHT: bool>(x: &[f32], from: usize, to: usize, xk: f32, rk2: f32) -> usize {
    let mut l = from;
    // SAFETY: AVX2 is enabled for this build; full loads read `l..l + 8` inside `..to`,
    // the last one only the lanes below `to` (mask)
    unsafe {
        let (vk, vr, zero) = (_mm256_set1_ps(xk), _mm256_set1_ps(rk2), _mm256_setzero_ps());
        let stops = |v: __m256| {
            let dx = _mm256_sub_ps(v, vk);
            let far = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_mul_ps(dx, dx), vr);
            let m = if RIGHT {
                _mm256_and_ps(far, _mm256_cmp_ps::<_CMP_GT_OQ>(dx, zero))
            } else {
                _mm256_and_ps(far, _mm256_cmp_ps::<_CMP_LT_OQ>(dx, zero))
            };
            let bits = _mm256_movemask_ps(m) as u32;
            if RIGHT {
                bits
            } else {
                !bits & 0xff
            }
        };
        while l + LANES <= to {
            let bits = stops(_mm256_loadu_ps(x.as_ptr().add(l)));
            if bits != 0 {
                return l + bits.trailing_zeros() as usize;
            }
            l += LANES;
        }
        if l < to {
            let mask = _mm256_loadu_si256(TAIL[to - l].as_ptr() as *const __m256i);
            let bits = stops(_mm256_maskload_ps(x.as_ptr().add(l), mask)) & ((1u32 << (to - l)) - 1);
            if bits != 0 {
                return l + bits.trailing_zeros() as usize;
            }
            return to;
        }
    }
    l
}

/// [`super::portable::pair_sums`] eight candidates per vector, a band's full groups two by two
/// into the own sums' lanes 0-7 and 8-15 (the half a constant in each call, so that the own
/// sums stay in registers): the same lanes, the same order, the same bits.
#[inline(always)]
pub(super) fn pair_sums<const THREE_D: bool>(
    p: &SphPoints32,
    k: usize,
    bands: Bands,
    kn: &Kernel32,
    base: usize,
    acc: &mut Sums,
) -> [f64; 3] {
    let (px, py, pz, pm) = (p.x.as_ptr(), p.y.as_ptr(), p.z.as_ptr(), p.md.as_ptr());
    let (ax, ay, az) = (acc[0].as_mut_ptr(), acc[1].as_mut_ptr(), acc[2].as_mut_ptr());
    // `acc` covers particles `base..base + len`, inside the copies
    let len = acc[0].len();
    // SAFETY: AVX2 is enabled for this build (the cfg of `mod avx2` in pairs.rs). The caller checked that every
    // band lies inside the copies and inside `base..base + len` (all three sums of that
    // length, `base + len` at most the particles); full groups read and write `o..o + 8`
    // inside a band, the last group of a band `o..o + 8` where that lies in `base..base +
    // len`, else only the lanes inside the band (mask)
    unsafe {
        let pk = [_mm256_set1_ps(p.x[k]), _mm256_set1_ps(p.y[k]), _mm256_set1_ps(p.z[k])];
        let mdk = _mm256_set1_ps(p.md[k]);
        let (rk, rk2, rmin) = (_mm256_set1_ps(kn.rk), _mm256_set1_ps(kn.rk2), _mm256_set1_ps(kn.rmin));
        // the own sums' lanes 0-7 and 8-15: a band's groups of eight in turn
        let mut s = [[_mm256_setzero_ps(); 2]; 3];
        // `mask`: the lanes of the group inside its band; `mem`: the lanes read and written
        // (`None`: all eight, which lie in the particles and in `acc`; the lanes outside
        // the band add an exact zero to their sums, which leaves them as they are); `h`: the
        // half of the own sums it adds to (its group's parity in the band)
        let mut group = |o: usize, mask: Option<__m256i>, mem: Option<__m256i>, h: usize| {
            let dx = _mm256_sub_ps(load8(px.add(o), mem), pk[0]);
            let dy = _mm256_sub_ps(load8(py.add(o), mem), pk[1]);
            let dz = if THREE_D {
                _mm256_sub_ps(load8(pz.add(o), mem), pk[2])
            } else {
                _mm256_setzero_ps()
            };
            let fm = load8(pm.add(o), mem);
            // fused multiply-adds (IEEE, one rounding each: the same bits as `f32::mul_add`)
            let d2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            // max(sqrt(d2), rmin): sqrt(d2) is never NaN for finite positions
            let d = _mm256_max_ps(_mm256_sqrt_ps(d2), rmin);
            let hr = _mm256_sub_ps(rk, d);
            let w = _mm256_div_ps(_mm256_mul_ps(hr, hr), d);
            let mut inside = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, rk2);
            if let Some(m) = mask {
                inside = _mm256_and_ps(inside, _mm256_castsi256_ps(m));
            }
            let w = _mm256_and_ps(w, inside);
            // `md` holds m * dfac
            let (t, t2) = (_mm256_mul_ps(fm, w), _mm256_mul_ps(mdk, w));
            s[0][h] = _mm256_fmadd_ps(t, dx, s[0][h]);
            s[1][h] = _mm256_fmadd_ps(t, dy, s[1][h]);
            let a = o - base;
            store8(ax.add(a), mem, _mm256_fnmadd_ps(t2, dx, load8(ax.add(a), mem)));
            store8(ay.add(a), mem, _mm256_fnmadd_ps(t2, dy, load8(ay.add(a), mem)));
            if THREE_D {
                s[2][h] = _mm256_fmadd_ps(t, dz, s[2][h]);
                store8(az.add(a), mem, _mm256_fnmadd_ps(t2, dz, load8(az.add(a), mem)));
            }
        };
        for r in bands {
            // the full groups two by two, into lanes 0-7 and 8-15 (`h` a constant in each
            // call: the own sums stay in registers), then the odd one
            let mut o = r.start;
            while o + 2 * LANES <= r.end {
                group(o, None, None, 0);
                group(o + LANES, None, None, 1);
                o += 2 * LANES;
            }
            let mut h = 0;
            if o + LANES <= r.end {
                group(o, None, None, 0);
                o += LANES;
                h = 1;
            }
            if o < r.end {
                // the last 1-7 candidates: the other lanes add 0; they are read and written
                // whole where all eight lie in `acc` (masked stores are slow on some CPUs),
                // else by masked loads and stores (masked-off lanes touch nothing); a row of
                // `TAIL` holds 8 i32
                let mask = _mm256_loadu_si256(TAIL[r.end - o].as_ptr() as *const __m256i);
                let mem = (o + LANES > base + len).then_some(mask);
                if h == 0 {
                    group(o, Some(mask), mem, 0);
                } else {
                    group(o, Some(mask), mem, 1);
                }
            }
        }
        lane_sums8x2(s)
    }
}

/// [`super::lane_sums`] of the three sums' sixteen lanes (lanes 0-7 and 8-15 in two
/// vectors) in registers: each half of each vector converted to four f64, lane `l` and lane
/// `l + 8` added (`w0..w3`, `w4..w7`), then the same tree, ((w0 + w1) + (w2 + w3)) + ((w4 +
/// w5) + (w6 + w7)), by a horizontal add of the pairs, the pairs of pairs and a last
/// addition (IEEE addition commutes: the same bits as the scalar tree).
#[inline(always)]
fn lane_sums8x2(s: [[__m256; 2]; 3]) -> [f64; 3] {
    // SAFETY: AVX2 is enabled for this build (the cfg of `mod avx2` in pairs.rs); register operations only
    unsafe {
        s.map(|[a, b]| {
            let lo = _mm256_add_pd(
                _mm256_cvtps_pd(_mm256_castps256_ps128(a)),
                _mm256_cvtps_pd(_mm256_castps256_ps128(b)),
            );
            let hi = _mm256_add_pd(
                _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(a)),
                _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(b)),
            );
            // (w0 + w1, w4 + w5, w2 + w3, w6 + w7)
            let x = _mm256_hadd_pd(lo, hi);
            // ((w0 + w1) + (w2 + w3), (w4 + w5) + (w6 + w7), ..)
            let y = _mm256_add_pd(x, _mm256_permute2f128_pd::<1>(x, x));
            let y = _mm256_castpd256_pd128(y);
            _mm_cvtsd_f64(_mm_add_sd(y, _mm_unpackhi_pd(y, y)))
        })
    }
}
