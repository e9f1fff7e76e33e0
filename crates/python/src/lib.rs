//! The native part of the Python package `lawine` (`lawine._lawine`, wrapped by
//! `python/lawine/__init__.py`): runs an avalanche directory exactly as `lawine run` does (the
//! same outputs, files and one-line errors), with the GIL released while it simulates, reads
//! result rasters, and writes generated terrain. Depends on the `lawine` CLI library and
//! `lawine-io`; nothing depends on it. Built by maturin (`crates/python/pyproject.toml`).
#![warn(missing_docs)]

use pyo3::prelude::*;
use std::path::PathBuf;

mod opts;
mod tasks;

use opts::{run_opts, LawineError};

/// The `lawine` binary's allocator (`lawine::alloc`): large blocks on cache lines, as in
/// `lawine run` (about 1 % of a run's time, the same bits; docs/performance.md round 29).
#[global_allocator]
static ALLOC: lawine::alloc::Counting = lawine::alloc::Counting;

/// One simulation of a run: its name, its summary as JSON text and the files it wrote.
type SimTuple = (String, String, Vec<String>);

/// The simulations as Python receives them, or the CLI's one-line error as a [`LawineError`].
fn to_python(r: anyhow::Result<Vec<lawine::run::SimOutput>>) -> PyResult<Vec<SimTuple>> {
    let outs = r.map_err(|e| LawineError::new_err(format!("{e:#}")))?;
    Ok(outs
        .into_iter()
        .map(|o| {
            (
                o.name,
                o.summary.to_string(),
                o.files.iter().map(|f| f.display().to_string()).collect(),
            )
        })
        .collect())
}

/// Run every simulation of an avalanche directory (`lawine run DIR`): `ini` a com1DFA `.ini`
/// override, `overrides` `key=value` strings (`--set`), `jobs` simulations at a time.
#[pyfunction]
#[pyo3(signature = (avadir, ini=None, overrides=Vec::new(), jobs=1, force=false, threads=None))]
fn run(
    py: Python<'_>,
    avadir: PathBuf,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    jobs: usize,
    force: bool,
    threads: Option<usize>,
) -> PyResult<Vec<SimTuple>> {
    let opts = run_opts(ini, overrides, jobs, force, threads);
    // the GIL released while lawine simulates: other Python threads go on
    to_python(py.detach(|| lawine::run::run_dir(&avadir, &opts)))
}

/// A com1DFA-style probability analysis of an avalanche directory (`lawine ensemble DIR`):
/// `probana` a probAna `.ini` (default: the `[probana]` table of lawine.toml, else probAna's
/// defaults); the members as [`run`] returns simulations, the maps in
/// `DIR/Outputs/lawine/probability/`.
#[pyfunction]
#[pyo3(signature = (avadir, probana=None, ini=None, overrides=Vec::new(), jobs=1, force=false, threads=None))]
fn ensemble(
    py: Python<'_>,
    avadir: PathBuf,
    probana: Option<PathBuf>,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    jobs: usize,
    force: bool,
    threads: Option<usize>,
) -> PyResult<Vec<SimTuple>> {
    let o = opts::ensemble_opts(avadir, probana, ini, overrides, jobs, force, threads);
    to_python(py.detach(|| lawine::ensemble::ensemble(&o)))
}

/// A raster as Python receives it: values, columns, rows, lower-left corner x and y, cell size,
/// CRS as WKT.
type RasterTuple = (Vec<f64>, usize, usize, f64, f64, f64, String);

/// A raster file (.asc or .tif): values row by row from the north (NaN for nodata), the number
/// of columns and rows, the lower-left corner (x, y) and the cell size \[m\], and the CRS as WKT
/// (empty when unknown).
#[pyfunction]
fn read_raster(py: Python<'_>, path: PathBuf) -> PyResult<RasterTuple> {
    let (r, crs) = py
        .detach(|| lawine_io::read_raster(&path))
        .map_err(|e| LawineError::new_err(e.to_string()))?;
    let g = &r.geom;
    let mut north_up = Vec::with_capacity(r.data.len());
    for j in (0..g.nrows).rev() {
        north_up.extend_from_slice(&r.data[j * g.ncols..(j + 1) * g.ncols]);
    }
    Ok((
        north_up,
        g.ncols,
        g.nrows,
        g.xll_corner(),
        g.yll_corner(),
        g.csz,
        crs.wkt.unwrap_or_default(),
    ))
}

/// Write a generated avalanche directory (`lawine topo KIND --out DIR`).
#[pyfunction]
#[pyo3(signature = (kind, out, cell_size=5.0, thickness=1.0))]
fn topo(kind: &str, out: PathBuf, cell_size: f64, thickness: f64) -> PyResult<()> {
    use clap::ValueEnum;
    let k = lawine::topo_cmd::TopoKind::from_str(kind, true).map_err(|_| {
        LawineError::new_err(format!(
            "topo: unknown kind `{kind}` — use inclined, parabola, helix, bowl, flat, hockey or pyramid"
        ))
    })?;
    lawine::topo_cmd::write_topo(k, &out, cell_size, thickness)
        .map(|_| ())
        .map_err(|e| LawineError::new_err(format!("{e:#}")))
}

/// The module `lawine._lawine`.
#[pymodule]
fn _lawine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(ensemble, m)?)?;
    m.add_function(wrap_pyfunction!(read_raster, m)?)?;
    m.add_function(wrap_pyfunction!(topo, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::ensemble_plan, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::ensemble_job, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::probability_group, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::regional_check, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::regional_directory, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::regional_merge, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::regional_summary, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::regional, m)?)?;
    m.add("LawineError", m.py().get_type::<LawineError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
