//! SPH gradient of the flow thickness with the spiky kernel
//! `W(r) = 10/(pi r_k^5) (r_k - r)^3`, `dW/dr = -30/(pi r_k^5) (r_k - r)^2`
//! (model.md §4.7). Particles must be sorted by the neighbour grid.
//!
//! The neighbour sum of options 1 and 2 runs over contiguous slices of the
//! sorted arrays in groups of [`LANES`] candidates with one partial sum per
//! lane (LLVM turns a group into one AVX2 vector); the lanes are added in a
//! fixed order at the end, so the result depends only on the particle order,
//! never on the thread count.

use crate::neighbours::NeighbourGrid;
use lawine_terrain::{cross, normalize};

/// Inputs of the SPH force for one particle order.
pub struct SphInput<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub ux: &'a [f64],
    pub uy: &'a [f64],
    pub uz: &'a [f64],
    pub m: &'a [f64],
    /// gravity used per particle (g or effective normal gravity)
    pub g3: &'a [f64],
    /// unit normal per particle (options 2 and 3)
    pub n: &'a [[f64; 3]],
}

/// Sorted particle positions and masses: what the neighbour sum reads.
#[derive(Clone, Copy)]
pub struct SphPoints<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub m: &'a [f64],
}

/// Kernel constants of one run.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    /// kernel radius r_k [m]
    pub rk: f64,
    rk2: f64,
    /// distances below this are clamped (minRKern * r_k)
    rmin: f64,
    /// -30 / (pi r_k^5)
    dfac: f64,
}

impl Kernel {
    pub fn new(rk: f64, min_r_kern: f64) -> Self {
        Kernel {
            rk,
            rk2: rk * rk,
            rmin: min_r_kern * rk,
            dfac: -30.0 / (std::f64::consts::PI * rk.powi(5)),
        }
    }
}

/// Candidates per group: the kernel factor of a group is computed in one
/// AVX2 vector of eight f32, its products with the distances are added into
/// eight f64 partial sums (two vectors of four).
const LANES: usize = 8;
/// Partial sums per lane of the three components.
type Acc = [[f64; LANES]; 3];

/// Kernel constants in single precision (the kernel factor of a pair).
#[derive(Clone, Copy)]
struct Kernel32 {
    rk: f32,
    rk2: f32,
    rmin: f32,
    dfac: f32,
}

impl Kernel32 {
    fn of(kn: &Kernel) -> Self {
        Kernel32 {
            rk: kn.rk as f32,
            rk2: kn.rk2 as f32,
            rmin: kn.rmin as f32,
            dfac: kn.dfac as f32,
        }
    }
}

/// One group of [`LANES`] candidates: adds `m_l dW/dr / r (x_l - x_k)` to
/// the lane sums. The distances `x_l - x_k` are f64; the kernel factor
/// `c = m_l dW/dr / r` is computed in f32 from the distances rounded to f32
/// (IEEE sqrt and division: the same bits on every CPU; relative error
/// ~1e-7, far below the SPH estimate's own) and added as `f64(c) (x_l - x_k)`.
/// The particle itself (and any coincident one) has zero distances and adds
/// nothing; a candidate outside r_k adds zero.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn group<const THREE_D: bool>(
    xq: [f64; LANES],
    yq: [f64; LANES],
    zq: [f64; LANES],
    mq: [f64; LANES],
    pk: [f64; 3],
    kn: &Kernel32,
    mut acc: Acc,
) -> Acc {
    let mut dx = [0.0; LANES];
    let mut dy = [0.0; LANES];
    let mut dz = [0.0; LANES];
    let mut c = [0.0f32; LANES];
    for l in 0..LANES {
        dx[l] = xq[l] - pk[0];
        dy[l] = yq[l] - pk[1];
        dz[l] = if THREE_D { zq[l] - pk[2] } else { 0.0 };
    }
    for l in 0..LANES {
        let (fx, fy, fz) = (dx[l] as f32, dy[l] as f32, dz[l] as f32);
        let d2 = fx * fx + fy * fy + fz * fz;
        let d = d2.sqrt().max(kn.rmin);
        let hr = kn.rk - d;
        c[l] = if d2 < kn.rk2 { (mq[l] as f32) * kn.dfac * hr * hr / d } else { 0.0 };
    }
    for l in 0..LANES {
        let cl = c[l] as f64;
        acc[0][l] += cl * dx[l];
        acc[1][l] += cl * dy[l];
        if THREE_D {
            acc[2][l] += cl * dz[l];
        }
    }
    acc
}

