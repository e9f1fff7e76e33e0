//! The time loop (model.md §4): operator splitting in com1DFA's order.

use crate::fields::Fields;
use crate::friction::Friction;
use crate::init::{place_particles, Initialised};
use crate::neighbours::NeighbourGrid;
use crate::params::{FrictionModel, Params, PressureMethod, StopCritType};
use crate::particles::Particles;
use crate::pressure;
use crate::stop::StopCriterion;
use geo::MultiPolygon;
use lawine_terrain::{cross, dot, norm, normalize, Mesh, Stencil};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The [`StepCtx`] of a `Simulation` for time step `dt`: a macro, not a method, so that it
/// borrows only the fields it reads (the stages hold the particles mutably beside it).
macro_rules! step_ctx {
    ($sim:ident, $dt:expr) => {
        StepCtx {
            p: &$sim.params,
            mesh: &$sim.mesh,
            fields: &$sim.fields,
            friction: $sim.friction,
            mu_xi: $sim.mu_xi.as_ref(),
            ent_mass: $sim.ent_mass.as_deref(),
            res_cells: $sim.res_cells.as_deref(),
            dt: $dt,
        }
    };
}

/// Everything a simulation needs; built by the I/O layer or by a test.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// shared: the scenarios of one avalanche directory (release scenarios x
    /// simulation types) and their simulations use one mesh, not a copy each
    pub mesh: std::sync::Arc<Mesh>,
    /// slope-normal release thickness per cell [m] (0 outside release areas)
    pub release_thickness: Vec<f64>,
    /// release polygons in world coordinates; particles outside are dropped
    pub release_polygons: Option<Vec<MultiPolygon<f64>>>,
    /// per-cell (mu, xi) for `spatialVoellmy`
    pub mu_xi: Option<(Vec<f64>, Vec<f64>)>,
    /// entrainable snow thickness per cell [m] (model.md §4.5); None = no entrainment
    pub entrainment_thickness: Option<Vec<f64>>,
    /// cells inside resistance (forest) areas (model.md §4.6); None = no resistance
    pub resistance: Option<Vec<bool>>,
    /// secondary release areas, released when the flow reaches them
    pub secondary: Vec<SecondaryRelease>,
    /// dams (crown lines)
    pub dams: Vec<crate::dam::DamLine>,
    pub params: Params,
}

/// A secondary release area (model.md §2).
#[derive(Clone, Debug)]
pub struct SecondaryRelease {
    pub name: String,
    /// slope-normal thickness [m]
    pub thickness: f64,
    /// mesh cells of the area
    pub cells: Vec<usize>,
    /// outline, world coordinates
    pub polygon: Option<MultiPolygon<f64>>,
}

/// When a secondary release area was released.
#[derive(Clone, Debug, Serialize)]
pub struct SecondaryEvent {
    pub name: String,
    pub t: f64,
    pub mass_kg: f64,
    pub particles: usize,
}

impl Scenario {
    /// A scenario with only a release (the null simulation).
    pub fn null(mesh: Mesh, release_thickness: Vec<f64>, params: Params) -> Self {
        Scenario {
            mesh: std::sync::Arc::new(mesh),
            release_thickness,
            release_polygons: None,
            mu_xi: None,
            entrainment_thickness: None,
            resistance: None,
            secondary: vec![],
            dams: vec![],
            params,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("{0}")]
    Param(#[from] crate::params::ParamError),
    #[error("the release thickness field has {got} cells but the mesh has {want}")]
    ReleaseShape { got: usize, want: usize },
    #[error("no particle could be created: the release areas are empty, outside the DEM or over nodata")]
    NoParticles,
    #[error("frict_model spatialVoellmy needs mu and xi rasters (Inputs/RASTERS/*_mu, *_xi)")]
    MissingMuXi,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// kinetic energy below stop_crit x its running maximum
    KineticEnergy,
    /// flowing mass below stop_crit x its running maximum
    MassFlowing,
    /// t_end reached
    EndTime,
    /// every particle left the domain
    NoParticles,
}

/// Wall time spent in each stage of the time step, summed over the run [s].
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageTimes {
    /// viscosity, curvature, gravity, friction (§4.1-4.4); in the one-pass step (no mass
    /// exchange, `Simulation::stage_move`) also the lateral pressure and the position update
    /// (§4.7-4.8), whose own times then stay 0
    pub forces: f64,
    /// entrainment and detrainment (§4.5-4.6)
    pub mass_exchange: f64,
    /// lateral pressure (§4.7)
    pub pressure: f64,
    /// velocity and position update, reprojection, dams (§4.8)
    pub position: f64,
    /// applying the update, removing particles, splitting, secondary release
    pub apply: f64,
    /// neighbour sort and fields (§4.10)
    pub fields: f64,
    /// parts of `fields`, each timed on the thread that ran it (the field
    /// update runs two pairs side by side: sort + first part of the
    /// permutation beside the scatter, the rest of the permutation beside the
    /// finishing of the cells; on one thread one after the other)
    pub field_parts: FieldPartTimes,
}

/// Time of each part of the field update on the thread that ran it, summed over the run [s].
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct FieldPartTimes {
    /// counting sort by neighbour cell
    pub sort: f64,
    /// the arrays the scatter does not read permuted (after the sort, beside the scatter)
    pub permute_cold: f64,
    /// scatter of mass and momentum to the cells
    pub scatter: f64,
    /// positions, masses and velocities permuted (beside the finishing)
    pub permute_hot: f64,
    /// thickness, velocity and peaks of the cells with mass (and the cells the flow left cleared)
    pub finish: f64,
}

impl FieldPartTimes {
    fn add(&mut self, o: FieldPartTimes) {
        self.sort += o.sort;
        self.permute_cold += o.permute_cold;
        self.scatter += o.scatter;
        self.permute_hot += o.permute_hot;
        self.finish += o.finish;
    }
}

/// One line of the mass log.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct MassRecord {
    pub t: f64,
    pub current: f64,
    pub entrained: f64,
    pub detrained: f64,
}

/// Progress of one step, for observers.
#[derive(Clone, Copy, Debug)]
pub struct StepInfo {
    pub step: usize,
    pub t: f64,
    pub n_particles: usize,
    pub kinetic_energy: f64,
    pub peak_kinetic_energy: f64,
    pub mass: f64,
}

/// What a finished simulation hands back.
#[derive(Clone, Debug)]
pub struct SimResult {
    pub fields: Fields,
    pub mass_log: Vec<MassRecord>,
    /// total kinetic energy after each step [J]
    pub ke_log: Vec<f64>,
    pub stop_reason: StopReason,
    pub steps: usize,
    pub t_end: f64,
    pub n_particles_start: usize,
    pub n_particles_end: usize,
    pub mass_initial: f64,
    pub mass_final: f64,
    pub mass_lost_border: f64,
    /// total entrained mass [kg] (>= 0)
    pub mass_entrained: f64,
    /// total detrained mass [kg] (<= 0)
    pub mass_detrained: f64,
    /// mass released by secondary release areas [kg]
    pub mass_secondary: f64,
    pub secondary_events: Vec<SecondaryEvent>,
    /// wall time per solver stage [s]
    pub stage_times: StageTimes,
    pub friction_model: FrictionModel,
    pub release_volume: f64,
    pub release_area: f64,
    pub mass_per_part: f64,
    pub particles: Particles,
}

/// Forces on one particle (steps 1-7); its velocity after the artificial
/// viscosity goes back into the particle store.
#[derive(Clone, Copy, Default)]
struct ForceOut {
    /// gravity, tangential part, plus the lateral pressure force once step 7 ran [N]
    f: [f64; 3],
    /// friction (and resistance) factor
    ff: f64,
}

/// Mass exchange demand of one particle (only with entrainment or resistance).
#[derive(Clone, Copy, Default)]
struct MassOut {
    /// entrainment demand [kg] and the cell it is taken from
    dm_ent: f64,
    cell: usize,
    /// detrained mass (<= 0) [kg]
    dm_det: f64,
    /// normal acceleration for the SPH pressure (sph_option 2), which runs after the exchange
    g3: f64,
}

/// A running simulation.
pub struct Simulation {
    pub mesh: std::sync::Arc<Mesh>,
    pub params: Params,
    pub friction: Friction,
    pub friction_model: FrictionModel,
    /// The particles. Their thickness `h` is the one the last forces pass
    /// interpolated (at the positions before the last move); after a step,
    /// [`Simulation::refresh_particle_h`] gives the thickness at the current
    /// positions (the exports and [`Simulation::into_result`] call it).
    pub particles: Particles,
    pub fields: Fields,
    pub t: f64,
    pub step: usize,
    pub stop: StopCriterion,
    mu_xi: Option<(Vec<f64>, Vec<f64>)>,
    /// entrainable mass per area left [kg/m2]
    ent_mass: Option<Vec<f64>>,
    /// resistance cells
    res_cells: Option<Vec<bool>>,
    /// cumulative entrained / detrained mass [kg]
    pub mass_entrained: f64,
    pub mass_detrained: f64,
    pub mass_secondary: f64,
    pub secondary_events: Vec<SecondaryEvent>,
    n_particles_start: usize,
    /// wall time per stage, summed over the steps
    pub times: StageTimes,
    /// keep a pool thread busily waiting through the serial part of each step
    /// (faster when this is the only simulation in the pool; switch it off
    /// when several simulations share the pool, as a waiting thread holds up
    /// the simulation it was taken from)
    pub keep_pool_awake: bool,
    /// initial particles per kernel disc
    nppk0: f64,
    secondary: Vec<SecondaryRelease>,
    /// cells whose flow triggers each secondary area
    secondary_trigger: Vec<Vec<usize>>,
    dams: Vec<crate::dam::Dam>,
    next_id: u32,
    grid: NeighbourGrid,
    rk: f64,
    dt: f64,
    init: Initialised,
    mass_initial: f64,
    mass_lost: f64,
    mass_log: Vec<MassRecord>,
    ke_log: Vec<f64>,
    perm: Vec<u32>,
    /// scratch particle store for the permutation
    scratch: crate::particles::PermuteScratch,
    fout: Vec<ForceOut>,
    /// mass exchange demands (empty without entrainment and resistance)
    mout: Vec<MassOut>,
    /// unit surface normal per particle (see `ensure_normals`)
    nrm: Vec<[f64; 3]>,
    nrm_valid: bool,
    /// `particles.h` was interpolated from the current fields at the current
    /// positions (by `refresh_particle_h`); the field update clears it. The
    /// forces pass interpolates `h` for its own step, and the stages after
    /// it up to the next field update (mass exchange; splitting, after the
    /// move) read that value, at the positions before the move, as before.
    h_fresh: bool,
    /// particle still on the DEM after the position update
    keep: Vec<bool>,
    /// travel angle per particle [deg] (only with travel_angle)
    ta: Vec<f64>,
    /// sums of the position update per chunk (reused between steps)
    chunk_sums: Vec<StepSums>,
    umax: f64,
}

impl Simulation {
    pub fn new(sc: Scenario) -> Result<Self, SimError> {
        sc.params.validate()?;
        let n = sc.mesh.ncols * sc.mesh.nrows;
        if sc.release_thickness.len() != n {
            return Err(SimError::ReleaseShape {
                got: sc.release_thickness.len(),
                want: n,
            });
        }
        let p = sc.params;
        let mut init = place_particles(&sc.mesh, &sc.release_thickness, sc.release_polygons.as_deref(), &p, 0, 0);
        if init.particles.is_empty() {
            return Err(SimError::NoParticles);
        }
        // samosATAuto classifies the primary plus the secondary release volume
        let sec_volume: f64 = sc
            .secondary
            .iter()
            .map(|s| s.cells.iter().map(|&c| sc.mesh.area[c] * s.thickness).sum::<f64>())
            .sum();
        let (friction, friction_model) = Friction::resolve(&p, init.release_volume + sec_volume);
        if friction == Friction::SpatialVoellmy && sc.mu_xi.is_none() {
            return Err(SimError::MissingMuXi);
        }
        // entrainable mass, none in release cells (model.md §2)
        let ent_mass = sc.entrainment_thickness.as_ref().map(|th| {
            let mut em: Vec<f64> = th
                .iter()
                .zip(&sc.release_thickness)
                .map(|(&h, &r)| if r > 0.0 || h.is_nan() || h <= 0.0 { 0.0 } else { p.rho_ent * h })
                .collect();
            // priority: release > secondary release > entrainment
            for s in &sc.secondary {
                for &c in &s.cells {
                    em[c] = 0.0;
                }
            }
            em
        });
        let secondary: Vec<SecondaryRelease> = sc
            .secondary
            .iter()
            .map(|s| SecondaryRelease {
                cells: s.cells.iter().copied().filter(|&c| sc.release_thickness[c] <= 0.0).collect(),
                ..s.clone()
            })
            .filter(|s| !s.cells.is_empty())
            .collect();
        // the cells whose flow triggers each area: as com1DFA's area raster, the polygon
        // widened by half a cell diagonal (a cell counts when its centre is within
        // csz sqrt(2)/2 of the polygon), less the primary release
        let geom = sc.mesh.geom();
        let widen = 0.5 * std::f64::consts::SQRT_2 * sc.mesh.csz * (1.0 + 1e-9);
        let secondary_trigger: Vec<Vec<usize>> = secondary
            .iter()
            .map(|s| match &s.polygon {
                Some(poly) => lawine_terrain::polygon::rasterize(&geom, poly, widen)
                    .into_iter()
                    .filter(|&c| sc.release_thickness[c] <= 0.0 && !sc.mesh.out[c])
                    .collect(),
                None => s.cells.clone(),
            })
            .collect();
        let dams: Vec<crate::dam::Dam> = sc.dams.iter().filter_map(|d| crate::dam::Dam::new(&sc.mesh, d)).collect();
        let next_id = init.particles.len() as u32;
        let rk = p.kernel_radius();
        let dt = if p.cfl_time_stepping { p.c_max * sc.mesh.csz.min(rk) } else { p.dt };
        let mut sim = Simulation {
            fields: Fields::new(&sc.mesh),
            mesh: sc.mesh,
            friction,
            friction_model,
            particles: std::mem::take(&mut init.particles),
            t: 0.0,
            step: 0,
            stop: StopCriterion::new(p.stop_crit_type, p.stop_crit),
            mu_xi: sc.mu_xi,
            ent_mass,
            res_cells: sc.resistance,
            mass_entrained: 0.0,
            mass_detrained: 0.0,
            mass_secondary: 0.0,
            secondary_events: vec![],
            n_particles_start: 0,
            times: StageTimes::default(),
            keep_pool_awake: true,
            nppk0: 0.0,
            secondary,
            secondary_trigger,
            dams,
            next_id,
            grid: NeighbourGrid::new(rk),
            rk,
            dt,
            mass_initial: 0.0,
            mass_lost: 0.0,
            mass_log: Vec::new(),
            ke_log: Vec::new(),
            perm: Vec::new(),
            scratch: Default::default(),
            fout: Vec::new(),
            mout: Vec::new(),
            nrm: Vec::new(),
            nrm_valid: false,
            h_fresh: true,
            keep: Vec::new(),
            ta: Vec::new(),
            chunk_sums: Vec::new(),
            umax: 0.0,
            init,
            params: p,
        };
        sim.particles.shrink_to_fit();
        // the logs for the steps up to t_end at the initial time step, so that the loop does not
        // grow them (a shorter time step, CFL, grows them later)
        let steps = (sim.params.t_end / sim.dt).ceil();
        let steps = if steps.is_finite() && steps > 0.0 {
            (steps as usize).saturating_add(2).min(1 << 20)
        } else {
            0
        };
        sim.mass_log.reserve_exact(steps);
        sim.ke_log.reserve_exact(steps);
        sim.mass_initial = sim.particles.total_mass();
        sim.n_particles_start = sim.particles.len();
        let a_tot: f64 = (0..sim.particles.len())
            .map(|k| sim.particles.m[k] / (sim.params.rho * sim.particles.h[k].max(sim.params.dep_min)))
            .sum();
        sim.nppk0 = sim.particles.len() as f64 * std::f64::consts::PI * rk * rk / a_tot.max(1e-12);
        sim.sort_and_update_fields();
        Ok(sim)
    }

