//! Steps 1-8 of the time step in one pass over the particles, [`Simulation::stage_move`].
//!
//! Why a second path exists: the forces (steps 1-7) and the position update (step 8) of a
//! block of particles read and write the same arrays, so running both while the block is
//! in the cache saves a whole pass over memory per step (the forces never go to `PassForces`):
//! it is the step of the runs without mass exchange. It is exact only when no mass
//! changes between the forces and the pressure (no entrainment, no resistance) and the
//! pressure reads no neighbour that moves meanwhile (sphOption 3 reads the f64 positions;
//! options 1 and 2 read the single-precision copies made before the pass): then the
//! particles come out bit for bit as from the two-pass path (`forces.rs`, `entrainment.rs`,
//! `pressure/stage.rs`, `position.rs`), and the step's sums too below 4 096 particles, where
//! both sum per 256 particles (a test checks it). Both paths run the same per-block
//! kernels, [`forces_block`] and [`position_block`], on the same chunk and block views
//! ([`move_arrays`], [`ForceBlock::new`]); only the order of the passes and the chunk sizes
//! differ.

use crate::ctx::{blocks, BlockScratch, ForceOut, StepSums, FORCE_BLOCK, FORCE_CHUNK};
use crate::forces::{forces_block, ForceBlock};
use crate::params::PressureMethod;
use crate::position::{move_arrays, position_block};
use crate::pressure::particle::pressure_ctx;
use crate::state::{step_ctx, Simulation};

impl Simulation {
    /// Whether the whole step's particle work runs in one pass ([`Simulation::stage_move`]):
    /// no mass changes between the forces and the pressure (no entrainment or resistance), and
    /// no pressure that reads the other particles' positions as they move (sphOption 3 reads
    /// the f64 arrays; options 1 and 2 read the copies made before the pass).
    pub(crate) fn one_pass(&self) -> bool {
        self.ent_mass.is_none() && self.res_cells.is_none() && !self.pressure_reads_moving()
    }

    /// Whether the lateral pressure reads the other particles' f64 positions (sphOption 3), so
    /// that it cannot run inside a pass that moves them (options 1 and 2 read copies made before).
    pub(crate) fn pressure_reads_moving(&self) -> bool {
        matches!(self.params.pressure_method, PressureMethod::Sph) && self.params.sph_option == 3
    }

    /// Steps 1-8 in one pass over the particles (when [`Simulation::one_pass`]): each block of
    /// particles gets its forces, the lateral pressure (from the single-precision copies of
    /// the positions and masses made before the pass, so a neighbour that already moved is
    /// seen where it was) and its new velocity and position, while its arrays are in the
    /// cache; the forces never leave the block (no `PassForces`). The same arithmetic as
    /// [`Simulation::stage_forces`] and [`Simulation::stage_position`] one after the other;
    /// the sums per chunk of [`FORCE_CHUNK`] particles, added in chunk order (the chunks on
    /// the threads of `balance.rs`: on two, a run of chunks per thread).
    pub(crate) fn stage_move(&mut self, dt: f64) -> StepSums {
        let n = self.particles.len();
        self.keep.clear();
        crate::grow::resize(&mut self.keep, n, true);
        let ctx = step_ctx!(self, dt);
        let dams = &self.dams;
        let pp = &self.particles;
        let pc = pressure_ctx!(self, [&pp.x, &pp.y, &pp.z, &pp.m]);
        let mut chunks = std::mem::take(&mut self.chunk_sums);
        let ch = FORCE_CHUNK;
        let (m, parts) = move_arrays(&mut self.particles, &mut self.keep, ch);
        parts.run(&mut self.splits.moves, &mut chunks, |ci, mut c| {
            let mut s = StepSums::default();
            let mut fo = [ForceOut::default(); FORCE_BLOCK];
            let mut sc = BlockScratch::default();
            let mc = &m[ci * ch..ci * ch + c.x.len()];
            for r in blocks(c.x.len()) {
                let nb = r.len();
                {
                    let blk = ForceBlock::new(ci * ch + r.start, [&*c.x, &*c.y, &*c.z], mc, r.clone());
                    let [ux, uy, uz] = &mut c.u;
                    let u = [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]];
                    forces_block(&ctx, Some(&pc), &blk, u, &mut c.h[r.clone()], &mut fo[..nb], None, &mut sc.proj);
                }
                position_block(&ctx, dams, &fo[..nb], &mc[r.clone()], c.block(r), &mut s, &mut sc);
            }
            s
        });
        let tot = StepSums::total(&chunks);
        self.chunk_sums = chunks;
        tot
    }
}
