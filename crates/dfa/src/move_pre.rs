//! The first phase of step 8 (model.md §4.8) for a block of particles: the new velocity
//! (forces, then the implicit friction) and the new position before its projection onto
//! the terrain, [`move_pre_block`]; four particles per AVX2 vector where the build has AVX2
//! and the friction is implicit (the default), the same operations lane by lane as
//! [`move_pre`] (the same bits; a test compares them), else particle by particle.

use crate::ctx::{ForceOut, PreBlock, StepCtx, FORCE_BLOCK};
use lawine_terrain::{norm, normalize};

impl PreBlock {
    /// Lane `q` from a [`move_pre`] result.
    #[inline(always)]
    fn set(&mut self, q: usize, p: Option<([f64; 3], f64, f64, f64)>) {
        self.live[q] = p.is_some();
        let (un, x, y, z) = p.unwrap_or(([0.0; 3], 0.0, 0.0, 0.0));
        for c in 0..3 {
            self.un[c][q] = un[c];
        }
        (self.x[q], self.y[q], self.z[q]) = (x, y, z);
    }
}

/// [`move_pre`] of the block's particles (forces `fo`, velocities `u`, masses `m`,
/// positions `x`, `y`, `z`, all of the block's length) into `out`.
#[inline(always)]
pub(crate) fn move_pre_block(ctx: &StepCtx, fo: &[ForceOut], u: [&[f64]; 3], m: &[f64], [x, y, z]: [&[f64]; 3], out: &mut PreBlock) {
    let nb = m.len();
    assert!(nb <= FORCE_BLOCK && fo.len() == nb && x.len() == nb && y.len() == nb && z.len() == nb && u.iter().all(|c| c.len() == nb));
    #[allow(unused_mut)]
    let mut q0 = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if ctx.p.explicit_friction != 1 {
        while q0 + avx2::LANES <= nb {
            // SAFETY: AVX2 is enabled for this build; lanes `q0..q0 + 4` lie in every slice
            // (asserted above) and in `out`'s arrays (`nb <= FORCE_BLOCK`)
            unsafe { avx2::four(ctx, fo, u, m, [x, y, z], q0, out) };
            q0 += avx2::LANES;
        }
    }
    for q in q0..nb {
        out.set(q, move_pre(ctx, &fo[q], [u[0][q], u[1][q], u[2][q]], m[q], x[q], y[q], z[q]));
    }
}

/// Step 8 (§4.8) for one particle of mass `m` at (x, y, z) with forces `o`
/// (the lateral pressure force included), in phases over blocks of particles
/// like the forces (see [`force_pre_block`]): [`move_pre`], the new velocity and
/// the new position before the projection (`None` for a massless particle);
/// the positions projected onto the terrain (`Mesh::project_samos_block`);
/// the normals there and the velocities in the tangent planes
/// ([`normalize_block`], [`tangential_block`]); [`move_post`].
#[inline(always)]
pub(crate) fn move_pre(ctx: &StepCtx, o: &ForceOut, u: [f64; 3], m: f64, x: f64, y: f64, z: f64) -> Option<([f64; 3], f64, f64, f64)> {
    let (p, dt) = (ctx.p, ctx.dt);
    if m <= 0.0 {
        return None;
    }
    let umag0 = norm(u);
    let mut un = [0.0; 3];
    let mut dt_stop = dt;
    if p.explicit_friction == 1 {
        for c in 0..3 {
            un[c] = u[c] + o.f[c] * dt / m;
        }
        let unm = norm(un);
        if unm < dt * o.ff / m {
            dt_stop = if umag0 <= 0.0 || o.ff <= 0.0 { 0.0 } else { m * unm / o.ff };
            un = [0.0; 3];
        } else {
            let d = normalize(un);
            for c in 0..3 {
                un[c] -= d[c] * o.ff * dt / m;
            }
        }
    } else {
        // `(u + f dt / m) / (1 + dt ff / m)` as `(u m + f dt) / (m + ff dt)`: one division
        // instead of five
        let r = 1.0 / (m + o.ff * dt);
        for c in 0..3 {
            un[c] = (u[c] * m + o.f[c] * dt) * r;
        }
    }
    let (xn, yn, zn) = if p.centered_position == 1 {
        (
            x + dt_stop * 0.5 * (u[0] + un[0]),
            y + dt_stop * 0.5 * (u[1] + un[1]),
            z + dt_stop * 0.5 * (u[2] + un[2]),
        )
    } else {
        (x + dt_stop * un[0], y + dt_stop * un[1], z + dt_stop * un[2])
    };
    Some((un, xn, yn, zn))
}