    /// Entrainable snow mass still lying in the cells [kg].
    pub fn entrainable_mass_left(&self) -> f64 {
        self.ent_mass
            .as_ref()
            .map(|em| em.iter().zip(&self.mesh.area).map(|(q, a)| q * a).sum())
            .unwrap_or(0.0)
    }

    pub fn mass_per_part(&self) -> f64 {
        self.init.mass_per_part
    }
    pub fn release_volume(&self) -> f64 {
        self.init.release_volume
    }
    /// Mass removed at the DEM border or nodata so far [kg].
    /// Heap bytes of the per-cell arrays (mesh, fields, neighbour-grid cells,
    /// friction, entrainment and resistance rasters): what does not grow with
    /// the number of particles. `lawine bench` subtracts it from the peak heap.
    pub fn raster_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        self.mesh.heap_bytes()
            + self.fields.heap_bytes()
            + self.grid.cell_bytes()
            + self.mu_xi.as_ref().map_or(0, |(a, b)| (a.capacity() + b.capacity()) * f)
            + self.ent_mass.as_ref().map_or(0, |v| v.capacity() * f)
            + self.res_cells.as_ref().map_or(0, |v| v.capacity())
            + self
                .secondary
                .iter()
                .map(|s| s.cells.capacity() * std::mem::size_of::<usize>())
                .sum::<usize>()
            + self
                .secondary_trigger
                .iter()
                .map(|c| c.capacity() * std::mem::size_of::<usize>())
                .sum::<usize>()
            + self.dams.iter().map(|d| d.near.capacity()).sum::<usize>()
    }

    /// Heap bytes of the per-step logs (mass and kinetic energy): they grow with
    /// the steps, not the particles (`lawine bench` reports them apart).
    pub fn log_bytes(&self) -> usize {
        self.mass_log.capacity() * std::mem::size_of::<MassRecord>() + self.ke_log.capacity() * std::mem::size_of::<f64>()
    }

    pub fn mass_lost(&self) -> f64 {
        self.mass_lost
    }
    pub fn mass_initial(&self) -> f64 {
        self.mass_initial
    }

    /// Re-sort the particles by neighbour cell and update the fields. The
    /// scatter runs in the order before the sort (the last sort's, changed only
    /// by the moves of one step, so its bands are still nearly disjoint), at the
    /// same time as the sort; the cells are finished while the particles are
    /// permuted. On one thread the same work runs one part after the other, with
    /// the same sums. Returns the time of each part, on the thread that ran it.
    fn sort_and_update_fields(&mut self) -> FieldPartTimes {
        // travel angle (for pta) only when asked for: it costs an atan per particle
        let travel = self.params.travel_angle;
        if travel {
            let pp = &self.particles;
            (0..pp.len())
                .into_par_iter()
                .with_min_len(MIN_LEN)
                .map(|k| {
                    if pp.s_xy[k] > 0.0 {
                        ((pp.z0(k) - pp.z[k]) / pp.s_xy[k]).atan().to_degrees()
                    } else {
                        0.0
                    }
                })
                .collect_into_vec(&mut self.ta);
        }
        let ta = travel.then_some(&self.ta[..]);
        let (mesh, rho) = (&self.mesh, self.params.rho);
        self.fields.begin(mesh, &self.particles, &self.grid);
        let (grid, perm, fields, scratch) = (&mut self.grid, &mut self.perm, &mut self.fields, &mut self.scratch);
        // the sort, then the arrays the scatter does not read permuted, beside the scatter
        // (`h` is not permuted: it is interpolated again before it is read, `h_fresh`)
        let (cols, mut cold) = self.particles.split_for_scatter();
        let keep_nrm = self.nrm_valid && self.nrm.len() == cols.len();
        let nrm = &mut self.nrm;
        let since = |t: Instant| t.elapsed().as_secs_f64();
        let ((t_sort, t_cold), t_scatter) = rayon::join(
            || {
                let t = Instant::now();
                // half the threads: the scatter runs beside it (two threads: the serial sort)
                grid.sort_with(cols.x, cols.y, perm, scratch.free_u32(), rayon::current_num_threads() / 2);
                let t_sort = since(t);
                let t = Instant::now();
                cold.permute(perm, scratch, keep_nrm.then_some(nrm));
                (t_sort, since(t))
            },
            || {
                let t = Instant::now();
                fields.accumulate(mesh, cols, ta);
                since(t)
            },
        );
        let (particles, scratch, perm, fields) = (&mut self.particles, &mut self.scratch, &self.perm, &mut self.fields);
        // the rest of the permutation beside the finishing of the cells
        let (t_hot, t_finish) = rayon::join(
            || {
                let t = Instant::now();
                particles.permute_scatter_cols(perm, scratch);
                since(t)
            },
            || {
                let t = Instant::now();
                fields.finish_cells(mesh, rho);
                since(t)
            },
        );
        if !keep_nrm {
            self.nrm_valid = false;
        }
        // the thickness at the particles comes with the next forces pass (or `refresh_particle_h`)
        self.h_fresh = false;
        FieldPartTimes {
            sort: t_sort,
            permute_cold: t_cold,
            scatter: t_scatter,
            permute_hot: t_hot,
            finish: t_finish,
        }
    }

