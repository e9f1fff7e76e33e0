//! Running the simulations of one `lawine run`: several at a time
//! (`--jobs N`, results identical to one at a time), with a progress bar
//! each, the optional exports, and safe outputs:
//!
//! * every file is written to a temporary name and renamed
//!   ([`lawine_io::write_atomic`]);
//! * the summary JSON is written last and lists every output with a
//!   fingerprint of the configuration and of the input files; a simulation
//!   whose summary exists with the same fingerprint and all of whose outputs
//!   exist is skipped on a re-run (`--force` redoes it). An interrupted run
//!   leaves no summary, so its simulation is redone.

use crate::export::{self, Schedule};
pub use crate::job::{Ctx, Job, SimOutput};
use anyhow::{Context, Result};
use lawine_coupling::{Avalanche, CloudPart};
use lawine_dfa::{SimResult, Simulation, StepInfo, StopReason};
use lawine_io::output;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// FNV-1a over bytes, as 16 hex digits.
fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Hash of every file under `dir` (path and bytes), sorted by path.
pub fn tree_hash(dir: &Path) -> String {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        if let Ok(rd) = std::fs::read_dir(d) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.is_file() {
                    out.push(p);
                }
            }
        }
    }
    let mut files = vec![];
    walk(dir, &mut files);
    files.sort();
    let mut text = String::new();
    for f in files {
        let bytes = std::fs::read(&f).unwrap_or_default();
        text.push_str(&format!(
            "{} {} {}\n",
            f.strip_prefix(dir).unwrap_or(&f).display(),
            bytes.len(),
            fnv(&bytes)
        ));
    }
    output::config_hash(&text)
}

/// Run every job and write the report; outputs in the order of `jobs`.
pub fn run_jobs(ctx: &Ctx, jobs: Vec<Job>) -> Result<Vec<SimOutput>> {
    std::fs::create_dir_all(&ctx.out_dir)
        .with_context(|| format!("{}: cannot create the output folder — check the permissions", ctx.out_dir.display()))?;
    // every input file: any change redoes the simulations
    let inputs_hash = &ctx.inputs_hash;
    let n = jobs.len();
    // a report will draw the maps (plain runs: run_jobs writes it; variations: run_members): a
    // run of one simulation keeps its peak rasters for it (as much memory as the report's reads
    // of the files took); with more, the report reads each simulation's files when it draws it,
    // so that memory does not grow with the number of simulations
    let keep_peaks = ctx.report_maps && n == 1;
    let workers = ctx.opts.jobs.max(1).min(n.max(1));
    let results: Vec<Mutex<Option<Result<SimOutput>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    // a simulation that fails (it blew up, a file could not be written) does not stop the
    // others: each is reported, and the run fails at the end
    let work = || loop {
        let i = next.fetch_add(1, Ordering::SeqCst);
        if i >= n {
            break;
        }
        let r = run_one(ctx, &jobs[i], inputs_hash, keep_peaks);
        if let Err(e) = &r {
            ctx.ui.line(&format!("failed: {e:#}"));
        }
        *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
    };
    if workers <= 1 {
        work();
    } else {
        std::thread::scope(|s| {
            for _ in 0..workers {
                s.spawn(work);
            }
        });
    }
    let mut outs = vec![];
    let mut errors = vec![];
    for r in results {
        match r.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok(o)) => outs.push(o),
            Some(Err(e)) => errors.push(e),
            None => {}
        }
    }
    if !ctx.opts.no_report && !outs.is_empty() {
        let path = crate::report::write_report(ctx, &outs)?;
        ctx.ui.line(&format!("report: {}", path.display()));
    }
    match errors.len() {
        0 => Ok(outs),
        1 => Err(errors.remove(0)),
        k => Err(anyhow::anyhow!(
            "{k} of {n} simulations failed, the first: {:#} — the others' outputs are complete in {}",
            errors[0],
            ctx.out_dir.display()
        )),
    }
}

