//! Step 8 of the time step (model.md §4.8): the new velocity (gravity, lateral pressure,
//! friction) and the centred position, the reprojection onto the terrain and of the
//! velocity into the tangent plane, the dams, and the removal of the particles that left
//! the DEM. The per-block kernel [`position_block`] is shared by the two-pass stage here
//! ([`Simulation::stage_position`]) and the one-pass step (`one_pass.rs`).

use crate::balance::{chunk_range, two_sided, Split};
use crate::ctx::{blocks, normalize_block, pos_chunk, BlockScratch, ForceOut, PassForces, StepCtx, StepSums, FORCE_BLOCK};
use crate::move_pre::move_pre_block;
use crate::neighbours::SharedSlice;
use crate::particles::Particles;
use crate::pressure::particle::pressure_ctx;
use crate::state::{step_ctx, Simulation};
use lawine_terrain::{cross, dot, norm, normalize};
use std::ops::Range;

impl Simulation {
    /// Step 8 (§4.8) in place, in fixed chunks of particles: new velocity and
    /// position, reprojection, dams; `keep` marks the particles still on the DEM. The chunk sums
    /// are added in chunk order (independent of the thread count).
    ///
    /// With `with_pressure`, step 7 too, block by block before the block moves: the lateral
    /// pressure force added to the block's forces (the two-pass step with mass exchange, where
    /// the pressure reads the masses after it; the same force as [`Simulation::stage_pressure`]
    /// from the same inputs, added the same way, one pass over the particles less). Only for a
    /// pressure that reads no neighbour that moves meanwhile (not sphOption 3: the copies of
    /// the positions are made before the pass).
    pub(crate) fn stage_position(&mut self, dt: f64, with_pressure: bool) -> StepSums {
        let ctx = step_ctx!(self, dt);
        let pp = &self.particles;
        // the pressure here passes no normal (below): never sphOption 3, the one that reads it
        assert!(!(with_pressure && self.pressure_reads_moving()), "sphOption 3 in the position pass");
        let press = with_pressure.then(|| pressure_ctx!(self, [&pp.x, &pp.y, &pp.z, &pp.m]));
        let dams = &self.dams;
        let PassForces { fo, g3 } = &mut self.pass;
        let g3s = &g3[..];
        // the pressure adds to the forces in place, each chunk to its own
        let fos = SharedSlice::new(&mut fo[..]);
        let n = self.particles.len();
        self.keep.clear();
        crate::grow::resize(&mut self.keep, n, true);
        let mut chunks = std::mem::take(&mut self.chunk_sums);
        // chunks of a size set by the particle count alone (the sums are per chunk)
        let pc = pos_chunk(n);
        let (m, parts) = move_arrays(&mut self.particles, &mut self.keep, pc);
        parts.run(&mut self.splits.position, &mut chunks, |ci, mut c| {
            let mut s = StepSums::default();
            let mut sc = BlockScratch::default();
            // SAFETY: `run` gives every chunk once, and the chunks are disjoint ranges
            let fo = unsafe { fos.slice(ci * pc..ci * pc + c.x.len()) };
            for r in blocks(c.x.len()) {
                let g = ci * pc + r.start..ci * pc + r.end;
                let fb = &mut fo[r.clone()];
                if let Some(press) = &press {
                    // the block's forces with the pressure added (`pass.g3` is there: the
                    // pressure runs here only with mass exchange; it is not sphOption 3, the
                    // only one that reads the normal)
                    let mut g3 = [0.0; FORCE_BLOCK];
                    let g3 = lanes(&g3s[g.clone()], &mut g3);
                    const ZERO: [f64; FORCE_BLOCK] = [0.0; FORCE_BLOCK];
                    let zero = &ZERO;
                    let u = [&c.u[0][r.clone()], &c.u[1][r.clone()], &c.u[2][r.clone()]];
                    let pos = [&c.x[r.clone()], &c.y[r.clone()], &m[g.clone()]];
                    press.add_block(g.start, pos, [zero; 3], u, g3, fb);
                }
                position_block(&ctx, dams, fb, &m[g], c.block(r), &mut s, &mut sc);
            }
            s
        });
        let tot = StepSums::total(&chunks);
        self.chunk_sums = chunks;
        tot
    }

