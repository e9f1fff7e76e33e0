//! One simulation of a `lawine run` and what it hands back: the [`Job`]
//! (`run.rs` builds them after checking every input), the [`Ctx`] all jobs
//! share, and the [`SimOutput`] of a finished one (`exec.rs` runs the jobs,
//! `report.rs` reads their outputs). Below `run`, `exec` and `report`, so
//! none of them needs another for these types.

use crate::export::TSteps;
use crate::progress::Ui;
use crate::RunOpts;
use lawine_dfa::{Scenario, Simulation};
use lawine_io::avadir::{AvaDir, Terrain};
use lawine_io::config::RunConfig;
use std::path::PathBuf;
use std::sync::Mutex;

/// One simulation to run: a release scenario and a simulation type.
pub struct Job {
    /// the release scenario (shapefile or thickness raster in Inputs/REL)
    pub rel: PathBuf,
    /// the simulation type (`null`, `ent`, `res`, `entres`, `msc`)
    pub sim_type: String,
    /// the scenario with entrainment / resistance set for `sim_type`
    pub scenario: Scenario,
    /// the simulation already built from `scenario` when the inputs were checked
    /// (kept for the first job only: the others are built when they start)
    pub prepared: Mutex<Option<Simulation>>,
    /// the variation member this job runs (its own configuration, hence name and summary);
    /// None: the run's configuration ([`Ctx::cfg`])
    pub member: Option<std::sync::Arc<lawine_io::config::Member>>,
}

/// What every job of a run shares.
pub struct Ctx<'a> {
    /// the avalanche directory
    pub ava: &'a AvaDir,
    /// the DEM on the computational grid, with its CRS
    pub terrain: &'a Terrain,
    /// the configuration of the run
    pub cfg: &'a RunConfig,
    /// the command-line options
    pub opts: &'a RunOpts,
    /// where the outputs go (`Outputs/lawine`)
    pub out_dir: PathBuf,
    /// the field export times, if any (`--t-steps` or `t_steps`)
    pub t_steps: Option<TSteps>,
    /// progress bars and status lines
    pub ui: &'a Ui,
    /// whether a report with maps follows the run (the peak rasters are then kept in memory
    /// for it, [`SimOutput::peaks`])
    pub report_maps: bool,
    /// the hash of every input file (part of each simulation's fingerprint)
    pub inputs_hash: String,
    /// the report's hillshade of the DEM, once made (`run.rs` makes it beside the jobs' set-up)
    pub hillshade: std::sync::OnceLock<Vec<f64>>,
}

/// What one finished simulation wrote.
pub struct SimOutput {
    /// simulation name (release scenario, type and configuration hash), the stem of its outputs
    pub name: String,
    /// every file written, the summary last
    pub files: Vec<PathBuf>,
    /// the summary JSON as written
    pub summary: serde_json::Value,
    /// the dfa peak rasters (`ppr`, `pft`, `pfv`) as their files hold them, kept for the
    /// report's maps when a run of one simulation just wrote them
    /// (`lawine_io::output::PeakFiles::kept`); empty otherwise (the report then reads the files)
    pub peaks: Vec<(&'static str, lawine_io::Raster<f64>)>,
}

impl SimOutput {
    /// The peak raster of model `model` (`dfa`, `psa`) and result type `res` (`ppr`, ...), if
    /// the simulation wrote one.
    pub fn peak_file(&self, model: &str, res: &str) -> Option<PathBuf> {
        self.files
            .iter()
            .find(|f| {
                let n = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                f.parent().and_then(|p| p.file_name()).is_some_and(|p| p == "peakFiles") && n.contains(&format!("_{model}_{res}."))
            })
            .cloned()
    }
}
