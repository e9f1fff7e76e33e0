//! The lateral pressure force of one particle as the time step asks for it (step 7,
//! model.md §4.7): `PressureCtx` picks the method (SPH, legacy grid, none) once per step
//! and holds what it reads; `sph_copies` makes the single-precision copies of the
//! positions and masses and from them the SPH gradient sums of options 1 and 2. Depends on
//! `sph.rs`, `pairs.rs`, `grid.rs` and the data modules; `forces.rs`, `position.rs`,
//! `one_pass.rs` and `stage.rs` depend on it.

use crate::ctx::{ForceOut, FORCE_BLOCK};
use crate::fields::Fields;
use crate::neighbours::NeighbourGrid;
use crate::params::{Params, PressureMethod};
use crate::pressure;
use lawine_terrain::Mesh;

/// The SPH gradient sums of options 1 and 2 for the current (sorted) order, from
/// single-precision copies of the positions and masses, both in the permutation's free
/// buffers (no sums otherwise).
pub(crate) fn sph_copies<'a>(
    p: &Params,
    x: &[f64],
    y: &[f64],
    z: &[f64],
    m: &[f64],
    grid: &NeighbourGrid,
    scratch: &'a mut crate::particles::PermuteScratch,
    split: &mut crate::balance::PhaseSplits,
) -> pressure::pairs::GradSums<'a> {
    use pressure::pairs::GradSums;
    use pressure::sph::SphPoints32;
    if !(matches!(p.pressure_method, PressureMethod::Sph) && matches!(p.sph_option, 1 | 2)) {
        return GradSums::NONE;
    }
    // the kernel of `PressureCtx::new` (the grid's cells are one kernel radius)
    let kn = pressure::sph::Kernel::new(grid.rk, p.min_r_kern);
    let [c0, c1, c2, c3, s0, s1, s2] = scratch.free_f32x7(x.len());
    let p32 = SphPoints32::fill(x, y, z, m, &kn, SphPoints32::origin(grid, z), [c0, c1, c2, c3]);
    pressure::pairs::gradient_sums_split(&p32, grid, &kn, p.sph_option == 2, [&mut *s0, &mut *s1, &mut *s2], split);
    GradSums { x: s0, y: s1, z: s2 }
}

/// The [`PressureCtx`] of this step of a `Simulation` from the particle arrays `[x, y, z, m]`
/// (sorted by the grid): the SPH gradient sums made in the permutation's free buffers
/// ([`sph_copies`]); with `f64` it also reads the f64 arrays (sphOption 3, where the positions
/// do not move meanwhile; without, the context holds no borrow of them). A macro, not a
/// method, so that it borrows only the fields it reads (the stages hold the particles
/// mutably beside it).
macro_rules! pressure_ctx {
    ($sim:ident, [$x:expr, $y:expr, $z:expr, $m:expr]) => {{
        let grad =
            $crate::pressure::particle::sph_copies(&$sim.params, $x, $y, $z, $m, &$sim.grid, &mut $sim.scratch, &mut $sim.splits.pairs);
        $crate::pressure::particle::PressureCtx::new(&$sim.params, None, grad, &$sim.mesh, &$sim.fields, &$sim.grid, $sim.rk)
    }};
    ($sim:ident, [$x:expr, $y:expr, $z:expr, $m:expr], f64) => {{
        let grad =
            $crate::pressure::particle::sph_copies(&$sim.params, $x, $y, $z, $m, &$sim.grid, &mut $sim.scratch, &mut $sim.splits.pairs);
        let all = $crate::pressure::sph::SphPoints {
            x: $x,
            y: $y,
            z: $z,
            m: $m,
        };
        $crate::pressure::particle::PressureCtx::new(&$sim.params, Some(all), grad, &$sim.mesh, &$sim.fields, &$sim.grid, $sim.rk)
    }};
}
pub(crate) use pressure_ctx;

