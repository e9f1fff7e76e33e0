//! `lawine compare A B`: AIMEC-style comparison (Fischer 2013) of two
//! results — lawine's `Outputs/lawine/peakFiles` or a com1DFA reference
//! folder — along the avalanche path: runout for a pressure threshold,
//! max-along-path profiles and area indicators, with A as the reference.

use anyhow::{anyhow, bail, Context, Result};
use lawine_analysis::aimec::{self, Comparison, Peaks};
use lawine_analysis::plot::{Figure, Panel, Series, Style, COLORS};
use lawine_io::Raster;
use std::path::{Path, PathBuf};

/// Options of `lawine compare`.
// the field docs are also the `--help` text, where units stay in brackets
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#[derive(clap::Args, Clone, Debug)]
pub struct CompareOpts {
    /// reference result: a peakFiles folder (files *_ppr, *_pft, *_pfv as .asc or .tif) or one *_ppr file
    pub a: PathBuf,
    /// the result to compare with A (same forms)
    pub b: PathBuf,
    /// thalweg line (shapefile); default: Inputs/LINES/*aimec*.shp of the avalanche directory above A or B
    #[arg(long)]
    pub path: Option<PathBuf>,
    /// DEM for the elevation along the path; default: the DEM in Inputs/ above A or B, if there is exactly one
    #[arg(long)]
    pub dem: Option<PathBuf>,
    /// width of the path domain [m]
    #[arg(long, default_value_t = 600.0)]
    pub width: f64,
    /// peak-pressure threshold for runout and areas [kPa]
    #[arg(long, default_value_t = 1.0)]
    pub threshold: f64,
    /// only results whose file names contain this text (when a folder holds several)
    #[arg(long)]
    pub name: Option<String>,
    /// output folder for aimec.json and aimec.png
    #[arg(long, default_value = "lawine-compare")]
    pub out: PathBuf,
}

fn is_raster(p: &Path) -> bool {
    matches!(
        p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref(),
        Some("asc" | "tif" | "tiff")
    )
}

