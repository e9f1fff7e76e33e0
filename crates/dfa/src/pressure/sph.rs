//! SPH gradient of the flow thickness with the spiky kernel
//! `W(r) = 10/(pi r_k^5) (r_k - r)^3`, `dW/dr = -30/(pi r_k^5) (r_k - r)^2`
//! (model.md §4.7). Particles must be sorted by the neighbour grid.
//!
//! The neighbour sum of options 1 and 2 runs over contiguous slices of
//! single-precision copies of the sorted positions (relative to an origin near
//! the flow) and masses ([`SphPoints32`]) in groups of `LANES` (8) candidates with
//! one partial sum per lane (one AVX2 vector per group); the lanes are added in
//! f64 in a fixed order at the end, so the result depends only on the particle
//! order, never on the thread count.

use crate::neighbours::{NearBands, NeighbourGrid};
use lawine_terrain::{cross, normalize};

/// Inputs of the SPH force for one particle order.
pub struct SphInput<'a> {
    /// x positions \[m\]
    pub x: &'a [f64],
    /// y positions \[m\]
    pub y: &'a [f64],
    /// elevations \[m\]
    pub z: &'a [f64],
    /// velocities, x [m/s]
    pub ux: &'a [f64],
    /// velocities, y [m/s]
    pub uy: &'a [f64],
    /// velocities, z [m/s]
    pub uz: &'a [f64],
    /// masses \[kg\]
    pub m: &'a [f64],
    /// gravity used per particle (g or effective normal gravity)
    pub g3: &'a [f64],
    /// unit normal per particle (options 2 and 3)
    pub n: &'a [[f64; 3]],
}

/// Sorted particle positions and masses: what the neighbour sum reads.
#[derive(Clone, Copy)]
pub struct SphPoints<'a> {
    /// x positions \[m\]
    pub x: &'a [f64],
    /// y positions \[m\]
    pub y: &'a [f64],
    /// elevations \[m\]
    pub z: &'a [f64],
    /// masses \[kg\]
    pub m: &'a [f64],
}

/// The sorted particles' positions relative to an origin near the flow, and their
/// masses times the kernel factor, in single precision: what the neighbour sum of
/// options 1 and 2 reads (half the bytes of the f64 arrays, no conversions in the sum). Relative to an
/// origin inside the neighbour window the positions keep ~0.1 mm on a flow a few
/// kilometres wide (f32 has 24 bits), against kernel radii of metres; the
/// difference of two nearby f32 positions is exact.
#[derive(Clone, Copy)]
pub struct SphPoints32<'a> {
    /// x positions relative to the origin \[m\]
    pub x: &'a [f32],
    /// y positions relative to the origin \[m\]
    pub y: &'a [f32],
    /// elevations relative to the origin \[m\]
    pub z: &'a [f32],
    /// `m dW/dr` factor: the mass times the kernel's `-30 / (pi r_k^5)`, both rounded to f32
    /// and multiplied in f32 (the product the sum formed for every candidate before)
    pub md: &'a [f32],
}

impl<'a> SphPoints32<'a> {
    /// The origin of [`SphPoints32::fill`] for the current order: the middle of
    /// the neighbour window, and the elevation of the first particle.
    pub fn origin(grid: &NeighbourGrid, z: &[f64]) -> [f64; 3] {
        [
            (grid.i0 as f64 + (grid.ni / 2) as f64) * grid.rk,
            (grid.j0 as f64 + (grid.nj / 2) as f64) * grid.rk,
            z.first().copied().unwrap_or(0.0),
        ]
    }

    /// `(x - origin, y - origin, z - origin, m * dfac)` in single precision into `out`
    /// (each at least `x.len()` long; `dfac` is [`Kernel`]'s, `m` and it rounded to f32
    /// first), in parallel chunks: a map, so the result does not depend on the threads.
    #[allow(clippy::too_many_arguments)]
    pub fn fill(x: &[f64], y: &[f64], z: &[f64], m: &[f64], kn: &Kernel, origin: [f64; 3], out: [&'a mut [f32]; 4]) -> Self {
        let dfac = kn.dfac as f32;
        use rayon::prelude::*;
        let n = x.len();
        assert!(y.len() == n && z.len() == n && m.len() == n && out.iter().all(|o| o.len() >= n));
        let [ox, oy, oz, om] = out;
        let (ox, oy, oz, om) = (&mut ox[..n], &mut oy[..n], &mut oz[..n], &mut om[..n]);
        const CH: usize = 2048;
        (
            ox.par_chunks_mut(CH),
            oy.par_chunks_mut(CH),
            oz.par_chunks_mut(CH),
            om.par_chunks_mut(CH),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (ox, oy, oz, om))| {
                let r = c * CH..c * CH + ox.len();
                let (x, y, z, m) = (&x[r.clone()], &y[r.clone()], &z[r.clone()], &m[r]);
                for q in 0..ox.len() {
                    ox[q] = (x[q] - origin[0]) as f32;
                    oy[q] = (y[q] - origin[1]) as f32;
                    oz[q] = (z[q] - origin[2]) as f32;
                    om[q] = m[q] as f32 * dfac;
                }
            });
        SphPoints32 {
            x: ox,
            y: oy,
            z: oz,
            md: om,
        }
    }
}