/// What the lateral pressure force of one particle reads (step 7).
pub(crate) struct PressureCtx<'a> {
    method: PressureMethod,
    /// the f64 positions and masses of all particles (only sphOption 3 reads its neighbours
    /// there; `None` in the one-pass step, where they move meanwhile)
    pts: Option<pressure::sph::SphPoints<'a>>,
    /// the gradient sums of options 1 and 2 (empty otherwise)
    grad: pressure::pairs::GradSums<'a>,
    kn: pressure::sph::Kernel,
    grid: &'a NeighbourGrid,
    mesh: &'a Mesh,
    fields: &'a Fields,
    g: f64,
    rho: f64,
    vmm: f64,
    opt: u8,
}

impl<'a> PressureCtx<'a> {
    /// The context of this step's pressure force; `pts` only where the sum reads the f64
    /// arrays (sphOption 3), `rk` the kernel radius \[m\].
    pub(crate) fn new(
        p: &Params,
        pts: Option<pressure::sph::SphPoints<'a>>,
        grad: pressure::pairs::GradSums<'a>,
        mesh: &'a Mesh,
        fields: &'a Fields,
        grid: &'a NeighbourGrid,
        rk: f64,
    ) -> Self {
        PressureCtx {
            method: if p.sph_option == 0 {
                PressureMethod::None
            } else {
                p.pressure_method
            },
            pts,
            grad,
            kn: pressure::sph::Kernel::new(rk, p.min_r_kern),
            grid,
            mesh,
            fields,
            g: p.grav_acc,
            rho: p.rho,
            vmm: p.vel_mag_min,
            opt: p.sph_option,
        }
    }

    /// [`PressureCtx::at`] of a block of particles `k0..k0 + m.len()` (positions `x`, `y`,
    /// masses `m`, unit normals `n`, velocities `u`, normal accelerations `g3`), added to
    /// their forces `fo`: for sphOption 1 and 2 without a branch per particle (the same
    /// products, so the same bits), else particle by particle.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn add_block(
        &self,
        k0: usize,
        [x, y, m]: [&[f64]; 3],
        n: [&[f64; FORCE_BLOCK]; 3],
        u: [&[f64]; 3],
        g3: &[f64; FORCE_BLOCK],
        fo: &mut [ForceOut],
    ) {
        let nb = m.len();
        assert!(nb <= FORCE_BLOCK && fo.len() == nb && x.len() == nb && y.len() == nb && u.iter().all(|c| c.len() == nb));
        if matches!(self.method, PressureMethod::Sph) && matches!(self.opt, 1 | 2) {
            // `force_at` of options 1 and 2: the sum times m g3 / rho
            let (gx, gy, gz) = (&self.grad.x[k0..k0 + nb], &self.grad.y[k0..k0 + nb], &self.grad.z[k0..k0 + nb]);
            for q in 0..nb {
                let g = if self.opt == 1 { self.g } else { g3[q] };
                let f = m[q] * g / self.rho;
                let o = &mut fo[q].f;
                o[0] += gx[q] as f64 * f;
                o[1] += gy[q] as f64 * f;
                o[2] += gz[q] as f64 * f;
            }
        } else {
            for q in 0..nb {
                let fs = self.at(
                    k0 + q,
                    [x[q], y[q], m[q]],
                    [n[0][q], n[1][q], n[2][q]],
                    [u[0][q], u[1][q], u[2][q]],
                    g3[q],
                );
                for c in 0..3 {
                    fo[q].f[c] += fs[c];
                }
            }
        }
    }

    /// The lateral pressure force on particle `k` at `own = [x, y, m]` with unit normal `n`,
    /// velocity `u` (after the viscosity) and normal acceleration `g3`.
    #[inline]
    pub(crate) fn at(&self, k: usize, own: [f64; 3], n: [f64; 3], u: [f64; 3], g3: f64) -> [f64; 3] {
        match self.method {
            PressureMethod::Sph => {
                let g3 = if self.opt == 1 { self.g } else { g3 };
                force_at(
                    k,
                    own,
                    self.pts.as_ref(),
                    &self.grad,
                    self.grid,
                    &self.kn,
                    self.opt,
                    g3,
                    n,
                    u,
                    self.rho,
                    self.vmm,
                )
            }
            PressureMethod::Grid => match self.mesh.stencil(own[0], own[1]) {
                Some(s) => pressure::grid::force(own[2], self.g, &s, self.mesh.csz, self.fields.ft_corners(&s)),
                None => [0.0; 3],
            },
            PressureMethod::None => [0.0; 3],
        }
    }
}

