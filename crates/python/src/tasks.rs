//! The task-level functions of a distributed run (`lawine.dask`, `python/lawine/dask.py`): the
//! driver checks every input and lists the jobs ([`ensemble_plan`], [`regional_check`]); each
//! task runs one ensemble job or one avalanche directory in its worker process
//! ([`ensemble_job`], [`regional_directory`]) and hands back its peak raster; a reduction task
//! on a worker computes and writes the probability or merged rasters with the very functions
//! `lawine ensemble` and `lawine regional` use ([`probability_group`], [`regional_merge`]), so
//! the maps are the same, bit for bit. Rasters travel as the row-major values (row 0 south) in
//! little-endian f64 bytes with their grid `(ncols, nrows, xll, yll, csz)` (`xll`, `yll`: the
//! centre of the lower-left cell, as [`lawine_io::GridGeom`] holds it).

use crate::opts::{ensemble_opts, run_opts, LawineError};
use lawine_io::{Crs, GridGeom, Raster};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;

/// The grid of a raster: columns, rows, centre of the lower-left cell (x, y), cell size \[m\].
type Geom = (usize, usize, f64, f64, f64);

fn err(e: anyhow::Error) -> PyErr {
    LawineError::new_err(format!("{e:#}").replace('\n', " "))
}

fn geom_of(g: &GridGeom) -> Geom {
    (g.ncols, g.nrows, g.xll, g.yll, g.csz)
}

fn to_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A raster from its values as bytes and its grid; an error when they do not fit.
fn raster_of(bytes: &[u8], g: Geom) -> PyResult<Raster<f64>> {
    let geom = GridGeom::new(g.0, g.1, g.2, g.3, g.4);
    if bytes.len() != geom.len() * 8 {
        return Err(LawineError::new_err(format!(
            "a raster of {} x {} cells needs {} bytes of values, got {}",
            g.0,
            g.1,
            geom.len() * 8,
            bytes.len()
        )));
    }
    let data = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect();
    Ok(Raster { geom, data })
}

/// A CRS as it travels: the WKT ('' if none) and the GeoTIFF GeoKeys (directory, doubles,
/// ascii) if any — both, so that a GeoTIFF written by a task carries the same tags.
type CrsTuple = (String, Option<(Vec<u16>, Vec<f64>, String)>);

fn crs_of(c: CrsTuple) -> Crs {
    Crs {
        wkt: (!c.0.is_empty()).then_some(c.0),
        geokeys: c
            .1
            .map(|(directory, doubles, ascii)| lawine_io::GeoKeys { directory, doubles, ascii }),
    }
}

fn crs_tuple(c: Crs) -> CrsTuple {
    (c.wkt.unwrap_or_default(), c.geokeys.map(|k| (k.directory, k.doubles, k.ascii)))
}

/// The plan of an ensemble: every input of every member checked, nothing run. Returns the jobs
/// `[(release scenario, simulation type)]` in order, `peakVar`, `peakLim`, the output folder and
/// where the settings came from.
#[pyfunction]
#[pyo3(signature = (avadir, probana=None, ini=None, overrides=Vec::new()))]
#[allow(clippy::type_complexity)]
pub fn ensemble_plan(
    py: Python<'_>,
    avadir: PathBuf,
    probana: Option<PathBuf>,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
) -> PyResult<(Vec<(String, String)>, String, f64, String, String)> {
    let o = ensemble_opts(avadir, probana, ini, overrides, 1, false, None);
    let p = py.detach(|| lawine::ensemble::ensemble_plan(&o)).map_err(err)?;
    Ok((
        p.jobs.into_iter().map(|j| (j.release, j.sim_type)).collect(),
        p.peak_var,
        p.peak_lim,
        p.out_dir.display().to_string(),
        p.source,
    ))
}

/// Run job `index` of an ensemble in this process (its outputs written as `lawine ensemble`
/// writes them; skipped when complete unless `force`). Returns its name, summary (JSON text),
/// files, and its `peakVar` peak raster: values as bytes, grid, CRS, file extension.
#[pyfunction]
#[pyo3(signature = (avadir, index, probana=None, ini=None, overrides=Vec::new(), force=false, threads=None))]
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
pub fn ensemble_job<'py>(
    py: Python<'py>,
    avadir: PathBuf,
    index: usize,
    probana: Option<PathBuf>,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    force: bool,
    threads: Option<usize>,
) -> PyResult<(String, String, Vec<String>, Bound<'py, PyBytes>, Geom, CrsTuple, String)> {
    let o = ensemble_opts(avadir, probana, ini, overrides, 1, force, threads);
    let (out, r, crs, ext) = py.detach(|| lawine::ensemble::ensemble_job(&o, index)).map_err(err)?;
    let bytes = PyBytes::new(py, &to_bytes(&r.data));
    Ok((
        out.name,
        out.summary.to_string(),
        out.files.iter().map(|f| f.display().to_string()).collect(),
        bytes,
        geom_of(&r.geom),
        crs_tuple(crs),
        ext,
    ))
}

