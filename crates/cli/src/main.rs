//! `lawine`: snow-avalanche dense-flow simulations from the command line.

use lawine::{check, demo, init, run, topo_cmd, RunOpts};

use anyhow::Result;

/// Counts heap bytes so that `lawine bench` can report memory per particle.
#[global_allocator]
static ALLOC: lawine::alloc::Counting = lawine::alloc::Counting;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "lawine",
    version,
    about = "Fast, trustworthy dense-flow snow avalanche simulations (SamosAT / com1DFA model)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run every release scenario of an AvaFrame-style avalanche directory
    Run {
        /// avalanche directory (holds Inputs/)
        dir: PathBuf,
        /// only validate the configuration and inputs, list every problem, simulate nothing
        #[arg(long)]
        check: bool,
        #[command(flatten)]
        opts: RunOpts,
    },
    /// Create an empty avalanche directory (Inputs/REL, ENT, RES, ... with a README)
    Init {
        /// the avalanche directory to create
        dir: PathBuf,
    },
    /// Write an avalanche directory on a generated topography, ready for `lawine run`
    Topo {
        /// the topography
        #[arg(value_enum)]
        kind: topo_cmd::TopoKind,
        /// the avalanche directory to write
        #[arg(long)]
        out: PathBuf,
        /// DEM cell size [m]
        #[arg(long, default_value_t = 5.0)]
        cell_size: f64,
        /// release thickness [m, slope-normal]
        #[arg(long, default_value_t = 1.0)]
        thickness: f64,
    },
    /// Time whole runs per particle and time step (generated terrain, or --dir AVADIR)
    Bench {
        /// particle counts to try (generated terrain)
        #[arg(long, value_delimiter = ',', default_values_t = [10_000usize, 100_000])]
        particles: Vec<usize>,
        /// time steps per run (generated terrain)
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// thread counts to compare side by side
        #[arg(long, value_delimiter = ',', default_values_t = [1usize, 2])]
        threads: Vec<usize>,
        /// time the release scenarios of this avalanche directory instead
        #[arg(long)]
        dir: Option<PathBuf>,
        /// com1DFA .ini override for --dir
        #[arg(long)]
        ini: Option<PathBuf>,
        /// `key=value` overrides for --dir (e.g. `--set psa=true`: the coupled run beside the dense one)
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// also write the rows as JSON
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Generate an idealised avalanche path, simulate it and show where the results are
    Demo {
        /// where to write the example avalanche directory
        #[arg(long, default_value = "lawine-demo")]
        out: PathBuf,
        #[command(flatten)]
        opts: RunOpts,
    },
    /// Run the verification cases (similarity solution, dam break, energy line, flat plane, rotation) against their reference solutions
    Verify(lawine::verify::VerifyOpts),
    /// Compare two results along the avalanche path (AIMEC): runout, max-along-path profiles, area indicators
    Compare(lawine::compare::CompareOpts),
    /// Run a com1DFA probAna ensemble (latin hypercube or one at a time) and write probability maps
    Ensemble(lawine::ensemble::EnsembleOpts),
    /// Run every avalanche directory under ROOT and merge their peak fields onto one grid
    Regional(lawine::regional::RegionalOpts),
    /// Split one large DEM and a shapefile of many release areas into avalanche directories (one per group, with a buffer), for `lawine regional`
    Split(lawine::split::SplitOpts),
}

fn main() {
    let cli = Cli::parse();
    let r: Result<()> = match cli.cmd {
        Cmd::Run { dir, check: true, opts } => check::check_cmd(&dir, &opts),
        Cmd::Run { dir, opts, .. } => run::run_dir(&dir, &opts).map(|_| ()),
        Cmd::Init { dir } => init::init(&dir),
        Cmd::Topo {
            kind,
            out,
            cell_size,
            thickness,
        } => topo_cmd::topo_cmd(kind, &out, cell_size, thickness),
        Cmd::Demo { out, opts } => demo::demo(&out, &opts),
        Cmd::Verify(o) => lawine::verify::verify_cmd(&o),
        Cmd::Compare(o) => lawine::compare::compare(&o).map(|_| ()),
        Cmd::Ensemble(o) => lawine::ensemble::ensemble(&o).map(|_| ()),
        Cmd::Regional(o) => lawine::regional::regional(&o).map(|_| ()),
        Cmd::Split(o) => lawine::split::split(&o).map(|_| ()),
        Cmd::Bench {
            particles,
            steps,
            threads,
            dir,
            ini,
            set,
            json,
        } => lawine::bench::bench(&particles, steps, &threads, dir.as_deref(), ini.as_deref(), &set, json.as_deref()),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
