//! `lawine bench`: whole-run timings on generated terrain (or a real
//! avalanche directory), per particle and time step, with the time split by
//! solver stage. Speed is measured here, never in tests.

use anyhow::{Context, Result};
use lawine_coupling::Avalanche;
use lawine_dfa::{Params, Scenario, Simulation, StageTimes};
use lawine_psa::PsaParams;
use lawine_terrain::{topo, Mesh};
use std::path::Path;
use std::time::Instant;

/// One measured run.
#[derive(Debug, serde::Serialize)]
pub struct BenchRow {
    /// the benchmark case, e.g. `plane` or an avalanche directory name
    pub case: String,
    /// worker threads of the run
    pub threads: usize,
    /// mean particle count over the steps
    pub particles: usize,
    /// time steps timed
    pub steps: usize,
    /// wall time of the time loop \[s\]
    pub wall_s: f64,
    /// wall time per particle and step \[us\]
    pub us_per_particle_step: f64,
    /// largest particle count of the run
    pub max_particles: usize,
    /// peak heap while building the scenario and the simulation (rasters,
    /// particle placement) \[bytes\]
    pub init_peak_heap_bytes: usize,
    /// peak heap during the time loop \[bytes\]
    pub peak_heap_bytes: usize,
    /// heap of the simulation's per-cell arrays (mesh, fields, grids) \[bytes\]
    pub raster_bytes: usize,
    /// heap of the per-step logs (mass, kinetic energy) \[bytes\]
    pub log_bytes: usize,
    /// (peak heap - rasters - logs) / largest particle count \[bytes\]
    pub bytes_per_particle: f64,
    /// heap allocations per time step in the loop after the first step, which sizes the
    /// reused buffers (the engine aims at none)
    pub allocs_per_step: f64,
    /// wall time per solver stage (the dense flow's)
    pub stages: StageTimes,
    /// wall time of the powder-snow cloud and its hand-over \[s\] (0 without the cloud)
    pub cloud_s: f64,
    /// cloud sub-steps per dense step (0 without the cloud)
    pub cloud_substeps_per_step: f64,
    /// wet cells over the cells of the active window, summed over the steps
    pub cloud_wet_share_of_window: f64,
}

/// Time one run; the scenario is built by `make` inside the heap measurement.
/// Memory per particle is the peak heap of the time loop less the per-cell
/// arrays (mesh, fields, grids, release raster) and the per-step logs, over the
/// largest particle count: everything else the loop holds counts as particle memory.
/// With `psa` (its `psa = true`), the avalanche of both parts is timed, the cloud's share apart.
fn time_sim(
    case: &str,
    make: impl FnOnce() -> Scenario + Send,
    steps: Option<usize>,
    threads: usize,
    psa: Option<&PsaParams>,
) -> Result<BenchRow> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| {
        let heap0 = crate::alloc::current();
        crate::alloc::reset_peak();
        let sc = make();
        let sim = Simulation::new(sc)?;
        let mut av = Avalanche::new(sim, psa.unwrap_or(&PsaParams::default())).map_err(|e| anyhow::anyhow!("configuration: {e}"))?;
        let init_peak = crate::alloc::peak().saturating_sub(heap0);
        crate::alloc::reset_peak();
        let mut allocs0 = crate::alloc::count();
        let t0 = Instant::now();
        let mut particle_steps = 0usize;
        let mut n = 0;
        let mut max_particles = 0;
        loop {
            particle_steps += av.dense.particles.len();
            max_particles = max_particles.max(av.dense.particles.len());
            n += 1;
            let stop = av.advance();
            if n == 1 {
                // the first step sizes the buffers the loop reuses: counted from the second on
                allocs0 = crate::alloc::count();
            }
            if stop.is_some() || steps.map(|s| n >= s).unwrap_or(false) {
                break;
            }
        }
        let (cloud_s, substeps, wet_share) = av
            .cloud
            .as_ref()
            .map(|c| {
                let n = c.log.len().max(1) as f64;
                let wet: usize = c.log.iter().map(|r| r.wet_cells).sum();
                let win: usize = c.log.iter().map(|r| r.window_cells).sum();
                (
                    c.wall_s,
                    c.log.iter().map(|r| r.substeps).sum::<usize>() as f64 / n,
                    wet as f64 / win.max(1) as f64,
                )
            })
            .unwrap_or((0.0, 0.0, 0.0));
        let sim = &av.dense;
        let wall = t0.elapsed().as_secs_f64();
        let allocs = crate::alloc::count() - allocs0;
        let peak = crate::alloc::peak().saturating_sub(heap0);
        // a mesh shared with a scenario built before the measurement is not in its heap
        let mesh_outside = std::sync::Arc::strong_count(&sim.mesh) > 1;
        let cloud_bytes = av.cloud.as_ref().map(|c| c.heap_bytes()).unwrap_or(0);
        let raster = sim.raster_bytes() + cloud_bytes - if mesh_outside { sim.mesh.heap_bytes() } else { 0 };
        let logs = sim.log_bytes();
        Ok(BenchRow {
            case: case.to_string(),
            threads,
            particles: particle_steps / n.max(1),
            steps: n,
            wall_s: wall,
            us_per_particle_step: wall * 1e6 / particle_steps.max(1) as f64,
            max_particles,
            init_peak_heap_bytes: init_peak,
            peak_heap_bytes: peak,
            raster_bytes: raster,
            log_bytes: logs,
            bytes_per_particle: peak.saturating_sub(raster + logs) as f64 / max_particles.max(1) as f64,
            allocs_per_step: allocs as f64 / n.saturating_sub(1).max(1) as f64,
            stages: sim.times,
            cloud_s,
            cloud_substeps_per_step: substeps,
            cloud_wet_share_of_window: wet_share,
        })
    })
}