/// Kernel constants of one run.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    /// kernel radius r_k \[m\]
    pub rk: f64,
    rk2: f64,
    /// distances below this are clamped (minRKern * r_k)
    rmin: f64,
    /// -30 / (pi r_k^5)
    dfac: f64,
}

impl Kernel {
    /// The spiky kernel of radius `rk` \[m\]; distances below `min_r_kern rk` are clamped.
    pub fn new(rk: f64, min_r_kern: f64) -> Self {
        Kernel {
            rk,
            rk2: rk * rk,
            rmin: min_r_kern * rk,
            dfac: -30.0 / (std::f64::consts::PI * rk.powi(5)),
        }
    }
}

/// Candidates per group: one AVX2 vector of eight f32.
const LANES: usize = 8;
/// Partial sums per lane of the three components.
type Acc = [[f32; LANES]; 3];

/// Kernel constants in single precision.
#[derive(Clone, Copy)]
struct Kernel32 {
    rk: f32,
    rk2: f32,
    rmin: f32,
}

impl Kernel32 {
    fn of(kn: &Kernel) -> Self {
        Kernel32 {
            rk: kn.rk as f32,
            rk2: kn.rk2 as f32,
            rmin: kn.rmin as f32,
        }
    }
}

/// One group of [`LANES`] candidates: adds `m_l dW/dr / r (x_l - x_k)` to the
/// lane sums, all in f32 (IEEE sub, mul, fused multiply-add, div, sqrt, max: the same
/// bits on every CPU). The particle itself (and any coincident one) has zero distances and adds
/// nothing; a candidate outside r_k adds zero.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn group<const THREE_D: bool>(
    xq: [f32; LANES],
    yq: [f32; LANES],
    zq: [f32; LANES],
    mq: [f32; LANES],
    pk: [f32; 3],
    kn: &Kernel32,
    mut acc: Acc,
) -> Acc {
    for l in 0..LANES {
        let dx = xq[l] - pk[0];
        let dy = yq[l] - pk[1];
        let dz = if THREE_D { zq[l] - pk[2] } else { 0.0 };
        // fused multiply-adds, as the AVX2 path (`mul_add` rounds once, in hardware or not)
        let d2 = dx.mul_add(dx, dy.mul_add(dy, dz * dz));
        let d = d2.sqrt().max(kn.rmin);
        let hr = kn.rk - d;
        // `mq` holds m * dfac (rounded as `mq * dfac` would be here)
        let c = if d2 < kn.rk2 { mq[l] * hr * hr / d } else { 0.0 };
        acc[0][l] = c.mul_add(dx, acc[0][l]);
        acc[1][l] = c.mul_add(dy, acc[1][l]);
        if THREE_D {
            acc[2][l] = c.mul_add(dz, acc[2][l]);
        }
    }
    acc
}

/// Sum over one contiguous band of candidates `r` (options 1 and 2); the
/// last, partial group is padded with massless points beyond r_k.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline(always)]
fn band<const THREE_D: bool>(pts: &SphPoints32, r: std::ops::Range<usize>, pk: [f32; 3], kn: &Kernel32, mut acc: Acc) -> Acc {
    // contiguous slices of the sorted arrays: no bounds checks in the loop
    let (xs, ys, zs, ms) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], &pts.md[r]);
    let n = xs.len();
    let n8 = n - n % LANES;
    let arr = |v: &[f32]| -> [f32; LANES] { v.try_into().expect("a group has LANES candidates") };
    let mut q = 0;
    while q < n8 {
        let e = q + LANES;
        acc = group::<THREE_D>(arr(&xs[q..e]), arr(&ys[q..e]), arr(&zs[q..e]), arr(&ms[q..e]), pk, kn, acc);
        q = e;
    }
    if n8 < n {
        let far = pk[0] + 2.0 * kn.rk;
        let (mut xq, mut yq, mut zq, mut mq) = ([far; LANES], [pk[1]; LANES], [pk[2]; LANES], [0.0; LANES]);
        for l in 0..n - n8 {
            (xq[l], yq[l], zq[l], mq[l]) = (xs[n8 + l], ys[n8 + l], zs[n8 + l], ms[n8 + l]);
        }
        acc = group::<THREE_D>(xq, yq, zq, mq, pk, kn, acc);
    }
    acc
}

