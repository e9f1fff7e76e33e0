//! The pairs with AVX-512F vectors of sixteen f32 (two groups of eight at once), selected
//! at run time: the same operations as [`super::portable`] lane by lane (the lanes outside a band
//! masked off: they neither read nor write), so the same bits.

use super::lanes::{Bands, Kernel32, Sums, OWN};
use crate::pressure::sph::SphPoints32;
use std::arch::x86_64::*;

/// Whether this CPU runs AVX-512 F, DQ, VL, BW and CD, the features these functions are
/// compiled for (the block kernels' set, `crate::isa`: LLVM then also vectorises the rows'
/// bookkeeping with them; F alone was 1 % slower).
pub(super) fn available() -> bool {
    crate::isa::avx512_available()
}

/// [`super::portable::pair_sums`] sixteen candidates (two groups of eight) per vector, into
/// the particle's sixteen own lanes by one fused multiply-add (the AVX2 path adds its groups
/// of eight into the two halves in turn: the same lanes, the same order).
///
/// # Safety
/// The CPU runs AVX-512 ([`available`]); the bands lie inside the copies and inside `base..base +
/// acc[0].len()` (the caller, `super::pair_sums`, checked it).
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
#[inline]
pub(super) unsafe fn pair_sums<const THREE_D: bool>(
    p: &SphPoints32,
    k: usize,
    bands: Bands,
    kn: &Kernel32,
    base: usize,
    acc: &mut Sums,
) -> [f64; 3] {
    let (px, py, pz, pm) = (p.x.as_ptr(), p.y.as_ptr(), p.z.as_ptr(), p.md.as_ptr());
    let (ax, ay, az) = (acc[0].as_mut_ptr(), acc[1].as_mut_ptr(), acc[2].as_mut_ptr());
    // SAFETY: AVX-512 by the caller's contract; a full vector reads and writes `o..o + 16`
    // inside a band (inside the copies and `acc`), the last one of a band only the lanes
    // inside it (masked loads and stores touch no other lane, and cannot fault there)
    unsafe {
        let pk = [_mm512_set1_ps(p.x[k]), _mm512_set1_ps(p.y[k]), _mm512_set1_ps(p.z[k])];
        let mdk = _mm512_set1_ps(p.md[k]);
        let (rk, rk2, rmin) = (_mm512_set1_ps(kn.rk), _mm512_set1_ps(kn.rk2), _mm512_set1_ps(kn.rmin));
        let mut s = [_mm512_setzero_ps(); 3];
        // `m`: the lanes inside the band (all sixteen: `FULL`)
        const FULL: __mmask16 = 0xffff;
        let mut group = |o: usize, m: __mmask16| {
            let ld = |ptr: *const f32| {
                if m == FULL {
                    _mm512_loadu_ps(ptr)
                } else {
                    _mm512_maskz_loadu_ps(m, ptr)
                }
            };
            let dx = _mm512_sub_ps(ld(px.add(o)), pk[0]);
            let dy = _mm512_sub_ps(ld(py.add(o)), pk[1]);
            let dz = if THREE_D {
                _mm512_sub_ps(ld(pz.add(o)), pk[2])
            } else {
                _mm512_setzero_ps()
            };
            let fm = ld(pm.add(o));
            let d2 = _mm512_fmadd_ps(dx, dx, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dz, dz)));
            let d = _mm512_max_ps(_mm512_sqrt_ps(d2), rmin);
            let hr = _mm512_sub_ps(rk, d);
            // w = hr hr / d within r_k, +0 elsewhere (as the and-mask of the AVX2 path)
            let inside = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(m, d2, rk2);
            let w = _mm512_maskz_div_ps(inside, _mm512_mul_ps(hr, hr), d);
            let (t, t2) = (_mm512_mul_ps(fm, w), _mm512_mul_ps(mdk, w));
            let a = o - base;
            let upd = |s: &mut __m512, d: __m512, ac: *mut f32| {
                // the lanes outside the band add t = +0 times d: as the AVX2 path's
                *s = _mm512_fmadd_ps(t, d, *s);
                if m == FULL {
                    _mm512_storeu_ps(ac, _mm512_fnmadd_ps(t2, d, _mm512_loadu_ps(ac)));
                } else {
                    _mm512_mask_storeu_ps(ac, m, _mm512_fnmadd_ps(t2, d, _mm512_maskz_loadu_ps(m, ac)));
                }
            };
            let [s0, s1, s2] = &mut s;
            upd(s0, dx, ax.add(a));
            upd(s1, dy, ay.add(a));
            if THREE_D {
                upd(s2, dz, az.add(a));
            }
        };
        for r in bands {
            let mut o = r.start;
            while o + OWN <= r.end {
                group(o, FULL);
                o += OWN;
            }
            if o < r.end {
                group(o, ((1u32 << (r.end - o)) - 1) as __mmask16);
            }
        }
        lane_sums16(s)
    }
}

/// [`super::lane_sums`] of the three sums' sixteen lanes in vector registers: each half
/// converted to eight f64 and the halves added (lane `l` and lane `l + 8`), then the same
/// tree of additions, ((w0 + w1) + (w2 + w3)) + ((w4 + w5) + (w6 + w7)), by adding the
/// vector to its own lanes swapped in pairs, then in pairs of pairs, then halves (lane 0
/// ends with the tree's sum; IEEE addition commutes, so the same bits as the scalar tree).
///
/// # Safety
/// The CPU runs AVX-512 ([`available`]).
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
#[inline]
unsafe fn lane_sums16(s: [__m512; 3]) -> [f64; 3] {
    s.map(|v| {
        let lo = _mm512_castps512_ps256(v);
        let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)));
        let a = _mm512_add_pd(_mm512_cvtps_pd(lo), _mm512_cvtps_pd(hi));
        let b = _mm512_add_pd(a, _mm512_permute_pd::<0x55>(a));
        let c = _mm512_add_pd(b, _mm512_permutex_pd::<0x4e>(b));
        let d = _mm512_add_pd(c, _mm512_shuffle_f64x2::<0x4e>(c, c));
        _mm512_cvtsd_f64(d)
    })
}
