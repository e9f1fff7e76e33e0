//! `lawine run`: avalanche directory in, peak files, mass logs and
//! summaries out. Every input is validated before the first simulation
//! starts, so bad input leaves no partial output.

pub use crate::job::SimOutput;
use crate::RunOpts;
use anyhow::{Context, Result};
use lawine_dfa::Simulation;
use lawine_io::avadir::{build_scenario, read_terrain, AvaDir, Terrain};
use lawine_io::config::{ConfigBuilder, Member, RunConfig};
use std::path::Path;

/// The configuration of a run in `dir`: `--config` (else `dir/lawine.toml`), then `--ini`, then each `--set`.
pub fn load_config(dir: &Path, opts: &RunOpts) -> Result<RunConfig> {
    let opts = &opts.normalised();
    let mut b = ConfigBuilder::new();
    let toml = opts
        .config
        .clone()
        .or_else(|| Some(dir.join("lawine.toml")).filter(|p| p.is_file()));
    if let Some(t) = toml {
        b = b.toml_file(&t)?;
    }
    if let Some(ini) = &opts.ini {
        b = b.ini_file(ini)?;
    }
    for kv in &opts.set {
        b = b.set(kv)?;
    }
    Ok(b.build()?)
}

/// `lawine run DIR`: checks every input, runs every release scenario and simulation type (and,
/// with variation keys, every variation: [`RunConfig::members`]), writes the outputs and the
/// report; the outputs in job order.
pub fn run_dir(dir: &Path, opts: &RunOpts) -> Result<Vec<SimOutput>> {
    let opts = &opts.normalised();
    if let Some(g) = opts.speed_guard {
        if !(g.is_finite() && g > 0.0) {
            anyhow::bail!(
                "--speed-guard {g}: must be a speed above 0 m/s (default {} m/s)",
                lawine_dfa::SPEED_GUARD_MS
            );
        }
    }
    if let Some(n) = opts.threads {
        let _ = rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global();
    }
    let cfg = load_config(dir, opts)?;
    // t_steps / tSteps are read by the CLI itself (crate::export)
    for w in cfg.warnings.iter().filter(|w| !w.contains("`t_steps`") && !w.contains("`tSteps`")) {
        eprintln!("warning: {w}");
    }
    let members = cfg.members()?;
    if !members.is_empty() && !opts.quiet {
        eprintln!("{} variation(s) of the configuration", members.len());
    }
    run_members(dir, opts, &cfg, members, |_, _| Ok(String::new()))
}

/// One job of a run as [`plan_members`] lists it: the release scenario (file stem) and the
/// simulation type; its index in the list is the index [`RunOpts::only_jobs`] selects.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedJob {
    /// the release scenario (file stem of its shapefile or raster in Inputs/REL)
    pub release: String,
    /// the simulation type (`null`, `ent`, ...)
    pub sim_type: String,
}

/// The simulation types of a run (com1DFA names), `available` expanded for `ava`; an error names
/// a type whose input is missing.
pub(crate) fn sim_types(dir: &Path, ava: &AvaDir, cfg: &RunConfig) -> Result<Vec<String>> {
    let mut types: Vec<String> = vec![];
    let mut add = |t: &str| {
        if !types.iter().any(|x| x == t) {
            types.push(t.to_string())
        }
    };
    for t in &cfg.sim_types {
        match t.as_str() {
            "available" => {
                add("null");
                match (ava.ent.is_some(), ava.res.is_some()) {
                    (true, true) => add("entres"),
                    (true, false) => add("ent"),
                    (false, true) => add("res"),
                    (false, false) => {}
                }
            }
            other => add(other),
        }
    }
    if types.is_empty() {
        types.push("null".into());
    }
    for t in &types {
        if t.contains("ent") && ava.ent.is_none() {
            anyhow::bail!(
                "{}: sim type `{t}` needs an entrainment shapefile in Inputs/ENT — add one or remove `{t}` from sim_type_list",
                dir.join("Inputs/ENT").display()
            );
        }
        if t.contains("res") && ava.res.is_none() {
            anyhow::bail!(
                "{}: sim type `{t}` needs a resistance shapefile in Inputs/RES — add one or remove `{t}` from sim_type_list",
                dir.join("Inputs/RES").display()
            );
        }
    }
    Ok(types)
}