/// AVX2 version of [`group`] and [`band`]: the same operations lane by lane
/// (the same fused multiply-adds), so it gives the same bits as the portable code.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{Kernel32, SphPoints32, LANES};
    use std::arch::x86_64::*;

    /// Partial sums of the three components.
    pub type VAcc = [__m256; 3];

    /// Eight f32 from `v[o..o + 8]`, the lanes of `mask` only (the others 0).
    ///
    /// # Safety
    /// `o + 8 <= v.len()`, or with a mask, every enabled lane lies inside `v`.
    #[inline(always)]
    unsafe fn load8(v: &[f32], o: usize, mask: Option<__m256i>) -> __m256 {
        debug_assert!(mask.is_some() || o + 8 <= v.len());
        // SAFETY: by the caller's contract; unaligned (masked) loads
        unsafe {
            match mask {
                None => _mm256_loadu_ps(v.as_ptr().add(o)),
                Some(m) => _mm256_maskload_ps(v.as_ptr().add(o), m),
            }
        }
    }

    /// One group of eight candidates from offset `o`; with `mask` only the
    /// enabled lanes take part, the others add an exact zero.
    #[inline(always)]
    fn group<const THREE_D: bool>(p: &SphPoints32, o: usize, mask: Option<__m256i>, c: &Consts, acc: &mut VAcc) {
        let [rk, rk2, rmin] = c.kn;
        // SAFETY: AVX2 is enabled for this build (cfg above); the caller passes `o + 8 <= len`
        // (all four slices have the same length) or a mask that enables only lanes inside them
        unsafe {
            let dx = _mm256_sub_ps(load8(p.x, o, mask), c.pk[0]);
            let dy = _mm256_sub_ps(load8(p.y, o, mask), c.pk[1]);
            let dz = if THREE_D {
                _mm256_sub_ps(load8(p.z, o, mask), c.pk[2])
            } else {
                _mm256_setzero_ps()
            };
            let fm = load8(p.md, o, mask);
            // fused multiply-adds (IEEE, one rounding each: the same bits as `f32::mul_add`)
            let d2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            // max(sqrt(d2), rmin): sqrt(d2) is never NaN for finite positions
            let d = _mm256_max_ps(_mm256_sqrt_ps(d2), rmin);
            let hr = _mm256_sub_ps(rk, d);
            // `fm` is m * dfac, formed once per step in the copies (the same product)
            let k = _mm256_div_ps(_mm256_mul_ps(_mm256_mul_ps(fm, hr), hr), d);
            let mut inside = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, rk2);
            if let Some(m) = mask {
                inside = _mm256_and_ps(inside, _mm256_castsi256_ps(m));
            }
            let k = _mm256_and_ps(k, inside);
            acc[0] = _mm256_fmadd_ps(k, dx, acc[0]);
            acc[1] = _mm256_fmadd_ps(k, dy, acc[1]);
            if THREE_D {
                acc[2] = _mm256_fmadd_ps(k, dz, acc[2]);
            }
        }
    }

    /// The broadcast constants of one particle's sum.
    #[derive(Clone, Copy)]
    pub struct Consts {
        pk: [__m256; 3],
        kn: [__m256; 3],
    }

    #[inline(always)]
    pub fn consts(pk: [f32; 3], kn: &Kernel32) -> Consts {
        // SAFETY: AVX2 is enabled for this build; broadcasts only
        unsafe {
            Consts {
                pk: [_mm256_set1_ps(pk[0]), _mm256_set1_ps(pk[1]), _mm256_set1_ps(pk[2])],
                kn: [_mm256_set1_ps(kn.rk), _mm256_set1_ps(kn.rk2), _mm256_set1_ps(kn.rmin)],
            }
        }
    }

    /// Lane masks of a last group of `rem` candidates (lanes `< rem` on).
    const TAIL: [[i32; LANES]; LANES] = {
        let mut t = [[0i32; LANES]; LANES];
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
    pub fn band<const THREE_D: bool>(pts: &SphPoints32, r: std::ops::Range<usize>, c: &Consts, acc: &mut VAcc) {
        let p = SphPoints32 {
            x: &pts.x[r.clone()],
            y: &pts.y[r.clone()],
            z: &pts.z[r.clone()],
            md: &pts.md[r],
        };
        // `group` reads the four slices at the same offsets
        assert!(p.y.len() == p.x.len() && p.z.len() == p.x.len() && p.md.len() == p.x.len());
        let n = p.x.len();
        let n8 = n - n % LANES;
        let mut q = 0;
        while q < n8 {
            group::<THREE_D>(&p, q, None, c, acc);
            q += LANES;
        }
        if n8 < n {
            // the last 1-7 candidates by masked loads (masked-off lanes read nothing and add 0)
            // SAFETY: AVX2 is enabled; a row of `TAIL` holds 8 i32; the mask enables only the
            // lanes n8..n, inside the slices
            let mask = unsafe { _mm256_loadu_si256(TAIL[n - n8].as_ptr() as *const __m256i) };
            group::<THREE_D>(&p, n8, Some(mask), c, acc);
        }
    }

    #[inline(always)]
    pub fn zero() -> VAcc {
        // SAFETY: AVX2 is enabled for this build
        unsafe { [_mm256_setzero_ps(); 3] }
    }

    #[inline(always)]
    pub fn lanes(acc: &VAcc) -> [[f32; LANES]; 3] {
        let mut out = [[0.0; LANES]; 3];
        for c in 0..3 {
            // SAFETY: `out[c]` holds 8 f32; an unaligned store
            unsafe { _mm256_storeu_ps(out[c].as_mut_ptr(), acc[c]) };
        }
        out
    }
}