/// Sum over one contiguous band of candidates `r` (options 1 and 2); the
/// last, partial group is padded with massless points beyond r_k.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn band<const THREE_D: bool>(pts: &SphPoints, r: std::ops::Range<usize>, pk: [f64; 3], kn: &Kernel32, mut acc: Acc) -> Acc {
    // contiguous slices of the sorted arrays: no bounds checks in the loop
    let (xs, ys, zs, ms) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], &pts.m[r]);
    let n = xs.len();
    let n8 = n - n % LANES;
    let arr = |v: &[f64]| -> [f64; LANES] { v.try_into().expect("a group has LANES candidates") };
    let mut q = 0;
    while q < n8 {
        let e = q + LANES;
        acc = group::<THREE_D>(arr(&xs[q..e]), arr(&ys[q..e]), arr(&zs[q..e]), arr(&ms[q..e]), pk, kn, acc);
        q = e;
    }
    if n8 < n {
        let far = pk[0] + 2.0 * (kn.rk as f64);
        let (mut xq, mut yq, mut zq, mut mq) = ([far; LANES], [pk[1]; LANES], [pk[2]; LANES], [0.0; LANES]);
        for l in 0..n - n8 {
            (xq[l], yq[l], zq[l], mq[l]) = (xs[n8 + l], ys[n8 + l], zs[n8 + l], ms[n8 + l]);
        }
        acc = group::<THREE_D>(xq, yq, zq, mq, pk, kn, acc);
    }
    acc
}