    /// Interpolate the flow thickness of the current fields at the particles
    /// into `particles.h`, unless it is there already. The time step leaves
    /// `h` at the positions of the last forces pass (before the move): call
    /// this before reading `particles.h` between steps.
    pub fn refresh_particle_h(&mut self) {
        if !self.h_fresh {
            self.fields.particle_h(&self.mesh, &mut self.particles);
            self.h_fresh = true;
        }
    }

    /// Current time step [s].
    fn current_dt(&self) -> f64 {
        if self.params.cfl > 0.0 && self.umax > 0.0 {
            self.dt.min(self.params.cfl * self.rk / self.umax)
        } else {
            self.dt
        }
    }

    /// Advance one time step. Returns `Some(reason)` when the run must stop.
    pub fn advance(&mut self) -> Option<StopReason> {
        // the whole step with the other pool threads kept awake (they run the parallel
        // stages' jobs while they wait), so no parallel stage waits for a thread to wake up
        let awake = self.keep_pool_awake;
        with_pool_awake(awake, || self.advance_step())
    }

    fn advance_step(&mut self) -> Option<StopReason> {
        let dt = self.current_dt();
        let mut clock = std::time::Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = std::time::Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        let mut times = self.times;
        // 1-4: viscosity, curvature, gravity, friction coefficient; and 7, the
        // lateral pressure, in the same pass when no mass changes in between
        let (sums, step_ent, step_det) = if self.one_pass() {
            // 1-8 in one pass: no mass changes, the pressure reads copies of the positions
            let sums = self.stage_move(dt);
            lap(&mut times.forces);
            (sums, 0.0, 0.0)
        } else {
            let fused = self.ent_mass.is_none() && self.res_cells.is_none();
            self.stage_forces(dt, fused);
            lap(&mut times.forces);
            // 5-6: entrainment (limited by the cell's snow) and detrainment
            let (step_ent, step_det) = self.apply_mass_exchange();
            lap(&mut times.mass_exchange);
            // 7: lateral pressure
            if !fused {
                self.stage_pressure();
            }
            lap(&mut times.pressure);
            // 8: velocity and position update, in place
            let sums = self.stage_position(dt);
            lap(&mut times.position);
            (sums, step_ent, step_det)
        };
        // remove particles that left the DEM
        if sums.removed {
            self.particles.retain(&self.keep);
            let keep = &self.keep;
            let mut k = 0;
            self.nrm.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        self.mass_lost += sums.lost;
        self.umax = sums.umax;
        self.t += dt;
        self.step += 1;
        let (ke, flowing) = (sums.ke, sums.flowing);

        lap(&mut times.apply);
        // the serial part of the step (sorting, the field update of small runs)
        // 9: splitting (only particles that grew by entrainment exceed the threshold)
        if self.params.split_option == 0 && self.ent_mass.is_some() && self.split_particles() {
            self.nrm_valid = false;
        }

        // secondary release: an area is released when the flow reaches it
        if !self.secondary.is_empty() && self.release_secondary() {
            self.nrm_valid = false;
        }

        // 10: neighbours and fields
        times.field_parts.add(self.sort_and_update_fields());
        if self.params.split_option == 1 && self.split_merge() {
            self.nrm_valid = false;
            times.field_parts.add(self.sort_and_update_fields());
        }
        // a forest hit by flow faster than forest_v_max or thicker than forest_th_max is
        // destroyed for the rest of the run (com1DFA removes it from the resistance raster)
        // (only with detrainment: com1DFA updates the forest only then)
        if let Some(rc) = self.res_cells.as_mut().filter(|_| self.params.detrainment) {
            let (vmax, thmax) = (self.params.forest_v_max, self.params.forest_th_max);
            let f = &self.fields;
            for c in f.covered_cells() {
                if rc[c] && (norm(f.v_at(c)) > vmax || f.ft_at(c) > thmax) {
                    rc[c] = false;
                }
            }
        }

        let mass = self.particles.total_mass();
        self.mass_log.push(MassRecord {
            t: self.t,
            current: mass,
            entrained: step_ent,
            detrained: step_det,
        });
        self.ke_log.push(ke);

        lap(&mut times.fields);
        self.times = times;
        // 11: stop criterion
        if self.particles.is_empty() {
            return Some(StopReason::NoParticles);
        }
        let value = match self.params.stop_crit_type {
            StopCritType::KinEnergy => ke,
            StopCritType::MassFlowing => flowing,
        };
        if self.stop.update(value) {
            return Some(match self.params.stop_crit_type {
                StopCritType::KinEnergy => StopReason::KineticEnergy,
                StopCritType::MassFlowing => StopReason::MassFlowing,
            });
        }
        if self.t + self.current_dt() > self.params.t_end * (1.0 + 1e-13) {
            return Some(StopReason::EndTime);
        }
        None
    }

    /// The unit surface normal of every particle: kept from the last position
    /// update (it is the normal at the particle's stencil, permuted with the
    /// particles), recomputed only after particles were added or moved otherwise.
    fn ensure_normals(&mut self) {
        let n = self.particles.len();
        if self.nrm_valid && self.nrm.len() == n {
            return;
        }
        let (mesh, pp) = (&self.mesh, &self.particles);
        (0..n)
            .into_par_iter()
            .with_min_len(MIN_LEN)
            .map(|k| mesh.stencil(pp.x[k], pp.y[k]).map(|s| mesh.normal(&s)).unwrap_or([0.0; 3]))
            .collect_into_vec(&mut self.nrm);
        self.nrm_valid = true;
    }

    /// Whether the whole step's particle work runs in one pass ([`Simulation::stage_move`]):
    /// no mass changes between the forces and the pressure (no entrainment or resistance), and
    /// no pressure that reads the other particles' positions as they move (sphOption 3 reads
    /// the f64 arrays; options 1 and 2 read the copies made before the pass).
    fn one_pass(&self) -> bool {
        let p = &self.params;
        self.ent_mass.is_none() && self.res_cells.is_none() && !(matches!(p.pressure_method, PressureMethod::Sph) && p.sph_option == 3)
    }

    /// Steps 1-6 per particle (§4.1-4.6) into `fout` (and `mout` with mass
    /// exchange); the velocity after the artificial viscosity replaces the
    /// particle's (no other particle reads it before the position update).
    /// With `with_pressure` also step 7, the lateral pressure force, in the
    /// same pass: exact only when no mass changes between the two (no
    /// entrainment, no detrainment), as the pressure force reads the masses
    /// of the neighbours.
    fn stage_forces(&mut self, dt: f64, with_pressure: bool) {
        self.ensure_normals();
        let n = self.particles.len();
        let exchange = self.ent_mass.is_some() || self.res_cells.is_some();
        self.fout.resize(n, ForceOut::default());
        self.mout.clear();
        if exchange {
            self.mout.resize(n, MassOut::default());
        }
        let ctx = step_ctx!(self, dt);
        let Particles {
            x, y, z, ux, uy, uz, m, h, ..
        } = &mut self.particles;
        let (x, y, z, m) = (&x[..], &y[..], &z[..], &m[..]);
        let nrm = &self.nrm[..];
        let pc = with_pressure.then(|| {
            let p32 = sph_copies(&self.params, x, y, z, m, &self.grid, &mut self.scratch);
            let all = pressure::sph::SphPoints { x, y, z, m };
            PressureCtx::new(&self.params, Some(all), p32, &self.mesh, &self.fields, &self.grid, self.rk)
        });
        let mout = crate::neighbours::SharedSlice::new(&mut self.mout);
        (
            ux.par_chunks_mut(FORCE_CHUNK),
            uy.par_chunks_mut(FORCE_CHUNK),
            uz.par_chunks_mut(FORCE_CHUNK),
            h.par_chunks_mut(FORCE_CHUNK),
            self.fout.par_chunks_mut(FORCE_CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(ci, (ux, uy, uz, h, fo))| {
                for b0 in (0..ux.len()).step_by(FORCE_BLOCK) {
                    let b1 = (b0 + FORCE_BLOCK).min(ux.len());
                    let (k0, r) = (ci * FORCE_CHUNK + b0, b0..b1);
                    let g = k0..k0 + (b1 - b0);
                    let blk = ForceBlock {
                        k0,
                        x: &x[g.clone()],
                        y: &y[g.clone()],
                        z: &z[g.clone()],
                        m: &m[g.clone()],
                        nrm: &nrm[g],
                    };
                    let mo = |q: usize, o: MassOut| {
                        // SAFETY: index k0 + q belongs to this chunk only
                        unsafe { mout.write(k0 + q, o) }
                    };
                    let (ux, uy, uz) = (&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]);
                    forces_block(
                        &ctx,
                        pc.as_ref(),
                        &blk,
                        [ux, uy, uz],
                        &mut h[r.clone()],
                        &mut fo[r],
                        exchange.then_some(&mo),
                    );
                }
            });
    }

    /// Step 7: the lateral pressure force per particle, added to `fout.f`.
    fn stage_pressure(&mut self) {
        let pp = &self.particles;
        let p32 = sph_copies(&self.params, &pp.x, &pp.y, &pp.z, &pp.m, &self.grid, &mut self.scratch);
        let all = pressure::sph::SphPoints {
            x: &pp.x,
            y: &pp.y,
            z: &pp.z,
            m: &pp.m,
        };
        let pc = PressureCtx::new(&self.params, Some(all), p32, &self.mesh, &self.fields, &self.grid, self.rk);
        let (x, y, m, nrm) = (&pp.x, &pp.y, &pp.m, &self.nrm);
        let (ux, uy, uz) = (&pp.ux, &pp.uy, &pp.uz);
        // the pressure stage runs on its own only with mass exchange, so `mout` holds g3
        let mout = &self.mout;
        self.fout.par_iter_mut().enumerate().with_min_len(MIN_LEN).for_each(|(k, fo)| {
            let fs = pc.at(k, [x[k], y[k], m[k]], nrm[k], [ux[k], uy[k], uz[k]], mout[k].g3);
            for c in 0..3 {
                fo.f[c] += fs[c];
            }
        });
    }

    /// Step 8 (§4.8) in place, in fixed chunks of particles: new velocity and
    /// position, reprojection, dams; the particle's new normal goes to the
    /// cache and `keep` marks the particles still on the DEM. The chunk sums
    /// are added in chunk order (independent of the thread count).
    fn stage_position(&mut self, dt: f64) -> StepSums {
        let ctx = step_ctx!(self, dt);
        let dams = &self.dams;
        let fo = &self.fout;
        let n = self.particles.len();
        self.keep.clear();
        self.keep.resize(n, true);
        let Particles {
            x,
            y,
            z,
            ux,
            uy,
            uz,
            m,
            s_xy,
            l_xyz,
            ..
        } = &mut self.particles;
        let m = &*m;
        let mut chunks = std::mem::take(&mut self.chunk_sums);
        // chunks of a size set by the particle count alone (the sums are per chunk)
        let pc = pos_chunk(n);
        (
            x.par_chunks_mut(pc),
            y.par_chunks_mut(pc),
            z.par_chunks_mut(pc),
            ux.par_chunks_mut(pc),
            uy.par_chunks_mut(pc),
            uz.par_chunks_mut(pc),
            s_xy.par_chunks_mut(pc),
            l_xyz.par_chunks_mut(pc),
            self.nrm.par_chunks_mut(pc),
            self.keep.par_chunks_mut(pc),
        )
            .into_par_iter()
            .enumerate()
            .map(|(ci, (x, y, z, ux, uy, uz, sxy, lxyz, nrm, keep))| {
                let mut s = StepSums::default();
                for b0 in (0..x.len()).step_by(FORCE_BLOCK) {
                    let b1 = (b0 + FORCE_BLOCK).min(x.len());
                    let (k0, r) = (ci * pc + b0, b0..b1);
                    let st = MoveBlock {
                        x: &mut x[r.clone()],
                        y: &mut y[r.clone()],
                        z: &mut z[r.clone()],
                        u: [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]],
                        sxy: &mut sxy[r.clone()],
                        lxyz: &mut lxyz[r.clone()],
                        nrm: &mut nrm[r.clone()],
                        keep: &mut keep[r],
                    };
                    position_block(&ctx, dams, &fo[k0..k0 + (b1 - b0)], &m[k0..k0 + (b1 - b0)], st, &mut s);
                }
                s
            })
            .collect_into_vec(&mut chunks);
        let tot = StepSums::total(&chunks);
        self.chunk_sums = chunks;
        tot
    }

