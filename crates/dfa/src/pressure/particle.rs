//! The lateral pressure force of one particle as the time step asks for it (step 7,
//! model.md §4.7): [`PressureCtx`] picks the method (SPH, legacy grid, none) once per step
//! and holds what it reads; [`sph_copies`] makes the single-precision copies of the
//! positions and masses that the SPH sum of options 1 and 2 reads. Depends on `sph.rs`,
//! `grid.rs` and the data modules; `forces.rs` and `stage.rs` depend on it.

use crate::fields::Fields;
use crate::neighbours::{NearBands, NeighbourGrid};
use crate::params::{Params, PressureMethod};
use crate::pressure;
use lawine_terrain::Mesh;

/// The single-precision copies of the sorted positions and masses that the SPH sum of
/// options 1 and 2 reads, made in the permutation's free buffers (empty otherwise).
pub(crate) fn sph_copies<'a>(
    p: &Params,
    x: &[f64],
    y: &[f64],
    z: &[f64],
    m: &[f64],
    grid: &NeighbourGrid,
    scratch: &'a mut crate::particles::PermuteScratch,
) -> pressure::sph::SphPoints32<'a> {
    use pressure::sph::SphPoints32;
    if !(matches!(p.pressure_method, PressureMethod::Sph) && matches!(p.sph_option, 1 | 2)) {
        return SphPoints32 {
            x: &[],
            y: &[],
            z: &[],
            md: &[],
        };
    }
    // the kernel of `PressureCtx::new` (the grid's cells are one kernel radius)
    let kn = pressure::sph::Kernel::new(grid.rk, p.min_r_kern);
    SphPoints32::fill(x, y, z, m, &kn, SphPoints32::origin(grid, z), scratch.free_f32x4(x.len()))
}

/// What the lateral pressure force of one particle reads (step 7).
pub(crate) struct PressureCtx<'a> {
    method: PressureMethod,
    /// the f64 positions and masses of all particles (only sphOption 3 reads its neighbours
    /// there; `None` in the one-pass step, where they move meanwhile)
    pts: Option<pressure::sph::SphPoints<'a>>,
    /// single-precision copies of the positions and masses (empty unless the SPH sum of
    /// options 1 and 2 reads them)
    p32: pressure::sph::SphPoints32<'a>,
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
        p32: pressure::sph::SphPoints32<'a>,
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
            p32,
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

    /// The lateral pressure force on particle `k` at `own = [x, y, m]` with unit normal `n`,
    /// velocity `u` (after the viscosity) and normal acceleration `g3`; `near` keeps the SPH
    /// neighbour bands of the last particle's cell for the next (one per block of particles).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn at(&self, k: usize, near: &mut NearBands, own: [f64; 3], n: [f64; 3], u: [f64; 3], g3: f64) -> [f64; 3] {
        match self.method {
            PressureMethod::Sph => {
                let g3 = if self.opt == 1 { self.g } else { g3 };
                pressure::sph::force_at(
                    k,
                    near,
                    own,
                    self.pts.as_ref(),
                    &self.p32,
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
