//! What every function of the module shares: the exception [`LawineError`] and the options
//! of a run as a Python call gives them ([`run_opts`]).

use pyo3::create_exception;
use pyo3::exceptions::PyRuntimeError;
use std::path::PathBuf;

create_exception!(
    _lawine,
    LawineError,
    PyRuntimeError,
    "An error of lawine: the same one-line message as the CLI prints."
);

/// The options of `lawine run` a Python call gives (quiet: no progress bars).
pub fn run_opts(ini: Option<PathBuf>, overrides: Vec<String>, jobs: usize, force: bool, threads: Option<usize>) -> lawine::RunOpts {
    lawine::RunOpts {
        ini,
        set: overrides,
        quiet: true,
        jobs: jobs.max(1),
        force,
        threads,
        ..Default::default()
    }
}

/// The options of `lawine ensemble` a Python call gives.
pub fn ensemble_opts(
    avadir: PathBuf,
    probana: Option<PathBuf>,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    jobs: usize,
    force: bool,
    threads: Option<usize>,
) -> lawine::ensemble::EnsembleOpts {
    lawine::ensemble::EnsembleOpts {
        dir: avadir,
        probana,
        run: run_opts(ini, overrides, jobs, force, threads),
    }
}