    /// Steps 1-8 in one pass over the particles (when [`Simulation::one_pass`]): each block of
    /// particles gets its forces, the lateral pressure (from the single-precision copies of
    /// the positions and masses made before the pass, so a neighbour that already moved is
    /// seen where it was) and its new velocity and position, while its arrays are in the
    /// cache; the forces never leave the block (no `fout`). The same arithmetic as
    /// [`Simulation::stage_forces`] and [`Simulation::stage_position`] one after the other;
    /// the sums per chunk of [`FORCE_CHUNK`] particles, added in chunk order.
    fn stage_move(&mut self, dt: f64) -> StepSums {
        self.ensure_normals();
        let n = self.particles.len();
        self.keep.clear();
        self.keep.resize(n, true);
        self.mout.clear();
        // (`one_pass`: no entrainment, no resistance)
        let ctx = step_ctx!(self, dt);
        let dams = &self.dams;
        let Particles {
            x,
            y,
            z,
            ux,
            uy,
            uz,
            m,
            h,
            s_xy,
            l_xyz,
            ..
        } = &mut self.particles;
        let m = &*m;
        let p32 = sph_copies(&self.params, x, y, z, m, &self.grid, &mut self.scratch);
        let pc = PressureCtx::new(&self.params, None, p32, &self.mesh, &self.fields, &self.grid, self.rk);
        let mut chunks = std::mem::take(&mut self.chunk_sums);
        let ch = FORCE_CHUNK;
        (
            (x.par_chunks_mut(ch), y.par_chunks_mut(ch), z.par_chunks_mut(ch)),
            (ux.par_chunks_mut(ch), uy.par_chunks_mut(ch), uz.par_chunks_mut(ch)),
            h.par_chunks_mut(ch),
            s_xy.par_chunks_mut(ch),
            l_xyz.par_chunks_mut(ch),
            self.nrm.par_chunks_mut(ch),
            self.keep.par_chunks_mut(ch),
        )
            .into_par_iter()
            .enumerate()
            .map(|(ci, ((x, y, z), (ux, uy, uz), h, sxy, lxyz, nrm, keep))| {
                let mut s = StepSums::default();
                let mut fo = [ForceOut::default(); FORCE_BLOCK];
                for b0 in (0..x.len()).step_by(FORCE_BLOCK) {
                    let b1 = (b0 + FORCE_BLOCK).min(x.len());
                    let (k0, r, nb) = (ci * ch + b0, b0..b1, b1 - b0);
                    let mb = &m[k0..k0 + nb];
                    {
                        let blk = ForceBlock {
                            k0,
                            x: &x[r.clone()],
                            y: &y[r.clone()],
                            z: &z[r.clone()],
                            m: mb,
                            nrm: &nrm[r.clone()],
                        };
                        let (ux, uy, uz) = (&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]);
                        forces_block::<fn(usize, MassOut)>(&ctx, Some(&pc), &blk, [ux, uy, uz], &mut h[r.clone()], &mut fo[..nb], None);
                    }
                    let st = MoveBlock {
                        x: &mut x[r.clone()],
                        y: &mut y[r.clone()],
                        z: &mut z[r.clone()],
                        u: [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]],
                        sxy: &mut sxy[r.clone()],
                        lxyz: &mut lxyz[r.clone()],
                        nrm: &mut nrm[r.clone()],
                        keep: &mut keep[r],
                    };
                    position_block(&ctx, dams, &fo[..nb], mb, st, &mut s);
                }
                s
            })
            .collect_into_vec(&mut chunks);
        let tot = StepSums::total(&chunks);
        self.chunk_sums = chunks;
        tot
    }

    /// Entrainment and detrainment of this step: scales the entrainment
    /// demand of all particles in a cell so that together they never take
    /// more than the cell holds, updates masses and momentum (conserved:
    /// `u <- u m/(m+dm)`), and returns (entrained, detrained) [kg].
    fn apply_mass_exchange(&mut self) -> (f64, f64) {
        let mut ent = 0.0;
        let mut det = 0.0;
        let (ent_shear, ent_def) = (self.params.ent_shear_resistance, self.params.ent_def_resistance);
        let (rho, dep_min, vel_min) = (self.params.rho, self.params.dep_min, self.params.vel_mag_min);
        if let Some(em) = self.ent_mass.as_mut() {
            let area = &self.mesh.area;
            // demand per cell, summed in particle order (deterministic)
            let mut demand: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
            for o in self.mout.iter().filter(|o| o.dm_ent > 0.0) {
                *demand.entry(o.cell).or_insert(0.0) += o.dm_ent;
            }
            let mut scale: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
            for (&c, &d) in &demand {
                let avail = em[c] * area[c];
                if d >= avail {
                    scale.insert(c, avail / d);
                    em[c] = 0.0;
                } else {
                    scale.insert(c, 1.0);
                    em[c] = (avail - d) / area[c];
                }
            }
            let pp = &mut self.particles;
            for (k, (o, mo)) in self.fout.iter_mut().zip(self.mout.iter_mut()).enumerate() {
                if mo.dm_ent > 0.0 {
                    let dm = mo.dm_ent * scale.get(&mo.cell).copied().unwrap_or(1.0);
                    mo.dm_ent = dm;
                    let m = pp.m[k];
                    let mut u = [pp.ux[k], pp.uy[k], pp.uz[k]];
                    for c in 0..3 {
                        u[c] *= m / (m + dm);
                        // gravity acts on the grown mass
                        o.f[c] *= (m + dm) / m;
                    }
                    // optional energy spent breaking and compacting the entrained snow
                    if ent_shear > 0.0 || ent_def > 0.0 {
                        let area_p = m / (rho * pp.h[k].max(dep_min));
                        let de = area_p * ent_shear + dm * ent_def;
                        let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
                        let dis = (1.0 - de / (0.5 * (m + dm) * (u2 + vel_min))).max(0.0);
                        for c in 0..3 {
                            u[c] *= dis;
                        }
                    }
                    (pp.ux[k], pp.uy[k], pp.uz[k]) = (u[0], u[1], u[2]);
                    pp.m[k] = m + dm;
                    ent += dm;
                }
            }
        }
        if self.res_cells.is_some() {
            let pp = &mut self.particles;
            for (k, (o, mo)) in self.fout.iter_mut().zip(&self.mout).enumerate() {
                if mo.dm_det < 0.0 {
                    let m = pp.m[k];
                    let dm = mo.dm_det.max(-m);
                    let mn = m + dm;
                    // the rest keeps its velocity; forces scale with its mass
                    if mn > 0.0 {
                        for c in 0..3 {
                            o.f[c] *= mn / m;
                        }
                        o.ff *= mn / m;
                    }
                    pp.m[k] = mn;
                    det += dm;
                    // detrained mass left in the cell (dmDet field, kg; negative = lost by the flow)
                    self.fields.dm_det[mo.cell] += dm;
                }
            }
        }
        self.mass_entrained += ent;
        self.mass_detrained += det;
        (ent, det)
    }

    /// Particles per kernel disc the run aims at (nPPK): MPPKR's target, else
    /// the initial density `n pi r_k^2 / A_total` (com1DFA).
    fn nppk(&self) -> f64 {
        let (_, n) = crate::init::mass_per_particle(&self.params, self.mesh.csz, 1.0);
        if n > 0.0 {
            n
        } else {
            self.nppk0
        }
    }

    /// splitOption 1: split particles whose basal area exceeds `pi r_k^2 / (c_min_nppk nPPK)`
    /// into `n_split` pieces on a circle of `dist_split_part r_part`, and merge particles whose
    /// area is below `pi r_k^2 / (c_max_nppk nPPK)` with their closest neighbour within `r_k`
    /// (mass-weighted position and velocity). Needs a current neighbour grid. Returns whether
    /// anything changed.
    fn split_merge(&mut self) -> bool {
        self.refresh_particle_h();
        let p = self.params.clone();
        let rk = self.rk;
        let nppk = self.nppk();
        let mpp = self.init.mass_per_part;
        let a_max = std::f64::consts::PI * rk * rk / (p.c_min_nppk * nppk);
        let a_min = std::f64::consts::PI * rk * rk / (p.c_max_nppk * nppk);
        let n = self.particles.len();
        let area = |pp: &Particles, k: usize| pp.m[k] / (p.rho * pp.h[k].max(p.dep_min));
        // merge first (uses the sorted order and grid)
        let mut keep = vec![true; n];
        let mut changed = false;
        for k in 0..n {
            if !keep[k] || area(&self.particles, k) >= a_min || self.particles.m[k] > p.c_max_n_mass * mpp {
                continue;
            }
            let pp = &self.particles;
            let mut best = (rk, usize::MAX);
            self.grid.for_each_near(pp.x[k], pp.y[k], |r| {
                for l in r {
                    if l != k && keep[l] {
                        let d = ((pp.x[l] - pp.x[k]).powi(2) + (pp.y[l] - pp.y[k]).powi(2) + (pp.z[l] - pp.z[k]).powi(2)).sqrt();
                        if d < best.0 {
                            best = (d, l);
                        }
                    }
                }
            });
            let l = best.1;
            if l == usize::MAX {
                continue;
            }
            let pp = &mut self.particles;
            let (mk, ml) = (pp.m[k], pp.m[l]);
            let mn = mk + ml;
            for v in [&mut pp.x, &mut pp.y, &mut pp.z, &mut pp.ux, &mut pp.uy, &mut pp.uz] {
                v[k] = (mk * v[k] + ml * v[l]) / mn;
            }
            pp.m[k] = mn;
            keep[l] = false;
            changed = true;
        }
        if changed {
            self.particles.retain(&keep);
            // merged positions are averages: put them back on the surface
            let pp = &mut self.particles;
            for k in 0..pp.len() {
                if let Some(s) = self.mesh.stencil(pp.x[k], pp.y[k]) {
                    pp.z[k] = self.mesh.elevation(&s);
                }
            }
        }
        // split
        let n = self.particles.len();
        for k in 0..n {
            let pp = &mut self.particles;
            let a = area(pp, k);
            let mnew = pp.m[k] / p.n_split as f64;
            if a <= a_max || mnew <= p.c_min_mass * mpp {
                continue;
            }
            let r_part = (a / std::f64::consts::PI).sqrt();
            let d = p.dist_split_part * r_part;
            let u = [pp.ux[k], pp.uy[k], pp.uz[k]];
            let phi0 = u[1].atan2(u[0]);
            let mut pos = vec![];
            for q in 0..p.n_split {
                let phi = phi0 + std::f64::consts::TAU * q as f64 / p.n_split as f64;
                let (x, y) = (pp.x[k] + d * phi.cos(), pp.y[k] + d * phi.sin());
                match self.mesh.valid_stencil(x, y) {
                    Some(s) => pos.push((x, y, self.mesh.elevation(&s))),
                    None => break,
                }
            }
            if pos.len() < p.n_split {
                continue;
            }
            pp.m[k] = mnew;
            (pp.x[k], pp.y[k], pp.z[k]) = pos[0];
            for &(x, y, z) in &pos[1..] {
                let id = self.next_id;
                self.next_id += 1;
                let hk = pp.h[k];
                pp.push(x, y, z, mnew, hk, id);
                let j = pp.len() - 1;
                (pp.ux[j], pp.uy[j], pp.uz[j]) = (u[0], u[1], u[2]);
                pp.split_from(j, k);
                pp.s_xy[j] = pp.s_xy[k];
                pp.l_xyz[j] = pp.l_xyz[k];
            }
            changed = true;
        }
        changed
    }

    /// Release every secondary area that has flow (FT > 0) in one of its cells;
    /// returns whether one was released.
    fn release_secondary(&mut self) -> bool {
        let mut released = false;
        let mut k = 0;
        while k < self.secondary.len() {
            let hit = self.secondary_trigger[k].iter().any(|&c| self.fields.ft_at(c) > 0.0);
            if !hit {
                k += 1;
                continue;
            }
            let s = self.secondary.remove(k);
            self.secondary_trigger.remove(k);
            released = true;
            let mut th = vec![0.0; self.mesh.ncols * self.mesh.nrows];
            for &c in &s.cells {
                th[c] = s.thickness;
            }
            let polys = s.polygon.clone().map(|p| vec![p]);
            let seed_offset = 1 + self.secondary_events.len() as u64;
            let init = place_particles(&self.mesh, &th, polys.as_deref(), &self.params, self.next_id, seed_offset);
            let np = init.particles.len();
            self.next_id += np as u32;
            let mass = init.particles.total_mass();
            let src = init.particles;
            let pp = &mut self.particles;
            for q in 0..np {
                pp.push(src.x[q], src.y[q], src.z[q], src.m[q], src.h[q], src.id[q]);
            }
            self.mass_secondary += mass;
            self.secondary_events.push(SecondaryEvent {
                name: s.name.clone(),
                t: self.t,
                mass_kg: mass,
                particles: np,
            });
        }
        released
    }

    /// Split particles heavier than `threshold_mass_split x massPerPart`
    /// into two halves placed `dist_split_part x r_part` ahead and behind
    /// along the velocity (model.md §4.9, `splitOption 0`).
    fn split_particles(&mut self) -> bool {
        let mut changed = false;
        let thr = self.params.threshold_mass_split * self.init.mass_per_part;
        let n = self.particles.len();
        for k in 0..n {
            let pp = &mut self.particles;
            if pp.m[k] <= thr {
                continue;
            }
            let m2 = pp.m[k] / 2.0;
            let h = pp.h[k].max(self.params.dep_min);
            let r_part = (m2 / (self.params.rho * h) / std::f64::consts::PI).sqrt();
            let d = self.params.dist_split_part * r_part;
            let u = [pp.ux[k], pp.uy[k], pp.uz[k]];
            let dir = if u[0].hypot(u[1]) > 0.0 {
                normalize([u[0], u[1], 0.0])
            } else {
                [1.0, 0.0, 0.0]
            };
            let (xa, ya) = (pp.x[k] + d * dir[0], pp.y[k] + d * dir[1]);
            let (xb, yb) = (pp.x[k] - d * dir[0], pp.y[k] - d * dir[1]);
            let (Some(sa), Some(sb)) = (self.mesh.valid_stencil(xa, ya), self.mesh.valid_stencil(xb, yb)) else {
                continue;
            };
            pp.m[k] = m2;
            changed = true;
            pp.x[k] = xb;
            pp.y[k] = yb;
            pp.z[k] = self.mesh.elevation(&sb);
            let id = self.next_id;
            self.next_id += 1;
            let hk = pp.h[k];
            pp.push(xa, ya, self.mesh.elevation(&sa), m2, hk, id);
            let j = pp.len() - 1;
            pp.ux[j] = u[0];
            pp.uy[j] = u[1];
            pp.uz[j] = u[2];
            pp.split_from(j, k);
            pp.s_xy[j] = pp.s_xy[k];
            pp.l_xyz[j] = pp.l_xyz[k];
        }
        changed
    }

    pub fn info(&self) -> StepInfo {
        StepInfo {
            step: self.step,
            t: self.t,
            n_particles: self.particles.len(),
            kinetic_energy: self.ke_log.last().copied().unwrap_or(0.0),
            peak_kinetic_energy: self.stop.peak,
            mass: self.particles.total_mass(),
        }
    }

    /// Run to the end; `observer` is called after every step.
    pub fn run(mut self, mut observer: impl FnMut(&StepInfo)) -> SimResult {
        let reason = loop {
            let r = self.advance();
            observer(&self.info());
            if let Some(r) = r {
                break r;
            }
        };
        self.into_result(reason)
    }

    /// The mass log so far (one record per step).
    pub fn mass_log(&self) -> &[MassRecord] {
        &self.mass_log
    }

    /// Total kinetic energy after each step so far [J].
    pub fn ke_log(&self) -> &[f64] {
        &self.ke_log
    }

    /// Finish: hand the fields, logs and final particles back.
    pub fn into_result(mut self, reason: StopReason) -> SimResult {
        self.refresh_particle_h();
        SimResult {
            mass_final: self.particles.total_mass(),
            n_particles_end: self.particles.len(),
            fields: self.fields,
            mass_log: self.mass_log,
            ke_log: self.ke_log,
            stop_reason: reason,
            steps: self.step,
            t_end: self.t,
            n_particles_start: self.n_particles_start,
            mass_initial: self.mass_initial,
            mass_lost_border: self.mass_lost,
            mass_entrained: self.mass_entrained,
            mass_detrained: self.mass_detrained,
            mass_secondary: self.mass_secondary,
            secondary_events: self.secondary_events,
            stage_times: self.times,
            friction_model: self.friction_model,
            release_volume: self.init.release_volume,
            release_area: self.init.release_area,
            mass_per_part: self.init.mass_per_part,
            particles: self.particles,
        }
    }
}