    /// After the position update: the particles that left the DEM removed, their mass added
    /// to the mass lost.
    pub(crate) fn remove_left(&mut self, sums: &StepSums) {
        if sums.removed {
            self.particles.retain(&self.keep);
        }
        self.mass_lost += sums.lost;
    }
}

/// The arrays of one chunk of particles that the position update changes, and `h`, which
/// the forces write (the one-pass step runs both on the chunk); cut by [`MoveArrays::chunk`].
pub(crate) struct MoveChunk<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) y: &'a mut [f64],
    pub(crate) z: &'a mut [f64],
    pub(crate) u: [&'a mut [f64]; 3],
    pub(crate) h: &'a mut [f64],
    pub(crate) sxy: &'a mut [f64],
    pub(crate) lxyz: &'a mut [f64],
    pub(crate) keep: &'a mut [bool],
}

impl MoveChunk<'_> {
    /// The block `r` (indices in the chunk) as the position update changes it.
    #[inline]
    pub(crate) fn block(&mut self, r: Range<usize>) -> MoveBlock<'_> {
        let [ux, uy, uz] = &mut self.u;
        MoveBlock {
            x: &mut self.x[r.clone()],
            y: &mut self.y[r.clone()],
            z: &mut self.z[r.clone()],
            u: [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]],
            sxy: &mut self.sxy[r.clone()],
            lxyz: &mut self.lxyz[r.clone()],
            keep: &mut self.keep[r],
        }
    }
}

/// The particles' arrays that the position update changes (and `h`) with the flags `keep`,
/// whose chunks of `size` particles the passes take by index ([`MoveArrays::chunk`], on the
/// threads of `balance.rs`).
pub(crate) struct MoveArrays<'a> {
    cols: [SharedSlice<f64>; 9],
    keep: SharedSlice<bool>,
    n: usize,
    size: usize,
    _borrow: std::marker::PhantomData<&'a mut [f64]>,
}

impl MoveArrays<'_> {
    /// Number of chunks.
    pub(crate) fn count(&self) -> usize {
        self.n.div_ceil(self.size)
    }

    /// `body(ci, chunk)` for every chunk, on the threads of [`two_sided`] (with `split`), its
    /// sums into `sums[ci]` (`sums` resized to the chunks).
    pub(crate) fn run(&self, split: &mut Split, sums: &mut Vec<StepSums>, body: impl Fn(usize, MoveChunk) -> StepSums + Sync + Send) {
        let nc = self.count();
        sums.clear();
        crate::grow::resize(sums, nc, StepSums::default());
        let out = SharedSlice::new(sums);
        two_sided(split, nc, |ci| {
            // SAFETY: `two_sided` runs each chunk once, and entry ci of `out` is this chunk's
            unsafe { out.write(ci, body(ci, self.chunk(ci))) };
        });
    }

    /// Chunk `ci`: particles `ci * size ..` (the last chunk shorter).
    ///
    /// # Safety
    /// No two chunks of the same index are alive at the same time.
    unsafe fn chunk(&self, ci: usize) -> MoveChunk<'_> {
        let r = chunk_range(ci, self.size, self.n);
        // SAFETY: distinct chunks are disjoint ranges, and the caller holds one per index
        let [x, y, z, ux, uy, uz, h, sxy, lxyz] = self.cols.each_ref().map(|c| unsafe { c.slice(r.clone()) });
        MoveChunk {
            x,
            y,
            z,
            u: [ux, uy, uz],
            h,
            sxy,
            lxyz,
            // SAFETY: as above
            keep: unsafe { self.keep.slice(r) },
        }
    }
}