/// The outputs of a simulation when its summary says they are complete
/// for `fingerprint`.
fn complete_outputs(out_dir: &Path, summary_path: &Path, fingerprint: &str) -> Option<SimOutput> {
    let text = std::fs::read_to_string(summary_path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    if v.get("fingerprint")?.as_str()? != fingerprint {
        return None;
    }
    let mut files = vec![];
    for f in v.get("outputs")?.as_array()? {
        let p = out_dir.join(f.as_str()?);
        if !p.is_file() {
            return None;
        }
        files.push(p);
    }
    files.push(summary_path.to_path_buf());
    Some(SimOutput {
        name: v.get("simulation")?.as_str()?.to_string(),
        files,
        summary: v,
        peaks: vec![],
    })
}

fn rel_to(out_dir: &Path, p: &Path) -> String {
    p.strip_prefix(out_dir).unwrap_or(p).to_string_lossy().replace('\\', "/")
}

fn run_one(ctx: &Ctx, job: &Job, inputs_hash: &str, keep_peaks: bool) -> Result<SimOutput> {
    let cfg = job.member.as_ref().map(|m| &m.cfg).unwrap_or(ctx.cfg);
    let p = &cfg.params;
    let rel = &job.rel;
    let ty = &job.sim_type;
    let out_dir = &ctx.out_dir;
    let stem = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let prepared = job.prepared.lock().unwrap_or_else(|e| e.into_inner()).take();
    let mut sim = match prepared {
        Some(sim) => sim,
        None => Simulation::new(job.scenario.clone()).with_context(|| format!("{}: cannot start the simulation", rel.display()))?,
    };
    // several simulations at once share the pool: no thread waits busily for one of them
    sim.keep_pool_awake = ctx.opts.jobs <= 1;
    sim.speed_guard = ctx.opts.speed_guard.unwrap_or(lawine_dfa::SPEED_GUARD_MS);
    let table_text = toml::to_string(&cfg.table).unwrap_or_default();
    let changed = cfg.params != lawine_dfa::Params::default();
    // like com1DFA's simHash: the configuration only (the inputs are in the skip fingerprint),
    // so the same set-up gets the same name wherever the avalanche directory lies
    let hash = output::config_hash(&format!("{table_text}\n{stem}\n{ty}"));
    let name = output::sim_name(&stem, &hash, changed, sim.friction_model, ty);
    // everything the outputs depend on
    let mut fp = format!(
        "{table_text}\n{stem}\n{ty}\nlawine {}\nt_steps {:?}\nparticles {}\n",
        env!("CARGO_PKG_VERSION"),
        ctx.t_steps.as_ref().map(|t| t.canonical()),
        ctx.opts.particles
    );
    fp.push_str(&format!("inputs {inputs_hash}\n"));
    let fingerprint = output::config_hash(&fp);
    let summary_path = out_dir.join(format!("{name}_summary.json"));
    if !ctx.opts.force {
        if let Some(o) = complete_outputs(out_dir, &summary_path, &fingerprint) {
            ctx.ui.line(&format!(
                "skipping {name}: its outputs are complete for this configuration (use --force to run it again)"
            ));
            return Ok(o);
        }
    }
    // the outputs are about to change: the old summary no longer vouches for them
    if summary_path.exists() {
        std::fs::remove_file(&summary_path)
            .with_context(|| format!("{}: cannot remove the old summary — check the permissions", summary_path.display()))?;
    }
    ctx.ui.line(&format!(
        "running {name}: {} particles, {:.0} m3 released, friction {}",
        sim.particles.len(),
        sim.release_volume(),
        sim.friction_model.name()
    ));
    let stop_crit = (p.stop_crit_type == lawine_dfa::params::StopCritType::KinEnergy).then_some(p.stop_crit);
    let bar = ctx.ui.bar(&name, p.t_end, stop_crit);
    let wall = Instant::now();
    let cpu = cpu_time::ProcessTime::now();
    let mut files: Vec<PathBuf> = vec![];
    let exporting = ctx.t_steps.is_some() || ctx.opts.particles;
    // run the time loop on a worker of the thread pool: its parallel stages then start
    // without waking the pool from outside at every step (a futex round trip each)
    let coupled = cfg.psa.psa;
    let (r, cloud) = rayon::scope(|_| -> Result<(SimResult, Option<CloudPart>)> {
        Ok(if exporting || coupled {
            let av = Avalanche::new(sim, &cfg.psa).map_err(|e| anyhow::anyhow!("configuration: {e}"))?;
            drive(av, |info| bar.update(info), ctx, &name, &mut files)?
        } else {
            (sim.run(|info| bar.update(info)), None)
        })
    })?;
    bar.finish();
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = cpu.elapsed().as_secs_f64();
    // a run that blew up writes no result, only a summary that says so (without a
    // fingerprint: a re-run redoes it)
    if let Some(b) = r.blow_up.clone().or_else(|| cloud.as_ref().and_then(|c| c.blow_up.clone())) {
        let summary = json!({
            "simulation": name,
            "release_scenario": stem,
            "sim_type": ty,
            "status": "failed",
            "stop_reason": StopReason::BlowUp,
            "error": b.message(),
            "blow_up": b,
            "steps": r.steps,
            "simulated_time_s": r.t_end,
            "wall_time_s": wall_s,
            "configuration": serde_json::to_value(&cfg.table).unwrap_or_default(),
        });
        output::write_json(&summary_path, &summary)?;
        anyhow::bail!("{}: {name}: {} (summary: {})", rel.display(), b.message(), summary_path.display());
    }
    // no figure that is not a finite number reaches a file: checked before the first is written
    output::finite_or_err(
        &summary_path,
        "a mass figure of the summary",
        &[
            r.mass_initial,
            r.mass_final,
            r.mass_lost_border,
            r.mass_entrained,
            r.mass_detrained,
            r.mass_secondary,
            r.release_volume,
        ],
    )?;
    output::finite_or_err(&out_dir.join(format!("energy_{name}.txt")), "the kinetic energy log", &r.ke_log)?;
    let t = ctx.terrain;
    // the rasters as written kept for the report's maps (a section of their own), not read back
    let peaks = output::write_peak_files(out_dir, &name, &t.ext, &t.dem.geom, &t.crs, &r, keep_peaks)?;
    let mut outs = peaks.paths;
    let mass = out_dir.join(format!("mass_{name}.txt"));
    let energy = out_dir.join(format!("energy_{name}.txt"));
    let cloud_summary = match &cloud {
        None => {
            output::write_mass_log(&mass, &r)?;
            write_energy_log(&energy, &r)?;
            None
        }
        Some(cp) => {
            outs.extend(crate::cloud::write_outputs(ctx, &name, &mass, &energy, &r, cp)?);
            Some(crate::cloud::summary(&job.scenario, &t.dem.geom, &r, cp))
        }
    };
    outs.push(mass);
    outs.push(energy);
    outs.append(&mut files);
    let outputs: Vec<String> = outs.iter().map(|f| rel_to(out_dir, f)).collect();
    let mut summary = json!({
        "simulation": name,
        "status": "ok",
        "release_scenario": stem,
        "release_file": rel.display().to_string(),
        "sim_type": ty,
        "dem": ctx.ava.dem.display().to_string(),
        "release_area_m2": r.release_area,
        "release_volume_m3": r.release_volume,
        "release_mass_kg": r.mass_initial,
        "friction_model": r.friction_model.name(),
        "particles_start": r.n_particles_start,
        "particles_end": r.n_particles_end,
        "mass_per_particle_kg": r.mass_per_part,
        "steps": r.steps,
        "simulated_time_s": r.t_end,
        "stop_reason": r.stop_reason,
        "mass_final_kg": r.mass_final,
        "mass_lost_border_kg": r.mass_lost_border,
        "mass_entrained_kg": r.mass_entrained,
        "mass_detrained_kg": r.mass_detrained,
        "mass_secondary_kg": r.mass_secondary,
        "secondary_releases": r.secondary_events,
        "stage_times_s": r.stage_times,
        "wall_time_s": wall_s,
        "cpu_time_s": cpu_s,
        "threads": rayon::current_num_threads(),
        "lawine_version": env!("CARGO_PKG_VERSION"),
        "max_pft_m": r.fields.pft.iter().copied().fold(0.0, f64::max),
        "max_pfv_ms": r.fields.pfv.iter().copied().fold(0.0, f64::max),
        "max_ppr_kpa": r.fields.ppr.iter().copied().fold(0.0, f64::max) * 1e-3,
        "configuration": serde_json::to_value(&cfg.table).unwrap_or_default(),
        "outputs": outputs,
        "fingerprint": fingerprint,
    });
    if let Some(c) = cloud_summary {
        summary["psa"] = c;
    }
    if let Some(m) = &job.member {
        summary["variation"] = m.label.clone();
    }
    // last: its presence marks the outputs as complete
    output::write_json(&summary_path, &summary)?;
    outs.push(summary_path);
    ctx.ui.line(&format!(
        "  {name} done in {wall_s:.2} s ({} steps, t = {:.1} s, stop: {:?}); max pft {:.2} m, pfv {:.2} m/s, ppr {:.1} kPa",
        r.steps,
        r.t_end,
        r.stop_reason,
        summary["max_pft_m"].as_f64().unwrap_or(0.0),
        summary["max_pfv_ms"].as_f64().unwrap_or(0.0),
        summary["max_ppr_kpa"].as_f64().unwrap_or(0.0)
    ));
    Ok(SimOutput {
        name,
        files: outs,
        summary,
        peaks: peaks.kept,
    })
}

/// `energy_<simName>.txt`: `time, kinetic_energy` [s, J] per step.
pub fn write_energy_log(path: &Path, r: &SimResult) -> Result<()> {
    use std::fmt::Write as _;
    let mut s = String::from("time, kinetic_energy\n");
    for (m, ke) in r.mass_log.iter().zip(&r.ke_log) {
        let _ = writeln!(s, "{:.4}, {:.6e}", m.t, ke);
    }
    lawine_io::write_atomic(path, s.as_bytes())?;
    Ok(())
}

/// Step the avalanche by hand, exporting the dense fields and particles at the requested
/// times (and the final state); without the cloud the result is the one [`Simulation::run`]
/// gives, with it also the cloud part.
pub fn drive(
    mut av: Avalanche,
    mut observer: impl FnMut(&StepInfo),
    ctx: &Ctx,
    name: &str,
    files: &mut Vec<PathBuf>,
) -> Result<(SimResult, Option<CloudPart>)> {
    let (xll, yll) = (av.dense.mesh.xll, av.dense.mesh.yll);
    let t = ctx.terrain;
    let rho = av.dense.params.rho;
    let mut sched = ctx.t_steps.clone().map(Schedule::new);
    let export = |sim: &mut Simulation, files: &mut Vec<PathBuf>| -> Result<()> {
        if ctx.t_steps.is_some() {
            files.extend(export::write_time_step(
                &ctx.out_dir,
                name,
                &t.ext,
                &t.dem.geom,
                &t.crs,
                &sim.fields,
                rho,
                sim.t,
            )?);
        }
        if ctx.opts.particles {
            // the thickness at the current positions (a step leaves the one before the move)
            sim.refresh_particle_h();
            files.extend(export::write_particles(&ctx.out_dir, name, &sim.particles, xll, yll, sim.t)?);
        }
        Ok(())
    };
    let mut last_export = None;
    if let Some(s) = sched.as_mut() {
        if s.due(0.0) {
            export(&mut av.dense, files)?;
            last_export = Some(av.dense.step);
        }
    }
    let reason = loop {
        let r = av.advance();
        let mut info = av.dense.info();
        info.t = av.t;
        observer(&info);
        if let Some(s) = sched.as_mut() {
            if s.due(av.dense.t) && last_export != Some(av.dense.step) {
                export(&mut av.dense, files)?;
                last_export = Some(av.dense.step);
            }
        }
        if let Some(r) = r {
            break r;
        }
    };
    if last_export != Some(av.dense.step) {
        export(&mut av.dense, files)?;
    }
    let cloud = av.cloud.take();
    Ok((av.dense.into_result(reason), cloud))
}