/// A release on a long inclined plane sized for about `n` particles
/// (MPPDH: ~4 particles per cell and metre of release thickness).
pub fn generated(n: usize) -> Scenario {
    let cells = (n as f64 / 4.0).max(4.0);
    let side = (cells.sqrt() * 5.0).max(20.0);
    let width = side + 200.0;
    let dem = topo::inclined(side + 900.0, width, 5.0, 32.0);
    let rel = (0..dem.geom.len())
        .map(|c| {
            let (x, y) = dem.geom.centre(c % dem.geom.ncols, c / dem.geom.ncols);
            if (50.0..50.0 + side).contains(&x) && (100.0..100.0 + side).contains(&y) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    Scenario::null(
        Mesh::new(&dem),
        rel,
        Params {
            t_end: 400.0,
            ..Params::default()
        },
    )
}

fn print_row(r: &BenchRow) {
    let s = &r.stages;
    let tot = (s.forces + s.mass_exchange + s.pressure + s.position + s.apply + s.fields).max(1e-12);
    println!(
        "{:<22} threads {} particles {:>8} steps {:>5} wall {:>8.3} s  {:>6.3} us/particle-step  {:>4.0} B/particle (+{:.1} MB rasters, +{:.0} kB logs, init peak {:.1} MB) {:.1} allocs/step  [{} {:.0}% pressure {:.0}% position {:.0}% apply {:.0}% fields {:.0}% mass {:.0}%]",
        r.case,
        r.threads,
        r.particles,
        r.steps,
        r.wall_s,
        r.us_per_particle_step,
        r.bytes_per_particle,
        r.raster_bytes as f64 / 1e6,
        r.log_bytes as f64 / 1e3,
        r.init_peak_heap_bytes as f64 / 1e6,
        r.allocs_per_step,
        // one pass (no mass exchange): forces, pressure and position together
        if s.position == 0.0 && s.pressure == 0.0 { "forces+position" } else { "forces" },
        100.0 * s.forces / tot,
        100.0 * s.pressure / tot,
        100.0 * s.position / tot,
        100.0 * s.apply / tot,
        100.0 * s.fields / tot,
        100.0 * s.mass_exchange / tot,
    );
    if r.cloud_s > 0.0 {
        println!(
            "{:<22} powder-snow cloud {:.3} s = {:.0} % of the run ({:.2} sub-steps per step, wet cells {:.0} % of the window)",
            "",
            r.cloud_s,
            100.0 * r.cloud_s / r.wall_s.max(1e-12),
            r.cloud_substeps_per_step,
            100.0 * r.cloud_wet_share_of_window
        );
    }
    // the parts of the field update, timed on the thread that ran each (two pairs run side by side)
    let f = &s.field_parts;
    println!(
        "{:<22} field update {:.3} s: sort {:.3} s + permutation, first part {:.3} s | scatter {:.3} s; permutation, rest {:.3} s | finish {:.3} s",
        "", s.fields, f.sort, f.permute_cold, f.scatter, f.permute_hot, f.finish
    );
    if s.threads_idle > 0.0 {
        // the two threads' time in the particle passes (forces, pressure, position) not spent on a chunk
        let passes = 2.0 * (s.forces + s.pressure + s.position);
        println!(
            "{:<22} two threads idle in the particle passes {:.3} s = {:.1} % of their thread-time",
            "",
            s.threads_idle,
            100.0 * s.threads_idle / passes.max(1e-12)
        );
    }
}

/// Run the benchmark; `dir` times a real avalanche directory instead (with `psa = true` in its
/// configuration or `set`, the dense-only and the coupled run of each scenario side by side).
pub fn bench(
    particles: &[usize],
    steps: usize,
    threads: &[usize],
    dir: Option<&Path>,
    ini: Option<&Path>,
    set: &[String],
    json: Option<&Path>,
) -> Result<()> {
    let mut rows = vec![];
    if let Some(d) = dir {
        rows = bench_dir(d, threads, ini, set)?;
    } else {
        for &n in particles {
            for &t in threads {
                let r = time_sim(&format!("plane ~{n}"), || generated(n), Some(steps), t, None)?;
                print_row(&r);
                rows.push(r);
            }
        }
    }
    if let Some(j) = json {
        lawine_io::write_atomic(j, serde_json::to_string_pretty(&rows)?.as_bytes())?;
    }
    Ok(())
}

/// The rows of `lawine bench --dir`: every release scenario and simulation type of the
/// avalanche directory `d` (as `lawine run` builds them), on each thread count.
fn bench_dir(d: &Path, threads: &[usize], ini: Option<&Path>, set: &[String]) -> Result<Vec<BenchRow>> {
    let mut rows = vec![];
    let opts = crate::RunOpts {
        ini: ini.map(|p| p.to_path_buf()),
        set: set.to_vec(),
        quiet: true,
        ..Default::default()
    };
    let cfg = crate::run::load_config(d, &opts)?;
    let ava = lawine_io::avadir::AvaDir::discover(d)?;
    let terrain = lawine_io::avadir::read_terrain(&ava.dem, &cfg.params)?;
    // every simulation type of the configuration, as `lawine run` makes them (e.g. `ent`:
    // the two-pass step with mass exchange)
    let types = crate::run::sim_types(d, &ava, &cfg)?;
    let inputs = lawine_io::processes::load_inputs(&ava, &terrain, &types, &cfg.params)?;
    for rel in ava.releases(&cfg.release_scenarios)? {
        let (base, _) = lawine_io::avadir::build_scenario(&ava.dem, &terrain, &rel, &cfg.params)?;
        for ty in &types {
            let sc = lawine_io::processes::scenario_for(&base, &inputs, ty, &rel)?;
            let stem = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let name = format!("{stem} {ty}");
            for &t in threads {
                let r = time_sim(&name, || sc.clone(), None, t, None).with_context(|| format!("{}", rel.display()))?;
                print_row(&r);
                if cfg.psa.psa {
                    // the coupled run right after the dense one: the ratio of the two, side by side
                    let c = time_sim(&format!("{name}+psa"), || sc.clone(), None, t, Some(&cfg.psa))
                        .with_context(|| format!("{}", rel.display()))?;
                    print_row(&c);
                    println!("{:<22} coupled / dense-only wall time: {:.2}x", "", c.wall_s / r.wall_s.max(1e-12));
                    rows.push(r);
                    rows.push(c);
                } else {
                    rows.push(r);
                }
            }
        }
    }
    Ok(rows)
}