/// AVX2 version of [`group`] and [`band`]: the same operations lane by lane
/// (IEEE add, mul, div, sqrt, max, conversions; no FMA), so it gives the
/// same bits as the portable code.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{Kernel32, SphPoints, LANES};
    use std::arch::x86_64::*;

    /// Partial sums: lanes 0-3 and 4-7 of the three components.
    pub type VAcc = [[__m256d; 3]; 2];

    /// Four f64 from `v[o..o + 4]`, the lanes of `mask` only (the others 0).
    ///
    /// # Safety
    /// `o + 4 <= v.len()`, or with a mask, every enabled lane lies inside `v`.
    #[inline(always)]
    unsafe fn load4(v: &[f64], o: usize, mask: Option<__m256i>) -> __m256d {
        debug_assert!(mask.is_some() || o + 4 <= v.len());
        // SAFETY: by the caller's contract; unaligned (masked) loads
        unsafe {
            match mask {
                None => _mm256_loadu_pd(v.as_ptr().add(o)),
                Some(m) => _mm256_maskload_pd(v.as_ptr().add(o), m),
            }
        }
    }

    /// One group of eight candidates from offset `o`; with `mask` (lanes 0-3,
    /// lanes 4-7) only the enabled lanes take part, the others add an exact zero.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn group<const THREE_D: bool>(
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        ms: &[f64],
        o: usize,
        mask: Option<(__m256i, __m256i)>,
        pk: [__m256d; 3],
        kn: [__m256; 4],
        acc: &mut VAcc,
    ) {
        let [rk, rk2, rmin, dfac] = kn;
        let (ma, mb) = (mask.map(|m| m.0), mask.map(|m| m.1));
        // SAFETY: AVX2 is enabled for this build (cfg above); the caller passes `o + 8 <= len`
        // (all four slices have the same length) or masks that enable only lanes inside them
        unsafe {
            let half = |o: usize, m: Option<__m256i>| {
                let dx = _mm256_sub_pd(load4(xs, o, m), pk[0]);
                let dy = _mm256_sub_pd(load4(ys, o, m), pk[1]);
                let dz = if THREE_D {
                    _mm256_sub_pd(load4(zs, o, m), pk[2])
                } else {
                    _mm256_setzero_pd()
                };
                (dx, dy, dz, load4(ms, o, m))
            };
            let (dxa, dya, dza, mma) = half(o, ma);
            let (dxb, dyb, dzb, mmb) = half(o + 4, mb);
            let f32x8 = |a: __m256d, b: __m256d| _mm256_set_m128(_mm256_cvtpd_ps(b), _mm256_cvtpd_ps(a));
            let (fx, fy, fz, fm) = (f32x8(dxa, dxb), f32x8(dya, dyb), f32x8(dza, dzb), f32x8(mma, mmb));
            let d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(fx, fx), _mm256_mul_ps(fy, fy)), _mm256_mul_ps(fz, fz));
            // max(sqrt(d2), rmin): sqrt(d2) is never NaN for finite positions
            let d = _mm256_max_ps(_mm256_sqrt_ps(d2), rmin);
            let hr = _mm256_sub_ps(rk, d);
            let c = _mm256_div_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(fm, dfac), hr), hr), d);
            let mut inside = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, rk2);
            if let Some((a, b)) = mask {
                // the f64 lane masks as one f32 lane mask (each 64-bit lane is all ones or zeros)
                let a32 = _mm256_castsi256_ps(_mm256_permutevar8x32_epi32(a, _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
                let b32 = _mm256_castsi256_ps(_mm256_permutevar8x32_epi32(b, _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
                let lanes = _mm256_blend_ps::<0b1111_0000>(a32, b32);
                inside = _mm256_and_ps(inside, lanes);
            }
            let c = _mm256_and_ps(c, inside);
            let ca = _mm256_cvtps_pd(_mm256_castps256_ps128(c));
            let cb = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(c));
            let [a, b] = acc;
            a[0] = _mm256_add_pd(a[0], _mm256_mul_pd(ca, dxa));
            a[1] = _mm256_add_pd(a[1], _mm256_mul_pd(ca, dya));
            b[0] = _mm256_add_pd(b[0], _mm256_mul_pd(cb, dxb));
            b[1] = _mm256_add_pd(b[1], _mm256_mul_pd(cb, dyb));
            if THREE_D {
                a[2] = _mm256_add_pd(a[2], _mm256_mul_pd(ca, dza));
                b[2] = _mm256_add_pd(b[2], _mm256_mul_pd(cb, dzb));
            }
        }
    }

    /// The broadcast constants of one particle's sum.
    #[derive(Clone, Copy)]
    pub struct Consts {
        pk: [__m256d; 3],
        kn: [__m256; 4],
    }

    #[inline(always)]
    pub fn consts(pk3: [f64; 3], kn: &Kernel32) -> Consts {
        // SAFETY: AVX2 is enabled for this build; broadcasts only
        unsafe {
            Consts {
                pk: [_mm256_set1_pd(pk3[0]), _mm256_set1_pd(pk3[1]), _mm256_set1_pd(pk3[2])],
                kn: [
                    _mm256_set1_ps(kn.rk),
                    _mm256_set1_ps(kn.rk2),
                    _mm256_set1_ps(kn.rmin),
                    _mm256_set1_ps(kn.dfac),
                ],
            }
        }
    }

    /// Lane masks of a last group of `rem` candidates (lanes `< rem` on).
    const TAIL: [[i64; LANES]; LANES] = {
        let mut t = [[0i64; LANES]; LANES];
        let mut r = 0;
        while r < LANES {
            let mut l = 0;
            while l < r {
                t[r][l] = -1;
                l += 1;
            }
            r += 1;
        }
        t
    };

    #[inline(always)]
    pub fn band<const THREE_D: bool>(pts: &SphPoints, r: std::ops::Range<usize>, c: &Consts, acc: &mut VAcc) {
        let (xs, ys, zs, ms) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], &pts.m[r]);
        // `group` reads the four slices at the same offsets
        assert!(ys.len() == xs.len() && zs.len() == xs.len() && ms.len() == xs.len());
        let n = xs.len();
        let n8 = n - n % LANES;
        let mut q = 0;
        while q < n8 {
            group::<THREE_D>(xs, ys, zs, ms, q, None, c.pk, c.kn, acc);
            q += LANES;
        }
        if n8 < n {
            // the last 1-7 candidates by masked loads (masked-off lanes read nothing and add 0)
            let t = &TAIL[n - n8];
            // SAFETY: AVX2 is enabled; `t` holds 8 i64; the masks enable only the lanes n8..n,
            // inside the slices
            let mask = unsafe {
                (
                    _mm256_loadu_si256(t.as_ptr() as *const __m256i),
                    _mm256_loadu_si256(t.as_ptr().add(4) as *const __m256i),
                )
            };
            group::<THREE_D>(xs, ys, zs, ms, n8, Some(mask), c.pk, c.kn, acc);
        }
    }

    #[inline(always)]
    pub fn zero() -> VAcc {
        // SAFETY: AVX2 is enabled for this build
        unsafe { [[_mm256_setzero_pd(); 3]; 2] }
    }

    #[inline(always)]
    pub fn lanes(acc: &VAcc) -> [[f64; LANES]; 3] {
        let mut out = [[0.0; LANES]; 3];
        for c in 0..3 {
            // SAFETY: `out[c]` holds 8 f64; unaligned stores of 4 each
            unsafe {
                _mm256_storeu_pd(out[c].as_mut_ptr(), acc[0][c]);
                _mm256_storeu_pd(out[c].as_mut_ptr().add(4), acc[1][c]);
            }
        }
        out
    }
}

