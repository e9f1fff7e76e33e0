//! `lawine regional ROOT`: every avalanche directory under ROOT (each folder holding `Inputs/`,
//! in name order) run as `lawine run` runs it, one after the other, a failure recorded and the
//! others run on; then the chosen peak fields of all simulations merged onto one grid (cell
//! size and origin of the first peak raster, extent the union of all) by max, min, sum or count
//! (AvaFrame's `com7Regional` idea), and a summary table of every directory.
//!
//! Outputs in `ROOT/Outputs/lawine_regional/`: `merged_<field>_<method>.<asc|tif>` (the first
//! directory's format and CRS; -9999 where no simulation reached, count 0 there) and
//! `summary.csv` (`directory, status, simulations, error`).

use crate::RunOpts;
use anyhow::{bail, Context, Result};
use lawine_io::{Crs, GridGeom, Raster};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `lawine regional`.
// the field docs are also the `--help` text
#[allow(rustdoc::broken_intra_doc_links)]
#[derive(clap::Args, Clone, Debug)]
pub struct RegionalOpts {
    /// folder holding the avalanche directories (each with Inputs/)
    pub root: PathBuf,
    /// peak fields to merge (ppr, pft, pfv)
    #[arg(long, value_delimiter = ',', default_value = "ppr")]
    pub fields: Vec<String>,
    /// how to merge per cell: max, min, sum, count (simulations whose value exceeds --count-above)
    #[arg(long, value_delimiter = ',', default_value = "max")]
    pub merge: Vec<String>,
    /// threshold of `count` (in the field's unit; default 0: every reached cell)
    #[arg(long, default_value_t = 0.0)]
    pub count_above: f64,
    #[command(flatten)]
    /// the options of `lawine run`, for every directory
    pub run: RunOpts,
}

/// The outcome of one directory.
#[derive(Clone, Debug)]
pub struct DirResult {
    /// the avalanche directory
    pub dir: PathBuf,
    /// its simulations' peak files per field (empty when it failed)
    pub peaks: Vec<(String, PathBuf)>,
    /// simulations run or skipped
    pub simulations: usize,
    /// the one-line error, if it failed
    pub error: Option<String>,
}

/// The avalanche directories under `root` (folders holding `Inputs/`), in name order; an empty
/// root is an error naming it.
pub fn avalanche_dirs(root: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(root).with_context(|| format!("{}: cannot read the folder — check the path", root.display()))?;
    let mut dirs: Vec<PathBuf> = rd.flatten().map(|e| e.path()).filter(|p| p.join("Inputs").is_dir()).collect();
    dirs.sort();
    if dirs.is_empty() {
        bail!(
            "{}: no avalanche directory (a folder holding Inputs/) — put one folder per avalanche under it (lawine init NAME)",
            root.display()
        );
    }
    Ok(dirs)
}

/// Merge `rasters` onto one grid: the first one's cell size and cell-centre lattice, the union
/// of their extents; `method` max, min, sum or count (values `> count_above`).
pub fn merge(rasters: &[Raster<f64>], method: &str, count_above: f64) -> Result<Raster<f64>> {
    let Some(first) = rasters.first() else {
        bail!("nothing to merge");
    };
    let g0 = &first.geom;
    let csz = g0.csz;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for r in rasters {
        let g = &r.geom;
        x0 = x0.min(g.xll);
        y0 = y0.min(g.yll);
        x1 = x1.max(g.xll + (g.ncols - 1) as f64 * g.csz);
        y1 = y1.max(g.yll + (g.nrows - 1) as f64 * g.csz);
    }
    // snap to the first raster's lattice of cell centres
    let xll = g0.xll + ((x0 - g0.xll) / csz).floor() * csz;
    let yll = g0.yll + ((y0 - g0.yll) / csz).floor() * csz;
    let ncols = ((x1 - xll) / csz).ceil() as usize + 1;
    let nrows = ((y1 - yll) / csz).ceil() as usize + 1;
    if ncols.saturating_mul(nrows) > 200_000_000 {
        bail!("the merged grid would be {ncols} x {nrows} cells of {csz} m — the directories lie far apart; merge fewer at a time");
    }
    let geom = GridGeom::new(ncols, nrows, xll, yll, csz);
    let count = method == "count";
    let mut out = vec![if count { 0.0 } else { f64::NAN }; geom.len()];
    for r in rasters {
        let g = &r.geom;
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let v = r.data[g.idx(i, j)];
                if !v.is_finite() {
                    continue;
                }
                let (x, y) = g.centre(i, j);
                let ti = ((x - xll) / csz).round();
                let tj = ((y - yll) / csz).round();
                if ti < 0.0 || tj < 0.0 || ti as usize >= ncols || tj as usize >= nrows {
                    continue;
                }
                let c = geom.idx(ti as usize, tj as usize);
                let o = &mut out[c];
                *o = match method {
                    "max" => {
                        if o.is_nan() {
                            v
                        } else {
                            o.max(v)
                        }
                    }
                    "min" => {
                        if o.is_nan() {
                            v
                        } else {
                            o.min(v)
                        }
                    }
                    "sum" => {
                        if o.is_nan() {
                            v
                        } else {
                            *o + v
                        }
                    }
                    _ => *o + if v > count_above { 1.0 } else { 0.0 },
                };
            }
        }
    }
    Ok(Raster { geom, data: out })
}

