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

/// Candidates summed side by side (one AVX2 vector of f64).
const LANES: usize = 4;
/// Partial sums per lane of the three components.
type Acc = [[f64; LANES]; 3];

/// One group of [`LANES`] candidates: adds `m_l dW/dr / r (x_l - x_k)` to
/// the lane sums. The particle itself (and any coincident one) has
/// dx = dy = dz = 0 and adds nothing; a candidate outside r_k adds zero
/// (branch-free on whole arrays, so the group becomes vector instructions).
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn group<const THREE_D: bool>(
    xq: [f64; LANES],
    yq: [f64; LANES],
    zq: [f64; LANES],
    mq: [f64; LANES],
    pk: [f64; 3],
    kn: &Kernel,
    mut acc: Acc,
) -> Acc {
    let mut dx = [0.0; LANES];
    let mut dy = [0.0; LANES];
    let mut dz = [0.0; LANES];
    let mut c = [0.0; LANES];
    for l in 0..LANES {
        dx[l] = xq[l] - pk[0];
        dy[l] = yq[l] - pk[1];
        dz[l] = if THREE_D { zq[l] - pk[2] } else { 0.0 };
    }
    for l in 0..LANES {
        let d2 = dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l];
        let d = d2.sqrt().max(kn.rmin);
        let hr = kn.rk - d;
        c[l] = if d2 < kn.rk2 { mq[l] * kn.dfac * hr * hr / d } else { 0.0 };
    }
    for l in 0..LANES {
        acc[0][l] += c[l] * dx[l];
        acc[1][l] += c[l] * dy[l];
        if THREE_D {
            acc[2][l] += c[l] * dz[l];
        }
    }
    acc
}

/// Sum over one contiguous band of candidates `r` (options 1 and 2); the
/// last, partial group is padded with massless points beyond r_k.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn band<const THREE_D: bool>(pts: &SphPoints, r: std::ops::Range<usize>, pk: [f64; 3], kn: &Kernel, mut acc: Acc) -> Acc {
    // contiguous slices of the sorted arrays: no bounds checks in the loop
    let (xs, ys, zs, ms) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], &pts.m[r]);
    let n = xs.len();
    let n4 = n - n % LANES;
    let arr = |v: &[f64]| -> [f64; LANES] { [v[0], v[1], v[2], v[3]] };
    let mut q = 0;
    while q < n4 {
        let e = q + LANES;
        acc = group::<THREE_D>(arr(&xs[q..e]), arr(&ys[q..e]), arr(&zs[q..e]), arr(&ms[q..e]), pk, kn, acc);
        q = e;
    }
    if n4 < n {
        let far = pk[0] + 2.0 * kn.rk;
        let (mut xq, mut yq, mut zq, mut mq) = ([far; LANES], [pk[1]; LANES], [pk[2]; LANES], [0.0; LANES]);
        for l in 0..n - n4 {
            (xq[l], yq[l], zq[l], mq[l]) = (xs[n4 + l], ys[n4 + l], zs[n4 + l], ms[n4 + l]);
        }
        acc = group::<THREE_D>(xq, yq, zq, mq, pk, kn, acc);
    }
    acc
}