/// Fewest particles per rayon task in the per-particle stages.
const MIN_LEN: usize = 256;
/// Particles per chunk of the position update for `n` particles: its sums are per chunk,
/// so the size depends on `n` alone, never on the threads; a few thousand particles are cut
/// finer so that two threads share them evenly (avaKot's 3 420: 14 chunks of 256, not
/// 2 048 : 1 372 in chunks of 1024), larger runs keep 1024 (fewer tasks moving between threads).
fn pos_chunk(n: usize) -> usize {
    if n < 8 * 512 {
        256
    } else if n < 8 * 1024 {
        512
    } else {
        1024
    }
}

/// Particles per task of the forces stage: smaller than `pos_chunk` (its results do not
/// depend on the chunks, no sums), so that two threads share a few thousand particles evenly
/// (avaKot's 3 420 particles were 2 048 : 1 372 in chunks of 1024).
const FORCE_CHUNK: usize = 256;

/// Particles per block of the phased per-particle stages (see [`force_pre_block`]).
const FORCE_BLOCK: usize = 32;

/// What the per-particle stages of one step read.
struct StepCtx<'a> {
    p: &'a Params,
    mesh: &'a Mesh,
    fields: &'a Fields,
    friction: Friction,
    mu_xi: Option<&'a (Vec<f64>, Vec<f64>)>,
    ent_mass: Option<&'a [f64]>,
    res_cells: Option<&'a [bool]>,
    dt: f64,
}