/// The probability rasters of one group of members (release scenario `release`, simulation
/// type `sim_type`), from their peak fields in job order: computed and written into
/// `out_dir/probability/` exactly as `lawine ensemble` does. Returns the six paths (prob, mean,
/// min, max, p05, p95).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn probability_group(
    py: Python<'_>,
    out_dir: PathBuf,
    release: String,
    sim_type: String,
    peak_var: String,
    peak_lim: f64,
    fields: Vec<Bound<'_, PyBytes>>,
    geom: Geom,
    crs: CrsTuple,
    ext: String,
) -> PyResult<Vec<String>> {
    if fields.is_empty() {
        return Err(LawineError::new_err(format!("{release}_{sim_type}: no member to reduce")));
    }
    let rasters = fields.iter().map(|b| raster_of(b.as_bytes(), geom)).collect::<PyResult<Vec<_>>>()?;
    let crs = crs_of(crs);
    let paths = py
        .detach(|| {
            let data: Vec<Vec<f64>> = rasters.into_iter().map(|r| r.data).collect();
            let stats = lawine::ensemble::statistics(&data, peak_lim);
            let g = GridGeom::new(geom.0, geom.1, geom.2, geom.3, geom.4);
            lawine::ensemble::write_group(
                &out_dir.join("probability"),
                &release,
                &sim_type,
                &peak_var,
                peak_lim,
                &stats,
                &g,
                &crs,
                &ext,
            )
        })
        .map_err(err)?;
    Ok(paths.iter().map(|p| p.display().to_string()).collect())
}

/// The avalanche directories under `root` in name order, after checking the fields and merge
/// methods; an empty root or a bad option is a [`LawineError`] with the CLI's message.
#[pyfunction]
pub fn regional_check(root: PathBuf, fields: Vec<String>, merge: Vec<String>) -> PyResult<Vec<String>> {
    lawine::regional::check_options(&fields, &merge).map_err(err)?;
    let dirs = lawine::regional::avalanche_dirs(&root).map_err(err)?;
    Ok(dirs.iter().map(|d| d.display().to_string()).collect())
}

/// One peak raster of a regional directory: field, values as bytes, grid, CRS, extension.
type PeakTuple<'py> = (String, Bound<'py, PyBytes>, Geom, CrsTuple, String);

/// Run one avalanche directory as `lawine regional` does (a failure is returned, not raised).
/// Returns the number of simulations, the one-line error if it failed, and the peak rasters of
/// `fields` of its simulations in order.
#[pyfunction]
#[pyo3(signature = (dir, fields, ini=None, overrides=Vec::new(), force=false, threads=None))]
pub fn regional_directory<'py>(
    py: Python<'py>,
    dir: PathBuf,
    fields: Vec<String>,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    force: bool,
    threads: Option<usize>,
) -> PyResult<(usize, Option<String>, Vec<PeakTuple<'py>>)> {
    let opts = run_opts(ini, overrides, 1, force, threads);
    let (r, peaks) = py
        .detach(|| {
            let r = lawine::regional::run_directory(&dir, &opts, &fields);
            let mut peaks = vec![];
            for (f, p) in &r.peaks {
                let (raster, crs) = lawine_io::read_raster(p)?;
                let ext = p
                    .extension()
                    .map(|e| e.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "asc".into());
                peaks.push((f.clone(), raster, crs, ext));
            }
            Ok::<_, lawine_io::IoError>((r, peaks))
        })
        .map_err(|e| LawineError::new_err(e.to_string()))?;
    let peaks = peaks
        .into_iter()
        .map(|(f, raster, crs, ext)| {
            (
                f,
                PyBytes::new(py, &to_bytes(&raster.data)),
                geom_of(&raster.geom),
                crs_tuple(crs),
                ext,
            )
        })
        .collect();
    Ok((r.simulations, r.error, peaks))
}

/// Merge the peak rasters of one field (in directory order) by each method and write
/// `out/merged_<field>_<method>.<ext>` as `lawine regional` does; returns the paths.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn regional_merge(
    py: Python<'_>,
    out: PathBuf,
    field: String,
    methods: Vec<String>,
    count_above: f64,
    rasters: Vec<(Bound<'_, PyBytes>, Geom)>,
    crs: CrsTuple,
    ext: String,
) -> PyResult<Vec<String>> {
    let rasters = rasters
        .iter()
        .map(|(b, g)| raster_of(b.as_bytes(), *g))
        .collect::<PyResult<Vec<_>>>()?;
    let crs = crs_of(crs);
    let paths = py
        .detach(|| lawine::regional::write_merged(&out, &field, &methods, count_above, &rasters, &crs, &ext))
        .map_err(err)?;
    Ok(paths.iter().map(|p| p.display().to_string()).collect())
}

/// Write `out/summary.csv` of a regional run from `(directory, simulations, error)` per
/// directory, as `lawine regional` does; returns its path.
#[pyfunction]
pub fn regional_summary(out: PathBuf, results: Vec<(String, usize, Option<String>)>) -> PyResult<String> {
    let rs: Vec<lawine::regional::DirResult> = results
        .into_iter()
        .map(|(d, n, e)| lawine::regional::DirResult {
            dir: PathBuf::from(d),
            peaks: vec![],
            simulations: n,
            error: e,
        })
        .collect();
    let p = lawine::regional::write_summary(&out, &rs).map_err(err)?;
    Ok(p.display().to_string())
}

/// `lawine regional ROOT` in this process: every directory run, the fields merged, the table
/// written. Returns `(directory, simulations, error)` per directory.
#[pyfunction]
#[pyo3(signature = (root, fields, merge, count_above=0.0, ini=None, overrides=Vec::new(), force=false, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn regional(
    py: Python<'_>,
    root: PathBuf,
    fields: Vec<String>,
    merge: Vec<String>,
    count_above: f64,
    ini: Option<PathBuf>,
    overrides: Vec<String>,
    force: bool,
    threads: Option<usize>,
) -> PyResult<Vec<(String, usize, Option<String>)>> {
    let o = lawine::regional::RegionalOpts {
        root,
        fields,
        merge,
        count_above,
        run: run_opts(ini, overrides, 1, force, threads),
    };
    let rs = py.detach(|| lawine::regional::regional(&o)).map_err(err)?;
    Ok(rs
        .into_iter()
        .map(|r| (r.dir.display().to_string(), r.simulations, r.error))
        .collect())
}