/// AVX2 version of [`group`] and [`band`]: the same operations lane by lane
/// (IEEE add, mul, div, sqrt, max; no FMA), so it gives the same bits as
/// the portable code.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{Kernel, SphPoints, LANES};
    use std::arch::x86_64::*;

    pub type VAcc = [__m256d; 3];

    #[inline(always)]
    fn load(v: &[f64]) -> __m256d {
        let v: &[f64; LANES] = v.try_into().expect("a group has LANES candidates");
        // SAFETY: `v` holds LANES = 4 f64 (checked above); unaligned load
        unsafe { _mm256_loadu_pd(v.as_ptr()) }
    }

    #[inline(always)]
    fn group<const THREE_D: bool>(x: __m256d, y: __m256d, z: __m256d, m: __m256d, pk: [__m256d; 3], kn: [__m256d; 4], acc: &mut VAcc) {
        // SAFETY: AVX2 is enabled for this build; all lanes are used
        let all = unsafe { _mm256_castsi256_pd(_mm256_set1_epi64x(-1)) };
        group_masked::<THREE_D>(x, y, z, m, all, pk, kn, acc)
    }

    /// [`group`] with only the lanes of `lanes` (all bits set) taking part:
    /// the others add an exact zero, as the far, massless padding of the
    /// portable version does.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn group_masked<const THREE_D: bool>(
        x: __m256d,
        y: __m256d,
        z: __m256d,
        m: __m256d,
        lanes: __m256d,
        pk: [__m256d; 3],
        kn: [__m256d; 4],
        acc: &mut VAcc,
    ) {
        let [rk, rk2, rmin, dfac] = kn;
        // SAFETY: AVX2 is enabled for this build (cfg above); pure register arithmetic
        unsafe {
            let dx = _mm256_sub_pd(x, pk[0]);
            let dy = _mm256_sub_pd(y, pk[1]);
            let dz = if THREE_D { _mm256_sub_pd(z, pk[2]) } else { _mm256_setzero_pd() };
            let d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
            // max(sqrt(d2), rmin): sqrt(d2) is never NaN for finite positions
            let d = _mm256_max_pd(_mm256_sqrt_pd(d2), rmin);
            let hr = _mm256_sub_pd(rk, d);
            let c = _mm256_div_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(m, dfac), hr), hr), d);
            let inside = _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, rk2), lanes);
            let c = _mm256_and_pd(c, inside);
            acc[0] = _mm256_add_pd(acc[0], _mm256_mul_pd(c, dx));
            acc[1] = _mm256_add_pd(acc[1], _mm256_mul_pd(c, dy));
            if THREE_D {
                acc[2] = _mm256_add_pd(acc[2], _mm256_mul_pd(c, dz));
            }
        }
    }

    #[inline(always)]
    pub fn band<const THREE_D: bool>(pts: &SphPoints, r: std::ops::Range<usize>, pk3: [f64; 3], kn: &Kernel, acc: &mut VAcc) {
        let (xs, ys, zs, ms) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], &pts.m[r]);
        // SAFETY: AVX2 is enabled for this build; broadcasts only
        let (pk, knv) = unsafe {
            (
                [_mm256_set1_pd(pk3[0]), _mm256_set1_pd(pk3[1]), _mm256_set1_pd(pk3[2])],
                [
                    _mm256_set1_pd(kn.rk),
                    _mm256_set1_pd(kn.rk2),
                    _mm256_set1_pd(kn.rmin),
                    _mm256_set1_pd(kn.dfac),
                ],
            )
        };
        let n = xs.len();
        let n4 = n - n % LANES;
        let mut q = 0;
        while q < n4 {
            let e = q + LANES;
            group::<THREE_D>(load(&xs[q..e]), load(&ys[q..e]), load(&zs[q..e]), load(&ms[q..e]), pk, knv, acc);
            q = e;
        }
        if n4 < n {
            // the last 1-3 candidates by masked loads (masked-off lanes read nothing and are 0)
            let rem = n - n4;
            debug_assert!(rem < LANES);
            let on = |l: usize| if l < rem { -1i64 } else { 0 };
            // SAFETY: AVX2 is enabled; the mask enables only the lanes n4..n, inside the slices
            unsafe {
                let mask = _mm256_set_epi64x(on(3), on(2), on(1), on(0));
                let ld = |v: &[f64]| _mm256_maskload_pd(v.as_ptr().add(n4), mask);
                group_masked::<THREE_D>(ld(xs), ld(ys), ld(zs), ld(ms), _mm256_castsi256_pd(mask), pk, knv, acc);
            }
        }
    }

    #[inline(always)]
    pub fn zero() -> VAcc {
        // SAFETY: AVX2 is enabled for this build
        unsafe { [_mm256_setzero_pd(); 3] }
    }

    #[inline(always)]
    pub fn lanes(acc: &VAcc) -> [[f64; LANES]; 3] {
        let mut out = [[0.0; LANES]; 3];
        for c in 0..3 {
            // SAFETY: `out[c]` holds 4 f64; unaligned store
            unsafe { _mm256_storeu_pd(out[c].as_mut_ptr(), acc[c]) };
        }
        out
    }
}

/// `sum_l m_l dW/dr(r_kl) (x_l - x_k) / r_kl` (= -rho grad h) over the
/// neighbours of particle `k`, options 1 (horizontal) and 2 (3-D distances).
#[inline]
fn gradient_sum_xy<const THREE_D: bool>(k: usize, pts: &SphPoints, grid: &NeighbourGrid, kn: &Kernel) -> [f64; 3] {
    let pk = [pts.x[k], pts.y[k], pts.z[k]];
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    let acc = {
        let mut v = avx2::zero();
        grid.for_each_near(pk[0], pk[1], |r| avx2::band::<THREE_D>(pts, r, pk, kn, &mut v));
        avx2::lanes(&v)
    };
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let acc = {
        let mut a: Acc = [[0.0; LANES]; 3];
        grid.for_each_near(pk[0], pk[1], |r| a = band::<THREE_D>(pts, r, pk, kn, a));
        a
    };
    let lanes = |a: [f64; LANES]| (a[0] + a[1]) + (a[2] + a[3]);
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