/// The single-precision copies of the sorted positions and masses that the SPH sum of
/// options 1 and 2 reads, made in the permutation's free buffers (empty otherwise).
fn sph_copies<'a>(
    p: &Params,
    x: &[f64],
    y: &[f64],
    z: &[f64],
    m: &[f64],
    grid: &NeighbourGrid,
    scratch: &'a mut crate::particles::PermuteScratch,
) -> pressure::sph::SphPoints32<'a> {
    use pressure::sph::SphPoints32;
    if !(matches!(p.pressure_method, PressureMethod::Sph) && matches!(p.sph_option, 1 | 2)) {
        return SphPoints32 {
            x: &[],
            y: &[],
            z: &[],
            m: &[],
        };
    }
    SphPoints32::fill(x, y, z, m, SphPoints32::origin(grid, z), scratch.free_f32x4(x.len()))
}

/// What the lateral pressure force of one particle reads (step 7).
struct PressureCtx<'a> {
    method: PressureMethod,
    /// the f64 positions and masses of all particles (only sphOption 3 reads its neighbours
    /// there; `None` in the one-pass step, where they move meanwhile)
    pts: Option<pressure::sph::SphPoints<'a>>,
    /// single-precision copies of the positions and masses (empty unless the SPH sum of
    /// options 1 and 2 reads them)
    p32: pressure::sph::SphPoints32<'a>,
    kn: pressure::sph::Kernel,
    grid: &'a NeighbourGrid,
    mesh: &'a Mesh,
    fields: &'a Fields,
    g: f64,
    rho: f64,
    vmm: f64,
    opt: u8,
}

impl<'a> PressureCtx<'a> {
    fn new(
        p: &Params,
        pts: Option<pressure::sph::SphPoints<'a>>,
        p32: pressure::sph::SphPoints32<'a>,
        mesh: &'a Mesh,
        fields: &'a Fields,
        grid: &'a NeighbourGrid,
        rk: f64,
    ) -> Self {
        PressureCtx {
            method: if p.sph_option == 0 {
                PressureMethod::None
            } else {
                p.pressure_method
            },
            pts,
            p32,
            kn: pressure::sph::Kernel::new(rk, p.min_r_kern),
            grid,
            mesh,
            fields,
            g: p.grav_acc,
            rho: p.rho,
            vmm: p.vel_mag_min,
            opt: p.sph_option,
        }
    }

    /// The lateral pressure force on particle `k` at `own = [x, y, m]` with unit normal `n`,
    /// velocity `u` (after the viscosity) and normal acceleration `g3`.
    #[inline]
    fn at(&self, k: usize, own: [f64; 3], n: [f64; 3], u: [f64; 3], g3: f64) -> [f64; 3] {
        match self.method {
            PressureMethod::Sph => {
                let g3 = if self.opt == 1 { self.g } else { g3 };
                pressure::sph::force_at(
                    k,
                    own,
                    self.pts.as_ref(),
                    &self.p32,
                    self.grid,
                    &self.kn,
                    self.opt,
                    g3,
                    n,
                    u,
                    self.rho,
                    self.vmm,
                )
            }
            PressureMethod::Grid => match self.mesh.stencil(own[0], own[1]) {
                Some(s) => pressure::grid::force(own[2], self.g, &s, self.mesh.csz, self.fields.ft_corners(&s)),
                None => [0.0; 3],
            },
            PressureMethod::None => [0.0; 3],
        }
    }
}

/// One block (at most [`FORCE_BLOCK`]) of particles as the forces read them; `k0`: the index
/// of its first particle (in the SPH copies and `mout`).
struct ForceBlock<'a> {
    k0: usize,
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
    m: &'a [f64],
    nrm: &'a [[f64; 3]],
}

/// Steps 1-6 (and 7 with `pc`) for one block of particles, one phase at a time (see
/// [`force_pre_block`]): the thickness at each particle into `h`, the velocity after the
/// viscosity into `u`, the forces into `fo`; with mass exchange `mout(q, ..)` takes the
/// demand of the block's particle `q` (a generic, not `&dyn Fn`: with the trait object the
/// one-pass step ran 2.5 % slower).
#[inline]
fn forces_block<F: Fn(usize, MassOut)>(
    ctx: &StepCtx,
    pc: Option<&PressureCtx>,
    b: &ForceBlock,
    u: [&mut [f64]; 3],
    h: &mut [f64],
    fo: &mut [ForceOut],
    mout: Option<&F>,
) {
    let nb = b.x.len();
    debug_assert!(nb <= FORCE_BLOCK && h.len() == nb && fo.len() == nb && u.iter().all(|c| c.len() == nb));
    let [ux, uy, uz] = u;
    let (x, y, z, m, nrm) = (b.x, b.y, b.z, b.m, b.nrm);
    let mut on = [false; FORCE_BLOCK];
    let mut vb = [[0.0; FORCE_BLOCK]; 4];
    for q in 0..nb {
        let v = ctx.mesh.stencil(x[q], y[q]).map(|s| {
            debug_assert!(nrm[q] == ctx.mesh.normal(&s), "stale normal cache");
            ctx.fields.velocity_thickness(&s)
        });
        on[q] = v.is_some();
        let v = v.unwrap_or_default();
        for c in 0..4 {
            vb[c][q] = v[c];
        }
        h[q] = v[3];
    }
    let (mut uv, hu) = force_pre_block(ctx, &vb, [&*ux, &*uy, &*uz], m, nrm);
    let mut end = [(0.0, 0.0, 0.0, 0.0); FORCE_BLOCK];
    for q in 0..nb {
        if !on[q] {
            uv[0][q] = 0.0;
            uv[1][q] = 0.0;
            uv[2][q] = 0.0;
        }
        (ux[q], uy[q], uz[q]) = (uv[0][q], uv[1][q], uv[2][q]);
        end[q] = if on[q] {
            let dt = ctx.dt;
            (hu[q], x[q] + dt * uv[0][q], y[q] + dt * uv[1][q], z[q] + dt * uv[2][q])
        } else {
            Default::default()
        };
    }
    // the end-point normals: interpolated one by one, normalised all at once
    let (mut rx, mut ry, mut rz) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [1.0; FORCE_BLOCK]);
    let mut raw = [false; FORCE_BLOCK];
    let (mut xe, mut ye, mut ze) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
    for q in 0..nb {
        (_, xe[q], ye[q], ze[q]) = end[q];
    }
    let mut pe = [None; FORCE_BLOCK];
    ctx.mesh
        .project_samos_block(&xe, &ye, &ze, nb, ctx.p.reprojection_iterations, &mut pe);
    for q in 0..nb {
        if let Some(r) = on[q].then(|| end_normal_raw(ctx, pe[q])).flatten() {
            (rx[q], ry[q], rz[q]) = (r[0], r[1], r[2]);
            raw[q] = true;
        }
    }
    normalize_block(&mut rx, &mut ry, &mut rz);
    let mut ne = [[0.0; 3]; FORCE_BLOCK];
    for q in 0..nb {
        ne[q] = if raw[q] {
            [rx[q], ry[q], rz[q]]
        } else if on[q] {
            nrm[q]
        } else {
            [0.0; 3]
        };
    }
    // the friction's thickness term (a logarithm for SamosAT), all at once
    let mut th = [0.0; FORCE_BLOCK];
    for q in 0..nb {
        th[q] = ctx.friction.thickness_term(end[q].0);
    }
    let mut g3 = [0.0; FORCE_BLOCK];
    for q in 0..nb {
        let (o, mo, g) = if on[q] {
            force_post(ctx, x[q], y[q], m[q], end[q].0, th[q], [ux[q], uy[q], uz[q]], nrm[q], ne[q])
        } else {
            (ForceOut::default(), MassOut::default(), 0.0)
        };
        fo[q] = o;
        g3[q] = g;
        if let Some(w) = mout {
            w(q, mo);
        }
    }
    if let Some(pc) = pc {
        for q in 0..nb {
            let fs = pc.at(b.k0 + q, [x[q], y[q], m[q]], nrm[q], [ux[q], uy[q], uz[q]], g3[q]);
            for c in 0..3 {
                fo[q].f[c] += fs[c];
            }
        }
    }
}

/// One block (at most [`FORCE_BLOCK`]) of particles as the position update changes them.
struct MoveBlock<'a> {
    x: &'a mut [f64],
    y: &'a mut [f64],
    z: &'a mut [f64],
    u: [&'a mut [f64]; 3],
    sxy: &'a mut [f64],
    lxyz: &'a mut [f64],
    nrm: &'a mut [[f64; 3]],
    keep: &'a mut [bool],
}

