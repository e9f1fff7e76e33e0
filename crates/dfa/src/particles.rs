//! Struct-of-arrays particle store (model.md §3).

use crate::neighbours::SharedSlice;
use rayon::prelude::*;

/// All particle state, one `Vec` per quantity; index `k` is one particle.
/// Positions are local (lower-left cell centre = origin).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// x position, local coordinates \[m\]
    pub x: Vec<f64>,
    /// y position, local coordinates \[m\]
    pub y: Vec<f64>,
    /// elevation \[m\]
    pub z: Vec<f64>,
    /// velocity, x component [m/s]
    pub ux: Vec<f64>,
    /// velocity, y component [m/s]
    pub uy: Vec<f64>,
    /// velocity, z component [m/s]
    pub uz: Vec<f64>,
    /// mass \[kg\]
    pub m: Vec<f64>,
    /// flow thickness at the particle \[m\]
    pub h: Vec<f64>,
    /// unique particle ids (the key of the per-id tables below)
    pub id: Vec<u32>,
    /// per id: the id of the particle it split from (its own id if none) [`Particles::parent`]
    parent_of: Vec<u32>,
    /// per id: elevation at release (for the travel angle) \[m\] [`Particles::z0`]
    z0_of: Vec<f64>,
    /// travelled horizontal distance \[m\]
    pub s_xy: Vec<f64>,
    /// travelled 3-D distance \[m\]
    pub l_xyz: Vec<f64>,
}

/// What the field scatter reads of the particles: positions, masses and
/// velocities (so that the other arrays can be permuted meanwhile).
#[derive(Clone, Copy)]
pub struct ScatterCols<'a> {
    /// x positions \[m\]
    pub x: &'a [f64],
    /// y positions \[m\]
    pub y: &'a [f64],
    /// masses \[kg\]
    pub m: &'a [f64],
    /// velocities, x [m/s]
    pub ux: &'a [f64],
    /// velocities, y [m/s]
    pub uy: &'a [f64],
    /// velocities, z [m/s]
    pub uz: &'a [f64],
}

impl ScatterCols<'_> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// The arrays of [`Particles`] the field scatter does not read, borrowed
/// apart from the ones it reads ([`Particles::split_for_scatter`]); not `h`,
/// which the solver interpolates again after the sort instead of permuting it.
pub struct ColdCols<'a> {
    z: &'a mut Vec<f64>,
    s_xy: &'a mut Vec<f64>,
    l_xyz: &'a mut Vec<f64>,
    id: &'a mut Vec<u32>,
}