/// `sum_l m_l dW/dr(r_kl) (x_l - x_k) / r_kl` (= -rho grad h) over the
/// neighbours of particle `k`, options 1 (horizontal) and 2 (3-D distances), from
/// the single-precision copies `p32`; `bands`: the row bands of its neighbour cells
/// ([`NeighbourGrid::near_bands`]).
#[inline]
fn gradient_sum_xy<const THREE_D: bool>(k: usize, bands: &[[u32; 2]], p32: &SphPoints32, kn: &Kernel) -> [f64; 3] {
    let pk = [p32.x[k], p32.y[k], p32.z[k]];
    let k32 = Kernel32::of(kn);
    let range = |b: &[u32; 2]| b[0] as usize..b[1] as usize;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    let acc = {
        let mut v = avx2::zero();
        let c = avx2::consts(pk, &k32);
        for b in bands {
            avx2::band::<THREE_D>(p32, range(b), &c, &mut v);
        }
        avx2::lanes(&v)
    };
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    let acc = {
        let mut a: Acc = [[0.0; LANES]; 3];
        for b in bands {
            a = band::<THREE_D>(p32, range(b), pk, &k32, a);
        }
        a
    };
    lane_sums(&acc)
}

/// The lanes of the partial sums added in f64 in a fixed order.
#[inline]
fn lane_sums(acc: &Acc) -> [f64; 3] {
    let lanes = |a: [f32; LANES]| {
        let a = a.map(f64::from);
        ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
    };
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

/// Force on particle `k` \[N\] for `sphOption` `option`, with its position and mass
/// `own = [x, y, m]` (f64; the position finds its neighbour cells), effective gravity
/// `g3`, unit normal `n` and velocity `u` (the last two for option 3). Options 1 and 2
/// read the neighbours in `p32`, option 3 in `pts` (the f64 arrays of all particles; it
/// panics without them). `near` keeps the neighbour bands of the last particle's cell
/// for the next (see [`NeighbourGrid::near_bands`]).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn force_at(
    k: usize,
    near: &mut NearBands,
    own: [f64; 3],
    pts: Option<&SphPoints>,
    p32: &SphPoints32,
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
        1 => gradient_sum_xy::<false>(k, grid.near_bands(own[0], own[1], near), p32, kn),
        2 => gradient_sum_xy::<true>(k, grid.near_bands(own[0], own[1], near), p32, kn),
        3 => gradient_sum_tangent(k, pts.expect("sphOption 3 reads the f64 positions"), grid, kn, n, u, vel_mag_min),
        _ => [0.0; 3],
    };
    let f = own[2] * g3 / rho;
    [s[0] * f, s[1] * f, s[2] * f]
}

