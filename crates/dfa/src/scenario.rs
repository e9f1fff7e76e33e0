//! What goes into a simulation: the [`Scenario`] (terrain, release, optional entrainment,
//! resistance, secondary release areas and dams, parameters) and the errors
//! [`crate::Simulation::new`] can refuse it with ([`SimError`]). Plain data; depends on
//! params, dam and terrain only.

use crate::params::Params;
use geo::MultiPolygon;
use lawine_terrain::Mesh;

/// Everything a simulation needs; built by the I/O layer or by a test.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// shared: the scenarios of one avalanche directory (release scenarios x
    /// simulation types) and their simulations use one mesh, not a copy each
    pub mesh: std::sync::Arc<Mesh>,
    /// slope-normal release thickness per cell \[m\] (0 outside release areas)
    pub release_thickness: Vec<f64>,
    /// release polygons in world coordinates; particles outside are dropped
    pub release_polygons: Option<Vec<MultiPolygon<f64>>>,
    /// per-cell (mu, xi) for `spatialVoellmy`
    pub mu_xi: Option<(Vec<f64>, Vec<f64>)>,
    /// entrainable snow thickness per cell \[m\] (model.md §4.5); None = no entrainment
    pub entrainment_thickness: Option<Vec<f64>>,
    /// cells inside resistance (forest) areas (model.md §4.6); None = no resistance
    pub resistance: Option<Vec<bool>>,
    /// secondary release areas, released when the flow reaches them
    pub secondary: Vec<SecondaryRelease>,
    /// dams (crown lines)
    pub dams: Vec<crate::dam::DamLine>,
    /// the simulation parameters
    pub params: Params,
}

/// A secondary release area (model.md §2).
#[derive(Clone, Debug)]
pub struct SecondaryRelease {
    /// name of the area (from the shapefile)
    pub name: String,
    /// slope-normal thickness \[m\]
    pub thickness: f64,
    /// mesh cells of the area
    pub cells: Vec<usize>,
    /// outline, world coordinates
    pub polygon: Option<MultiPolygon<f64>>,
}

impl Scenario {
    /// A scenario with only a release (the null simulation).
    pub fn null(mesh: Mesh, release_thickness: Vec<f64>, params: Params) -> Self {
        Self::null_shared(std::sync::Arc::new(mesh), release_thickness, params)
    }

    /// A scenario with only a release on a mesh shared with other scenarios.
    pub fn null_shared(mesh: std::sync::Arc<Mesh>, release_thickness: Vec<f64>, params: Params) -> Self {
        Scenario {
            mesh,
            release_thickness,
            release_polygons: None,
            mu_xi: None,
            entrainment_thickness: None,
            resistance: None,
            secondary: vec![],
            dams: vec![],
            params,
        }
    }
}

/// Why [`crate::Simulation::new`] refuses a scenario.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// a parameter is out of range
    #[error("{0}")]
    Param(#[from] crate::params::ParamError),
    /// the release thickness raster does not match the mesh
    #[error("the release thickness field has {got} cells but the mesh has {want}")]
    ReleaseShape {
        /// cells of the release thickness field
        got: usize,
        /// cells of the mesh
        want: usize,
    },
    /// the release would need more particles than [`crate::init::MAX_PARTICLES`]
    #[error("the release would need about {estimate:.3e} particles, more than lawine's bound of 5e7 (about 10 GB) — raise the mass per particle (massPerPart, deltaTh; or lower nPPK0), or check the release thickness")]
    TooManyParticles {
        /// the expected number of particles
        estimate: f64,
    },
    /// the release produced no particle
    #[error("no particle could be created: the release areas are empty, outside the DEM or over nodata")]
    NoParticles,
    /// `spatialVoellmy` without its mu and xi rasters
    #[error("frict_model spatialVoellmy needs mu and xi rasters (Inputs/RASTERS/*_mu, *_xi)")]
    MissingMuXi,
}
