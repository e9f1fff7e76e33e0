//! Steps 1-6 of the time step per particle (model.md §4.1-4.6): artificial viscosity,
//! curvature and the effective normal gravity, the tangential gravity, basal friction, and
//! the entrainment and resistance demands (their formulas in `entrainment.rs` and
//! `resistance.rs`); with a [`PressureCtx`] also step 7, the lateral pressure force. The
//! per-block kernel [`forces_block`] is shared by the two-pass stage here
//! ([`Simulation::stage_forces`]) and the one-pass step (`one_pass.rs`).

use crate::balance::{chunk_range, two_sided};
use crate::ctx::{
    blocks, normalize_block, BlockDemands, BlockScratch, DemandSink, ForceOut, PassForces, StepCtx, FORCE_BLOCK, FORCE_CHUNK,
};
use crate::force_post::{force_post_block, PostIn};
use crate::neighbours::SharedSlice;
use crate::particles::Particles;
use crate::pressure::particle::{pressure_ctx, PressureCtx};
use crate::state::{step_ctx, Simulation};
use lawine_terrain::{ProjectedBlock, Stencil};

impl Simulation {
    /// Steps 1-6 per particle (§4.1-4.6) into [`PassForces`] `fo`, in place (and, with mass
    /// exchange, the demands into the permutation's free buffers and `g3`: [`DemandSink`]);
    /// the velocity after the artificial viscosity replaces the particle's (no other particle
    /// reads it before the position update). With `with_pressure` also step 7, the lateral
    /// pressure force, in the same pass: exact only when no mass changes between the two (no
    /// entrainment, no detrainment), as the pressure force reads the masses of the neighbours.
    pub(crate) fn stage_forces(&mut self, dt: f64, with_pressure: bool) {
        let n = self.particles.len();
        let exchange = self.ent_mass.is_some() || self.res_cells.is_some();
        // every particle's entries are written below (`forces_block`): no clearing pass
        let PassForces { fo, g3 } = &mut self.pass;
        crate::grow::resize(fo, n, ForceOut::default());
        if exchange {
            crate::grow::resize(g3, n, 0.0);
        }
        let ctx = step_ctx!(self, dt);
        let Particles {
            x, y, z, ux, uy, uz, m, h, ..
        } = &mut self.particles;
        let (x, y, z, m) = (&x[..], &y[..], &z[..], &m[..]);
        // the pressure in this pass only without mass exchange: the SPH copies and the demands
        // never share the buffers
        assert!(!(with_pressure && exchange), "the pressure in the forces pass with mass exchange");
        let sink = exchange.then(|| {
            let ([ent, det], cell) = self.scratch.free_f64x2_u32(n);
            DemandSink {
                ent: SharedSlice::new(ent),
                det: SharedSlice::new(det),
                cell: SharedSlice::new(cell),
                g3: SharedSlice::new(&mut g3[..n]),
            }
        });
        let pc = with_pressure.then(|| pressure_ctx!(self, [x, y, z, m], f64));
        // which chunks hold a particle with an entrainment demand (the exchange visits only them)
        crate::grow::resize(&mut self.ent_chunks, n.div_ceil(FORCE_CHUNK), false);
        let takers = SharedSlice::new(&mut self.ent_chunks);
        let cols = [ux, uy, uz, h].map(|c| SharedSlice::new(&mut c[..n]));
        let fos = SharedSlice::new(&mut fo[..n]);
        two_sided(&mut self.splits.forces, n.div_ceil(FORCE_CHUNK), |ci| {
            let rc = chunk_range(ci, FORCE_CHUNK, n);
            // SAFETY: `two_sided` runs each chunk once, and the chunks are disjoint ranges
            let [ux, uy, uz, h] = cols.each_ref().map(|c| unsafe { c.slice(rc.clone()) });
            // SAFETY: as above
            let fo = unsafe { fos.slice(rc) };
            let mut sc = BlockScratch::default();
            let mut dem = BlockDemands::default();
            let mut taker = false;
            for r in blocks(ux.len()) {
                let (k0, nb) = (ci * FORCE_CHUNK + r.start, r.len());
                let blk = ForceBlock::new(k0, [x, y, z], m, k0..k0 + nb);
                let (ux, uy, uz) = (&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]);
                forces_block(
                    &ctx,
                    pc.as_ref(),
                    &blk,
                    [ux, uy, uz],
                    &mut h[r.clone()],
                    &mut fo[r.clone()],
                    sink.is_some().then_some(&mut dem),
                    &mut sc.proj,
                );
                if let Some(s) = &sink {
                    taker |= dem.ent[..nb].iter().any(|&d| d > 0.0);
                    // SAFETY: indices k0..k0 + nb belong to this chunk only
                    unsafe { s.write_block(k0, nb, &dem) }
                }
            }
            // SAFETY: entry ci belongs to this chunk only
            unsafe { takers.write(ci, taker) };
        });
    }
}

