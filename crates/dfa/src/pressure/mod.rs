//! Lateral pressure force from the flow-thickness gradient (model.md §4.7): the SPH sum
//! (`sph`, its sums over the pairs of neighbours `pairs`), the legacy grid method (`grid`), the force of one particle as the time step
//! asks for it (`particle`) and the two-pass step's pressure stage (`stage`).

pub mod grid;
pub mod pairs;
pub mod particle;
pub mod sph;
mod stage;