/// The `*_ppr` file of a result (a folder or the file itself) and the
/// common prefix of its siblings.
fn find_result(p: &Path, name: Option<&str>) -> Result<(PathBuf, String)> {
    let file = if p.is_file() {
        p.to_path_buf()
    } else if p.is_dir() {
        let mut c: Vec<PathBuf> = std::fs::read_dir(p)
            .with_context(|| format!("reading the folder {}", p.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| is_raster(f) && f.file_stem().is_some_and(|s| s.to_string_lossy().ends_with("_ppr")))
            .filter(|f| name.is_none_or(|n| f.file_name().is_some_and(|s| s.to_string_lossy().contains(n))))
            .collect();
        c.sort();
        match c.len() {
            0 => bail!(
                "{} holds no peak-pressure raster (*_ppr.asc or *_ppr.tif){} — pass a peakFiles folder",
                p.display(),
                name.map(|n| format!(" whose name contains `{n}`")).unwrap_or_default()
            ),
            1 => c.remove(0),
            _ => bail!(
                "{} holds {} results ({}); choose one with --name TEXT",
                p.display(),
                c.len(),
                c.iter()
                    .filter_map(|f| f.file_name())
                    .map(|s| s.to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    } else {
        bail!("{} does not exist — pass a peakFiles folder or a *_ppr raster", p.display());
    };
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let Some(prefix) = stem.strip_suffix("_ppr") else {
        bail!("{} is not a peak-pressure raster (its name must end in _ppr)", file.display());
    };
    Ok((file.clone(), prefix.to_string()))
}

fn read(p: &Path) -> Result<Raster<f64>> {
    let (r, _) = lawine_io::read_raster(p).with_context(|| format!("reading {}", p.display()))?;
    Ok(r)
}

/// The sibling raster `<prefix>_<kind>.<ext>` next to the ppr file, if any.
fn sibling(ppr: &Path, prefix: &str, kind: &str) -> Option<PathBuf> {
    let dir = ppr.parent()?;
    ["asc", "tif", "tiff", "ASC", "TIF"]
        .iter()
        .map(|e| dir.join(format!("{prefix}_{kind}.{e}")))
        .find(|f| f.is_file())
}

/// Avalanche directories above a result folder (up to 4 levels).
fn ava_dirs(p: &Path) -> Vec<PathBuf> {
    let start = if p.is_file() { p.parent() } else { Some(p) };
    let mut v = Vec::new();
    let mut cur = start.map(Path::to_path_buf);
    for _ in 0..5 {
        let Some(c) = cur else { break };
        if c.join("Inputs").is_dir() {
            v.push(c.clone());
        }
        cur = c.parent().map(Path::to_path_buf);
    }
    v
}

fn default_path(a: &Path, b: &Path) -> Option<PathBuf> {
    for d in ava_dirs(a).into_iter().chain(ava_dirs(b)) {
        let lines = d.join("Inputs").join("LINES");
        let mut c: Vec<PathBuf> = std::fs::read_dir(&lines)
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| {
                f.extension().is_some_and(|e| e.eq_ignore_ascii_case("shp"))
                    && f.file_stem()
                        .is_some_and(|s| s.to_string_lossy().to_ascii_lowercase().contains("aimec"))
            })
            .collect();
        c.sort();
        if let Some(f) = c.into_iter().next() {
            return Some(f);
        }
    }
    None
}

fn default_dem(a: &Path, b: &Path) -> Option<PathBuf> {
    for d in ava_dirs(a).into_iter().chain(ava_dirs(b)) {
        let c: Vec<PathBuf> = std::fs::read_dir(d.join("Inputs"))
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| f.is_file() && is_raster(f))
            .collect();
        if c.len() == 1 {
            return c.into_iter().next();
        }
    }
    None
}

/// Run the comparison; prints the table, writes `out/aimec.json` and `out/aimec.png`.
pub fn compare(opts: &CompareOpts) -> Result<Comparison> {
    if !(opts.width > 0.0 && opts.width.is_finite()) {
        bail!("--width must be a number of metres > 0 (got {})", opts.width);
    }
    if !(opts.threshold > 0.0 && opts.threshold.is_finite()) {
        bail!("--threshold must be a pressure in kPa > 0 (got {})", opts.threshold);
    }
    let (ppr_a, pre_a) = find_result(&opts.a, opts.name.as_deref()).context("result A")?;
    let (ppr_b, pre_b) = find_result(&opts.b, opts.name.as_deref()).context("result B")?;
    let path = match &opts.path {
        Some(p) => p.clone(),
        None => default_path(&opts.a, &opts.b).ok_or_else(|| {
            anyhow!("no thalweg line given and none found in Inputs/LINES/*aimec*.shp above A or B — pass --path LINE.shp")
        })?,
    };
    let (lines, _) = lawine_io::read_lines(&path).with_context(|| format!("reading the path line {}", path.display()))?;
    let line: Vec<(f64, f64)> = lines
        .first()
        .map(|l| l.points.iter().map(|p| (p[0], p[1])).collect())
        .unwrap_or_default();
    let dem_path = opts.dem.clone().or_else(|| default_dem(&opts.a, &opts.b));
    let dem = dem_path.as_deref().map(read).transpose()?;
    let ra = read(&ppr_a)?;
    let rb = read(&ppr_b)?;
    let opt = |ppr: &Path, pre: &str, k: &str| sibling(ppr, pre, k).map(|p| read(&p)).transpose();
    let (fa, fb) = (opt(&ppr_a, &pre_a, "pft")?, opt(&ppr_b, &pre_b, "pft")?);
    let (va, vb) = (opt(&ppr_a, &pre_a, "pfv")?, opt(&ppr_b, &pre_b, "pfv")?);
    let pa = Peaks {
        ppr: &ra,
        pft: fa.as_ref(),
        pfv: va.as_ref(),
    };
    let pb = Peaks {
        ppr: &rb,
        pft: fb.as_ref(),
        pfv: vb.as_ref(),
    };
    let c = aimec::compare(&pa, &pb, &line, opts.width, opts.threshold, dem.as_ref())
        .with_context(|| format!("path line {}", path.display()))?;
    print_table(&c, &ppr_a, &ppr_b, &path);
    std::fs::create_dir_all(&opts.out).with_context(|| format!("creating the output folder {}", opts.out.display()))?;
    let doc = serde_json::json!({
        "a": ppr_a.display().to_string(), "b": ppr_b.display().to_string(),
        "path": path.display().to_string(), "dem": dem_path.map(|p| p.display().to_string()),
        "comparison": c,
    });
    let jp = opts.out.join("aimec.json");
    std::fs::write(&jp, serde_json::to_string_pretty(&doc)? + "\n").with_context(|| format!("writing {}", jp.display()))?;
    let pp = opts.out.join("aimec.png");
    plot(&c).save_png(&pp).with_context(|| format!("writing {}", pp.display()))?;
    println!("written: {} and {}", jp.display(), pp.display());
    Ok(c)
}

fn f(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into())
}

fn print_table(c: &Comparison, a: &Path, b: &Path, path: &Path) {
    println!("A (reference): {}", a.display());
    println!("B:             {}", b.display());
    println!(
        "path:          {} (domain {} m wide, step {:.2} m)",
        path.display(),
        c.domain_width_m,
        c.step_m
    );
    println!("{:<34} {:>14} {:>14}", "", "A", "B");
    let ro = |r: &Option<aimec::Runout>, g: fn(&aimec::Runout) -> Option<f64>| r.as_ref().and_then(g);
    println!(
        "{:<34} {:>14} {:>14}",
        format!("runout s (ppr >= {} kPa) [m]", c.threshold_kpa),
        f(ro(&c.runout_a, |r| Some(r.s_m))),
        f(ro(&c.runout_b, |r| Some(r.s_m)))
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "runout x [m]",
        f(ro(&c.runout_a, |r| Some(r.x))),
        f(ro(&c.runout_b, |r| Some(r.x)))
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "runout y [m]",
        f(ro(&c.runout_a, |r| Some(r.y))),
        f(ro(&c.runout_b, |r| Some(r.y)))
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "runout z [m]",
        f(ro(&c.runout_a, |r| r.z)),
        f(ro(&c.runout_b, |r| r.z))
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "max peak pressure [kPa]",
        f(Some(c.max_ppr_a)),
        f(Some(c.max_ppr_b))
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "max peak flow thickness [m]",
        f(c.max_pft_a),
        f(c.max_pft_b)
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "max peak flow velocity [m/s]",
        f(c.max_pfv_a),
        f(c.max_pfv_b)
    );
    println!(
        "{:<34} {:>14} {:>14}",
        "affected area [m2]",
        f(Some(c.areas.area_a_m2)),
        f(Some(c.areas.area_b_m2))
    );
    println!("runout difference B - A [m]: {}", f(c.runout_diff_m));
    let a = &c.areas;
    println!(
        "areas (A = reference): TP {:.3}  FP {:.3}  FN {:.3}  (of A's area)   TN {:.3} (of the rest)",
        a.tp_ratio, a.fp_ratio, a.fn_ratio, a.tn_ratio
    );
}

fn plot(c: &Comparison) -> Figure {
    let p = &c.profiles;
    let ser = |v: &[f64]| p.s_m.iter().copied().zip(v.iter().copied()).collect::<Vec<_>>();
    let mut p1 = Panel::new("max peak pressure across the path", "s [m]", "ppr [kPa]")
        .with(Series::new("A", ser(&p.ppr_a), COLORS[0], Style::Line))
        .with(Series::new("B", ser(&p.ppr_b), COLORS[1], Style::Dashed));
    p1.hlines.push((c.threshold_kpa, COLORS[3]));
    if let Some(r) = c.runout_a {
        p1.vlines.push((r.s_m, COLORS[0]));
    }
    if let Some(r) = c.runout_b {
        p1.vlines.push((r.s_m, COLORS[1]));
    }
    let mut panels = vec![p1];
    for (title, unit, a, b) in [
        ("max peak flow thickness across the path", "pft [m]", &p.pft_a, &p.pft_b),
        ("max peak flow velocity across the path", "pfv [m/s]", &p.pfv_a, &p.pfv_b),
    ] {
        if a.is_some() || b.is_some() {
            let mut q = Panel::new(title, "s [m]", unit);
            if let Some(a) = a {
                q.series.push(Series::new("A", ser(a), COLORS[0], Style::Line));
            }
            if let Some(b) = b {
                q.series.push(Series::new("B", ser(b), COLORS[1], Style::Dashed));
            }
            panels.push(q);
        }
    }
    if let Some(z) = &p.z {
        let mut q = Panel::new("thalweg profile", "s [m]", "z [m]").with(Series::new("terrain", ser(z), COLORS[0], Style::Line));
        for (r, col) in [(c.runout_a, COLORS[0]), (c.runout_b, COLORS[1])] {
            if let Some(r) = r {
                q.vlines.push((r.s_m, col));
            }
        }
        panels.push(q);
    }
    Figure::new(
        &format!(
            "AIMEC comparison: runout A {} m, B {} m, TP {:.2} FP {:.2} FN {:.2}",
            f(c.runout_a.map(|r| r.s_m)),
            f(c.runout_b.map(|r| r.s_m)),
            c.areas.tp_ratio,
            c.areas.fp_ratio,
            c.areas.fn_ratio
        ),
        panels,
        2,
    )
}
