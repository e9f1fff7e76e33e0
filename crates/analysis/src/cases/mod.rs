//! The verification cases of `docs/verification.md`. Each builds its own
//! terrain and release, runs the solver, compares with the reference and
//! returns its figures ([`Record`]s), plots and details. Every case has a
//! `Fast` level (seconds, for `cargo test`) and a `Full` level (the
//! com1DFA set-up, for `lawine verify`).
//!
//! One file per set-up: [`similarity`](fn@similarity) (`similarity.rs`),
//! [`dambreak`](fn@dambreak) (`dambreak.rs`), [`energy_line`]
//! (`energyline.rs`), [`flat_plane`] (`flatplane.rs`), [`rotation`](fn@rotation)
//! (`rotation.rs`); what a case returns in `case.rs`, the helpers they share
//! in `common.rs`. A new case is a new file beside them whose function has
//! the signature [`CaseFn`], and one line in [`REGISTRY`] (its name, then
//! that function): `lawine verify NAME`, `verify all` and [`CASES`] follow
//! from the table.

mod case;
mod common;
mod dambreak;
mod energyline;
mod flatplane;
mod psa_budget;
mod psa_inclined;
mod psa_joint_stop;
mod psa_lake;
mod psa_radial;
mod psa_ritter;
mod psa_settling;
mod rotation;
mod similarity;

pub use case::{CaseError, CaseOutput, Level};
pub use dambreak::{dambreak, DAM_COM1DFA_HU_L2, DAM_COM1DFA_H_L2};
pub use energyline::{
    energy_line, energy_line_with, EL_ANGLE_THRESHOLD, EL_COM1DFA_ANGLE, EL_COM1DFA_ANGLE_ERR, EL_COM1DFA_RMSE, EL_COM1DFA_S_ERR,
    EL_COM1DFA_Z_ERR, EL_Z_THRESHOLD,
};
pub use flatplane::{flat_plane, four_fold_anisotropy, FP_ANISO_THRESHOLD, FP_DRIFT_THRESHOLD, FP_SLOPE_THRESHOLD, FP_UMAX_THRESHOLD};
pub use psa_budget::{psa_budget, PSA_BUDGET_THRESHOLD};
pub use psa_inclined::{psa_inclined, PSA_INCLINED_THRESHOLD};
pub use psa_joint_stop::psa_joint_stop;
pub use psa_lake::{psa_lake, psa_lake_on, PSA_LAKE_DH_THRESHOLD, PSA_LAKE_U_THRESHOLD};
pub use psa_radial::{psa_radial, PSA_RADIAL_ANISO_THRESHOLD, PSA_RADIAL_L2_THRESHOLD};
pub use psa_ritter::{psa_ritter, PSA_RITTER_FRONT_CELLS, PSA_RITTER_L2_THRESHOLD};
pub use psa_settling::{psa_settling, PSA_SETTLING_THRESHOLD};
pub use rotation::{rotation, ROT_ANGLE_THRESHOLD, ROT_IOU_THRESHOLD, ROT_S_THRESHOLD, ROT_S_THRESHOLD_FAST};
pub use similarity::{
    com1dfa_timing, run_similarity, run_similarity_with, similarity, similarity_convergence, SimiConfig, SimiRun, SIMI_COM1DFA_H_L2,
    SIMI_COM1DFA_H_LMAX, SIMI_COM1DFA_M_L2, SIMI_COM1DFA_M_LMAX, SIMI_COM1DFA_OWN_TIMING, SIMI_COM1DFA_SAME_TIME,
};

use crate::Record;
use std::path::Path;

/// A verification case: runs the set-up at `level` and returns its figures.
pub type CaseFn = fn(Level) -> Result<CaseOutput, CaseError>;

/// Every case by name, in the order `verify all` runs them. A new case is
/// one line here (and its name in [`CaseError::Unknown`]'s message, which a
/// test checks).
pub const REGISTRY: &[(&str, CaseFn)] = &[
    ("similarity", similarity),
    ("dambreak", dambreak),
    ("energyline", energy_line),
    ("flatplane", flat_plane),
    ("rotation", rotation),
    ("psa_ritter", psa_ritter),
    ("psa_lake", psa_lake),
    ("psa_settling", psa_settling),
    ("psa_inclined", psa_inclined),
    ("psa_radial", psa_radial),
    ("psa_budget", psa_budget),
    ("psa_joint_stop", psa_joint_stop),
];

/// All case names, in the order `verify all` runs them (the names of [`REGISTRY`]).
pub const CASES: [&str; REGISTRY.len()] = {
    let mut names = [""; REGISTRY.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = REGISTRY[i].0;
        i += 1;
    }
    names
};

/// Run one case by name.
pub fn run_case(name: &str, level: Level) -> Result<CaseOutput, CaseError> {
    match REGISTRY.iter().find(|(n, _)| *n == name) {
        Some((_, run)) => run(level),
        None => Err(CaseError::Unknown(name.to_string())),
    }
}

/// Write the records as a JSON list.
pub fn write_records(path: &Path, records: &[Record]) -> std::io::Result<()> {
    let s = serde_json::to_string_pretty(records).map_err(std::io::Error::other)?;
    std::fs::write(path, s + "\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_case_names_every_case() {
        let msg = run_case("no-such-case", Level::Fast)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(msg.contains("no-such-case"), "{msg}");
        for name in CASES {
            assert!(msg.contains(name), "CaseError::Unknown's message does not name `{name}`: {msg}");
        }
    }
}
