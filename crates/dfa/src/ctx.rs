//! What the per-particle stages of one time step share: the read-only context of the step
//! ([`StepCtx`]), the per-particle results that pass from one stage to the next
//! ([`ForceOut`], [`MassOut`], [`StepSums`]) and where the two-pass step keeps them between
//! its passes ([`PassForces`], [`DemandSink`]), the sizes of tasks and blocks, and the
//! block-wise helpers that more than one stage uses. Depends on the crate's data modules
//! only (params, fields, friction, terrain, and `neighbours.rs`'s `SharedSlice`); every stage
//! file depends on it.

use crate::fields::Fields;
use crate::friction::Friction;
use crate::neighbours::SharedSlice;
use crate::params::Params;
use lawine_terrain::{Mesh, ProjectedBlock};

/// Fewest particles per rayon task in the per-particle stages.
pub(crate) const MIN_LEN: usize = 256;
/// Particles per chunk of the position update for `n` particles: its sums are per chunk,
/// so the size depends on `n` alone, never on the threads; a few thousand particles are cut
/// finer so that two threads share them evenly (avaKot's 3 420: 14 chunks of 256, not
/// 2 048 : 1 372 in chunks of 1024), larger runs keep 1024 (fewer tasks moving between threads).
pub(crate) fn pos_chunk(n: usize) -> usize {
    if n < 8 * 512 {
        256
    } else if n < 8 * 1024 {
        512
    } else {
        1024
    }
}

/// Particles per task of the forces stage: smaller than `pos_chunk` (its results do not
/// depend on the chunks, no sums), so that two threads share a few thousand particles evenly
/// (avaKot's 3 420 particles were 2 048 : 1 372 in chunks of 1024).
pub(crate) const FORCE_CHUNK: usize = 256;

/// Particles per block of the phased per-particle stages (see [`crate::forces::force_pre_block`]).
pub(crate) const FORCE_BLOCK: usize = 32;

/// The block's particles after `move_pre` (`move_pre.rs`), lane by lane: the new velocity `un` and the
/// position `(x, y, z)` to project, where `live` (a particle with mass); `(0, 0, 0)` and an
/// undefined `un` where not.
pub(crate) struct PreBlock {
    pub(crate) un: [[f64; FORCE_BLOCK]; 3],
    pub(crate) x: [f64; FORCE_BLOCK],
    pub(crate) y: [f64; FORCE_BLOCK],
    pub(crate) z: [f64; FORCE_BLOCK],
    pub(crate) live: [bool; FORCE_BLOCK],
}

impl Default for PreBlock {
    fn default() -> Self {
        PreBlock {
            un: [[0.0; FORCE_BLOCK]; 3],
            x: [0.0; FORCE_BLOCK],
            y: [0.0; FORCE_BLOCK],
            z: [0.0; FORCE_BLOCK],
            live: [false; FORCE_BLOCK],
        }
    }
}

/// The per-block arrays of the phased kernels (`forces_block`, `position_block`) that are
/// too large to zero for every block of 32 particles: made once per task and written before
/// they are read, block after block (the lanes past a block's length hold what an earlier
/// block left and are computed on, never used).
#[derive(Default)]
pub(crate) struct BlockScratch {
    /// the projected end points (forces) or new positions (position update)
    pub(crate) proj: ProjectedBlock<FORCE_BLOCK>,
    /// the position update's first phase
    pub(crate) pre: PreBlock,
}

/// What the per-particle stages of one step read.
pub(crate) struct StepCtx<'a> {
    pub(crate) p: &'a Params,
    pub(crate) mesh: &'a Mesh,
    pub(crate) fields: &'a Fields,
    pub(crate) friction: Friction,
    pub(crate) mu_xi: Option<&'a (Vec<f64>, Vec<f64>)>,
    pub(crate) ent_mass: Option<&'a [f64]>,
    pub(crate) res_cells: Option<&'a [bool]>,
    pub(crate) dt: f64,
    /// run the block kernels' AVX-512 copies (`crate::isa`); true only where the processor
    /// has AVX-512 (the kernels rely on it)
    pub(crate) avx512: bool,
}

/// Forces on one particle (steps 1-7); its velocity after the artificial
/// viscosity goes back into the particle store. `repr(C)`: four f64 in this order, which the
/// vector path of the position update loads whole (`move_pre.rs`).
#[derive(Clone, Copy, Default)]
#[repr(C)]
pub(crate) struct ForceOut {
    /// gravity, tangential part, plus the lateral pressure force once step 7 ran \[N\]
    pub(crate) f: [f64; 3],
    /// friction (and resistance) factor
    pub(crate) ff: f64,
}

/// Mass exchange demand of one particle (only with entrainment or resistance).
#[derive(Clone, Copy, Default)]
pub(crate) struct MassOut {
    /// entrainment demand \[kg\] and the cell it is taken from
    pub(crate) dm_ent: f64,
    pub(crate) cell: usize,
    /// detrained mass (<= 0) \[kg\]
    pub(crate) dm_det: f64,
    /// normal acceleration for the SPH pressure (sph_option 2), which runs after the exchange
    pub(crate) g3: f64,
}

impl MassOut {
    /// The particle's cell as stored between the passes ([`DemandSink`]).
    #[inline]
    pub(crate) fn cell_u32(&self) -> u32 {
        u32::try_from(self.cell).expect("mesh cell index fits in u32")
    }
}

