//! [`InputError`]: a problem with the inputs of an avalanche directory, one line naming the
//! file (or feature) and the fix. Below `avadir.rs` and `plausibility.rs`, which both raise it.

use crate::error::IoError;
use std::path::PathBuf;

/// An input problem: what, where, how to fix.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// A reader or writer failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// Inputs/ holds no DEM.
    #[error("{}: no DEM found — put one ESRI ASCII grid (.asc) or GeoTIFF (.tif) in the Inputs folder", dir.display())]
    NoDem {
        /// the avalanche directory
        dir: PathBuf,
    },
    /// Inputs/ holds more than one DEM.
    #[error("{}: {n} DEMs found ({list}) — keep exactly one .asc or .tif in the Inputs folder", dir.display())]
    TwoDems {
        /// the avalanche directory
        dir: PathBuf,
        /// how many were found
        n: usize,
        /// the DEM files found
        list: String,
    },
    /// The folder has no Inputs/ folder.
    #[error("{}: not an avalanche directory (no Inputs folder) — create it with `lawine init DIR` or point to the folder that holds Inputs/", dir.display())]
    NoInputs {
        /// the avalanche directory
        dir: PathBuf,
    },
    /// Inputs/REL holds no release.
    #[error("{}: no release shapefile (*.shp) found — draw the release areas as polygons and save them in Inputs/REL", dir.display())]
    NoRelease {
        /// the avalanche directory
        dir: PathBuf,
    },
    /// A release scenario named in the configuration is not in Inputs/REL.
    #[error("{}: release scenario `{name}` not found (available: {list}) — fix releaseScenario / release_scenario", dir.display())]
    NoSuchScenario {
        /// the avalanche directory
        dir: PathBuf,
        /// the scenario asked for
        name: String,
        /// the scenarios available
        list: String,
    },
    /// A feature of a shapefile is unusable.
    #[error("{}: feature {feature}: {msg}", path.display())]
    Feature {
        /// the file concerned
        path: PathBuf,
        /// 0-based record number of the feature
        feature: usize,
        /// what is wrong and what to do
        msg: String,
    },
    /// A path of the avalanche directory resolves outside it ([`crate::avadir::escaping_paths`]).
    #[error("{msg}")]
    Contained {
        /// the whole message, naming the path and where it points
        msg: String,
    },
    /// Any other problem with an input file.
    #[error("{}: {msg}", path.display())]
    Other {
        /// the file concerned
        path: PathBuf,
        /// what is wrong and what to do
        msg: String,
    },
}
