//! lawine-dfa: the Lagrangian dense-flow avalanche solver (docs/model.md). No file I/O: a
//! [`Scenario`] goes in, a [`Simulation`] steps it, a [`SimResult`] comes out.
//!
//! Depends on `lawine-terrain` only (and general-purpose crates). Never on `lawine-io`,
//! `lawine-cli` or `lawine-analysis`: they depend on it. A future powder-snow crate
//! (`lawine-psa`) depends on `lawine-terrain` only, never on this crate; a coupling crate
//! will own both a dense [`Simulation`] and the cloud, and drive them through
//! [`Simulation::advance_unstopped`], [`Simulation::take_mass`] and the public state.
//!
//! # Layering
//!
//! The files form layers; a file uses only files of the layers below it, and in layer 4 the
//! files noted (no import circles):
//!
//! 1. `sum.rs` (deterministic sums), `grow.rs` (growth of the per-particle arrays), `awake.rs`
//!    (waiting busily inside a step), `llc.rs` (whether the cores share a last-level cache);
//!    the data and physics modules `params.rs`, `friction.rs`, `stop.rs`, `particles.rs`,
//!    `neighbours.rs`, `fields.rs` (uses `llc.rs`), `init.rs`, `dam.rs`, `pressure/sph.rs`,
//!    `pressure/grid.rs`, `pressure/pairs.rs` (the SPH sums over the pairs of neighbours; uses
//!    `pressure/sph.rs` and `neighbours.rs`).
//! 2. `scenario.rs` (what goes in), `results.rs` (what comes out), `ctx.rs` (what the
//!    per-particle stages of a step share), `pressure/particle.rs` (the pressure force of
//!    one particle and of a block).
//! 3. `state.rs`: the [`Simulation`] struct alone.
//! 4. The stages of the step, each an `impl Simulation` block named after its physics:
//!    `entrainment.rs` and `resistance.rs` (their per-particle formulas are used by
//!    `force_post.rs`), `force_post.rs` (phase 3 of the forces: a particle, and a block four
//!    per AVX2 vector) and `move_pre.rs` (the first phase of step 8, likewise), `forces.rs`
//!    (uses `force_post.rs`), `pressure/stage.rs`, `position.rs` (uses `move_pre.rs`),
//!    `one_pass.rs` (uses `forces.rs` and `position.rs`), `split.rs`, `secondary.rs`,
//!    `field_update.rs`.
//! 5. `simulation.rs`: construction, the time loop over the stages, the public methods.
//!
//! The step's stages in order, with their files, are listed in docs/design.md ("The dense
//! step").
#![warn(missing_docs)]

mod awake;
mod balance;
mod ctx;
pub mod dam;
mod entrainment;
mod field_update;
pub mod fields;
mod force_post;
mod forces;
pub mod friction;
mod grow;
pub mod init;
pub mod isa;
mod llc;
mod move_pre;
pub mod neighbours;
mod one_pass;
pub mod params;
pub mod particles;
mod position;
pub mod pressure;
mod resistance;
pub mod results;
pub mod scenario;
mod secondary;
mod simulation;
mod split;
mod state;
pub mod stop;
mod sum;

pub use params::Params;
pub use results::{BlowUp, FieldPartTimes, MassRecord, SecondaryEvent, SimResult, StageTimes, StepInfo, StepReport, StopReason};

/// The speed no avalanche reaches \[m/s\]: a particle (or a cloud cell) faster than this ends
/// its simulation as blown up (model.md §4.11). The fastest measured powder clouds reach about
/// 100 m/s (Vallée de la Sionne), dense flows 60-70 m/s.
pub const SPEED_GUARD_MS: f64 = 300.0;
pub use scenario::{Scenario, SecondaryRelease, SimError};
pub use state::Simulation;
pub use sum::{sum_fixed, sum_fixed_by};

/// The former home of the time loop, kept so that the paths `lawine_dfa::solver::...`
/// still resolve: the items now live in [`scenario`], [`results`] and the crate root.
pub mod solver {
    pub use crate::results::{FieldPartTimes, MassRecord, SecondaryEvent, SimResult, StageTimes, StepInfo, StepReport, StopReason};
    pub use crate::scenario::{Scenario, SecondaryRelease, SimError};
    pub use crate::state::Simulation;
    pub use crate::sum::sum_fixed_by;
}