/// Step 8 for one block of particles of masses `m` with forces `fo`, in three phases (see
/// [`force_pre_block`]): the new velocity, position on the terrain and normal before
/// normalisation; the normals normalised at once; the rest. Adds to the sums `s`.
#[inline]
fn position_block(ctx: &StepCtx, dams: &[crate::dam::Dam], fo: &[ForceOut], m: &[f64], b: MoveBlock, s: &mut StepSums) {
    let MoveBlock {
        x,
        y,
        z,
        u: [ux, uy, uz],
        sxy,
        lxyz,
        nrm,
        keep,
    } = b;
    let nb = x.len();
    debug_assert!(nb <= FORCE_BLOCK && fo.len() == nb && m.len() == nb);
    let mut pre = [None; FORCE_BLOCK];
    let (mut xt, mut yt, mut zt) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK]);
    for q in 0..nb {
        pre[q] = move_pre(ctx, &fo[q], [ux[q], uy[q], uz[q]], m[q], x[q], y[q], z[q]);
        (xt[q], yt[q], zt[q]) = pre[q].map_or((0.0, 0.0, 0.0), |p| (p.1, p.2, p.3));
    }
    let mut pr = [None; FORCE_BLOCK];
    ctx.mesh
        .project_samos_block(&xt, &yt, &zt, nb, ctx.p.reprojection_iterations, &mut pr);
    let mut mv: [Option<Moving>; FORCE_BLOCK] = [None; FORCE_BLOCK];
    let mut zp = [0.0; FORCE_BLOCK];
    let (mut nx, mut ny, mut nz) = ([0.0; FORCE_BLOCK], [0.0; FORCE_BLOCK], [1.0; FORCE_BLOCK]);
    for q in 0..nb {
        mv[q] = pre[q]
            .and_then(|(un, ..)| pr[q].map(|(xn, yn, sn)| Moving { xn, yn, sn, un }))
            .filter(|mv| ctx.mesh.valid_stencil_at(&mv.sn));
        if let Some(mv) = &mv[q] {
            zp[q] = ctx.mesh.elevation(&mv.sn);
            [nx[q], ny[q], nz[q]] = ctx.mesh.normal_raw(&mv.sn);
        }
    }
    normalize_block(&mut nx, &mut ny, &mut nz);
    // the velocities in the tangent planes, also at once
    let mut un = [[0.0; FORCE_BLOCK]; 3];
    for (q, mv) in mv[..nb].iter().enumerate() {
        if let Some(mv) = mv {
            (un[0][q], un[1][q], un[2][q]) = (mv.un[0], mv.un[1], mv.un[2]);
        }
    }
    let (ut, umag) = tangential_block(&un, [&nx, &ny, &nz], ctx.p.vel_mag_min);
    for q in 0..nb {
        let (nn, utq) = ([nx[q], ny[q], nz[q]], [ut[0][q], ut[1][q], ut[2][q]]);
        let moved = mv[q]
            .as_ref()
            .and_then(|mv| move_post(ctx, dams, mv, zp[q], nn, utq, umag[q], x[q], y[q], z[q]));
        let Some(mv) = moved else {
            keep[q] = false;
            s.removed = true;
            s.lost += m[q];
            continue;
        };
        (x[q], y[q], z[q]) = (mv.x, mv.y, mv.z);
        (ux[q], uy[q], uz[q]) = (mv.u[0], mv.u[1], mv.u[2]);
        sxy[q] += mv.ds;
        lxyz[q] += mv.dl;
        nrm[q] = mv.n;
        s.ke += 0.5 * m[q] * mv.umag * mv.umag;
        if mv.umag > ctx.p.u_flowing_threshold {
            s.flowing += m[q];
        }
        s.umax = s.umax.max(norm(mv.u));
    }
}

/// Sums of the position update over (a chunk of) the particles.
#[derive(Clone, Copy, Default)]
struct StepSums {
    /// kinetic energy [J]
    ke: f64,
    /// mass faster than u_flowing_threshold [kg]
    flowing: f64,
    /// mass of the particles that left the DEM [kg]
    lost: f64,
    /// largest speed [m/s]
    umax: f64,
    /// some particle left the DEM
    removed: bool,
}

impl StepSums {
    /// The chunks' sums added in chunk order.
    fn total(chunks: &[StepSums]) -> StepSums {
        let mut tot = StepSums::default();
        for c in chunks {
            tot.ke += c.ke;
            tot.flowing += c.flowing;
            tot.lost += c.lost;
            tot.umax = tot.umax.max(c.umax);
            tot.removed |= c.removed;
        }
        tot
    }
}

/// A particle after the position update.
struct Moved {
    x: f64,
    y: f64,
    z: f64,
    u: [f64; 3],
    /// unit normal at the new position
    n: [f64; 3],
    ds: f64,
    dl: f64,
    /// speed before the reprojection [m/s]
    umag: f64,
}

/// Steps 1-6 (§4.1-4.6) for a particle run in phases, [`force_pre_block`],
/// [`end_normal_raw`] and [`force_post`], which the forces stage runs over blocks
/// of particles one phase at a time: each phase is one long chain of
/// dependent divisions, square roots and loads, and shorter loop bodies let
/// the processor overlap the chains of consecutive particles (or, without
/// branches, compute several particles per vector). The arithmetic is the same
/// as in one pass.
///
/// Phase 1 (after the fields `vb = [vx, vy, vz, h]` were interpolated at the
/// block's particles, `on` where the particle is on the grid): the thickness used
/// (at least `dep_min`) and the velocity `u` after the artificial viscosity (§4.1),
/// lane by lane without a branch (the lanes off the grid are computed too and left
/// to the caller, which sets their velocity to 0). The caller then takes the estimated
/// end point of the step `x + dt u`.
#[inline(always)]
fn force_pre_block(
    ctx: &StepCtx,
    vb: &[[f64; FORCE_BLOCK]; 4],
    u: [&[f64]; 3],
    m: &[f64],
    nv: &[[f64; 3]],
) -> ([[f64; FORCE_BLOCK]; 3], [f64; FORCE_BLOCK]) {
    let (p, dt) = (ctx.p, ctx.dt);
    let rho = p.rho;
    let nb = m.len();
    debug_assert!(nb <= FORCE_BLOCK && u.iter().all(|c| c.len() == nb) && nv.len() == nb);
    let mut uo = [[0.0; FORCE_BLOCK]; 3];
    let mut hu = [0.0; FORCE_BLOCK];
    let mut mm = [1.0; FORCE_BLOCK];
    let mut n = [[0.0; FORCE_BLOCK]; 3];
    for q in 0..nb {
        for c in 0..3 {
            uo[c][q] = u[c][q];
            n[c][q] = nv[q][c];
        }
        mm[q] = m[q];
        hu[q] = vb[3][q].max(p.dep_min);
    }
    if p.visc_option == 1 {
        // artificial viscosity (§4.1): the same expressions as one particle at a time
        let f0 = p.subgrid_mixing_factor * 0.5 * rho;
        for q in 0..FORCE_BLOCK {
            let nq = [n[0][q], n[1][q], n[2][q]];
            let mut w = [vb[0][q], vb[1][q], vb[2][q]];
            let vn = w[0] * nq[0] + w[1] * nq[1] + w[2] * nq[2];
            for c in 0..3 {
                w[c] -= vn * nq[c];
            }
            let d = [w[0] - uo[0][q], w[1] - uo[1][q], w[2] - uo[2][q]];
            let dv = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let alat = 2.0 * (mm[q] * hu[q] / rho).sqrt();
            let cd = f0 * dv * alat * dt / mm[q];
            for c in 0..3 {
                uo[c][q] = (uo[c][q] + cd * w[c]) / (1.0 + cd);
            }
        }
    }
    (uo, hu)
}

/// Phase 2 of the forces (see [`force_pre_block`]): the normal at the estimated
/// end point before normalisation (`Mesh::normal_raw`), or `None` where the
/// point leaves the grid or the DEM (the normal at the position is used then).
/// `proj`: the end point projected onto the terrain (`Mesh::project_samos_block`
/// of the block's end points).
#[inline(always)]
fn end_normal_raw(ctx: &StepCtx, proj: Option<(f64, f64, Stencil)>) -> Option<[f64; 3]> {
    let mesh = ctx.mesh;
    match proj {
        Some((_, _, se)) if mesh.valid_stencil_at(&se) => Some(mesh.normal_raw(&se)),
        _ => None,
    }
}

/// `normalize` of the `n` vectors `(x, y, z)[..n]` in place, written over
/// lanes without branches so that it compiles to vector square roots and
/// divisions (the same bits as `normalize`).
#[inline]
fn normalize_block(x: &mut [f64; FORCE_BLOCK], y: &mut [f64; FORCE_BLOCK], z: &mut [f64; FORCE_BLOCK]) {
    for l in 0..FORCE_BLOCK {
        let n = (x[l] * x[l] + y[l] * y[l] + z[l] * z[l]).sqrt();
        let pos = n > 0.0;
        let r = 1.0 / n;
        x[l] = if pos { x[l] * r } else { 0.0 };
        y[l] = if pos { y[l] * r } else { 0.0 };
        z[l] = if pos { z[l] * r } else { 0.0 };
    }
}

/// Phase 3 of the forces (see [`force_pre_block`]): curvature, gravity, friction, entrainment and
/// resistance from the velocity `u` after the viscosity and the normals at
/// the position (`nv`) and at the end point (`ne`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn force_post(ctx: &StepCtx, x: f64, y: f64, m: f64, h: f64, th: f64, u: [f64; 3], nv: [f64; 3], ne: [f64; 3]) -> (ForceOut, MassOut, f64) {
    let (p, mesh, fields, dt) = (ctx.p, ctx.mesh, ctx.fields, ctx.dt);
    let (g, rho) = (p.grav_acc, p.rho);
    let na = normalize([nv[0] + ne[0], nv[1] + ne[1], nv[2] + ne[2]]);
    let acc_curv = (u[0] * (ne[0] - nv[0]) + u[1] * (ne[1] - nv[1]) + u[2] * (ne[2] - nv[2])) / dt;
    let g_norm = -g * na[2];
    let a_eff = g_norm + p.curv_acc_in_friction as f64 * acc_curv;
    let g3 = if p.curv_acc_in_gradient == 1 { (-a_eff).max(0.0) } else { -g_norm };
    // gravity, tangential part (§4.3)
    let gt = g_norm + p.curv_acc_in_tangent as f64 * acc_curv;
    let f = [-gt * na[0] * m, -gt * na[1] * m, (-g - gt * na[2]) * m];
    // the particle's cell (nearest centre, as com1DFA's round(x / csz), here x * (1 / csz)) for the friction
    // rasters, entrainment and resistance
    let ci = nearest_index(x * mesh.inv_csz + 0.5).min(mesh.ncols - 1);
    let cj = nearest_index(y * mesh.inv_csz + 0.5).min(mesh.nrows - 1);
    let cell = cj * mesh.ncols + ci;
    // friction (§4.4)
    let um = norm(u);
    let tau = if -a_eff < 0.0 {
        0.0
    } else {
        let sigma = -a_eff * rho * h;
        let mx = match ctx.mu_xi {
            Some((mu, xi)) => (mu[cell], xi[cell]),
            None => (0.0, 1.0),
        };
        debug_assert!(th.to_bits() == ctx.friction.thickness_term(h).to_bits());
        ctx.friction.tau_with(rho, g, sigma, um, th, mx)
    };
    let area = m / (h * rho);
    let mut ff = if p.explicit_friction == 1 {
        area * tau
    } else {
        area * tau / um.max(p.vel_mag_min)
    };
    // entrainment demand (§4.5), limited later by what the cell holds
    let mut dm_ent = 0.0;
    if let Some(em) = ctx.ent_mass {
        let q = em[cell];
        if q > 0.0 {
            dm_ent = if p.ent_ero_energy > 0.0 {
                area * tau * um * dt / p.ent_ero_energy
            } else {
                q * area.sqrt() * um * dt
            };
        }
    }
    // resistance and detrainment (§4.6, default model with thresholds); without
    // detrainment the resistance acts at every speed and thickness, as in com1DFA
    let mut dm_det = 0.0;
    if let Some(rc) = ctx.res_cells {
        if rc[cell] && !p.detrainment {
            if p.explicit_friction == 1 {
                ff += rho * area * p.c_res_h * um * um;
            } else {
                ff += rho * area * p.c_res_h * um;
            }
        } else if rc[cell] {
            let fv = norm(fields.v_at(cell));
            let ftc = fields.ft_at(cell);
            let destroyed = fv > p.forest_v_max || ftc > p.forest_th_max;
            if !destroyed {
                if fv <= p.forest_v_min || ftc <= p.forest_th_min {
                    if p.detrainment && um > 0.0 {
                        dm_det = (-p.det_k / um * dt * area).max(-m);
                    }
                } else if p.explicit_friction == 1 {
                    ff += rho * area * p.c_res_h * um * um;
                } else {
                    ff += rho * area * p.c_res_h * um;
                }
            }
        }
    }
    (ForceOut { f, ff }, MassOut { dm_ent, cell, dm_det, g3 }, g3)
}

