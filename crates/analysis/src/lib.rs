//! lawine-analysis: reference solutions with known answers, the
//! verification cases that run the solver against them, and the
//! AIMEC-style comparison of two results along an avalanche path.
//!
//! Crate arrows (docs/design.md, "Crate arrows"): lawine-analysis depends on
//! `lawine-dfa`, `lawine-terrain`, `lawine-psa` and `lawine-coupling` (its cases build a `Scenario` and
//! step a `Simulation` themselves); never on `lawine-io` or the cli. Only the
//! cli (and tests) may depend on it: no solver crate (terrain, dfa, the coming
//! `lawine-psa`, the coupling crate) and not `lawine-io`. The powder-snow
//! verification cases (`cases/psa_*.rs`) drive the cloud of `lawine-psa` and
//! the coupled run of `lawine-coupling`.
//!
//! * [`norms`]: relative L2 / Lmax error norms (com1DFA `analysisTools`).
//! * [`simisol`]: similarity solution of Hutter et al. (1993).
//! * [`dambreak`]: exact Riemann solution on an incline with Coulomb
//!   friction (Faccanoni & Mangeney 2012).
//! * [`energyline`]: mass-averaged path against the alpha line.
//! * [`aimec`]: peak fields in path coordinates, runout, area indicators
//!   (Fischer 2013).
//! * [`cases`]: the verification set-ups of `docs/verification.md`, each
//!   building its own terrain and release, running the solver and
//!   returning its figures.
//! * [`plot`]: small PNG line plots (no plotting framework needed).
//!
//! No file I/O except [`plot::Figure::save_png`] and
//! [`cases::write_records`]: readers live in `lawine-io`.

#![warn(missing_docs)]

pub mod aimec;
pub mod cases;
pub mod dambreak;
pub mod energyline;
pub mod norms;
pub mod plot;
pub mod psa_reference;
pub mod simisol;

use serde::Serialize;

/// One printed figure of a verification case (one record of `verify.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Record {
    /// case name, e.g. `similarity`
    pub test: String,
    /// what was measured, e.g. `h_l2_rel`
    pub metric: String,
    /// the figure (unit in `metric`)
    pub value: f64,
    /// the figure must satisfy `value <= threshold` (or `>=` for
    /// [`Record::higher_is_better`] metrics); None = reported only
    pub threshold: Option<f64>,
    /// what com1DFA 2.1 reaches on the same set-up (docs/verification.md); None = not measured
    pub com1dfa_value: Option<f64>,
    /// `value >= threshold` passes (e.g. an IoU) instead of `|value| <= threshold`
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub higher_is_better: bool,
}

impl Record {
    /// A figure where smaller is better (`|value| <= threshold` passes).
    pub fn new(test: &str, metric: &str, value: f64, threshold: Option<f64>, com1dfa_value: Option<f64>) -> Self {
        Record {
            test: test.to_string(),
            metric: metric.to_string(),
            value,
            threshold,
            com1dfa_value,
            higher_is_better: false,
        }
    }
    /// A figure where larger is better (`value >= threshold` passes).
    pub fn at_least(test: &str, metric: &str, value: f64, threshold: f64, com1dfa_value: Option<f64>) -> Self {
        Record {
            higher_is_better: true,
            ..Record::new(test, metric, value, Some(threshold), com1dfa_value)
        }
    }
    /// True when the figure meets its threshold (or has none). NaN fails.
    pub fn passed(&self) -> bool {
        match self.threshold {
            None => true,
            Some(t) if self.higher_is_better => self.value >= t,
            Some(t) => self.value.abs() <= t,
        }
    }
}