/// One block (at most [`FORCE_BLOCK`]) of particles as the forces read them; `k0`: the index
/// of its first particle (in the SPH copies and the demands).
pub(crate) struct ForceBlock<'a> {
    pub(crate) k0: usize,
    pub(crate) x: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) z: &'a [f64],
    pub(crate) m: &'a [f64],
}

impl<'a> ForceBlock<'a> {
    /// The block `r` of the arrays `[x, y, z]` and `m` (whose index `r.start` is the
    /// particle `k0`).
    #[inline]
    pub(crate) fn new(k0: usize, [x, y, z]: [&'a [f64]; 3], m: &'a [f64], r: std::ops::Range<usize>) -> Self {
        ForceBlock {
            k0,
            x: &x[r.clone()],
            y: &y[r.clone()],
            z: &z[r.clone()],
            m: &m[r],
        }
    }
}

crate::isa::with_avx512_copy! {
/// Steps 1-6 (and 7 with `pc`) for one block of particles, one phase at a time (see
/// [`force_pre_block`]): the thickness at each particle into `h`, the velocity after the
/// viscosity into `u`, the forces into `fo`; with mass exchange the demands of the block's
/// particles into `dem` (lane by lane, written as slices by the caller: per particle through
/// a closure of four checked writes they were 3 % of a step's instructions). `pe`: the task's
/// scratch for the projected end points.
///
/// With an AVX-512 copy ([`crate::isa`]): the same bits.
pub(crate) fn forces_block(
    ctx: &StepCtx,
    pc: Option<&PressureCtx>,
    b: &ForceBlock,
    u: [&mut [f64]; 3],
    h: &mut [f64],
    fo: &mut [ForceOut],
    dem: Option<&mut BlockDemands>,
    pe: &mut ProjectedBlock<FORCE_BLOCK>,
) {
    let nb = b.x.len();
    debug_assert!(nb <= FORCE_BLOCK && h.len() == nb && fo.len() == nb && u.iter().all(|c| c.len() == nb));
    let [ux, uy, uz] = u;
    let (x, y, z, m) = (b.x, b.y, b.z, b.m);
    let mut on = [false; FORCE_BLOCK];
    let mut vb = [[0.0; FORCE_BLOCK]; 4];
    // the unit normals at the particles: interpolated one by one, normalised all at once (the
    // same bits as `Mesh::normal`, and as the position update's normals at the same stencil)
    let (mut nx, mut ny, mut nz) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
    // the particles' stencils (`Mesh::stencil`), four per vector, into the end points' scratch
    // (free until their projection below)
    ctx.mesh.stencils(x, y, &mut pe.s);
    for q in 0..nb {
        // (`if let`, not a closure: the AVX-512 copy inlines no closure of a plain function)
        let v = if let Some(s) = pe.s.get(q) {
            [nx[q], ny[q], nz[q]] = ctx.mesh.normal_raw(&s);
            Some(ctx.fields.velocity_thickness(&s))
        } else {
            None
        };
        on[q] = v.is_some();
        let v = v.unwrap_or_default();
        for c in 0..4 {
            vb[c][q] = v[c];
        }
        h[q] = v[3];
    }
    normalize_block(&mut nx, &mut ny, &mut nz);
    debug_assert!((0..nb).all(|q| !on[q] || [nx[q], ny[q], nz[q]] == ctx.mesh.normal(&ctx.mesh.stencil(x[q], y[q]).unwrap())));
    let (mut uv, mut hu) = ([[0.0; FORCE_BLOCK]; 3], [0.0; FORCE_BLOCK]);
    force_pre_block(ctx, &vb, [&*ux, &*uy, &*uz], m, [&nx, &ny, &nz], &mut uv, &mut hu);
    // the velocities after the viscosity (0 off the grid) and the estimated end points
    let (mut xe, mut ye, mut ze) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
    let dt = ctx.dt;
    // (without branches, so in vectors: a bitwise select by a lane mask of all ones on the grid,
    // zero off it, gives the same values, and +0 off the grid; the end points off the grid are
    // left at 0)
    let onm: [u64; FORCE_BLOCK] = std::array::from_fn(|q| 0u64.wrapping_sub(u64::from(on[q])));
    let sel = |v: f64, m: u64| f64::from_bits(v.to_bits() & m);
    for q in 0..nb {
        let o = onm[q];
        (ux[q], uy[q], uz[q]) = (sel(uv[0][q], o), sel(uv[1][q], o), sel(uv[2][q], o));
        (xe[q], ye[q], ze[q]) = (
            sel(x[q] + dt * uv[0][q], o),
            sel(y[q] + dt * uv[1][q], o),
            sel(z[q] + dt * uv[2][q], o),
        );
    }
    // the end-point normals: interpolated one by one, normalised all at once
    let (mut rx, mut ry, mut rz) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [1.0; FORCE_BLOCK]);
    let mut raw = [false; FORCE_BLOCK];
    // the end points on the surface: along the normal (SamosAT), or vertically
    if ctx.p.reproj_method_force == 0 {
        ctx.mesh.project_vertical_block(&xe, &ye, nb, pe);
    } else {
        ctx.mesh.project_samos_block(&xe, &ye, &ze, nb, ctx.p.reprojection_iterations, pe);
    }
    for q in 0..nb {
        // (`end_normal_raw` of the projected stencil, most of them kept from the projection)
        if let Some((_, r)) = on[q].then(|| pe.surface(ctx.mesh, q)).flatten() {
            debug_assert!(Some(r) == end_normal_raw(ctx, pe.stencil(q)));
            (rx[q], ry[q], rz[q]) = (r[0], r[1], r[2]);
            raw[q] = true;
        }
    }
    normalize_block(&mut rx, &mut ry, &mut rz);
    // the end-point normal where found, else the one at the particle (in place of `r*`)
    for q in 0..nb {
        if !raw[q] {
            (rx[q], ry[q], rz[q]) = if on[q] { (nx[q], ny[q], nz[q]) } else { (0.0, 0.0, 0.0) };
        }
    }
    // the friction's thickness term (a logarithm for SamosAT), all at once
    let mut th = [0.0; FORCE_BLOCK];
    ctx.friction.thickness_terms(&hu, nb, &mut th);
    let mut g3 = [0.0; FORCE_BLOCK];
    let post = PostIn {
        x,
        y,
        m,
        h: &hu,
        th: &th,
        u: [&*ux, &*uy, &*uz],
        nv: [&nx, &ny, &nz],
        ne: [&rx, &ry, &rz],
        on: &on,
    };
    force_post_block(ctx, &post, fo, &mut g3, dem);
    if let Some(pc) = pc {
        pc.add_block(b.k0, [x, y, m], [&nx, &ny, &nz], [&*ux, &*uy, &*uz], &g3, fo);
    }
}
}

