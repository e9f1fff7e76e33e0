//! lawine-terrain: rasters, georeferencing, interpolation on the terrain mesh, normals,
//! reprojection onto the surface, polygon rasterising and generated test topographies.
//! No file I/O.
//!
//! Depends on general-purpose crates only, never on another lawine crate. Everything that
//! works on terrain may depend on it: the dense-flow solver `lawine-dfa`, a future
//! powder-snow crate `lawine-psa`, the I/O, cli and analysis crates. It must never depend
//! on any of them (the flow models share it as their common ground).
#![warn(missing_docs)]

pub mod raster;

pub use raster::{Crs, GeoKeys, GridGeom, Raster};
pub mod mesh;
pub use mesh::{cross, dot, norm, normalize, Mesh, Stencil};
pub mod polygon;
pub mod projection;
pub use projection::ProjectedBlock;
pub mod resample;
pub mod stencil_block;
pub use stencil_block::StencilBlock;
pub mod topo;
