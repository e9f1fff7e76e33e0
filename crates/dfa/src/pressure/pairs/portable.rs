//! The pairs lane by lane (IEEE sub, mul, fused multiply-add, div, sqrt, max: the same bits
//! as the AVX2 path on every CPU).

use super::lanes::{lane_sums, Bands, Kernel32, Sums, OWN};
use crate::pressure::sph::SphPoints32;

/// `super::pair_sums` candidate by candidate, candidate `q` of a band into own lane `q mod 16`.
#[inline(always)]
pub(super) fn pair_sums<const THREE_D: bool>(
    p: &SphPoints32,
    k: usize,
    bands: Bands,
    kn: &Kernel32,
    base: usize,
    acc: &mut Sums,
) -> [f64; 3] {
    let (pk, mdk) = ([p.x[k], p.y[k], p.z[k]], p.md[k]);
    let mut s = [[0.0f32; OWN]; 3];
    for r in bands {
        let mut q = 0;
        for l in r {
            let dx = p.x[l] - pk[0];
            let dy = p.y[l] - pk[1];
            let dz = if THREE_D { p.z[l] - pk[2] } else { 0.0 };
            // fused multiply-adds, as the AVX2 path (`mul_add` rounds once, in hardware or not)
            let d2 = dx.mul_add(dx, dy.mul_add(dy, dz * dz));
            let d = d2.sqrt().max(kn.rmin);
            let hr = kn.rk - d;
            let w = if d2 < kn.rk2 { hr * hr / d } else { 0.0 };
            // `md` holds m * dfac
            let (t, t2) = (p.md[l] * w, mdk * w);
            s[0][q] = t.mul_add(dx, s[0][q]);
            s[1][q] = t.mul_add(dy, s[1][q]);
            let a = l - base;
            acc[0][a] = (-t2).mul_add(dx, acc[0][a]);
            acc[1][a] = (-t2).mul_add(dy, acc[1][a]);
            if THREE_D {
                s[2][q] = t.mul_add(dz, s[2][q]);
                acc[2][a] = (-t2).mul_add(dz, acc[2][a]);
            }
            // lane of the candidate in its sixteen from the band's start
            q = (q + 1) % OWN;
        }
    }
    lane_sums(&s)
}