impl ColdCols<'_> {
    /// The first part of [`Particles::permute`]: these arrays.
    pub fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch) {
        let PermuteScratch { f, u } = scratch;
        let [a, b, c] = f;
        let [ua] = u;
        // the release elevation and the parent are kept per id: not moved
        gather_region(
            perm,
            [&mut *self.z, &mut *self.s_xy, &mut *self.l_xyz],
            [&mut *a, &mut *b, &mut *c],
            [&mut *self.id],
            [ua],
            streaming(),
        );
    }
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// The arrays the field scatter reads, and the others apart (mutable).
    pub fn split_for_scatter(&mut self) -> (ScatterCols<'_>, ColdCols<'_>) {
        let Particles {
            x,
            y,
            z,
            ux,
            uy,
            uz,
            m,
            id,
            s_xy,
            l_xyz,
            ..
        } = self;
        (ScatterCols { x, y, m, ux, uy, uz }, ColdCols { z, s_xy, l_xyz, id })
    }

    /// The arrays the field scatter reads.
    pub fn scatter_cols(&self) -> ScatterCols<'_> {
        ScatterCols {
            x: &self.x,
            y: &self.y,
            m: &self.m,
            ux: &self.ux,
            uy: &self.uy,
            uz: &self.uz,
        }
    }

    /// Total mass \[kg\], a deterministic sum ([`crate::sum_fixed`]).
    pub fn total_mass(&self) -> f64 {
        crate::sum::sum_fixed(&self.m)
    }
    /// The per-particle f64 arrays and the ids, each as long as the particles.
    pub(crate) fn arrays(&mut self) -> ([&mut Vec<f64>; 10], &mut Vec<u32>) {
        let Particles {
            x,
            y,
            z,
            ux,
            uy,
            uz,
            m,
            h,
            s_xy,
            l_xyz,
            id,
            ..
        } = self;
        ([x, y, z, ux, uy, uz, m, h, s_xy, l_xyz], id)
    }

    /// Give back the spare capacity of every array (after placement by `push`).
    pub fn shrink_to_fit(&mut self) {
        self.arrays().0.into_iter().for_each(|v| v.shrink_to_fit());
        self.id.shrink_to_fit();
        self.parent_of.shrink_to_fit();
        self.z0_of.shrink_to_fit();
    }

    /// Append one particle at rest.
    pub fn push(&mut self, x: f64, y: f64, z: f64, m: f64, h: f64, id: u32) {
        // a sixteenth more room in a full array (`grow.rs`), not twice as much (each array
        // on its own: the permutation swaps them with buffers of other capacities)
        self.arrays().0.into_iter().for_each(|v| crate::grow::reserve(v, 1));
        crate::grow::reserve(&mut self.id, 1);
        self.x.push(x);
        self.y.push(y);
        self.z.push(z);
        self.ux.push(0.0);
        self.uy.push(0.0);
        self.uz.push(0.0);
        self.m.push(m);
        self.h.push(h);
        self.id.push(id);
        let i = id as usize;
        if self.z0_of.len() <= i {
            crate::grow::resize(&mut self.z0_of, i + 1, f64::NAN);
            crate::grow::resize(&mut self.parent_of, i + 1, u32::MAX);
        }
        debug_assert!(self.parent_of[i] == u32::MAX, "particle id {id} given twice");
        self.parent_of[i] = id;
        self.z0_of[i] = z;
        self.s_xy.push(0.0);
        self.l_xyz.push(0.0);
    }

    /// Elevation at release of particle `k` (of the particle it split from) \[m\].
    #[inline]
    pub fn z0(&self, k: usize) -> f64 {
        self.z0_of[self.id[k] as usize]
    }

    /// Id of the particle `k` split from (its own id if it did not).
    #[inline]
    pub fn parent(&self, k: usize) -> u32 {
        self.parent_of[self.id[k] as usize]
    }

    /// Particle `k` (just added by a split of `from`) inherits its parent id and release elevation.
    pub fn split_from(&mut self, k: usize, from: usize) {
        let (i, f) = (self.id[k] as usize, self.id[from] as usize);
        self.parent_of[i] = self.id[from];
        self.z0_of[i] = self.z0_of[f];
    }

    /// Reorder: `new[k] = old[perm[k]]`, for every array (the solver runs the parts
    /// itself, without `h`: [`Particles::split_for_scatter`]). The arrays are
    /// gathered in parallel passes over chunks of `perm`, three arrays
    /// per pass into the three buffers of `scratch` (28 bytes per particle
    /// with the id buffer; not a second copy of the store); a plain copy,
    /// so the result does not depend on the thread count. Serial when there
    /// are too few particles to be worth waking another thread.
    pub fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch) {
        debug_assert_eq!(perm.len(), self.len());
        self.split_for_scatter().1.permute(perm, scratch);
        gather_region(perm, [&mut self.h], [&mut scratch.f[0]], [], [], false);
        self.permute_scatter_cols(perm, scratch);
    }

    /// The second part of [`Particles::permute`]: the arrays the field scatter
    /// reads (with [`ColdCols::permute`], in either order, this is `permute`
    /// without `h`).
    pub fn permute_scatter_cols(&mut self, perm: &[u32], scratch: &mut PermuteScratch) {
        let [a, b, c] = &mut scratch.f;
        gather_region(
            perm,
            [&mut self.x, &mut self.y, &mut self.m],
            [&mut *a, &mut *b, &mut *c],
            [],
            [],
            streaming(),
        );
        gather_region(perm, [&mut self.ux, &mut self.uy, &mut self.uz], [a, b, c], [], [], streaming());
    }

    /// Keep only the particles with `keep[k]`, preserving order. The particles before the
    /// first one dropped stay where they are; the arrays are compacted in parallel (one task
    /// per array) from 8 192 particles on: the same result, the removal of a few particles
    /// per step (a flow leaving the DEM) no longer costs a serial pass over every array.
    pub fn retain(&mut self, keep: &[bool]) {
        let n = self.len();
        assert!(keep.len() >= n, "retain: {} flags for {} particles", keep.len(), n);
        let Some(first) = keep[..n].iter().position(|&k| !k) else {
            return;
        };
        let (f64s, id) = self.arrays();
        if n >= PERMUTE_PAR_MIN {
            rayon::join(
                || f64s.into_par_iter().for_each(|v| retain_from(v, keep, first)),
                || retain_from(id, keep, first),
            );
        } else {
            f64s.into_iter().for_each(|v| retain_from(v, keep, first));
            retain_from(id, keep, first);
        }
    }
}

