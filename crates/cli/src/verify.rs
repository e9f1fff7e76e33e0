//! `lawine verify`: run the verification cases of docs/verification.md
//! (each builds its own terrain and release), print every figure against
//! its threshold and com1DFA's value, write `verify.json`, one JSON of
//! details and PNG plots per case, and fail when a figure misses its
//! threshold.

use anyhow::{bail, Context, Result};
use lawine_analysis::cases::{self, CaseOutput, Level};
use lawine_analysis::Record;
use std::path::{Path, PathBuf};

/// The DEM the powder-snow lake at rest is also checked over (relative to the working folder).
pub const AVAKOT_DEM: &str = "../shared/data/avaKot/Inputs/avaKot.asc";

/// The lake at rest over avaKot's DEM, None (with a note printed) when it is not there.
fn lake_over_avakot(level: Level) -> Result<Option<CaseOutput>> {
    let p = Path::new(AVAKOT_DEM);
    if !p.exists() {
        println!("{:<22} skipped: ../shared/data/avaKot not found", "psa_lake_avakot");
        return Ok(None);
    }
    let (dem, _) = lawine_io::asc::read_asc(p).with_context(|| format!("reading {}", p.display()))?;
    Ok(Some(
        cases::psa_lake_on(&dem, level).context("verification case `psa_lake_avakot`")?,
    ))
}

/// Which case to run.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum VerifyCase {
    /// similarity solution (Hutter et al. 1993) on a 35 deg plane
    Similarity,
    /// dam break on a 22 deg incline (Faccanoni & Mangeney 2012)
    Dambreak,
    /// energy line test on a parabolic track
    Energyline,
    /// a pile at rest on a flat plane
    Flatplane,
    /// the same release at 0/120/225 deg in a bowl
    Rotation,
    /// the seven powder-snow cloud set-ups (psa_ritter ... psa_joint_stop; psa_lake also over
    /// avaKot when ../shared/data/avaKot is there)
    Psa,
    /// every case
    All,
}

impl VerifyCase {
    fn names(self) -> Vec<&'static str> {
        match self {
            VerifyCase::Similarity => vec!["similarity"],
            VerifyCase::Dambreak => vec!["dambreak"],
            VerifyCase::Energyline => vec!["energyline"],
            VerifyCase::Flatplane => vec!["flatplane"],
            VerifyCase::Rotation => vec!["rotation"],
            VerifyCase::Psa => cases::CASES.iter().copied().filter(|n| n.starts_with("psa_")).collect(),
            VerifyCase::All => cases::CASES.to_vec(),
        }
    }
}

/// Options of `lawine verify`.
// the field docs are also the `--help` text, where units stay in brackets
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#[derive(clap::Args, Clone, Debug)]
pub struct VerifyOpts {
    /// the case to run
    #[arg(value_enum)]
    pub case: VerifyCase,
    /// output folder: verify.json, <case>.json and PNG plots
    #[arg(long, default_value = "lawine-verify")]
    pub out: PathBuf,
    /// similarity solution: also sweep kernel radius and particles per kernel and report the observed order
    #[arg(long)]
    pub convergence: bool,
    /// the coarse variants `cargo test` runs (seconds) instead of the com1DFA set-ups
    #[arg(long)]
    pub fast: bool,
    /// worker threads (default: all cores)
    #[arg(long)]
    pub threads: Option<usize>,
}

fn fmt_opt(v: Option<f64>) -> String {
    match v {
        Some(v) => fmt_num(v),
        None => "-".into(),
    }
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// One line of the printed table.
pub fn format_record(r: &Record) -> String {
    let status = match (r.threshold, r.passed()) {
        (None, _) => "info",
        (Some(_), true) => "pass",
        (Some(_), false) => "FAIL",
    };
    let thr = match r.threshold {
        Some(t) if r.higher_is_better => format!(">= {}", fmt_num(t)),
        Some(t) => format!("<= {}", fmt_num(t)),
        None => "-".into(),
    };
    format!(
        "{:<22} {:<38} {:>12} {:>12} {:>10}  {}",
        r.test,
        r.metric,
        fmt_num(r.value),
        thr,
        fmt_opt(r.com1dfa_value),
        status
    )
}

fn write_case(out: &Path, c: &CaseOutput) -> Result<()> {
    let doc = serde_json::json!({ "test": c.name, "records": c.records, "details": c.details });
    let p = out.join(format!("{}.json", c.name));
    std::fs::write(&p, serde_json::to_string_pretty(&doc)? + "\n").with_context(|| format!("writing {}", p.display()))?;
    for (stem, fig) in &c.figures {
        let p = out.join(format!("{stem}.png"));
        fig.save_png(&p).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// Run the cases; returns all records (also written to `out/verify.json`).
pub fn verify(opts: &VerifyOpts) -> Result<Vec<Record>> {
    if opts.convergence && !matches!(opts.case, VerifyCase::Similarity | VerifyCase::All) {
        bail!("--convergence sweeps the similarity solution; use `lawine verify similarity --convergence`");
    }
    let level = if opts.fast { Level::Fast } else { Level::Full };
    std::fs::create_dir_all(&opts.out).with_context(|| format!("creating the output folder {}", opts.out.display()))?;
    let run = || -> Result<Vec<Record>> {
        let mut all = Vec::new();
        println!(
            "{:<22} {:<38} {:>12} {:>12} {:>10}  status",
            "test", "metric", "value", "threshold", "com1DFA"
        );
        let mut jobs: Vec<&str> = opts.case.names();
        if opts.convergence {
            jobs.push("similarity_convergence");
        }
        for name in jobs {
            let t = std::time::Instant::now();
            let c = if name == "similarity_convergence" {
                cases::similarity_convergence(level)
            } else {
                cases::run_case(name, level)
            }
            .with_context(|| format!("verification case `{name}`"))?;
            for r in &c.records {
                println!("{}", format_record(r));
            }
            println!("{:<22} ({:.1} s)", "", t.elapsed().as_secs_f64());
            write_case(&opts.out, &c)?;
            all.extend(c.records);
            if name == "psa_lake" {
                let t = std::time::Instant::now();
                if let Some(c) = lake_over_avakot(level)? {
                    for r in &c.records {
                        println!("{}", format_record(r));
                    }
                    println!("{:<22} ({:.1} s)", "", t.elapsed().as_secs_f64());
                    write_case(&opts.out, &c)?;
                    all.extend(c.records);
                }
            }
        }
        let p = opts.out.join("verify.json");
        cases::write_records(&p, &all).with_context(|| format!("writing {}", p.display()))?;
        Ok(all)
    };
    match opts.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .context("starting the worker threads")?
            .install(run),
        None => run(),
    }
}

/// `lawine verify ...`: Err (exit code 1) when a figure misses its threshold.
pub fn verify_cmd(opts: &VerifyOpts) -> Result<()> {
    let records = verify(opts)?;
    let failed: Vec<&Record> = records.iter().filter(|r| !r.passed()).collect();
    println!("figures and plots in {}", opts.out.display());
    if !failed.is_empty() {
        let names: Vec<String> = failed.iter().map(|r| format!("{}/{}", r.test, r.metric)).collect();
        bail!(
            "{} of {} figures miss their threshold: {}",
            failed.len(),
            records.len(),
            names.join(", ")
        );
    }
    println!("all {} figures within their thresholds", records.len());
    Ok(())
}
