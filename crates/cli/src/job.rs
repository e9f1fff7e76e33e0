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
    pub rel: PathBuf,
    pub sim_type: String,
    /// the scenario with entrainment / resistance set for `sim_type`
    pub scenario: Scenario,
    /// the simulation already built from `scenario` when the inputs were checked
    /// (kept for the first job only: the others are built when they start)
    pub prepared: Mutex<Option<Simulation>>,
}

/// What every job of a run shares.
pub struct Ctx<'a> {
    pub ava: &'a AvaDir,
    pub terrain: &'a Terrain,
    pub cfg: &'a RunConfig,
    pub opts: &'a RunOpts,
    pub out_dir: PathBuf,
    pub t_steps: Option<TSteps>,
    pub ui: &'a Ui,
}

/// What one finished simulation wrote.
pub struct SimOutput {
    pub name: String,
    pub files: Vec<PathBuf>,
    pub summary: serde_json::Value,
}