/// Keep `v[k]` where `keep[k]`, in order, given that `v[..first]` are all kept.
fn retain_from<T: Copy>(v: &mut Vec<T>, keep: &[bool], first: usize) {
    let n = v.len();
    let (keep, mut j) = (&keep[..n], first);
    for k in first..n {
        // branch-free: every element is written, the write index moves on where kept
        v[j] = v[k];
        j += keep[k] as usize;
    }
    v.truncate(j);
}

/// Fewest particles for the parallel permutation.
const PERMUTE_PAR_MIN: usize = 8192;

/// Scratch buffers of [`Particles::permute`], reused between steps.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch {
    f: [Vec<f64>; 3],
    u: [Vec<u32>; 1],
}

impl PermuteScratch {
    /// The three free `f64` buffers and the `u32` one at least `n` long (each grows on its own).
    fn size_free(&mut self, n: usize) {
        for v in &mut self.f {
            if v.len() < n {
                crate::grow::resize(v, n, 0.0);
            }
        }
        let u = &mut self.u[0];
        if u.len() < n {
            crate::grow::resize(u, n, 0);
        }
    }

    /// A `u32` buffer that holds nothing between permutations (the sort's keys).
    pub fn free_u32(&mut self) -> &mut Vec<u32> {
        &mut self.u[0]
    }

    /// Seven `f32` arrays of `n` elements in the three `f64` buffers and the `u32` one, which
    /// hold nothing between permutations (the solver keeps the single-precision copies of the
    /// SPH points there, `pressure::sph::SphPoints32`, and their gradient sums,
    /// `pressure::sph::GradSums`: no memory of their own).
    pub fn free_f32x7(&mut self, n: usize) -> [&mut [f32]; 7] {
        self.size_free(n);
        let [a, b, c] = &mut self.f;
        let u = &mut self.u[0];
        let (a0, a1) = bytemuck::cast_slice_mut::<f64, f32>(&mut a[..n]).split_at_mut(n);
        let (b0, b1) = bytemuck::cast_slice_mut::<f64, f32>(&mut b[..n]).split_at_mut(n);
        let (c0, c1) = bytemuck::cast_slice_mut::<f64, f32>(&mut c[..n]).split_at_mut(n);
        let u0 = bytemuck::cast_slice_mut::<u32, f32>(&mut u[..n]);
        [a0, a1, b0, b1, c0, c1, u0]
    }

    /// Two `f64` arrays and one `u32` array of `n` elements in the buffers of
    /// [`PermuteScratch::free_f32x7`], which hold nothing between permutations (the solver
    /// keeps the mass exchange demands there between its forces pass and the exchange, before
    /// the SPH copies take the buffers: no memory of their own). What they held is left in
    /// them (every element is written before it is read).
    pub fn free_f64x2_u32(&mut self, n: usize) -> ([&mut [f64]; 2], &mut [u32]) {
        let (d, cell, _) = self.free_f64x2_u32x2(n);
        (d, cell)
    }

    /// [`PermuteScratch::free_f64x2_u32`] and the third `f64` buffer as `n` more `u32`
    /// (the mass exchange's list of the particles that demand: no memory of its own).
    pub fn free_f64x2_u32x2(&mut self, n: usize) -> ([&mut [f64]; 2], &mut [u32], &mut [u32]) {
        self.size_free(n);
        let [a, b, c] = &mut self.f;
        let u = &mut self.u[0];
        let list = &mut bytemuck::cast_slice_mut::<f64, u32>(&mut c[..n])[..n];
        ([&mut a[..n], &mut b[..n]], &mut u[..n], list)
    }
}