/// Force on particle `k` \[N\] for `sphOption` `option`, with its position and mass
/// `own = [x, y, m]` (f64; the position finds its neighbour cells for option 3), effective
/// gravity `g3`, unit normal `n` and velocity `u` (the last two for option 3). Options 1 and 2
/// read the particle's sum in `grad`, option 3 sums its neighbours in `pts` (the f64 arrays of
/// all particles; it panics without them).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn force_at(
    k: usize,
    own: [f64; 3],
    pts: Option<&pressure::sph::SphPoints>,
    grad: &pressure::pairs::GradSums,
    grid: &NeighbourGrid,
    kn: &pressure::sph::Kernel,
    option: u8,
    g3: f64,
    n: [f64; 3],
    u: [f64; 3],
    rho: f64,
    vel_mag_min: f64,
) -> [f64; 3] {
    let s = match option {
        1 | 2 => [grad.x[k] as f64, grad.y[k] as f64, grad.z[k] as f64],
        3 => pressure::sph::gradient_sum_tangent(k, pts.expect("sphOption 3 reads the f64 positions"), grid, kn, n, u, vel_mag_min),
        _ => [0.0; 3],
    };
    let f = own[2] * g3 / rho;
    [s[0] * f, s[1] * f, s[2] * f]
}

/// Force on particle `k` \[N\]: `F = -m_k g_3 grad h_k` with
/// `grad h_k = (1/rho) sum_l m_l dW/dr(r_kl) (x_k - x_l)/r_kl`. Makes the
/// single-precision copies and the gradient sums of all particles on every call (for tests;
/// the solver makes them once per step and calls [`force_at`]).
#[allow(clippy::too_many_arguments)]
pub fn force(
    k: usize,
    inp: &pressure::sph::SphInput,
    grid: &NeighbourGrid,
    option: u8,
    rk: f64,
    min_r_kern: f64,
    rho: f64,
    vel_mag_min: f64,
) -> [f64; 3] {
    let pts = pressure::sph::SphPoints {
        x: inp.x,
        y: inp.y,
        z: inp.z,
        m: inp.m,
    };
    let u = [inp.ux[k], inp.uy[k], inp.uz[k]];
    let n = inp.x.len();
    let mut b = vec![vec![0.0f32; n]; 7];
    let [b0, b1, b2, b3, s0, s1, s2] = &mut b[..] else {
        unreachable!("seven buffers")
    };
    let kn = pressure::sph::Kernel::new(rk, min_r_kern);
    let p32 = pressure::sph::SphPoints32::fill(
        inp.x,
        inp.y,
        inp.z,
        inp.m,
        &kn,
        pressure::sph::SphPoints32::origin(grid, inp.z),
        [b0, b1, b2, b3],
    );
    if matches!(option, 1 | 2) {
        pressure::pairs::gradient_sums(&p32, grid, &kn, option == 2, [&mut *s0, &mut *s1, &mut *s2]);
    }
    let grad = pressure::pairs::GradSums { x: s0, y: s1, z: s2 };
    force_at(
        k,
        [inp.x[k], inp.y[k], inp.m[k]],
        Some(&pts),
        &grad,
        grid,
        &kn,
        option,
        inp.g3[k],
        inp.n[k],
        u,
        rho,
        vel_mag_min,
    )
}