/// The particles' masses, and their other arrays with `keep` as [`MoveArrays`] of chunks of
/// `size` particles.
pub(crate) fn move_arrays<'a>(pp: &'a mut Particles, keep: &'a mut [bool], size: usize) -> (&'a [f64], MoveArrays<'a>) {
    let ([x, y, z, ux, uy, uz, m, h, s_xy, l_xyz], _) = pp.arrays();
    let n = x.len();
    assert!(size > 0 && keep.len() >= n && [&y, &z, &ux, &uy, &uz, &h, &s_xy, &l_xyz].iter().all(|c| c.len() == n));
    let cols = [x, y, z, ux, uy, uz, h, s_xy, l_xyz].map(|c| SharedSlice::new(&mut c[..]));
    let arrays = MoveArrays {
        cols,
        keep: SharedSlice::new(&mut keep[..n]),
        n,
        size,
        _borrow: std::marker::PhantomData,
    };
    (&m[..], arrays)
}

/// One block (at most [`FORCE_BLOCK`]) of particles as the position update changes them.
pub(crate) struct MoveBlock<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) y: &'a mut [f64],
    pub(crate) z: &'a mut [f64],
    pub(crate) u: [&'a mut [f64]; 3],
    pub(crate) sxy: &'a mut [f64],
    pub(crate) lxyz: &'a mut [f64],
    pub(crate) keep: &'a mut [bool],
}