/// Whether the permutation writes past the caches ([`gather_region`]): with more than one
/// thread (a store into a line another core has read waits for that core, a non-temporal
/// store does not: avaAlr's permutation on two threads 0.35 -> 0.17 s, the simulation -3.6 %;
/// on one thread no gain, the next stage reads the particles back from memory).
fn streaming() -> bool {
    rayon::current_num_threads() > 1
}

/// Gather `cols` and `ucols` through `perm` into their buffers in one
/// parallel pass and swap each array with its buffer. With `nt` the f64
/// gathers write by non-temporal stores (x86-64; the same values, then a
/// store fence; see [`streaming`]).
fn gather_region<const F: usize, const U: usize>(
    perm: &[u32],
    cols: [&mut Vec<f64>; F],
    bufs: [&mut Vec<f64>; F],
    ucols: [&mut Vec<u32>; U],
    ubufs: [&mut Vec<u32>; U],
    nt: bool,
) {
    let n = perm.len();
    // non-temporal stores on x86-64 only (elsewhere plain ones)
    let nt = nt && cfg!(target_arch = "x86_64");
    let par = n >= PERMUTE_PAR_MIN;
    // chunks: a few per thread (a copy: the result does not depend on their size)
    let ch = if par {
        n.div_ceil(4 * rayon::current_num_threads()).max(1024)
    } else {
        n.max(1)
    };
    // every source has n elements: with all indices below n the gathers need no bounds checks
    assert!(
        perm.iter().fold(0u32, |a, &q| a.max(q)) < n as u32 || n == 0,
        "permutation index out of range"
    );
    assert!(
        cols.iter().all(|c| c.len() == n) && ucols.iter().all(|c| c.len() == n),
        "arrays of unequal length"
    );
    let nch = n.div_ceil(ch);
    let mut bufs = bufs;
    let mut ubufs = ubufs;
    {
        for v in bufs.iter_mut() {
            crate::grow::resize(v, n, 0.0);
        }
        for v in ubufs.iter_mut() {
            crate::grow::resize(v, n, 0);
        }
        let d: [SharedSlice<f64>; F] = std::array::from_fn(|i| SharedSlice::new(&mut bufs[i][..]));
        let du: [SharedSlice<u32>; U] = std::array::from_fn(|i| SharedSlice::new(&mut ubufs[i][..]));
        let srcs: [&[f64]; F] = std::array::from_fn(|i| &cols[i][..]);
        let usrcs: [&[u32]; U] = std::array::from_fn(|i| &ucols[i][..]);
        let gather = |c: usize| {
            let r = c * ch..((c + 1) * ch).min(n);
            let idx = &perm[r.clone()];
            // SAFETY: the chunks `r` are disjoint and inside every destination (all of length n);
            // every index q < n, the length of every source (asserted above); a non-temporal
            // store writes one aligned f64 of the destination like a plain one
            unsafe {
                for (s, o) in srcs.iter().zip(&d) {
                    if nt {
                        #[cfg(target_arch = "x86_64")]
                        for (v, &q) in o.slice(r.clone()).iter_mut().zip(idx) {
                            std::arch::x86_64::_mm_stream_si64(v as *mut f64 as *mut i64, s.get_unchecked(q as usize).to_bits() as i64);
                        }
                    } else {
                        for (v, &q) in o.slice(r.clone()).iter_mut().zip(idx) {
                            *v = *s.get_unchecked(q as usize);
                        }
                    }
                }
                for (s, o) in usrcs.iter().zip(&du) {
                    for (v, &q) in o.slice(r.clone()).iter_mut().zip(idx) {
                        *v = *s.get_unchecked(q as usize);
                    }
                }
            }
        };
        let gather = |c: usize| {
            gather(c);
            // the non-temporal stores ordered before whatever reads the chunk after the join
            #[cfg(target_arch = "x86_64")]
            if nt {
                // SAFETY: a store fence, no memory access of its own
                unsafe { std::arch::x86_64::_mm_sfence() };
            }
        };
        if par {
            (0..nch).into_par_iter().for_each(gather);
        } else {
            (0..nch).for_each(gather);
        }
    }
    for (c, b) in cols.into_iter().zip(bufs) {
        std::mem::swap(c, b);
    }
    for (c, b) in ucols.into_iter().zip(ubufs) {
        std::mem::swap(c, b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` particles whose arrays hold multiples of their index `k`: x, y, z, m, h = 1..5 k,
    /// ux, uy, uz, s_xy, l_xyz = 6..10 k, id k.
    fn numbered(n: usize) -> Particles {
        let mut p = Particles::default();
        for k in 0..n {
            let v = k as f64;
            p.push(v, 2.0 * v, 3.0 * v, 4.0 * v, 5.0 * v, k as u32);
            p.ux[k] = 6.0 * v;
            p.uy[k] = 7.0 * v;
            p.uz[k] = 8.0 * v;
            p.s_xy[k] = 9.0 * v;
            p.l_xyz[k] = 10.0 * v;
        }
        p
    }

    /// Every array follows the permutation, serial and parallel sizes alike.
    #[test]
    fn permute_moves_every_array() {
        for n in [5usize, 9000, 20000] {
            let mut p = numbered(n);
            for k in (1..n).step_by(2) {
                p.split_from(k, k - 1);
            }
            // a permutation with long and short cycles
            let perm: Vec<u32> = (0..n).map(|k| ((k * 7 + 3) % n) as u32).collect();
            assert!(n % 7 != 0);
            {
                let mut q = p.clone();
                q.permute(&perm, &mut PermuteScratch::default());
                for k in 0..n {
                    let o = perm[k] as usize;
                    let v = o as f64;
                    assert_eq!(
                        [
                            q.x[k],
                            q.y[k],
                            q.z[k],
                            q.ux[k],
                            q.uy[k],
                            q.uz[k],
                            q.m[k],
                            q.z0(k),
                            q.s_xy[k],
                            q.l_xyz[k]
                        ],
                        [
                            v,
                            2.0 * v,
                            3.0 * v,
                            6.0 * v,
                            7.0 * v,
                            8.0 * v,
                            4.0 * v,
                            3.0 * (o - o % 2) as f64,
                            9.0 * v,
                            10.0 * v
                        ]
                    );
                    // an odd particle o split from o - 1: its parent and release elevation
                    assert_eq!((q.id[k], q.parent(k)), (o as u32, (o - o % 2) as u32));
                    assert_eq!(q.h[k], 5.0 * v);
                }
            }
        }
    }

    /// `retain` keeps the flagged particles of every array in order, for serial and parallel
    /// sizes, nothing or everything dropped, and the first or the last particle dropped.
    #[test]
    fn retain_keeps_flagged_particles_in_order() {
        for n in [0usize, 1, 7, 9000, 20000] {
            let p = numbered(n);
            let patterns: [&dyn Fn(usize) -> bool; 5] = [&|_| true, &|_| false, &|k| k != 0, &|k| k + 1 != n, &|k| {
                (k * 2_654_435_761) % 97 > 3
            }];
            for keep_fn in patterns {
                let keep: Vec<bool> = (0..n).map(keep_fn).collect();
                let mut q = p.clone();
                q.retain(&keep);
                let kept: Vec<usize> = (0..n).filter(|&k| keep[k]).collect();
                assert_eq!(q.len(), kept.len());
                for (j, &k) in kept.iter().enumerate() {
                    let v = k as f64;
                    let got = [
                        q.x[j], q.y[j], q.z[j], q.m[j], q.h[j], q.ux[j], q.uy[j], q.uz[j], q.s_xy[j], q.l_xyz[j],
                    ];
                    assert_eq!(
                        got,
                        [v, 2.0 * v, 3.0 * v, 4.0 * v, 5.0 * v, 6.0 * v, 7.0 * v, 8.0 * v, 9.0 * v, 10.0 * v]
                    );
                    assert_eq!(q.id[j], k as u32);
                }
                for a in [&q.y, &q.z, &q.ux, &q.uy, &q.uz, &q.m, &q.h, &q.s_xy, &q.l_xyz] {
                    assert_eq!(a.len(), kept.len());
                }
            }
        }
    }
}