/// Steps 1-6 (§4.1-4.6) for a particle run in phases, [`force_pre_block`],
/// [`end_normal_raw`] and [`crate::force_post::force_post`], which the forces stage runs over blocks
/// of particles one phase at a time: each phase is one long chain of
/// dependent divisions, square roots and loads, and shorter loop bodies let
/// the processor overlap the chains of consecutive particles (or, without
/// branches, compute several particles per vector). The arithmetic is the same
/// as in one pass.
///
/// Phase 1 (after the fields `vb = [vx, vy, vz, h]` were interpolated at the
/// block's particles, `on` where the particle is on the grid, and the unit normals `n`
/// there): the thickness used (at least `dep_min`) into `hu` and the velocity `u` after the
/// artificial viscosity (§4.1) into `uo` (lanes past the block's length: whatever `uo` held,
/// computed on and not used), lane by lane without a branch (the lanes off the grid are
/// computed too and left to the caller, which sets their velocity to 0). The caller then
/// takes the estimated end point of the step `x + dt u`.
#[inline(always)]
pub(crate) fn force_pre_block(
    ctx: &StepCtx,
    vb: &[[f64; FORCE_BLOCK]; 4],
    u: [&[f64]; 3],
    m: &[f64],
    n: [&[f64; FORCE_BLOCK]; 3],
    uo: &mut [[f64; FORCE_BLOCK]; 3],
    hu: &mut [f64; FORCE_BLOCK],
) {
    let (p, dt) = (ctx.p, ctx.dt);
    let rho = p.rho;
    let nb = m.len();
    debug_assert!(nb <= FORCE_BLOCK && u.iter().all(|c| c.len() == nb));
    let mut mm = [1.0; FORCE_BLOCK];
    for q in 0..nb {
        for c in 0..3 {
            uo[c][q] = u[c][q];
        }
        mm[q] = m[q];
        hu[q] = vb[3][q].max(p.dep_min);
    }
    if p.visc_option == 1 {
        // artificial viscosity (§4.1): the same expressions as one particle at a time
        let (f0, inv_rho) = (p.subgrid_mixing_factor * 0.5 * rho, 1.0 / rho);
        for q in 0..FORCE_BLOCK {
            let nq = [n[0][q], n[1][q], n[2][q]];
            let mut w = [vb[0][q], vb[1][q], vb[2][q]];
            let vn = w[0] * nq[0] + w[1] * nq[1] + w[2] * nq[2];
            for c in 0..3 {
                w[c] -= vn * nq[c];
            }
            // `cd = f0 |d| alat dt / m` with `alat = 2 sqrt(m h / rho)`, and the new velocity
            // `(u + cd w) / (1 + cd)`, as `(u m + k w) / (m + k)` with `k = cd m` and the two
            // square roots as one: one square root and one division instead of two and five
            let d = [w[0] - uo[0][q], w[1] - uo[1][q], w[2] - uo[2][q]];
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let k = f0 * (2.0 * (dd * (mm[q] * hu[q] * inv_rho)).sqrt()) * dt;
            let r = 1.0 / (mm[q] + k);
            for c in 0..3 {
                uo[c][q] = (uo[c][q] * mm[q] + k * w[c]) * r;
            }
        }
    }
}

/// Phase 2 of the forces (see [`force_pre_block`]): the normal at the estimated
/// end point before normalisation (`Mesh::normal_raw`), or `None` where the
/// point leaves the grid or the DEM (the normal at the position is used then).
/// `proj`: the stencil of the end point projected onto the terrain
/// (`Mesh::project_samos_block` of the block's end points).
#[inline(always)]
pub(crate) fn end_normal_raw(ctx: &StepCtx, proj: Option<Stencil>) -> Option<[f64; 3]> {
    let mesh = ctx.mesh;
    match proj {
        Some(se) if mesh.valid_stencil_at(&se) => Some(mesh.normal_raw(&se)),
        _ => None,
    }
}