/// `sum_l m_l dW/dr(r_kl) (x_l - x_k) / r_kl` (= -rho grad h) over the
/// neighbours of particle `k`, options 1 (horizontal) and 2 (3-D distances).
#[inline]
fn gradient_sum_xy<const THREE_D: bool>(k: usize, pts: &SphPoints, grid: &NeighbourGrid, kn: &Kernel) -> [f64; 3] {
    let pk = [pts.x[k], pts.y[k], pts.z[k]];
    let k32 = Kernel32::of(kn);
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    let acc = {
        let mut v = avx2::zero();
        let c = avx2::consts(pk, &k32);
        grid.for_each_near(pk[0], pk[1], |r| avx2::band::<THREE_D>(pts, r, &c, &mut v));
        avx2::lanes(&v)
    };
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let acc = {
        let mut a: Acc = [[0.0; LANES]; 3];
        grid.for_each_near(pk[0], pk[1], |r| a = band::<THREE_D>(pts, r, pk, &k32, a));
        a
    };
    let lanes = |a: [f64; LANES]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    [lanes(acc[0]), lanes(acc[1]), lanes(acc[2])]
}

/// The same sum for option 3: the kernel is evaluated in the tangent plane in
/// flow / cross-flow axes (`n` unit normal, `u` velocity of particle `k`).
fn gradient_sum_tangent(
    k: usize,
    pts: &SphPoints,
    grid: &NeighbourGrid,
    kn: &Kernel,
    n: [f64; 3],
    u: [f64; 3],
    vel_mag_min: f64,
) -> [f64; 3] {
    let (xk, yk, zk) = (pts.x[k], pts.y[k], pts.z[k]);
    let mut s = [0.0f64; 3];
    let un = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    let e1 = if un < vel_mag_min {
        normalize([1.0, 0.0, -n[0] / n[2]])
    } else {
        normalize(u)
    };
    let e2 = normalize(cross(n, e1));
    let (g1, g2) = (n[0] / n[2], n[1] / n[2]);
    grid.for_each_near(xk, yk, |r| {
        for l in r {
            if l == k {
                continue;
            }
            let d3 = [pts.x[l] - xk, pts.y[l] - yk, pts.z[l] - zk];
            let r1 = d3[0] * e1[0] + d3[1] * e1[1] + d3[2] * e1[2];
            let r2 = d3[0] * e2[0] + d3[1] * e2[1] + d3[2] * e2[2];
            let mut d = (r1 * r1 + r2 * r2).sqrt();
            if d < kn.rk {
                if d < kn.rmin {
                    d = kn.rmin;
                }
                let hr = kn.rk - d;
                let c = pts.m[l] * kn.dfac * hr * hr / d;
                let (a1, a2) = (c * r1, c * r2);
                let gx = e1[0] * a1 + e2[0] * a2;
                let gy = e1[1] * a1 + e2[1] * a2;
                s[0] += gx;
                s[1] += gy;
                s[2] += -g1 * gx - g2 * gy;
            }
        }
    });
    s
}