crate::isa::with_avx512_copy! {
/// Step 8 for one block of particles of masses `m` with forces `fo`, in three phases (see
/// [`force_pre_block`]): the new velocity, position on the terrain and normal before
/// normalisation; the normals normalised at once; the rest. Adds to the sums `s`; `sc`: the
/// task's scratch ([`BlockScratch`]).
///
/// With an AVX-512 copy ([`crate::isa`]): the same bits.
pub(crate) fn position_block(
    ctx: &StepCtx,
    dams: &[crate::dam::Dam],
    fo: &[ForceOut],
    m: &[f64],
    b: MoveBlock,
    s: &mut StepSums,
    sc: &mut BlockScratch,
) {
    let MoveBlock {
        x,
        y,
        z,
        u: [ux, uy, uz],
        sxy,
        lxyz,
        keep,
    } = b;
    let nb = x.len();
    debug_assert!(nb <= FORCE_BLOCK && fo.len() == nb && m.len() == nb);
    let BlockScratch { pre, proj: pr } = sc;
    move_pre_block(ctx, fo, [&*ux, &*uy, &*uz], m, [&*x, &*y, &*z], pre);
    // the new positions on the surface: along the normal (SamosAT), or vertically
    if ctx.p.reproj_method_position == 0 {
        ctx.mesh.project_vertical_block(&pre.x, &pre.y, nb, pr);
    } else {
        ctx.mesh
            .project_samos_block(&pre.x, &pre.y, &pre.z, nb, ctx.p.reprojection_iterations, pr);
    }
    // which particles move on (alive, projected onto the grid, on valid cells): a mask, the
    // `Moving` of each built only where dams need it (below)
    let mut on = [false; FORCE_BLOCK];
    let mut zp = [0.0; FORCE_BLOCK];
    let (mut nx, mut ny, mut nz) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [1.0; FORCE_BLOCK]);
    for q in 0..nb {
        // the elevation and normal at the new position (`Mesh::elevation_normal_raw` where the
        // stencil is valid), most of them kept from the projection
        if let Some(sf) = pre.live[q].then(|| pr.surface(ctx.mesh, q)).flatten() {
            on[q] = true;
            (zp[q], [nx[q], ny[q], nz[q]]) = sf;
        }
    }
    normalize_block(&mut nx, &mut ny, &mut nz);
    // the velocities in the tangent planes, also at once (the lanes without a `Moving` are
    // computed too and not used)
    let (mut ut, mut usq) = ([[0.0; FORCE_BLOCK]; 3], [0.0; FORCE_BLOCK]);
    tangential_block(&pre.un, [&nx, &ny, &nz], ctx.p.vel_mag_min, &mut ut, &mut usq);
    // (the flowing mass: faster than the threshold, compared as squares)
    let flow2 = ctx.p.u_flowing_threshold * ctx.p.u_flowing_threshold;
    if dams.is_empty() {
        // `move_post` without dams: the travelled distances and the speeds of the block at
        // once, without branches (vector square roots; the same expressions, so the same bits)
        let (mut xo, mut yo, mut zo) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
        let (xo, yo, zo) = (lanes(x, &mut xo), lanes(y, &mut yo), lanes(z, &mut zo));
        // (the largest speed as the square root of the largest squared speed: the same value,
        // the square root being monotone and correctly rounded, one square root per block)
        let (mut dl, mut ds, mut us2) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
        for l in 0..FORCE_BLOCK {
            let (dx, dy, dz) = (pr.x[l] - xo[l], pr.y[l] - yo[l], zp[l] - zo[l]);
            dl[l] = (dx * dx + dy * dy + dz * dz).sqrt();
            ds[l] = (dx * dx + dy * dy).sqrt();
            us2[l] = ut[0][l] * ut[0][l] + ut[1][l] * ut[1][l] + ut[2][l] * ut[2][l];
        }
        let mut u2max = 0.0f64;
        for q in 0..nb {
            if !on[q] {
                keep[q] = false;
                s.removed = true;
                s.lost += m[q];
                continue;
            }
            (x[q], y[q], z[q]) = (pr.x[q], pr.y[q], zp[q]);
            (ux[q], uy[q], uz[q]) = (ut[0][q], ut[1][q], ut[2][q]);
            sxy[q] += ds[q];
            lxyz[q] += dl[q];
            s.ke += 0.5 * m[q] * usq[q];
            if usq[q] > flow2 {
                s.flowing += m[q];
            }
            u2max = u2max.max(us2[q]);
        }
        s.umax = s.umax.max(u2max.sqrt());
        return;
    }
    for q in 0..nb {
        let (nn, utq) = ([nx[q], ny[q], nz[q]], [ut[0][q], ut[1][q], ut[2][q]]);
        let mv = on[q].then(|| pr.get(q)).flatten().map(|(xn, yn, _)| Moving {
            xn,
            yn,
            un: [pre.un[0][q], pre.un[1][q], pre.un[2][q]],
        });
        let moved = mv.and_then(|mv| move_post(ctx, dams, &mv, zp[q], nn, utq, usq[q], x[q], y[q], z[q]));
        let Some(mv) = moved else {
            keep[q] = false;
            s.removed = true;
            s.lost += m[q];
            continue;
        };
        (x[q], y[q], z[q]) = (mv.x, mv.y, mv.z);
        (ux[q], uy[q], uz[q]) = (mv.u[0], mv.u[1], mv.u[2]);
        sxy[q] += mv.ds;
        lxyz[q] += mv.dl;
        s.ke += 0.5 * m[q] * mv.usq;
        if mv.usq > flow2 {
            s.flowing += m[q];
        }
        s.umax = s.umax.max(norm(mv.u));
    }
}
}

/// `v` (`v.len() <= FORCE_BLOCK`) as the lanes of a block: itself where it is a whole block,
/// else copied into the first lanes of `tmp` (the others as they are), so that a whole block
/// is read in place instead of being copied by a `memcpy` call (three per block in the
/// position update, ~0.7 % of a two-thread step with the pressure in the position pass, `perf`).
#[inline(always)]
fn lanes<'a>(v: &'a [f64], tmp: &'a mut [f64; FORCE_BLOCK]) -> &'a [f64; FORCE_BLOCK] {
    match <&[f64; FORCE_BLOCK]>::try_from(v) {
        Ok(whole) => whole,
        Err(_) => {
            tmp[..v.len()].copy_from_slice(v);
            tmp
        }
    }
}

/// A particle after the position update.
pub(crate) struct Moved {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) z: f64,
    pub(crate) u: [f64; 3],
    pub(crate) ds: f64,
    pub(crate) dl: f64,
    /// squared speed before the reprojection \[m²/s²\]
    pub(crate) usq: f64,
}

