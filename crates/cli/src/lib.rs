//! The `lawine` command-line front end as a library, so that integration
//! tests drive exactly what the binary does: `run`, `init`, `demo`, `topo`,
//! `verify`, `compare`, `bench`, progress bars, maps and the HTML report.
//!
//! Crate arrows (docs/design.md, "Crate arrows"): the cli depends on every
//! crate of the workspace (`lawine-terrain`, `lawine-dfa`, `lawine-io`,
//! `lawine-analysis`; later the coupling crate and `lawine-psa`) and nothing
//! may depend on it: it is the top, and another front end (Python bindings,
//! a web demo) sits beside it, not on it.

#![warn(missing_docs)]

pub mod alloc;
pub mod bench;
pub mod check;
pub mod cloud;
pub mod compare;
pub mod demo;
pub mod ensemble;
pub mod exec;
pub mod export;
pub mod fuzz;
pub mod html;
pub mod init;
pub mod job;
pub mod map;
pub mod progress;
pub mod regional;
pub mod render;
pub mod report;
pub mod report_cloud;
pub mod run;
pub mod split;
pub mod topo_cmd;
pub mod vary;
pub mod verify;

use std::path::PathBuf;

/// Options shared by `lawine run` and `lawine demo`.
// the field docs are also the `--help` text, where units stay in brackets
#[allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#[derive(clap::Args, Clone, Debug, Default)]
pub struct RunOpts {
    /// configuration file (default: DIR/lawine.toml if it exists)
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// com1DFA-style .ini override file (e.g. avaKot_com1DFACfg.ini)
    #[arg(long)]
    pub ini: Option<PathBuf>,
    /// override one key, e.g. --set stop_crit=0.02 (repeatable)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// worker threads (default: all cores)
    #[arg(long)]
    pub threads: Option<usize>,
    /// print less (and no progress bars)
    #[arg(long, short)]
    pub quiet: bool,
    /// simulations run at the same time (release scenarios x simulation types); results do not depend on it
    #[arg(long, short = 'j', value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// redo simulations whose outputs are already complete for this configuration
    #[arg(long)]
    pub force: bool,
    /// export FT, FV, P and FM at these times [s]: `start:interval` (e.g. 0:5) or a list (e.g. 10,20,40); also config key t_steps
    #[arg(long = "t-steps", value_name = "TIMES")]
    pub t_steps: Option<String>,
    /// export the particles (CSV and ParaView .vtp) at the --t-steps times, else at the end
    #[arg(long)]
    pub particles: bool,
    /// do not write Outputs/lawine/report.html
    #[arg(long)]
    pub no_report: bool,
    /// a particle or cloud cell faster than this [m/s] ends its simulation as blown up (default 300: no avalanche is that fast); the other simulations go on
    #[arg(long, value_name = "M/S")]
    pub speed_guard: Option<f64>,
    /// run only these jobs of the run (indices in job order: release scenario, member, simulation
    /// type), checking only their inputs, and write no report: one task of a distributed run
    /// (`lawine.dask`), whose driver checked every input first ([`run::plan_members`])
    #[arg(skip)]
    pub only_jobs: Option<Vec<usize>>,
}

impl RunOpts {
    /// `--set t_steps=...` is the output schedule, not a solver key: it moves to
    /// `t_steps` (where `--t-steps` wins if both are given). Values as in the
    /// TOML file: `0:5`, `"0:5"`, `10,20,40` or `[10, 20, 40]`.
    pub fn normalised(&self) -> RunOpts {
        let mut o = self.clone();
        let mut from_set = None;
        o.set.retain(|kv| match kv.split_once('=') {
            Some((k, v)) if k.trim() == "t_steps" => {
                let v = v.trim().trim_matches('"').trim_matches('\'');
                let v = v.strip_prefix('[').and_then(|v| v.strip_suffix(']')).unwrap_or(v);
                from_set = Some(v.split(',').map(str::trim).collect::<Vec<_>>().join(","));
                false
            }
            _ => true,
        });
        if o.t_steps.is_none() {
            o.t_steps = from_set;
        }
        o
    }
}