/// [`move_pre`] with implicit friction, four particles per vector: the same operations in the
/// same order lane by lane (no fused multiply-add), so the same bits.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{ForceOut, PreBlock, StepCtx};
    use lawine_terrain::stencil_block::avx2::transpose4;
    use std::arch::x86_64::*;

    /// Particles per vector.
    pub(super) const LANES: usize = 4;

    /// Lanes `q0..q0 + 4`.
    ///
    /// # Safety
    /// AVX2 is enabled; `q0 + 4` is at most the length of every slice and `FORCE_BLOCK`;
    /// the friction is implicit (`explicit_friction != 1`).
    #[inline(always)]
    pub(super) unsafe fn four(
        ctx: &StepCtx,
        fo: &[ForceOut],
        u: [&[f64]; 3],
        m: &[f64],
        [x, y, z]: [&[f64]; 3],
        q0: usize,
        out: &mut PreBlock,
    ) {
        debug_assert!(q0 + LANES <= m.len() && ctx.p.explicit_friction != 1);
        // SAFETY: every load reads lanes `q0..q0 + 4` of its slice (`ForceOut` is four f64,
        // `repr(C)`), every store writes lanes `q0..q0 + 4` of `out`'s arrays
        unsafe {
            // four `ForceOut { f: [f0, f1, f2], ff }`, transposed to f0, f1, f2, ff per lane
            let p = fo.as_ptr().add(q0) as *const f64;
            let r = [
                _mm256_loadu_pd(p),
                _mm256_loadu_pd(p.add(4)),
                _mm256_loadu_pd(p.add(8)),
                _mm256_loadu_pd(p.add(12)),
            ];
            let [f0, f1, f2, ff] = transpose4(r);
            let f = [f0, f1, f2];
            let mv = _mm256_loadu_pd(m.as_ptr().add(q0));
            // `m <= 0` gives None: live where not (NaN included, as the scalar comparison)
            let live = _mm256_cmp_pd::<_CMP_NLE_UQ>(mv, _mm256_setzero_pd());
            let dt = _mm256_set1_pd(ctx.dt);
            let uv = [
                _mm256_loadu_pd(u[0].as_ptr().add(q0)),
                _mm256_loadu_pd(u[1].as_ptr().add(q0)),
                _mm256_loadu_pd(u[2].as_ptr().add(q0)),
            ];
            // un = (u m + f dt) times 1 / (m + ff dt)
            let r = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_add_pd(mv, _mm256_mul_pd(ff, dt)));
            let mut un = [_mm256_setzero_pd(); 3];
            for c in 0..3 {
                un[c] = _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(uv[c], mv), _mm256_mul_pd(f[c], dt)), r);
                _mm256_storeu_pd(out.un[c].as_mut_ptr().add(q0), un[c]);
            }
            let pos = [
                _mm256_loadu_pd(x.as_ptr().add(q0)),
                _mm256_loadu_pd(y.as_ptr().add(q0)),
                _mm256_loadu_pd(z.as_ptr().add(q0)),
            ];
            let half = _mm256_mul_pd(dt, _mm256_set1_pd(0.5));
            let dst = [out.x.as_mut_ptr(), out.y.as_mut_ptr(), out.z.as_mut_ptr()];
            for c in 0..3 {
                let moved = if ctx.p.centered_position == 1 {
                    _mm256_add_pd(pos[c], _mm256_mul_pd(half, _mm256_add_pd(uv[c], un[c])))
                } else {
                    _mm256_add_pd(pos[c], _mm256_mul_pd(dt, un[c]))
                };
                // (0, 0, 0) where not live, as the scalar path
                _mm256_storeu_pd(dst[c].add(q0), _mm256_and_pd(moved, live));
            }
            let bits = _mm256_movemask_pd(live);
            for l in 0..LANES {
                out.live[q0 + l] = bits & (1 << l) != 0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::Fields;
    use crate::friction::Friction;
    use crate::params::Params;
    use lawine_terrain::{topo, Mesh};

    /// The block gives the bits of `move_pre` particle by particle: masses positive, zero,
    /// negative and NaN, every option of the friction and the position, blocks of every
    /// length up to 32 (the vector path and its scalar tail).
    #[test]
    fn block_matches_move_pre_lane_by_lane() {
        let mut st = 7u64;
        let mut r = || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut live, mut dead) = (0, 0);
        for (explicit, centered) in [(0, 1), (0, 0), (1, 1)] {
            let mut p = Params::default();
            (p.explicit_friction, p.centered_position) = (explicit, centered);
            let mesh = Mesh::new(&topo::flat(100.0, 50.0, 5.0));
            let fields = Fields::new(&mesh);
            let ctx = StepCtx {
                p: &p,
                mesh: &mesh,
                fields: &fields,
                friction: Friction::resolve(&p, 1e5).0,
                mu_xi: None,
                ent_mass: None,
                res_cells: None,
                dt: 0.1,
                avx512: false,
            };
            for nb in 0..=FORCE_BLOCK {
                let mut fo = vec![ForceOut::default(); nb];
                let mut a: Vec<[f64; 7]> = vec![[0.0; 7]; nb];
                for q in 0..nb {
                    fo[q] = ForceOut {
                        f: [1e4 * r(), 1e4 * r(), 1e4 * r()],
                        ff: 500.0 * (r() + 0.5),
                    };
                    a[q] = [
                        20.0 * r(),
                        20.0 * r(),
                        5.0 * r(),
                        200.0 * (r() + 0.5),
                        100.0 * r(),
                        100.0 * r(),
                        50.0 * r(),
                    ];
                    a[q][3] = match q % 9 {
                        3 => 0.0,
                        5 => -1.0,
                        7 => f64::NAN,
                        _ => a[q][3],
                    };
                }
                let col = |c: usize| a.iter().map(|v| v[c]).collect::<Vec<f64>>();
                let (ux, uy, uz, m, x, y, z) = (col(0), col(1), col(2), col(3), col(4), col(5), col(6));
                let mut out = PreBlock::default();
                move_pre_block(&ctx, &fo, [&ux, &uy, &uz], &m, [&x, &y, &z], &mut out);
                for q in 0..nb {
                    let want = move_pre(&ctx, &fo[q], [ux[q], uy[q], uz[q]], m[q], x[q], y[q], z[q]);
                    assert_eq!(out.live[q], want.is_some(), "lane {q} of {nb}");
                    let Some((un, xn, yn, zn)) = want else {
                        dead += 1;
                        continue;
                    };
                    live += 1;
                    let got = [out.un[0][q], out.un[1][q], out.un[2][q], out.x[q], out.y[q], out.z[q]];
                    let want = [un[0], un[1], un[2], xn, yn, zn];
                    assert_eq!(
                        got.map(f64::to_bits),
                        want.map(f64::to_bits),
                        "lane {q} of {nb}, explicit {explicit}, centered {centered}"
                    );
                }
            }
        }
        assert!(live > 1000 && dead > 100, "{live} live, {dead} without mass");
    }
}