/// The terrain of `ava` (a DEM without CRS takes the release shapefile's .prj), its notes printed.
fn terrain_of(ava: &AvaDir, cfg: &RunConfig, opts: &RunOpts) -> Result<Terrain> {
    let mut terrain = read_terrain(&ava.dem, &cfg.params)?;
    // a DEM without CRS (an .asc without .prj): carry the release shapefile's .prj to the outputs
    if terrain.crs.is_unknown() {
        if let Some(prj) = ava.rel.first().map(|r| r.with_extension("prj")).filter(|p| p.is_file()) {
            terrain.crs.wkt = std::fs::read_to_string(&prj).ok();
            if !opts.quiet && terrain.crs.wkt.is_some() {
                eprintln!("note: {} has no CRS; outputs take the CRS of {}", ava.dem.display(), prj.display());
            }
        }
    }
    if !opts.quiet {
        for n in &terrain.notes {
            eprintln!("note: {}: {n}", ava.dem.display());
        }
    }
    Ok(terrain)
}

/// The jobs of a run (release scenarios x members x simulation types, in that nesting) built from
/// checked inputs: with `only`, only those job indices are built (and their inputs checked),
/// the others skipped; without, every input of every job is checked.
fn build_jobs(
    dir: &Path,
    ava: &AvaDir,
    terrain: &Terrain,
    cfg: &RunConfig,
    members: &[Option<std::sync::Arc<Member>>],
    only: Option<&[usize]>,
) -> Result<(Vec<crate::job::Job>, Vec<PlannedJob>)> {
    let p = &cfg.params;
    let types = sim_types(dir, ava, cfg)?;
    let wanted = |k: usize| only.is_none_or(|o| o.contains(&k));
    // validate every scenario first
    let inputs = lawine_io::processes::load_inputs(ava, terrain, &types, p)?;
    let rels = ava.releases(&cfg.release_scenarios)?;
    let mut jobs = vec![];
    let mut plan = vec![];
    for rel in &rels {
        let stem = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if only.is_none() {
            for w in lawine_io::avadir::release_slope_warnings(rel, terrain, p)? {
                eprintln!("warning: {w}");
            }
        }
        for member in members {
            let first_index = plan.len();
            for ty in &types {
                plan.push(PlannedJob {
                    release: stem.clone(),
                    sim_type: ty.clone(),
                });
            }
            if !(first_index..plan.len()).any(wanted) {
                continue;
            }
            let mp = member.as_ref().map(|m| &m.cfg.params).unwrap_or(p);
            let (mut sc, _area) = build_scenario(&ava.dem, terrain, rel, mp)?;
            let member_inputs;
            let inputs = match member {
                Some(m) => {
                    crate::vary::vary_release(&mut sc, ava, terrain, rel, mp, &m.th)?;
                    member_inputs = lawine_io::processes::load_inputs(ava, terrain, &types, mp)?;
                    &member_inputs
                }
                None => &inputs,
            };
            for (k, ty) in types.iter().enumerate() {
                if !wanted(first_index + k) {
                    continue;
                }
                let mut sc = lawine_io::processes::scenario_for(&sc, inputs, ty, rel)?;
                if let Some(m) = member {
                    crate::vary::vary_processes(&mut sc, ava, terrain, mp, &m.th)?;
                }
                // create particles once, with every input of the simulation type (e.g. the
                // friction rasters), to surface errors before writing anything
                let sim = Simulation::new(sc.clone()).with_context(|| format!("{}: cannot start the `{ty}` simulation", rel.display()))?;
                let first = jobs.is_empty();
                jobs.push(crate::job::Job {
                    rel: rel.clone(),
                    sim_type: ty.clone(),
                    scenario: sc,
                    prepared: std::sync::Mutex::new(first.then_some(sim)),
                    member: member.clone(),
                });
            }
        }
    }
    if let Some(o) = only {
        if let Some(k) = o.iter().find(|&&k| k >= plan.len()) {
            anyhow::bail!("{}: the run has {} job(s), there is no job {k}", dir.display(), plan.len());
        }
    }
    Ok((jobs, plan))
}

fn wrap_members(members: Vec<Member>) -> Vec<Option<std::sync::Arc<Member>>> {
    if members.is_empty() {
        vec![None]
    } else {
        members.into_iter().map(|m| Some(std::sync::Arc::new(m))).collect()
    }
}