/// A particle between the two phases of the position update.
#[derive(Clone, Copy)]
pub(crate) struct Moving {
    pub(crate) xn: f64,
    pub(crate) yn: f64,
    pub(crate) un: [f64; 3],
}

/// Phase 2 of the position update ([`move_pre`]): the distances, the dams
/// and the particle's new state. `zp`, `nn`: elevation and unit normal at the
/// new position; `ut`: the velocity `un` in the tangent plane with its
/// magnitude kept ([`tangential_keep_magnitude`]), `usq` the squared magnitude; the caller
/// computes them per block.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn move_post(
    ctx: &StepCtx,
    dams: &[crate::dam::Dam],
    mv: &Moving,
    zp: f64,
    nn: [f64; 3],
    ut: [f64; 3],
    usq: f64,
    x: f64,
    y: f64,
    z: f64,
) -> Option<Moved> {
    let (p, mesh, fields) = (ctx.p, ctx.mesh, ctx.fields);
    let Moving { mut xn, mut yn, un } = *mv;
    let (mut zp, mut nn, mut ut) = (zp, nn, ut);
    debug_assert!(usq == dot(un, un) && ut == tangential_keep_magnitude(un, nn, p.vel_mag_min));
    // travelled distances of the step (before a dam moves the particle, as com1DFA)
    let dl = norm([xn - x, yn - y, zp - z]);
    let ds = ((xn - x).powi(2) + (yn - y).powi(2)).sqrt();
    if !dams.is_empty() {
        let c0 = ((x / mesh.csz + 0.5) as usize).min(mesh.ncols - 1) + ((y / mesh.csz + 0.5) as usize).min(mesh.nrows - 1) * mesh.ncols;
        let ground = |xs: f64, ys: f64| mesh.valid_stencil(xs, ys).map(|s| (mesh.elevation(&s), mesh.normal(&s)));
        let flow = |xs: f64, ys: f64| mesh.stencil(xs, ys).map(|s| fields.ft_interp(&s)).unwrap_or(0.0);
        let hit = dams
            .iter()
            .filter(|d| d.near[c0])
            .find_map(|d| d.interact([x, y], [xn, yn, zp], ut, ground, flow));
        if let Some(hit) = hit {
            // back onto the terrain; a particle thrown off the DEM is removed
            let s2 = mesh.valid_stencil(hit.x[0], hit.x[1])?;
            let mut u2 = hit.u;
            if p.diss_dam && hit.height > 0.0 {
                // the speed towards the wall pays for climbing the dam: up to sqrt(2 g H)
                let f_n = normalize(cross(nn, hit.tangent));
                let towards = -dot(u2, f_n);
                let dv = (2.0 * p.grav_acc * hit.height).sqrt().min(towards);
                if dv > 0.0 {
                    for k in 0..3 {
                        u2[k] += dv * f_n[k];
                    }
                }
            }
            xn = hit.x[0];
            yn = hit.x[1];
            zp = mesh.elevation(&s2);
            nn = mesh.normal(&s2);
            ut = tangential_keep_magnitude(u2, nn, p.vel_mag_min);
        }
    }
    Some(Moved {
        x: xn,
        y: yn,
        z: zp,
        u: ut,
        ds,
        dl,
        usq,
    })
}

/// [`tangential_keep_magnitude`] of a block of velocities `u` (components
/// per lane) with unit normals `n` into `ut`, and `|u|^2` into `usq`: branch-free over lanes,
/// so that it compiles to vector square roots and divisions (the same bits). (Into the
/// caller's arrays: returned by value, they were copied by a `memcpy` call per block.)
#[inline(always)]
pub(crate) fn tangential_block(
    u: &[[f64; FORCE_BLOCK]; 3],
    n: [&[f64; FORCE_BLOCK]; 3],
    vel_mag_min: f64,
    ut: &mut [[f64; FORCE_BLOCK]; 3],
    usq: &mut [f64; FORCE_BLOCK],
) {
    let vmin2 = vel_mag_min * vel_mag_min;
    for l in 0..FORCE_BLOCK {
        let (ux, uy, uz) = (u[0][l], u[1][l], u[2][l]);
        let u2 = ux * ux + uy * uy + uz * uz;
        let un = ux * n[0][l] + uy * n[1][l] + uz * n[2][l];
        let t = [ux - un * n[0][l], uy - un * n[1][l], uz - un * n[2][l]];
        let t2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        // `1 * t` is `t`: the same as leaving it unscaled
        let f = if u2 > 0.0 { (u2 / t2.max(vmin2)).sqrt() } else { 1.0 };
        for c in 0..3 {
            ut[c][l] = t[c] * f;
        }
        usq[l] = u2;
    }
}

