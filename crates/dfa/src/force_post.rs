//! Phase 3 of the forces (model.md §4.2-4.6) for a block of particles, [`force_post_block`]:
//! curvature, gravity, basal friction, and the entrainment and resistance demands. With
//! AVX2 and the SamosAT friction (the default), four particles per vector, the same
//! operations lane by lane as [`force_post`] (the same bits; a test compares them); the mass
//! demands, which read per-cell rasters, then lane by lane ([`mass_demands`]). Else particle
//! by particle.

use crate::ctx::{BlockDemands, ForceOut, MassOut, StepCtx, FORCE_BLOCK};
use crate::{entrainment, resistance};
use lawine_terrain::{norm, normalize};

/// What phase 3 reads for a block of `x.len()` particles: positions `x`, `y`, masses `m`,
/// the thickness used `h` and the friction's thickness term `th`, the velocity `u` after the
/// viscosity, the unit normals at the particle `nv` and at the end point `ne` (per
/// component), and `on`, where the particle lies on the grid.
pub(crate) struct PostIn<'a> {
    pub(crate) x: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) m: &'a [f64],
    pub(crate) h: &'a [f64; FORCE_BLOCK],
    pub(crate) th: &'a [f64; FORCE_BLOCK],
    pub(crate) u: [&'a [f64]; 3],
    pub(crate) nv: [&'a [f64; FORCE_BLOCK]; 3],
    pub(crate) ne: [&'a [f64; FORCE_BLOCK]; 3],
    pub(crate) on: &'a [bool; FORCE_BLOCK],
}

/// [`force_post`] of the block's particles: the forces into `fo`, the normal accelerations
/// into `g3` and, with `dem` (mass exchange), the demands there; zeros where a particle is off
/// the grid.
#[inline(always)]
pub(crate) fn force_post_block(
    ctx: &StepCtx,
    b: &PostIn,
    fo: &mut [ForceOut],
    g3: &mut [f64; FORCE_BLOCK],
    mut dem: Option<&mut BlockDemands>,
) {
    let nb = b.x.len();
    assert!(nb <= FORCE_BLOCK && fo.len() == nb && b.y.len() == nb && b.m.len() == nb && b.u.iter().all(|c| c.len() == nb));
    #[allow(unused_mut)]
    let mut q0 = 0;
    // no demand unless `mass_demands` finds one (whole arrays, in vectors)
    if let Some(d) = dem.as_deref_mut() {
        (d.ent, d.det) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if let crate::friction::Friction::SamosAT(c) = ctx.friction {
        if avx2::fits(ctx) {
            while q0 + avx2::LANES <= nb {
                // SAFETY: AVX2 is enabled for this build; lanes `q0..q0 + 4` lie in every
                // slice (asserted above) and array (`nb <= FORCE_BLOCK`); the mesh fits
                let lanes = unsafe { avx2::four(ctx, &c, b, q0, fo, g3) };
                if let Some(d) = dem.as_deref_mut() {
                    // each lane's cell (0 off the grid); then `mass_demands` of the lanes on the
                    // grid where one of them may demand: with resistance, or on a cell that
                    // holds entrainable snow (elsewhere it gives 0 and 0 and leaves `ff` as it is)
                    let mut may = ctx.res_cells.is_some();
                    for l in 0..avx2::LANES {
                        let q = q0 + l;
                        let (on, cell) = (b.on[q], lanes.cell[l] as u32);
                        d.cell[q] = if on { cell } else { 0 };
                        // (every lane's cell lies on the grid, also off it: `four` clamps the
                        // indices; `&`, not `&&`: no branch per lane)
                        if let Some(em) = ctx.ent_mass {
                            may |= on & (em[cell as usize] > 0.0);
                        }
                    }
                    if may {
                        for l in 0..avx2::LANES {
                            let q = q0 + l;
                            if b.on[q] {
                                let [area, tau, um] = [lanes.area[l], lanes.tau[l], lanes.um[l]];
                                let cell = lanes.cell[l] as usize;
                                (d.ent[q], d.det[q]) = mass_demands(ctx, cell, b.m[q], area, tau, um, &mut fo[q].ff);
                            }
                        }
                    }
                }
                q0 += avx2::LANES;
            }
        }
    }
    for q in q0..nb {
        let (o, m, g) = if b.on[q] {
            let nv = [b.nv[0][q], b.nv[1][q], b.nv[2][q]];
            let ne = [b.ne[0][q], b.ne[1][q], b.ne[2][q]];
            let u = [b.u[0][q], b.u[1][q], b.u[2][q]];
            force_post(ctx, b.x[q], b.y[q], b.m[q], b.h[q], b.th[q], u, nv, ne)
        } else {
            (ForceOut::default(), MassOut::default(), 0.0)
        };
        (fo[q], g3[q]) = (o, g);
        if let Some(d) = dem.as_deref_mut() {
            d.set(q, &m);
        }
    }
    // `g3` of every lane (0 off the grid: `four` stores it so, as `MassOut::default()` has it)
    if let Some(d) = dem {
        d.g3 = *g3;
    }
}

/// Phase 3 of the forces (see `forces::force_pre_block`): curvature, gravity, friction, entrainment and
/// resistance from the velocity `u` after the viscosity and the normals at
/// the position (`nv`) and at the end point (`ne`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn force_post(
    ctx: &StepCtx,
    x: f64,
    y: f64,
    m: f64,
    h: f64,
    th: f64,
    u: [f64; 3],
    nv: [f64; 3],
    ne: [f64; 3],
) -> (ForceOut, MassOut, f64) {
    let (p, mesh, dt) = (ctx.p, ctx.mesh, ctx.dt);
    let (g, rho) = (p.grav_acc, p.rho);
    let na = normalize([nv[0] + ne[0], nv[1] + ne[1], nv[2] + ne[2]]);
    let acc_curv = (u[0] * (ne[0] - nv[0]) + u[1] * (ne[1] - nv[1]) + u[2] * (ne[2] - nv[2])) * (1.0 / dt);
    let g_norm = -g * na[2];
    let a_eff = g_norm + p.curv_acc_in_friction as f64 * acc_curv;
    let g3 = if p.curv_acc_in_gradient == 1 { (-a_eff).max(0.0) } else { -g_norm };
    // gravity, tangential part (§4.3)
    let gt = g_norm + p.curv_acc_in_tangent as f64 * acc_curv;
    let f = [-gt * na[0] * m, -gt * na[1] * m, (-g - gt * na[2]) * m];
    // the particle's cell (nearest centre, as com1DFA's round(x / csz), here x * (1 / csz)) for the friction
    // rasters, entrainment and resistance
    let ci = nearest_index(x * mesh.inv_csz + 0.5).min(mesh.ncols - 1);
    let cj = nearest_index(y * mesh.inv_csz + 0.5).min(mesh.nrows - 1);
    let cell = cj * mesh.ncols + ci;
    // friction (§4.4)
    let um = norm(u);
    let tau = if -a_eff < 0.0 {
        0.0
    } else {
        let sigma = -a_eff * rho * h;
        let mx = match ctx.mu_xi {
            Some((mu, xi)) => (mu[cell], xi[cell]),
            None => (0.0, 1.0),
        };
        debug_assert!(th.to_bits() == ctx.friction.thickness_term(h).to_bits());
        ctx.friction.tau_with(rho, g, sigma, um, th, mx)
    };
    let (area, mut ff) = if p.explicit_friction == 1 {
        let area = m / (h * rho);
        (area, area * tau)
    } else {
        // `area = m / (h rho)` and `ff = area tau / max(|u|, vel_mag_min)` with one division
        let umx = um.max(p.vel_mag_min);
        let r = 1.0 / (h * rho * umx);
        (m * umx * r, m * tau * r)
    };
    let (dm_ent, dm_det) = mass_demands(ctx, cell, m, area, tau, um, &mut ff);
    (ForceOut { f, ff }, MassOut { dm_ent, cell, dm_det, g3 }, g3)
}

/// The end of [`force_post`]: the entrainment demand (§4.5, limited later by what the cell
/// holds) and the resistance and detrainment (§4.6, default model with thresholds; without
/// detrainment the resistance acts at every speed and thickness, as in com1DFA, and adds to
/// the friction factor `ff`) of a particle of mass `m` and basal area `area` in `cell`.
#[inline(always)]
pub(crate) fn mass_demands(ctx: &StepCtx, cell: usize, m: f64, area: f64, tau: f64, um: f64, ff: &mut f64) -> (f64, f64) {
    let mut dm_ent = 0.0;
    if let Some(em) = ctx.ent_mass {
        let q = em[cell];
        if q > 0.0 {
            dm_ent = entrainment::demand(ctx.p, q, area, tau, um, ctx.dt);
        }
    }
    let mut dm_det = 0.0;
    if let Some(rc) = ctx.res_cells {
        dm_det = resistance::drag_and_detrainment(ctx, rc, cell, m, area, um, ff);
    }
    (dm_ent, dm_det)
}

/// `v as usize` for a `v` that the caller's stencil bounds to `[0, ncols)`:
/// the truncation through `i64` is a shorter sequence than the saturating
/// `f64 -> usize` cast, and gives the same value there (negative or NaN
/// `v` give 0, as the `as usize` cast does; larger ones are clamped by the caller).
#[inline]
pub(crate) fn nearest_index(v: f64) -> usize {
    if v >= 0.0 {
        (v as i64) as usize
    } else {
        0
    }
}

/// [`force_post`] with the SamosAT friction, four particles per vector: the same operations
/// in the same order lane by lane (no fused multiply-add; the cell index by truncation to
/// `i32`, clamped as the scalar one), so the same bits.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{ForceOut, PostIn, StepCtx, FORCE_BLOCK};
    use crate::params::SamosCoeffs;
    use lawine_terrain::stencil_block::avx2::transpose4;
    use std::arch::x86_64::*;

    /// Particles per vector.
    pub(super) const LANES: usize = 4;

    /// The cell indices fit in `i32`.
    pub(super) fn fits(ctx: &StepCtx) -> bool {
        ctx.mesh.ncols * ctx.mesh.nrows <= i32::MAX as usize
    }

    /// What the mass demands of four particles read (`mass_demands`).
    pub(super) struct Lanes {
        pub(super) area: [f64; LANES],
        pub(super) tau: [f64; LANES],
        pub(super) um: [f64; LANES],
        pub(super) cell: [i32; LANES],
    }

    /// Lanes `q0..q0 + 4`: the forces into `fo`, `g3`.
    ///
    /// # Safety
    /// AVX2 is enabled; `q0 + 4` is at most the block's length (every slice of `b` and `fo`)
    /// and `FORCE_BLOCK`; [`fits`]`(ctx)`.
    #[inline(always)]
    pub(super) unsafe fn four(
        ctx: &StepCtx,
        c: &SamosCoeffs,
        b: &PostIn,
        q0: usize,
        fo: &mut [ForceOut],
        g3: &mut [f64; FORCE_BLOCK],
    ) -> Lanes {
        debug_assert!(q0 + LANES <= b.x.len());
        let (p, mesh) = (ctx.p, ctx.mesh);
        // SAFETY: every load reads lanes `q0..q0 + 4` of its slice or array, every store
        // writes lanes `q0..q0 + 4` of `fo` (four f64 each, `repr(C)`) and `g3`
        unsafe {
            let ld = |s: &[f64]| _mm256_loadu_pd(s.as_ptr().add(q0));
            let set = _mm256_set1_pd;
            let (mul, add, sub, div) = (
                |a, b| _mm256_mul_pd(a, b),
                |a, b| _mm256_add_pd(a, b),
                |a, b| _mm256_sub_pd(a, b),
                |a, b| _mm256_div_pd(a, b),
            );
            let neg = |a| _mm256_xor_pd(a, set(-0.0));
            let zero = _mm256_setzero_pd();
            let nv = [ld(b.nv[0]), ld(b.nv[1]), ld(b.nv[2])];
            let ne = [ld(b.ne[0]), ld(b.ne[1]), ld(b.ne[2])];
            let u = [ld(b.u[0]), ld(b.u[1]), ld(b.u[2])];
            let (x, y, m, h, th) = (ld(b.x), ld(b.y), ld(b.m), ld(b.h), ld(b.th));
            // na = normalize(nv + ne)
            let s = [add(nv[0], ne[0]), add(nv[1], ne[1]), add(nv[2], ne[2])];
            let n = _mm256_sqrt_pd(add(add(mul(s[0], s[0]), mul(s[1], s[1])), mul(s[2], s[2])));
            let pos = _mm256_cmp_pd::<_CMP_GT_OQ>(n, zero);
            let r = div(set(1.0), n);
            let na = [
                _mm256_and_pd(mul(s[0], r), pos),
                _mm256_and_pd(mul(s[1], r), pos),
                _mm256_and_pd(mul(s[2], r), pos),
            ];
            let acc_curv = mul(
                add(
                    add(mul(u[0], sub(ne[0], nv[0])), mul(u[1], sub(ne[1], nv[1]))),
                    mul(u[2], sub(ne[2], nv[2])),
                ),
                set(1.0 / ctx.dt),
            );
            let g = set(p.grav_acc);
            let g_norm = mul(neg(g), na[2]);
            let a_eff = add(g_norm, mul(set(p.curv_acc_in_friction as f64), acc_curv));
            let gv = if p.curv_acc_in_gradient == 1 {
                _mm256_max_pd(neg(a_eff), zero)
            } else {
                neg(g_norm)
            };
            let gt = add(g_norm, mul(set(p.curv_acc_in_tangent as f64), acc_curv));
            let f = [
                mul(mul(neg(gt), na[0]), m),
                mul(mul(neg(gt), na[1]), m),
                mul(sub(neg(g), mul(gt, na[2])), m),
            ];
            // the nearest cell: as `nearest_index`, clamped to the grid
            let inv = set(mesh.inv_csz);
            let idx = |v: __m256d, n: usize| {
                let i = _mm256_cvttpd_epi32(add(mul(v, inv), set(0.5)));
                _mm_min_epi32(_mm_max_epi32(i, _mm_setzero_si128()), _mm_set1_epi32(n as i32 - 1))
            };
            let (ci, cj) = (idx(x, mesh.ncols), idx(y, mesh.nrows));
            let cell = _mm_add_epi32(_mm_mullo_epi32(cj, _mm_set1_epi32(mesh.ncols as i32)), ci);
            // friction (SamosAT, `samosat_tau_with`), 0 where detached
            let um = _mm256_sqrt_pd(add(add(mul(u[0], u[0]), mul(u[1], u[1])), mul(u[2], u[2])));
            let rho = set(p.rho);
            let detached = _mm256_cmp_pd::<_CMP_LT_OQ>(neg(a_eff), zero);
            let sigma = mul(mul(neg(a_eff), rho), h);
            let ru2 = mul(mul(rho, um), um);
            let s = mul(set(c.rs0), add(sigma, set(0.001)));
            let (a, smu) = (add(s, ru2), mul(sigma, set(c.mu)));
            let tau = add(add(set(c.tau0), smu), div(add(mul(mul(smu, s), th), mul(ru2, a)), mul(a, th)));
            let tau = _mm256_andnot_pd(detached, tau);
            let (area, ff) = if p.explicit_friction == 1 {
                let area = div(m, mul(h, rho));
                (area, mul(area, tau))
            } else {
                let umx = _mm256_max_pd(um, set(p.vel_mag_min));
                let r = div(set(1.0), mul(mul(h, rho), umx));
                (mul(mul(m, umx), r), mul(mul(m, tau), r))
            };
            // zeros off the grid
            let mut onb = [0i64; LANES];
            for l in 0..LANES {
                onb[l] = -i64::from(b.on[q0 + l]);
            }
            let on = _mm256_castsi256_pd(_mm256_loadu_si256(onb.as_ptr() as *const __m256i));
            let (f0, f1, f2, ff) = (
                _mm256_and_pd(f[0], on),
                _mm256_and_pd(f[1], on),
                _mm256_and_pd(f[2], on),
                _mm256_and_pd(ff, on),
            );
            _mm256_storeu_pd(g3.as_mut_ptr().add(q0), _mm256_and_pd(gv, on));
            // back to four `ForceOut { f: [f0, f1, f2], ff }`
            let o = fo.as_mut_ptr().add(q0) as *mut f64;
            for (i, rec) in transpose4([f0, f1, f2, ff]).into_iter().enumerate() {
                _mm256_storeu_pd(o.add(4 * i), rec);
            }
            let mut out = Lanes {
                area: [0.0; LANES],
                tau: [0.0; LANES],
                um: [0.0; LANES],
                cell: [0; LANES],
            };
            _mm256_storeu_pd(out.area.as_mut_ptr(), area);
            _mm256_storeu_pd(out.tau.as_mut_ptr(), tau);
            _mm256_storeu_pd(out.um.as_mut_ptr(), um);
            _mm_storeu_si128(out.cell.as_mut_ptr() as *mut __m128i, cell);
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::Fields;
    use crate::friction::Friction;
    use crate::params::{FrictionModel, Params};
    use lawine_terrain::{topo, Mesh};

    /// The block gives the bits of `force_post` particle by particle: particles on and off
    /// the grid, attached and detached (`-a_eff < 0`), with the curvature in the pressure
    /// gradient or not, implicit and explicit friction, with entrainment, resistance with
    /// detrainment, or both (the demands, a cell index and `g3` per lane, the stale lanes of an
    /// earlier block overwritten), SamosAT (the vector path) and Voellmy (particle by particle),
    /// blocks of every length up to 32 (the vector path's scalar tail).
    #[test]
    fn block_matches_force_post_lane_by_lane() {
        let mesh = Mesh::new(&topo::inclined(200.0, 100.0, 5.0, 30.0));
        let fields = Fields::new(&mesh);
        let ent: Vec<f64> = (0..mesh.ncols * mesh.nrows)
            .map(|c| if c % 3 == 0 { 0.0 } else { 40.0 + c as f64 })
            .collect();
        let mut st = 3u64;
        let mut r = || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // resistance cells (with detrainment, the default: the empty fields are below its
        // thresholds, so every particle there detrains)
        let res: Vec<bool> = (0..mesh.ncols * mesh.nrows).map(|c| c % 5 == 1).collect();
        let (mut tested, mut detached, mut demanded, mut detrained) = (0, 0, 0, 0);
        for (grad, explicit, model, with_ent, with_res) in [
            (0, 0, FrictionModel::SamosAT, false, false),
            (1, 0, FrictionModel::SamosAT, true, false),
            (0, 1, FrictionModel::SamosAT, true, false),
            (1, 0, FrictionModel::SamosAT, false, true),
            (0, 0, FrictionModel::SamosAT, true, true),
            (1, 0, FrictionModel::Voellmy, false, false),
        ] {
            let mut p = Params::default();
            (p.curv_acc_in_gradient, p.explicit_friction, p.frict_model) = (grad, explicit, model);
            let ctx = StepCtx {
                p: &p,
                mesh: &mesh,
                fields: &fields,
                friction: Friction::resolve(&p, 1e6).0,
                mu_xi: None,
                ent_mass: with_ent.then_some(&ent[..]),
                res_cells: with_res.then_some(&res[..]),
                dt: 0.1,
                avx512: false,
            };
            let exchange = with_ent || with_res;
            for nb in 0..=FORCE_BLOCK {
                let mut a = vec![[0.0; 15]; nb];
                let mut on = [false; FORCE_BLOCK];
                let (mut h, mut th) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
                let mut nv = [[0.0; FORCE_BLOCK]; 3];
                let mut ne = [[0.0; FORCE_BLOCK]; 3];
                for q in 0..nb {
                    on[q] = q % 7 != 3;
                    let t = lawine_terrain::normalize([0.5 + 0.2 * r(), 0.1 * r(), 0.87]);
                    // the end normal tilted forward or back: a strong convex bend detaches
                    let e = lawine_terrain::normalize([t[0] + 1.5 * r(), t[1] + 0.3 * r(), t[2]]);
                    for c in 0..3 {
                        (nv[c][q], ne[c][q]) = (t[c], e[c]);
                    }
                    a[q] = [
                        190.0 * (r() + 0.5),
                        95.0 * (r() + 0.5),
                        500.0 * (r() + 0.5),
                        30.0 * r(),
                        10.0 * r(),
                        3.0 * r(),
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                    ];
                    h[q] = 2.0 * (r() + 0.5);
                    th[q] = ctx.friction.thickness_term(h[q]);
                }
                let col = |c: usize| a.iter().map(|v| v[c]).collect::<Vec<f64>>();
                let (x, y, m, ux, uy, uz) = (col(0), col(1), col(2), col(3), col(4), col(5));
                let b = PostIn {
                    x: &x,
                    y: &y,
                    m: &m,
                    h: &h,
                    th: &th,
                    u: [&ux, &uy, &uz],
                    nv: [&nv[0], &nv[1], &nv[2]],
                    ne: [&ne[0], &ne[1], &ne[2]],
                    on: &on,
                };
                let mut fo = vec![ForceOut::default(); nb];
                let (mut g3, mut mo) = ([0.0; FORCE_BLOCK], BlockDemands::default());
                // stale lanes from an earlier block: every lane of the block must be written
                (mo.ent, mo.det, mo.cell, mo.g3) = ([7.0; FORCE_BLOCK], [-7.0; FORCE_BLOCK], [7; FORCE_BLOCK], [7.0; FORCE_BLOCK]);
                force_post_block(&ctx, &b, &mut fo, &mut g3, exchange.then_some(&mut mo));
                for q in 0..nb {
                    let (wo, wm, wg) = if on[q] {
                        let col3 = |v: &[[f64; FORCE_BLOCK]; 3]| [v[0][q], v[1][q], v[2][q]];
                        force_post(&ctx, x[q], y[q], m[q], h[q], th[q], [ux[q], uy[q], uz[q]], col3(&nv), col3(&ne))
                    } else {
                        (ForceOut::default(), MassOut::default(), 0.0)
                    };
                    let bits = |o: &ForceOut, g: f64| (o.f.map(f64::to_bits), o.ff.to_bits(), g.to_bits());
                    assert_eq!(
                        bits(&fo[q], g3[q]),
                        bits(&wo, wg),
                        "lane {q} of {nb}, {model:?}, gradient {grad}, explicit {explicit}"
                    );
                    if exchange {
                        let mb = |o: &MassOut| (o.dm_ent.to_bits(), o.cell_u32(), o.dm_det.to_bits(), o.g3.to_bits());
                        let lane = (mo.ent[q].to_bits(), mo.cell[q], mo.det[q].to_bits(), mo.g3[q].to_bits());
                        assert_eq!(lane, mb(&wm), "demand of lane {q} of {nb}");
                        demanded += usize::from(wm.dm_ent > 0.0);
                        detrained += usize::from(wm.dm_det < 0.0);
                    }
                    tested += 1;
                    detached += usize::from(on[q] && wo.ff == 0.0);
                }
            }
        }
        assert!(
            tested > 2500 && detached > 50 && demanded > 200 && detrained > 50,
            "{tested} lanes, {detached} detached, {demanded} demands, {detrained} detrained"
        );
    }
}
