//! lawine-psa: the powder-snow part of an avalanche (docs/model.md §7): a depth-averaged,
//! variable-density suspension cloud on a regular grid over the terrain, fed with snow by the
//! dense flow, diluted by the air it entrains, losing snow by settling, with drag against the
//! dense flow, the ground and the air above.
//!
//! Depends on `lawine-terrain` only (never on the dense solver `lawine-dfa`, nor on I/O): the
//! dense flow reaches it as per-cell forcing ([`cloud::Forcing`]) set by the coupling crate
//! `lawine-coupling`, which owns both parts, their joint stop criterion and their budgets.
//! Nothing here reads or writes files.
//!
//! * [`params`]: every key with its default and range.
//! * [`grid`]: the cloud grid over the DEM, slopes and effective gravity.
//! * [`riemann`]: the face flux (hydrostatic reconstruction + HLL).
//! * [`hyperbolic`]: MUSCL reconstruction and one forward-Euler transport stage.
//! * [`sources`]: entrainment, settling, drag, the dry rule.
//! * [`cloud`]: the cloud itself: state, sub-cycled steps, active window, budgets, peaks.
#![warn(missing_docs)]

pub mod cloud;
pub mod grid;
pub mod hyperbolic;
pub mod params;
pub mod riemann;
pub mod sources;

pub use cloud::{Budget, Cloud, Forcing, Peaks};
pub use grid::CloudGrid;
pub use params::{PsaParamError, PsaParams};
