//! What a verification case is: the [`Level`] it runs at, the [`CaseOutput`]
//! it hands back and the [`CaseError`] it can fail with. Every case file uses
//! this file; it uses none of them.

use crate::plot::Figure;
use crate::Record;
use lawine_dfa::SimError;
use serde_json::Value;

/// Resolution of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// coarse, seconds: `cargo test`
    Fast,
    /// the com1DFA set-up: `lawine verify`
    Full,
}

/// What one case hands back.
pub struct CaseOutput {
    /// the case name, as in [`super::CASES`]
    pub name: &'static str,
    /// the figures, each with its threshold (`verify.json`)
    pub records: Vec<Record>,
    /// (file stem, figure)
    pub figures: Vec<(String, Figure)>,
    /// per-case details for `<name>.json` (meshes, particle counts, profiles)
    pub details: Value,
}

impl CaseOutput {
    /// True when every record meets its threshold.
    pub fn passed(&self) -> bool {
        self.records.iter().all(Record::passed)
    }
    /// The figure named `metric` (first match).
    pub fn value(&self, metric: &str) -> Option<f64> {
        self.records.iter().find(|r| r.metric == metric).map(|r| r.value)
    }
}

/// Why a verification case gave no figures.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// No case has this name.
    #[error("unknown verification case `{0}` (known: similarity, dambreak, energyline, flatplane, rotation, psa_ritter, psa_lake, psa_settling, psa_inclined, psa_radial, psa_budget, psa_joint_stop, psa, all)")]
    Unknown(String),
    /// The solver did not accept the scenario the case built.
    #[error("the solver refused the set-up: {0}")]
    Sim(#[from] SimError),
    /// The run gave no comparable result (e.g. it ended before the compared time).
    #[error("{0}")]
    Analysis(String),
}