/// `u` projected into the plane of unit normal `n`, scaled back to `|u|`.
#[inline]
pub(crate) fn tangential_keep_magnitude(u: [f64; 3], n: [f64; 3], vel_mag_min: f64) -> [f64; 3] {
    // `|u| / max(|ut|, vel_mag_min)` as one square root of the squares' quotient
    let u2 = dot(u, u);
    let un = dot(u, n);
    let mut ut = [u[0] - un * n[0], u[1] - un * n[1], u[2] - un * n[2]];
    if u2 > 0.0 {
        let f = (u2 / dot(ut, ut).max(vel_mag_min * vel_mag_min)).sqrt();
        for c in ut.iter_mut() {
            *c *= f;
        }
    }
    ut
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tangential velocity (one square root of the squares' quotient) lies in the plane of
    /// the normal and keeps the speed `|u|`, as model.md §4.8 asks, to rounding; a velocity
    /// along the normal (tangential part below `vel_mag_min`) is not blown up; the block form
    /// is the one-by-one form bit for bit, with `|u|^2` beside it.
    #[test]
    fn tangential_velocity_keeps_the_speed_in_the_tangent_plane() {
        let vmin = 1.0e-6;
        let (mut u, mut n) = ([[0.0; FORCE_BLOCK]; 3], [[0.0; FORCE_BLOCK]; 3]);
        for l in 0..FORCE_BLOCK {
            let a = l as f64 * 0.61;
            let nl = normalize([0.3 * a.sin(), -0.5 * a.cos(), 1.0]);
            let s = [0.0, 1e-3, 2.0, 45.0][l % 4];
            let ul = [s * (1.3 * a).cos(), s * (0.7 * a).sin(), -0.4 * s];
            for c in 0..3 {
                (u[c][l], n[c][l]) = (ul[c], nl[c]);
            }
        }
        // one velocity along the normal: its tangential part is rounding noise
        for c in 0..3 {
            u[c][5] = 3.0 * n[c][5];
        }
        let (mut ut, mut usq) = ([[0.0; FORCE_BLOCK]; 3], [0.0; FORCE_BLOCK]);
        tangential_block(&u, [&n[0], &n[1], &n[2]], vmin, &mut ut, &mut usq);
        for l in 0..FORCE_BLOCK {
            let (ul, nl) = ([u[0][l], u[1][l], u[2][l]], [n[0][l], n[1][l], n[2][l]]);
            let t = tangential_keep_magnitude(ul, nl, vmin);
            assert_eq!([ut[0][l], ut[1][l], ut[2][l]].map(f64::to_bits), t.map(f64::to_bits), "lane {l}");
            assert_eq!(usq[l].to_bits(), dot(ul, ul).to_bits(), "lane {l}");
            let speed = norm(ul);
            if l == 5 {
                // the noise scaled by |u| / vmin: finite and far below |u| (its direction is
                // the rounding's, so not tested)
                assert!(t.iter().all(|c| c.is_finite()) && norm(t) <= 1e-6 * speed, "lane 5: {t:?}");
            } else {
                assert!(dot(t, nl).abs() <= 1e-12 * speed + 1e-300, "lane {l}: not tangential");
                assert!(
                    (norm(t) - speed).abs() <= 1e-13 * speed,
                    "lane {l}: |ut| {} vs |u| {speed}",
                    norm(t)
                );
            }
        }
    }
}