/// Force on particle `k` [N] for `sphOption` `option`, with its effective
/// gravity `g3`, unit normal `n` and velocity `u` (the last two for option 3).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn force_at(
    k: usize,
    pts: &SphPoints,
    grid: &NeighbourGrid,
    kn: &Kernel,
    option: u8,
    g3: f64,
    n: [f64; 3],
    u: [f64; 3],
    rho: f64,
    vel_mag_min: f64,
) -> [f64; 3] {
    let s = match option {
        1 => gradient_sum_xy::<false>(k, pts, grid, kn),
        2 => gradient_sum_xy::<true>(k, pts, grid, kn),
        3 => gradient_sum_tangent(k, pts, grid, kn, n, u, vel_mag_min),
        _ => [0.0; 3],
    };
    let f = pts.m[k] * g3 / rho;
    [s[0] * f, s[1] * f, s[2] * f]
}

/// Force on particle `k` [N]: `F = -m_k g_3 grad h_k` with
/// `grad h_k = (1/rho) sum_l m_l dW/dr(r_kl) (x_k - x_l)/r_kl`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn force(k: usize, inp: &SphInput, grid: &NeighbourGrid, option: u8, rk: f64, min_r_kern: f64, rho: f64, vel_mag_min: f64) -> [f64; 3] {
    let pts = SphPoints {
        x: inp.x,
        y: inp.y,
        z: inp.z,
        m: inp.m,
    };
    let u = [inp.ux[k], inp.uy[k], inp.uz[k]];
    force_at(
        k,
        &pts,
        grid,
        &Kernel::new(rk, min_r_kern),
        option,
        inp.g3[k],
        inp.n[k],
        u,
        rho,
        vel_mag_min,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pseudo-random points in a 12 m square around the origin, masses 50-150 kg.
    fn points(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut s = 7u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut v = (vec![], vec![], vec![], vec![]);
        for _ in 0..n {
            v.0.push(12.0 * r() - 6.0);
            v.1.push(12.0 * r() - 6.0);
            v.2.push(3.0 * r());
            v.3.push(50.0 + 100.0 * r());
        }
        v
    }

    /// The vector sum equals the portable one bit for bit (every band length
    /// 0..40, so every remainder of a group), and both agree with the f64
    /// formula to single precision.
    #[test]
    fn band_sums_are_the_same_bits_on_every_path_and_close_to_f64() {
        let (x, y, z, m) = points(40);
        let pts = SphPoints {
            x: &x,
            y: &y,
            z: &z,
            m: &m,
        };
        let kn = Kernel::new(5.0, 0.001);
        let k32 = Kernel32::of(&kn);
        let pk = [0.3, -0.2, 1.0];
        for n in 0..=40 {
            let portable = band::<true>(&pts, 0..n, pk, &k32, [[0.0; LANES]; 3]);
            #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
            {
                let mut v = avx2::zero();
                avx2::band::<true>(&pts, 0..n, &avx2::consts(pk, &k32), &mut v);
                let vec = avx2::lanes(&v);
                for c in 0..3 {
                    for l in 0..LANES {
                        assert_eq!(vec[c][l].to_bits(), portable[c][l].to_bits(), "n {n} comp {c} lane {l}");
                    }
                }
            }
            // reference in f64
            let mut exact = [0.0f64; 3];
            let mut scale = 0.0f64;
            for l in 0..n {
                let d3 = [x[l] - pk[0], y[l] - pk[1], z[l] - pk[2]];
                let d2 = d3[0] * d3[0] + d3[1] * d3[1] + d3[2] * d3[2];
                if d2 < 25.0 {
                    let d = d2.sqrt().max(0.005);
                    let c = m[l] * kn.dfac * (5.0 - d) * (5.0 - d) / d;
                    for q in 0..3 {
                        exact[q] += c * d3[q];
                    }
                    scale += (c * d).abs();
                }
            }
            for q in 0..3 {
                let got: f64 = portable[q].iter().sum();
                assert!(
                    (got - exact[q]).abs() <= 1e-6 * scale.max(1e-30),
                    "n {n} comp {q}: {got} vs {}",
                    exact[q]
                );
            }
        }
    }
}
