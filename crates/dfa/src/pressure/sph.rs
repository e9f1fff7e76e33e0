//! SPH gradient of the flow thickness with the spiky kernel
//! `W(r) = 10/(pi r_k^5) (r_k - r)^3`, `dW/dr = -30/(pi r_k^5) (r_k - r)^2`
//! (model.md §4.7). Particles must be sorted by the neighbour grid.
//!
//! Options 1 and 2 read single-precision copies of the sorted positions (relative to an
//! origin near the flow) and masses ([`SphPoints32`]); their sums over each pair of
//! neighbours once are in `pairs.rs` (`GradSums`), and depend only on the particle order,
//! never on the thread count. Option 3 (the kernel in the tangent plane) sums per particle
//! over the f64 positions here.

use crate::neighbours::NeighbourGrid;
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
            (grid.i0 as f64 + (grid.ni / 2) as f64) * grid.cell,
            (grid.j0 as f64 + (grid.nj / 2) as f64) * grid.cell,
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
    /// distances below this are clamped (minRKern * r_k)
    rmin: f64,
    /// -30 / (pi r_k^5)
    dfac: f64,
}

impl Kernel {
    /// Distances below this are clamped \[m\].
    pub fn rmin(&self) -> f64 {
        self.rmin
    }

    /// The spiky kernel of radius `rk` \[m\]; distances below `min_r_kern rk` are clamped.
    pub fn new(rk: f64, min_r_kern: f64) -> Self {
        Kernel {
            rk,
            rmin: min_r_kern * rk,
            dfac: -30.0 / (std::f64::consts::PI * rk.powi(5)),
        }
    }
}

/// The same sum for option 3: the kernel is evaluated in the tangent plane in
/// flow / cross-flow axes (`n` unit normal, `u` velocity of particle `k`).
pub(crate) fn gradient_sum_tangent(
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The copies hold the positions relative to the origin (here ~520 m from the points)
    /// rounded once, and the mass times the kernel factor in f32.
    #[test]
    fn copies_are_the_positions_from_the_origin_rounded_once() {
        let mut s = 7u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let org = [2503.0, -1201.0, 1500.0];
        let off = [517.25, -211.5, 37.75];
        let pts: Vec<[f64; 4]> = (0..40)
            .map(|_| [12.0 * r() - 6.0, 12.0 * r() - 6.0, 3.0 * r(), 50.0 + 100.0 * r()])
            .collect();
        let w = |c: usize| pts.iter().map(|p| p[c] + org[c] + off[c]).collect::<Vec<_>>();
        let (xw, yw, zw) = (w(0), w(1), w(2));
        let m: Vec<f64> = pts.iter().map(|p| p[3]).collect();
        let mut b = vec![vec![0.0f32; 40]; 4];
        let [b0, b1, b2, b3] = &mut b[..] else { unreachable!() };
        let kn = Kernel::new(5.0, 0.001);
        let p32 = SphPoints32::fill(&xw, &yw, &zw, &m, &kn, org, [b0, b1, b2, b3]);
        for (l, p) in pts.iter().enumerate() {
            let err = [
                p32.x[l] as f64 - (p[0] + off[0]),
                p32.y[l] as f64 - (p[1] + off[1]),
                p32.z[l] as f64 - (p[2] + off[2]),
            ];
            assert!(err.iter().all(|e| e.abs() <= 3.1e-5), "point {l}: {err:?}");
            assert_eq!(p32.md[l], m[l] as f32 * kn.dfac as f32);
        }
    }
}
