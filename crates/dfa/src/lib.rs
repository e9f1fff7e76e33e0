//! lawine-dfa: the Lagrangian dense-flow avalanche solver (docs/model.md).
//! No file I/O: a [`Scenario`] goes in, a [`SimResult`] comes out.

pub mod fields;
pub mod friction;
pub mod init;
pub mod neighbours;
pub mod params;
pub mod particles;
pub mod pressure;
pub mod solver;
pub mod stop;

pub use params::Params;
pub use solver::{
    FieldPartTimes, MassRecord, Scenario, SecondaryEvent, SecondaryRelease, SimError, SimResult, Simulation, StageTimes, StepInfo,
    StopReason,
};

/// Deterministic sum (fixed chunking, independent of the thread count).
pub fn sum_fixed(v: &[f64]) -> f64 {
    solver::sum_fixed_by(v.len(), |k| v[k])
}
pub mod dam;