/// Run one avalanche directory as `lawine regional` does (quiet, a failure recorded, not
/// raised) and list its simulations' peak files of `fields`.
pub fn run_directory(d: &Path, run: &RunOpts, fields: &[String]) -> DirResult {
    let opts = RunOpts {
        quiet: true,
        ..run.clone()
    };
    match crate::run::run_dir(d, &opts) {
        Ok(outs) => {
            let mut peaks = vec![];
            for s in &outs {
                for f in fields {
                    if let Some(p) = s.peak_file("dfa", f) {
                        peaks.push((f.clone(), p));
                    }
                }
            }
            DirResult {
                dir: d.to_path_buf(),
                peaks,
                simulations: outs.len(),
                error: None,
            }
        }
        Err(e) => DirResult {
            dir: d.to_path_buf(),
            peaks: vec![],
            simulations: 0,
            error: Some(format!("{e:#}").replace('\n', " ")),
        },
    }
}

/// Merge the peak rasters of one field by every method of `methods` ([`merge`]) and write
/// `merged_<field>_<method>.<ext>` into `out`; when `rasters` is empty, none, and those of an
/// earlier run removed. The paths written.
pub fn write_merged(
    out: &Path,
    field: &str,
    methods: &[String],
    count_above: f64,
    rasters: &[Raster<f64>],
    crs: &Crs,
    ext: &str,
) -> Result<Vec<PathBuf>> {
    let mut paths = vec![];
    if rasters.is_empty() {
        // no simulation of this run has the field: a merged file of an earlier run must not
        // pass for this one's
        for m in methods {
            for e in ["asc", "tif", "prj"] {
                let p = out.join(format!("merged_{field}_{m}.{e}"));
                if p.is_file() {
                    std::fs::remove_file(&p)
                        .with_context(|| format!("{}: cannot remove the stale merged file — check the permissions", p.display()))?;
                }
            }
        }
        return Ok(paths);
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder — check the permissions", out.display()))?;
    for m in methods {
        let merged = merge(rasters, m, count_above)?;
        let p = out.join(format!("merged_{field}_{m}.{ext}"));
        lawine_io::write_raster(&p, &merged, crs)?;
        paths.push(p);
    }
    Ok(paths)
}

/// Write `summary.csv` (`directory, status, simulations, error`, one line per directory) into `out`.
pub fn write_summary(out: &Path, results: &[DirResult]) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder — check the permissions", out.display()))?;
    let mut csv = String::from("directory, status, simulations, error\n");
    for r in results {
        let _ = writeln!(
            csv,
            "{}, {}, {}, {}",
            r.dir.display(),
            if r.error.is_some() { "failed" } else { "ok" },
            r.simulations,
            r.error.as_deref().unwrap_or("").replace(',', ";")
        );
    }
    let p = out.join("summary.csv");
    lawine_io::write_atomic(&p, csv.as_bytes())?;
    Ok(p)
}

/// Check the options of a regional run: the fields and merge methods named.
pub fn check_options(fields: &[String], methods: &[String]) -> Result<()> {
    for f in fields {
        if !["ppr", "pft", "pfv"].contains(&f.as_str()) {
            bail!("--fields: `{f}` is not a peak field — use ppr, pft or pfv");
        }
    }
    for m in methods {
        if !["max", "min", "sum", "count"].contains(&m.as_str()) {
            bail!("--merge: `{m}` is not a merge method — use max, min, sum or count");
        }
    }
    Ok(())
}

