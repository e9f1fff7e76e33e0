//! lawine-coupling: the avalanche with both of SamosAT's parts (docs/model.md §7.4): the
//! dense flow of `lawine-dfa` feeding the powder-snow cloud of `lawine-psa`, the coupled step,
//! the joint stop criterion (Granig et al. 2015: both parts below the threshold in the same
//! step) and the snow budget of both parts.
//!
//! Depends on `lawine-dfa`, `lawine-psa` and `lawine-terrain`; the two flow layers never
//! depend on it, nor on each other. The front ends (`lawine-io` for outputs, the CLI, the
//! analysis crate's verification cases) run an [`Avalanche`] instead of a bare dense
//! simulation. No file I/O.
//!
//! * [`suspension`]: the particles' hand-over of snow to the cloud (per cloud cell).
//! * [`avalanche`]: the coupled step, the joint stop, the cloud's log and the budgets.
#![warn(missing_docs)]

pub mod avalanche;
pub mod suspension;

pub use avalanche::{Avalanche, CloudPart, CloudRecord};