/// Force on particle `k` \[N\]: `F = -m_k g_3 grad h_k` with
/// `grad h_k = (1/rho) sum_l m_l dW/dr(r_kl) (x_k - x_l)/r_kl`. Makes the
/// single-precision copies of all particles on every call (for tests; the solver
/// keeps them per step and calls [`force_at`]).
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
    let n = inp.x.len();
    let mut b = vec![0.0f32; 4 * n];
    let (b0, r) = b.split_at_mut(n);
    let (b1, r) = r.split_at_mut(n);
    let (b2, b3) = r.split_at_mut(n);
    let kn = Kernel::new(rk, min_r_kern);
    let p32 = SphPoints32::fill(inp.x, inp.y, inp.z, inp.m, &kn, SphPoints32::origin(grid, inp.z), [b0, b1, b2, b3]);
    force_at(
        k,
        &mut NearBands::default(),
        [inp.x[k], inp.y[k], inp.m[k]],
        Some(&pts),
        &p32,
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
    /// 0..40, so every remainder of a group; options 1 and 2), and both agree with
    /// the f64 formula on the same coordinates to single precision; the copies hold
    /// the positions relative to the origin (here ~520 m from the points) rounded once.
    #[test]
    fn band_sums_are_the_same_bits_on_every_path_and_close_to_f64() {
        let (x, y, z, m) = points(40);
        let org = [2503.0, -1201.0, 1500.0];
        let off = [517.25, -211.5, 37.75];
        let w = |v: &[f64], c: usize| v.iter().map(|a| a + org[c] + off[c]).collect::<Vec<_>>();
        let (xw, yw, zw) = (w(&x, 0), w(&y, 1), w(&z, 2));
        let mut b = vec![0.0f32; 160];
        let (b0, r) = b.split_at_mut(40);
        let (b1, r) = r.split_at_mut(40);
        let (b2, b3) = r.split_at_mut(40);
        let kn = Kernel::new(5.0, 0.001);
        let p32 = SphPoints32::fill(&xw, &yw, &zw, &m, &kn, org, [b0, b1, b2, b3]);
        let pk = [0.3, -0.2, 1.0];
        let pk32 = [(pk[0] + off[0]) as f32, (pk[1] + off[1]) as f32, (pk[2] + off[2]) as f32];
        // the copies are the positions relative to the origin, rounded once (half an ulp of ~520 m)
        for l in 0..40 {
            let err = [
                p32.x[l] as f64 - (x[l] + off[0]),
                p32.y[l] as f64 - (y[l] + off[1]),
                p32.z[l] as f64 - (z[l] + off[2]),
            ];
            assert!(err.iter().all(|e| e.abs() <= 3.1e-5), "point {l}: {err:?}");
            assert_eq!(p32.md[l], m[l] as f32 * kn.dfac as f32);
        }
        check_bands::<false>(&p32, pk32, &kn);
        check_bands::<true>(&p32, pk32, &kn);
    }

    /// [`band`] against the AVX2 path (the same bits) and against the f64 formula on the
    /// same coordinates, for every band length 0..40 (every remainder of a group).
    fn check_bands<const THREE_D: bool>(p32: &SphPoints32, pk32: [f32; 3], kn: &Kernel) {
        let k32 = Kernel32::of(kn);
        for n in 0..=40 {
            let portable = band::<THREE_D>(p32, 0..n, pk32, &k32, [[0.0; LANES]; 3]);
            #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
            {
                let mut v = avx2::zero();
                avx2::band::<THREE_D>(p32, 0..n, &avx2::consts(pk32, &k32), &mut v);
                let vec = avx2::lanes(&v);
                for c in 0..3 {
                    for l in 0..LANES {
                        assert_eq!(
                            vec[c][l].to_bits(),
                            portable[c][l].to_bits(),
                            "3-D {THREE_D} n {n} comp {c} lane {l}"
                        );
                    }
                }
            }
            // reference in f64 from the same (rounded) coordinates: the f32 arithmetic
            let mut exact = [0.0f64; 3];
            let mut scale = 0.0f64;
            for l in 0..n {
                let d3 = [
                    p32.x[l] as f64 - pk32[0] as f64,
                    p32.y[l] as f64 - pk32[1] as f64,
                    if THREE_D { p32.z[l] as f64 - pk32[2] as f64 } else { 0.0 },
                ];
                let d2 = d3[0] * d3[0] + d3[1] * d3[1] + d3[2] * d3[2];
                if d2 < 25.0 {
                    let d = d2.sqrt().max(0.005);
                    let c = p32.md[l] as f64 * (5.0 - d) * (5.0 - d) / d;
                    for q in 0..3 {
                        exact[q] += c * d3[q];
                    }
                    scale += (c * d).abs();
                }
            }
            let got = lane_sums(&portable);
            for q in 0..3 {
                let got = got[q];
                assert!(
                    (got - exact[q]).abs() <= 1e-5 * scale.max(1e-30),
                    "3-D {THREE_D} n {n} comp {q}: {got} vs {}",
                    exact[q]
                );
            }
        }
    }
}