/// `lawine regional ROOT`: run every directory, merge, write the table; the directories'
/// outcomes in order (an error only for an empty root or bad options).
pub fn regional(o: &RegionalOpts) -> Result<Vec<DirResult>> {
    check_options(&o.fields, &o.merge)?;
    let dirs = avalanche_dirs(&o.root)?;
    let n = dirs.len();
    let show = !o.run.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if show {
        let b = indicatif::ProgressBar::new(n as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("regional {bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut results = vec![];
    for (k, d) in dirs.iter().enumerate() {
        let name = d.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        bar.set_message(name.clone());
        let r = run_directory(d, &o.run, &o.fields);
        if !o.run.quiet && !show {
            eprintln!(
                "[{}/{n}] {name}: {}",
                k + 1,
                r.error
                    .as_deref()
                    .map(|e| format!("failed: {e}"))
                    .unwrap_or_else(|| format!("ok ({} simulation(s))", r.simulations))
            );
        }
        bar.inc(1);
        results.push(r);
    }
    bar.finish_and_clear();
    let out = o.root.join("Outputs/lawine_regional");
    for f in &o.fields {
        let mut rasters = vec![];
        let mut crs: Option<Crs> = None;
        let mut ext = String::from("asc");
        for (ff, p) in results.iter().flat_map(|r| r.peaks.iter()) {
            if ff != f {
                continue;
            }
            let (r, c) = lawine_io::read_raster(p)?;
            if crs.is_none() {
                crs = Some(c);
                ext = p.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or(ext);
            }
            rasters.push(r);
        }
        write_merged(
            &out,
            f,
            &o.merge,
            o.count_above,
            &rasters,
            crs.as_ref().unwrap_or(&Crs::default()),
            &ext,
        )?;
    }
    write_summary(&out, &results)?;
    if !o.run.quiet {
        let w = results.iter().map(|r| r.dir.display().to_string().len()).max().unwrap_or(9).max(9);
        eprintln!("{:w$}  status  simulations  error", "directory");
        for r in &results {
            eprintln!(
                "{:w$}  {:6}  {:11}  {}",
                r.dir.display().to_string(),
                if r.error.is_some() { "failed" } else { "ok" },
                r.simulations,
                r.error.as_deref().unwrap_or("")
            );
        }
        let failed = results.iter().filter(|r| r.error.is_some()).count();
        eprintln!(
            "{} of {n} directories ok, {failed} failed; merged fields in {}",
            n - failed,
            out.display()
        );
    }
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_takes_the_union_of_the_grids() {
        let a = Raster {
            geom: GridGeom::new(2, 1, 0.0, 0.0, 10.0),
            data: vec![1.0, 2.0],
        };
        let b = Raster {
            geom: GridGeom::new(2, 1, 10.0, 0.0, 10.0),
            data: vec![5.0, f64::NAN],
        };
        let m = merge(&[a.clone(), b.clone()], "max", 0.0).unwrap();
        assert_eq!(m.geom.ncols, 3);
        assert_eq!(m.data[..2], [1.0, 5.0]);
        assert!(m.data[2].is_nan());
        assert_eq!(merge(&[a.clone(), b.clone()], "count", 1.5).unwrap().data, vec![0.0, 2.0, 0.0]);
        assert_eq!(merge(&[a.clone(), b.clone()], "sum", 0.0).unwrap().data[1], 7.0);
        assert_eq!(merge(&[a, b], "min", 0.0).unwrap().data[1], 2.0);
    }

    #[test]
    fn a_field_no_simulation_has_leaves_no_merged_file_of_an_earlier_run() {
        let t = tempfile::tempdir().unwrap();
        let a = Raster {
            geom: GridGeom::new(2, 1, 0.0, 0.0, 10.0),
            data: vec![1.0, 2.0],
        };
        let m = vec!["max".to_string()];
        let p = write_merged(t.path(), "pft", &m, 0.0, &[a], &Crs::default(), "asc").unwrap();
        assert_eq!(p, vec![t.path().join("merged_pft_max.asc")]);
        assert!(p[0].is_file());
        assert!(write_merged(t.path(), "pft", &m, 0.0, &[], &Crs::default(), "asc")
            .unwrap()
            .is_empty());
        assert!(!p[0].exists(), "the earlier run's merged file is gone");
    }
}