/// Step 8 (§4.8) for one particle of mass `m` at (x, y, z) with forces `o`
/// (the lateral pressure force included), in phases over blocks of particles
/// like the forces (see [`force_pre_block`]): [`move_pre`], the new velocity and
/// the new position before the projection (`None` for a massless particle);
/// the positions projected onto the terrain (`Mesh::project_samos_block`);
/// the normals there and the velocities in the tangent planes
/// ([`normalize_block`], [`tangential_block`]); [`move_post`].
#[inline(always)]
fn move_pre(ctx: &StepCtx, o: &ForceOut, u: [f64; 3], m: f64, x: f64, y: f64, z: f64) -> Option<([f64; 3], f64, f64, f64)> {
    let (p, dt) = (ctx.p, ctx.dt);
    if m <= 0.0 {
        return None;
    }
    let umag0 = norm(u);
    let mut un = [0.0; 3];
    for c in 0..3 {
        un[c] = u[c] + o.f[c] * dt / m;
    }
    let mut dt_stop = dt;
    if p.explicit_friction == 1 {
        let unm = norm(un);
        if unm < dt * o.ff / m {
            dt_stop = if umag0 <= 0.0 || o.ff <= 0.0 { 0.0 } else { m * unm / o.ff };
            un = [0.0; 3];
        } else {
            let d = normalize(un);
            for c in 0..3 {
                un[c] -= d[c] * o.ff * dt / m;
            }
        }
    } else {
        let f = 1.0 / (1.0 + dt * o.ff / m);
        for c in 0..3 {
            un[c] *= f;
        }
    }
    let (xn, yn, zn) = if p.centered_position == 1 {
        (
            x + dt_stop * 0.5 * (u[0] + un[0]),
            y + dt_stop * 0.5 * (u[1] + un[1]),
            z + dt_stop * 0.5 * (u[2] + un[2]),
        )
    } else {
        (x + dt_stop * un[0], y + dt_stop * un[1], z + dt_stop * un[2])
    };
    Some((un, xn, yn, zn))
}

/// A particle between the two phases of the position update.
#[derive(Clone, Copy)]
struct Moving {
    xn: f64,
    yn: f64,
    sn: Stencil,
    un: [f64; 3],
}

/// Phase 2 of the position update ([`move_pre`]): the distances, the dams
/// and the particle's new state. `zp`, `nn`: elevation and unit normal at the
/// new position; `ut`: the velocity `un` in the tangent plane with its
/// magnitude `umag` kept ([`tangential_keep_magnitude`]); the caller computes
/// them per block.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn move_post(
    ctx: &StepCtx,
    dams: &[crate::dam::Dam],
    mv: &Moving,
    zp: f64,
    nn: [f64; 3],
    ut: [f64; 3],
    umag: f64,
    x: f64,
    y: f64,
    z: f64,
) -> Option<Moved> {
    let (p, mesh, fields) = (ctx.p, ctx.mesh, ctx.fields);
    let Moving { mut xn, mut yn, un, .. } = *mv;
    let (mut zp, mut nn, mut ut) = (zp, nn, ut);
    debug_assert!(umag == norm(un) && ut == tangential_keep_magnitude(un, nn, p.vel_mag_min));
    // travelled distances of the step (before a dam moves the particle, as com1DFA)
    let dl = norm([xn - x, yn - y, zp - z]);
    let ds = ((xn - x).powi(2) + (yn - y).powi(2)).sqrt();
    if !dams.is_empty() {
        let c0 = ((x / mesh.csz + 0.5) as usize).min(mesh.ncols - 1) + ((y / mesh.csz + 0.5) as usize).min(mesh.nrows - 1) * mesh.ncols;
        let ground = |xs: f64, ys: f64| mesh.valid_stencil(xs, ys).map(|s| (mesh.elevation(&s), mesh.normal(&s)));
        let flow = |xs: f64, ys: f64| mesh.stencil(xs, ys).map(|s| fields.ft_interp(&s)).unwrap_or(0.0);
        let hit = dams
            .iter()
            .filter(|d| d.near[c0])
            .find_map(|d| d.interact([x, y], [xn, yn, zp], ut, ground, flow));
        if let Some(hit) = hit {
            // back onto the terrain; a particle thrown off the DEM is removed
            let s2 = mesh.valid_stencil(hit.x[0], hit.x[1])?;
            let mut u2 = hit.u;
            if p.diss_dam && hit.height > 0.0 {
                // the speed towards the wall pays for climbing the dam: up to sqrt(2 g H)
                let f_n = normalize(cross(nn, hit.tangent));
                let towards = -dot(u2, f_n);
                let dv = (2.0 * p.grav_acc * hit.height).sqrt().min(towards);
                if dv > 0.0 {
                    for k in 0..3 {
                        u2[k] += dv * f_n[k];
                    }
                }
            }
            xn = hit.x[0];
            yn = hit.x[1];
            zp = mesh.elevation(&s2);
            nn = mesh.normal(&s2);
            ut = tangential_keep_magnitude(u2, nn, p.vel_mag_min);
        }
    }
    Some(Moved {
        x: xn,
        y: yn,
        z: zp,
        u: ut,
        n: nn,
        ds,
        dl,
        umag,
    })
}

/// Run `f` on this thread while one other thread of the pool waits for it
/// busily (running any job `f` hands to the pool, so nested parallel loops
/// still get help): without that, a worker that finds no work for a while
/// goes to sleep, and waking it costs the next parallel stage tens of
/// microseconds. Pure scheduling: the results do not change.
fn with_pool_awake<R: Send>(enabled: bool, f: impl FnOnce() -> R + Send) -> R {
    use std::sync::atomic::{AtomicBool, Ordering};
    if !enabled || rayon::current_num_threads() < 2 || rayon::current_thread_index().is_none() {
        return f();
    }
    let done = AtomicBool::new(false);
    let (r, ()) = rayon::join(
        || {
            let r = f();
            done.store(true, Ordering::Release);
            r
        },
        || {
            while !done.load(Ordering::Acquire) {
                if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
                    std::hint::spin_loop();
                }
            }
        },
    );
    r
}

/// `v as usize` for a `v` that the caller's stencil bounds to `[0, ncols)`:
/// the truncation through `i64` is a shorter sequence than the saturating
/// `f64 -> usize` cast, and gives the same value there (negative or NaN
/// `v` give 0, as the `as usize` cast does; larger ones are clamped by the caller).
#[inline]
fn nearest_index(v: f64) -> usize {
    if v >= 0.0 {
        (v as i64) as usize
    } else {
        0
    }
}

/// [`tangential_keep_magnitude`] of a block of velocities `u` (components
/// per lane) with unit normals `n`, and `|u|`: branch-free over lanes, so that
/// it compiles to vector square roots and divisions (the same bits).
#[inline]
fn tangential_block(
    u: &[[f64; FORCE_BLOCK]; 3],
    n: [&[f64; FORCE_BLOCK]; 3],
    vel_mag_min: f64,
) -> ([[f64; FORCE_BLOCK]; 3], [f64; FORCE_BLOCK]) {
    let mut ut = [[0.0; FORCE_BLOCK]; 3];
    let mut umag = [0.0; FORCE_BLOCK];
    for l in 0..FORCE_BLOCK {
        let (ux, uy, uz) = (u[0][l], u[1][l], u[2][l]);
        let m = (ux * ux + uy * uy + uz * uz).sqrt();
        let un = ux * n[0][l] + uy * n[1][l] + uz * n[2][l];
        let t = [ux - un * n[0][l], uy - un * n[1][l], uz - un * n[2][l]];
        let tn = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        // `1 * t` is `t`: the same as leaving it unscaled
        let f = if m > 0.0 { m / tn.max(vel_mag_min) } else { 1.0 };
        for c in 0..3 {
            ut[c][l] = t[c] * f;
        }
        umag[l] = m;
    }
    (ut, umag)
}

/// `u` projected into the plane of unit normal `n`, scaled back to `|u|`.
#[inline]
fn tangential_keep_magnitude(u: [f64; 3], n: [f64; 3], vel_mag_min: f64) -> [f64; 3] {
    let umag = norm(u);
    let un = dot(u, n);
    let mut ut = [u[0] - un * n[0], u[1] - un * n[1], u[2] - un * n[2]];
    if umag > 0.0 {
        let f = umag / norm(ut).max(vel_mag_min);
        for c in ut.iter_mut() {
            *c *= f;
        }
    }
    ut
}

/// Deterministic sum of `f(0..n)`: fixed chunks, summed in order, so the
/// result does not depend on the number of threads.
pub fn sum_fixed_by(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    const CH: usize = 4096;
    let nch = n.div_ceil(CH);
    let chunk = |c: usize| (c * CH..((c + 1) * CH).min(n)).fold(0.0, |s, k| s + f(k));
    if nch <= 16 {
        // the same chunks summed the same way, on this thread (and without allocating)
        return (0..nch).fold(0.0, |tot, c| tot + chunk(c));
    }
    let parts: Vec<f64> = (0..nch).into_par_iter().map(chunk).collect();
    parts.iter().fold(0.0, |a, &b| a + b)
}
