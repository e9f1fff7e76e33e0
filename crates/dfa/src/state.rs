//! The state of a running dense-flow simulation: the [`Simulation`] struct and nothing
//! else (its methods live in the stage files and in `simulation.rs`). Its layer: it
//! depends on the data modules and `ctx.rs` (the per-particle buffers it keeps between
//! steps); the stage files depend on it, never the reverse.

use crate::ctx::{PassForces, StepSums};
use crate::fields::Fields;
use crate::friction::Friction;
use crate::init::Initialised;
use crate::neighbours::NeighbourGrid;
use crate::params::{FrictionModel, Params};
use crate::particles::Particles;
use crate::results::{MassRecord, SecondaryEvent, StageTimes};
use crate::scenario::SecondaryRelease;
use crate::stop::StopCriterion;
use lawine_terrain::Mesh;

/// The [`StepCtx`] of a `Simulation` for time step `dt`: a macro, not a method, so that it
/// borrows only the fields it reads (the stages hold the particles mutably beside it).
macro_rules! step_ctx {
    ($sim:ident, $dt:expr) => {
        $crate::ctx::StepCtx {
            p: &$sim.params,
            mesh: &$sim.mesh,
            fields: &$sim.fields,
            friction: $sim.friction,
            mu_xi: $sim.mu_xi.as_ref(),
            ent_mass: $sim.ent_mass.as_deref(),
            res_cells: $sim.res_cells.as_deref(),
            dt: $dt,
            avx512: $sim.avx512 && $crate::isa::avx512_available(),
        }
    };
}
pub(crate) use step_ctx;

/// A running simulation.
pub struct Simulation {
    /// the terrain (shared with the scenario and other simulations)
    pub mesh: std::sync::Arc<Mesh>,
    /// the parameters of the run
    pub params: Params,
    /// the friction law resolved for this run
    pub friction: Friction,
    /// the configured friction model (samosATAuto before classification)
    pub friction_model: FrictionModel,
    /// The particles. Their thickness `h` is the one the last forces pass
    /// interpolated (at the positions before the last move); after a step,
    /// [`Simulation::refresh_particle_h`] gives the thickness at the current
    /// positions (the exports and [`Simulation::into_result`] call it).
    pub particles: Particles,
    /// current and peak fields on the mesh (as of the last field update)
    pub fields: Fields,
    /// simulated time \[s\]
    pub t: f64,
    /// steps done
    pub step: usize,
    /// the dense flow's stop criterion (its running maximum)
    pub stop: StopCriterion,
    pub(crate) mu_xi: Option<(Vec<f64>, Vec<f64>)>,
    /// entrainable mass per area left [kg/m2]
    pub(crate) ent_mass: Option<Vec<f64>>,
    /// resistance cells
    pub(crate) res_cells: Option<Vec<bool>>,
    /// cumulative entrained mass \[kg\] (>= 0)
    pub mass_entrained: f64,
    /// cumulative detrained mass \[kg\] (<= 0)
    pub mass_detrained: f64,
    /// mass released by secondary release areas \[kg\]
    pub mass_secondary: f64,
    /// the secondary releases so far
    pub secondary_events: Vec<SecondaryEvent>,
    pub(crate) n_particles_start: usize,
    /// wall time per stage, summed over the steps
    pub times: StageTimes,
    /// keep a pool thread busily waiting through the serial part of each step
    /// (faster when this is the only simulation in the pool; switch it off
    /// when several simulations share the pool, as a waiting thread holds up
    /// the simulation it was taken from)
    pub keep_pool_awake: bool,
    /// run the per-particle kernels' AVX-512 copies where the processor has them (default:
    /// [`crate::isa::avx512`]); the same results either way, only the speed differs
    pub avx512: bool,
    /// a particle faster than this ends the run as blown up \[m/s\] (default
    /// [`crate::SPEED_GUARD_MS`]; tests lower it to see the guard work)
    pub speed_guard: f64,
    /// where the run blew up, once it has
    pub(crate) blow_up: Option<crate::results::BlowUp>,
    /// initial particles per kernel disc
    pub(crate) nppk0: f64,
    pub(crate) secondary: Vec<SecondaryRelease>,
    /// cells whose flow triggers each secondary area
    pub(crate) secondary_trigger: Vec<Vec<usize>>,
    pub(crate) dams: Vec<crate::dam::Dam>,
    pub(crate) next_id: u32,
    pub(crate) grid: NeighbourGrid,
    pub(crate) rk: f64,
    pub(crate) dt: f64,
    pub(crate) init: Initialised,
    pub(crate) mass_initial: f64,
    pub(crate) mass_lost: f64,
    pub(crate) mass_log: Vec<MassRecord>,
    pub(crate) ke_log: Vec<f64>,
    pub(crate) perm: Vec<u32>,
    /// scratch particle store for the permutation
    pub(crate) scratch: crate::particles::PermuteScratch,
    /// the forces of the two-pass step between its passes
    pub(crate) pass: PassForces,
    /// per mesh cell, the entrainment demand of the step (`entrainment.rs`; zeros between
    /// steps; empty without entrainment)
    pub(crate) ent_demand: Vec<f64>,
    /// per chunk of [`crate::ctx::FORCE_CHUNK`] particles of the forces pass: whether one of
    /// them demands entrainment (where `entrainment.rs` looks for the takers)
    pub(crate) ent_chunks: Vec<bool>,
    /// `particles.h` was interpolated from the current fields at the current
    /// positions (by `refresh_particle_h`); the field update clears it. The
    /// forces pass interpolates `h` for its own step, and the stages after
    /// it up to the next field update (mass exchange; splitting, after the
    /// move) read that value, at the positions before the move, as before.
    pub(crate) h_fresh: bool,
    /// particle still on the DEM after the position update
    pub(crate) keep: Vec<bool>,
    /// travel angle per particle \[deg\] (only with travel_angle)
    pub(crate) ta: Vec<f64>,
    /// sums of the position update per chunk (reused between steps)
    pub(crate) chunk_sums: Vec<StepSums>,
    /// on two threads, the share of each particle pass's chunks that the step's own thread
    /// runs (the other thread the rest), set from the two sides' times of the last step
    /// (`balance.rs`; scheduling only: the results do not depend on it)
    pub(crate) splits: crate::balance::Splits,
    /// largest particle speed of the last step [m/s] (for the CFL time step)
    pub(crate) umax: f64,
    /// time step of the last step \[s\] (0 before the first)
    pub(crate) last_dt: f64,
    /// mass taken out by `take_mass` so far \[kg\]
    pub(crate) mass_taken: f64,
}
