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
    pub name: &'static str,
    pub records: Vec<Record>,
    /// (file stem, figure)
    pub figures: Vec<(String, Figure)>,
    pub details: Value,
}

impl CaseOutput {
    pub fn passed(&self) -> bool {
        self.records.iter().all(Record::passed)
    }
    /// The figure named `metric` (first match).
    pub fn value(&self, metric: &str) -> Option<f64> {
        self.records.iter().find(|r| r.metric == metric).map(|r| r.value)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error("unknown verification case `{0}` (known: similarity, dambreak, energyline, flatplane, rotation, all)")]
    Unknown(String),
    #[error("the solver refused the set-up: {0}")]
    Sim(#[from] SimError),
    #[error("{0}")]
    Analysis(String),
}