/// What the two-pass step keeps per particle from its forces pass to its position pass, as
/// arrays ([`crate::forces`] writes them; `entrainment.rs`, `pressure/stage.rs` and
/// `position.rs` read and change them): the [`ForceOut`] of every particle (the forces and the
/// friction factor, written by the forces kernel in place), and with mass exchange the normal accelerations `g3` of [`MassOut`] (the
/// pressure, which reads them, runs after the exchange). The mass exchange demands wait in
/// the permutation's free buffers instead ([`DemandSink`]). Empty in the one-pass step.
#[derive(Default)]
pub(crate) struct PassForces {
    pub(crate) fo: Vec<ForceOut>,
    pub(crate) g3: Vec<f64>,
}

/// Where the forces pass writes each particle's [`MassOut`], from several threads at distinct
/// indices, block by block ([`BlockDemands`]): the demands (`ent`, `det`) and the cell in the
/// permutation's free buffers (`PermuteScratch::free_f64x2_u32`, free from the forces pass to
/// the end of the exchange), `g3` in [`PassForces::g3`].
#[derive(Clone, Copy)]
pub(crate) struct DemandSink {
    pub(crate) ent: SharedSlice<f64>,
    pub(crate) det: SharedSlice<f64>,
    pub(crate) cell: SharedSlice<u32>,
    pub(crate) g3: SharedSlice<f64>,
}

impl DemandSink {
    /// The demands of the block of particles `k0..k0 + nb` (its first `nb` lanes), as slices.
    ///
    /// # Safety
    /// No other thread writes or reads those indices meanwhile (each task writes its own
    /// particles).
    #[inline]
    pub(crate) unsafe fn write_block(&self, k0: usize, nb: usize, d: &BlockDemands) {
        let r = k0..k0 + nb;
        // SAFETY: as the caller guarantees
        unsafe {
            self.ent.slice(r.clone()).copy_from_slice(&d.ent[..nb]);
            self.det.slice(r.clone()).copy_from_slice(&d.det[..nb]);
            self.cell.slice(r.clone()).copy_from_slice(&d.cell[..nb]);
            self.g3.slice(r).copy_from_slice(&d.g3[..nb]);
        }
    }
}

/// The [`MassOut`] of a block's particles, lane by lane (what the forces kernel gives the
/// two-pass step's sink, [`DemandSink::write_block`]): a particle off the grid demands nothing,
/// in cell 0, with `g3` 0 (as `MassOut::default()`).
#[derive(Clone, Copy)]
pub(crate) struct BlockDemands {
    pub(crate) ent: [f64; FORCE_BLOCK],
    pub(crate) det: [f64; FORCE_BLOCK],
    pub(crate) cell: [u32; FORCE_BLOCK],
    pub(crate) g3: [f64; FORCE_BLOCK],
}

impl Default for BlockDemands {
    fn default() -> Self {
        BlockDemands {
            ent: [0.0; FORCE_BLOCK],
            det: [0.0; FORCE_BLOCK],
            cell: [0; FORCE_BLOCK],
            g3: [0.0; FORCE_BLOCK],
        }
    }
}

impl BlockDemands {
    /// Lane `q` from one particle's [`MassOut`].
    #[inline]
    pub(crate) fn set(&mut self, q: usize, o: &MassOut) {
        (self.ent[q], self.det[q], self.cell[q], self.g3[q]) = (o.dm_ent, o.dm_det, o.cell_u32(), o.g3);
    }
}

/// Sums of the position update over (a chunk of) the particles.
#[derive(Clone, Copy, Default)]
pub(crate) struct StepSums {
    /// kinetic energy \[J\]
    pub(crate) ke: f64,
    /// mass faster than u_flowing_threshold \[kg\]
    pub(crate) flowing: f64,
    /// mass of the particles that left the DEM \[kg\]
    pub(crate) lost: f64,
    /// largest speed [m/s]
    pub(crate) umax: f64,
    /// some particle left the DEM
    pub(crate) removed: bool,
}

impl StepSums {
    /// The chunks' sums added in chunk order.
    pub(crate) fn total(chunks: &[StepSums]) -> StepSums {
        let mut tot = StepSums::default();
        for c in chunks {
            tot.ke += c.ke;
            tot.flowing += c.flowing;
            tot.lost += c.lost;
            tot.umax = tot.umax.max(c.umax);
            tot.removed |= c.removed;
        }
        tot
    }
}

/// The blocks of (at most) [`FORCE_BLOCK`] particles of a run of `len` particles, in order.
#[inline]
pub(crate) fn blocks(len: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    (0..len).step_by(FORCE_BLOCK).map(move |b0| b0..(b0 + FORCE_BLOCK).min(len))
}

/// `normalize` of the `n` vectors `(x, y, z)[..n]` in place, written over
/// lanes without branches so that it compiles to vector square roots and
/// divisions (the same bits as `normalize`).
#[inline(always)]
pub(crate) fn normalize_block(x: &mut [f64; FORCE_BLOCK], y: &mut [f64; FORCE_BLOCK], z: &mut [f64; FORCE_BLOCK]) {
    for l in 0..FORCE_BLOCK {
        let n = (x[l] * x[l] + y[l] * y[l] + z[l] * z[l]).sqrt();
        let pos = n > 0.0;
        let r = 1.0 / n;
        x[l] = if pos { x[l] * r } else { 0.0 };
        y[l] = if pos { y[l] * r } else { 0.0 };
        z[l] = if pos { z[l] * r } else { 0.0 };
    }
}