/// Check every input of every job of a run as [`run_members`] does, and list the jobs without
/// running any: the plan of a distributed run, whose tasks then run one job each
/// ([`RunOpts::only_jobs`]).
pub fn plan_members(dir: &Path, opts: &RunOpts, cfg: &RunConfig, members: Vec<Member>) -> Result<Vec<PlannedJob>> {
    let ava = AvaDir::discover(dir)?;
    let terrain = terrain_of(&ava, cfg, opts)?;
    let (_, plan) = build_jobs(dir, &ava, &terrain, cfg, &wrap_members(members), None)?;
    crate::export::t_steps_from_config(config_path(dir, opts).as_deref(), opts.ini.as_deref(), opts.t_steps.as_deref())?;
    Ok(plan)
}

fn config_path(dir: &Path, opts: &RunOpts) -> Option<std::path::PathBuf> {
    opts.config
        .clone()
        .or_else(|| Some(dir.join("lawine.toml")).filter(|p| p.is_file()))
}

/// Run the release scenarios x simulation types of `dir` for every member of a variation
/// (or, with no members, the plain configuration `cfg`), checking every input of every
/// member before the first simulation starts. `after` gets the context and the outputs once
/// all have run and returns HTML for the report (placed before the simulations). With
/// [`RunOpts::only_jobs`], only those jobs (their inputs checked), no `after` and no report.
pub fn run_members(
    dir: &Path,
    opts: &RunOpts,
    cfg: &RunConfig,
    members: Vec<Member>,
    after: impl FnOnce(&crate::job::Ctx, &[SimOutput]) -> Result<String>,
) -> Result<Vec<SimOutput>> {
    let ava = AvaDir::discover(dir)?;
    let report_maps = !opts.no_report && opts.only_jobs.is_none();
    // the inputs' hash beside the terrain and the jobs' set-up, the report's hillshade beside
    // the jobs' set-up: threads of their own, while those stages have serial parts
    let inputs = ava.root.join("Inputs");
    let hillshade = std::sync::OnceLock::new();
    let (terrain, jobs, members, inputs_hash) = std::thread::scope(|s| -> Result<_> {
        let hash = s.spawn(|| crate::exec::tree_hash(&inputs));
        let terrain = terrain_of(&ava, cfg, opts)?;
        let members = wrap_members(members);
        let (jobs, hs) = std::thread::scope(|s2| {
            let hs = s2.spawn(|| report_maps.then(|| crate::render::hillshade(&terrain.dem)));
            let jobs = build_jobs(dir, &ava, &terrain, cfg, &members, opts.only_jobs.as_deref());
            (jobs, hs.join())
        });
        let (jobs, _) = jobs?;
        if let Ok(Some(h)) = hs {
            let _ = hillshade.set(h);
        }
        let inputs_hash = hash
            .join()
            .map_err(|_| anyhow::anyhow!("{}: hashing the inputs failed", inputs.display()))?;
        Ok((terrain, jobs, members, inputs_hash))
    })?;
    // t_steps: --t-steps, else the configuration files (checked before anything is written)
    let t_steps = crate::export::t_steps_from_config(config_path(dir, opts).as_deref(), opts.ini.as_deref(), opts.t_steps.as_deref())?;
    let out_dir = ava.output_dir();
    let ui = crate::progress::Ui::new(opts.quiet);
    // a plain run: run_jobs writes the report (also when some simulations failed)
    let plain = members.len() == 1 && members[0].is_none() && opts.only_jobs.is_none();
    // with members the report is written here, after `after`
    let run_opts = RunOpts {
        no_report: opts.no_report || !plain || opts.only_jobs.is_some(),
        ..opts.clone()
    };
    let ctx = crate::job::Ctx {
        ava: &ava,
        terrain: &terrain,
        cfg,
        opts: &run_opts,
        out_dir: out_dir.clone(),
        t_steps,
        ui: &ui,
        report_maps,
        inputs_hash,
        hillshade,
    };
    let outs = crate::exec::run_jobs(&ctx, jobs)?;
    if opts.only_jobs.is_some() {
        return Ok(outs);
    }
    let extra = after(&ctx, &outs)?;
    if !plain && !opts.no_report && !outs.is_empty() {
        let ctx = crate::job::Ctx { opts, ..ctx };
        let path = crate::report::write_report_with(&ctx, &outs, &extra)?;
        ui.line(&format!("report: {}", path.display()));
    }
    if !opts.quiet {
        eprintln!("results in {}", out_dir.display());
    }
    Ok(outs)
}
