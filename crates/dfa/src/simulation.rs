//! The dense-flow simulation's life: [`Simulation::new`] from a [`Scenario`], the time loop
//! ([`Simulation::advance`], [`Simulation::run`]) whose step, `advance_step`, runs the
//! stages of model.md §4 in order, each a method in the file named after its physics, and
//! what a caller or a coupler reads and changes between steps. The top of the crate's
//! layering: it depends on the stage files and the state, nothing depends on it.

use crate::awake::with_pool_awake;
use crate::ctx::StepSums;
use crate::fields::Fields;
use crate::friction::Friction;
use crate::init::place_particles;
use crate::neighbours::NeighbourGrid;
use crate::params::StopCritType;
use crate::results::{MassRecord, SimResult, StageTimes, StepInfo, StepReport, StopReason};
use crate::scenario::{Scenario, SecondaryRelease, SimError};
use crate::state::Simulation;
use crate::stop::StopCriterion;
use std::time::Instant;

impl Simulation {
    /// Build a simulation from a scenario: validates the parameters and the inputs, places
    /// the particles of the release, resolves the friction model and updates the fields.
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
        let estimate = crate::init::particle_estimate(&sc.mesh, &sc.release_thickness, &p);
        if estimate.is_nan() || estimate > crate::init::MAX_PARTICLES {
            return Err(SimError::TooManyParticles { estimate });
        }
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
            avx512: crate::isa::avx512(),
            speed_guard: crate::SPEED_GUARD_MS,
            blow_up: None,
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
            pass: Default::default(),
            ent_demand: Vec::new(),
            ent_chunks: Vec::new(),
            h_fresh: true,
            keep: Vec::new(),
            ta: Vec::new(),
            chunk_sums: Vec::new(),
            splits: crate::balance::Splits::default(),
            umax: 0.0,
            last_dt: 0.0,
            mass_taken: 0.0,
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

    /// Entrainable snow mass still lying in the cells \[kg\].
    pub fn entrainable_mass_left(&self) -> f64 {
        self.ent_mass
            .as_ref()
            .map(|em| em.iter().zip(&self.mesh.area).map(|(q, a)| q * a).sum())
            .unwrap_or(0.0)
    }

    /// Target mass per particle of the release \[kg\].
    pub fn mass_per_part(&self) -> f64 {
        self.init.mass_per_part
    }
    /// Release volume of the primary release \[m3\].
    pub fn release_volume(&self) -> f64 {
        self.init.release_volume
    }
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
            + self.ent_demand.capacity() * f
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

    /// Mass removed at the DEM border or at nodata so far \[kg\].
    pub fn mass_lost(&self) -> f64 {
        self.mass_lost
    }
    /// Mass of the particles at the start \[kg\].
    pub fn mass_initial(&self) -> f64 {
        self.mass_initial
    }

    /// Current time step \[s\].
    fn current_dt(&self) -> f64 {
        if self.params.cfl > 0.0 && self.umax > 0.0 {
            self.dt.min(self.params.cfl * self.rk / self.umax)
        } else {
            self.dt
        }
    }

    /// Advance one time step. Returns `Some(reason)` when the run must stop: no particle
    /// left, the dense stop criterion met (model.md §4.11), or `t_end` reached, in that order.
    pub fn advance(&mut self) -> Option<StopReason> {
        self.advance_unstopped().stop_reason()
    }

    /// Advance one time step like [`Simulation::advance`], but leave the decision to stop to
    /// the caller: the report says whether the dense flow's own criterion is met at this step
    /// (its running maximum is updated as `advance` does) and whether a hard stop (no
    /// particles, `t_end`) is reached. For a coupler that runs the dense flow beside another
    /// layer, which must meet its criterion in the same step (model.md §4.11).
    pub fn advance_unstopped(&mut self) -> StepReport {
        // the whole step with the other pool threads kept awake (they run the parallel
        // stages' jobs while they wait), so no parallel stage waits for a thread to wake up
        let awake = self.keep_pool_awake;
        with_pool_awake(awake, || self.advance_step())
    }

    /// One dense-flow time step (model.md §4): the stages in order, each in the file named
    /// after its physics; the wall time of each into [`Simulation::times`].
    fn advance_step(&mut self) -> StepReport {
        let dt = self.current_dt();
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        let mut times = self.times;
        let (sums, step_ent, step_det) = if self.one_pass() {
            // 1-8 in one pass: no mass changes, the pressure reads copies of the positions (one_pass.rs)
            let sums = self.stage_move(dt);
            lap(&mut times.forces);
            (sums, 0.0, 0.0)
        } else {
            // 1-4: viscosity, curvature, gravity, friction, and the demands of 5-6 (forces.rs); and
            // 7, the lateral pressure, in the same pass when no mass changes in between
            let fused = self.ent_mass.is_none() && self.res_cells.is_none();
            self.stage_forces(dt, fused);
            lap(&mut times.forces);
            // 5-6: entrainment (limited by the cell's snow) and detrainment (entrainment.rs)
            let (step_ent, step_det) = self.apply_mass_exchange();
            lap(&mut times.mass_exchange);
            // 7: lateral pressure (pressure/stage.rs), inside the position pass when it reads no
            // neighbour that moves meanwhile (all but sphOption 3)
            let in_position = !fused && !self.pressure_reads_moving();
            if !fused && !in_position {
                self.stage_pressure();
            }
            lap(&mut times.pressure);
            // 8: velocity and position update, in place (position.rs)
            let sums = self.stage_position(dt, in_position);
            lap(&mut times.position);
            (sums, step_ent, step_det)
        };
        // the particles that left the DEM removed (position.rs)
        self.remove_left(&sums);
        self.umax = sums.umax;
        self.t += dt;
        self.step += 1;
        self.last_dt = dt;
        lap(&mut times.apply);
        // the serial part of the step (sorting, the field update of small runs)
        // 9: splitting, splitOption 0 (split.rs)
        self.stage_split();
        // secondary release: an area is released when the flow reaches it (secondary.rs)
        self.stage_secondary();
        // 10: neighbours and fields (field_update.rs); 9 again for splitOption 1 (split.rs)
        times.field_parts.add(self.sort_and_update_fields());
        if self.stage_split_merge() {
            times.field_parts.add(self.sort_and_update_fields());
        }
        // the forest destroyed by the flow (resistance.rs)
        self.update_forest();
        self.log_step(sums.ke, step_ent, step_det);
        lap(&mut times.fields);
        times.threads_idle = self.splits.idle();
        self.times = times;
        // 11: stop criterion
        self.stop_test(dt, &sums)
    }

    /// The mass and kinetic energy logs of the step just done.
    fn log_step(&mut self, ke: f64, entrained: f64, detrained: f64) {
        let mass = self.particles.total_mass();
        self.mass_log.push(MassRecord {
            t: self.t,
            current: mass,
            entrained,
            detrained,
        });
        self.ke_log.push(ke);
    }

    /// Step 11 (model.md §4.11): the hard stops, and the dense stop criterion fed with this
    /// step's measure (not fed when no particle is left).
    fn stop_test(&mut self, dt: f64, sums: &StepSums) -> StepReport {
        let no_particles = self.particles.is_empty();
        // the guard: a speed beyond the physical bound or a non-finite measure ends the run
        let blown =
            !no_particles && (sums.umax.is_nan() || sums.umax > self.speed_guard || !sums.ke.is_finite() || !sums.flowing.is_finite());
        if blown && self.blow_up.is_none() {
            self.blow_up = Some(self.find_blow_up(sums));
        }
        let dense_stop = if no_particles || blown {
            None
        } else {
            let (value, reason) = match self.params.stop_crit_type {
                StopCritType::KinEnergy => (sums.ke, StopReason::KineticEnergy),
                StopCritType::MassFlowing => (sums.flowing, StopReason::MassFlowing),
            };
            self.stop.update(value).then_some(reason)
        };
        StepReport {
            dt,
            kinetic_energy: sums.ke,
            flowing_mass: sums.flowing,
            dense_stop,
            no_particles,
            end_time: self.t + self.current_dt() > self.params.t_end * (1.0 + 1e-13),
            blow_up: blown,
        }
    }

    /// The fastest particle (or the first with a non-finite position or speed), as a
    /// [`crate::results::BlowUp`] record in world coordinates.
    fn find_blow_up(&self, sums: &StepSums) -> crate::results::BlowUp {
        let p = &self.particles;
        let mut at = 0;
        let mut worst = f64::NEG_INFINITY;
        for k in 0..p.len() {
            let v = (p.ux[k] * p.ux[k] + p.uy[k] * p.uy[k] + p.uz[k] * p.uz[k]).sqrt();
            if !v.is_finite() || !p.x[k].is_finite() || !p.y[k].is_finite() || !p.m[k].is_finite() {
                at = k;
                worst = f64::NAN;
                break;
            }
            if v > worst {
                worst = v;
                at = k;
            }
        }
        let what = if worst.is_nan() {
            "a particle's position, speed or mass is not a finite number".to_string()
        } else if !sums.ke.is_finite() {
            "the kinetic energy is not a finite number".to_string()
        } else {
            format!(
                "a particle moves at {worst:.1} m/s, beyond the speed guard of {} m/s",
                self.speed_guard
            )
        };
        let (x, y) = if p.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            (p.x[at] + self.mesh.xll, p.y[at] + self.mesh.yll)
        };
        crate::results::BlowUp {
            step: self.step,
            t: self.t,
            x,
            y,
            speed: worst,
            part: "dense",
            what,
        }
    }

    /// Where the run blew up, once it has.
    pub fn blow_up(&self) -> Option<&crate::results::BlowUp> {
        self.blow_up.as_ref()
    }

    /// Take mass out of the particles, for a coupled layer (a powder-snow cloud fed by the
    /// dense flow): particle `k` (in the current order, `0..particles.len()`) loses the
    /// fraction `fraction[k]` (in `[0, 1]`) of its mass; its velocity is kept. A particle
    /// left without mass (fraction 1) is removed. Returns the mass removed \[kg\]: the sum,
    /// in particle order and fixed chunks (independent of the threads), of each particle's
    /// exact decrease `m_before - m_after`. The per-particle normals and the neighbour grid stay
    /// valid; the fields keep the values of the last field update until the next step's.
    ///
    /// Panics when `fraction` has not one value per particle or a value is outside `[0, 1]`.
    pub fn take_mass(&mut self, fraction: &[f64]) -> f64 {
        let n = self.particles.len();
        assert_eq!(fraction.len(), n, "take_mass: one fraction per particle");
        for (k, &f) in fraction.iter().enumerate() {
            assert!((0.0..=1.0).contains(&f), "take_mass: fraction {f} of particle {k} outside [0, 1]");
        }
        // what each particle keeps: exact (Sterbenz when it keeps at least half, else
        // `mk - mk f` is itself the exact result)
        let after = |mk: f64, f: f64| if f >= 1.0 { 0.0 } else { mk - mk * f };
        // the sum first, in fixed chunks over the decreases (no buffer), then the masses
        let total = {
            let m = &self.particles.m;
            crate::sum::sum_fixed_by(n, |k| m[k] - after(m[k], fraction[k]))
        };
        let m = &mut self.particles.m;
        let keep = &mut self.keep;
        keep.clear();
        crate::grow::resize(keep, n, true);
        for k in 0..n {
            let mn = after(m[k], fraction[k]);
            m[k] = mn;
            keep[k] = mn > 0.0;
        }
        let keep = &self.keep;
        if keep.iter().any(|&k| !k) {
            self.particles.retain(keep);
            // the neighbour grid's cells index the particles: sorted again (the order of the
            // ones left, still sorted by cell, is kept: the sort is stable)
            let pp = &mut self.particles;
            self.grid.sort(&pp.x, &pp.y, &mut self.perm);
            pp.permute(&self.perm, &mut self.scratch);
        }
        self.mass_taken += total;
        total
    }

    /// Mass taken out by [`Simulation::take_mass`] so far \[kg\].
    pub fn mass_taken(&self) -> f64 {
        self.mass_taken
    }

    /// The time step of the last step \[s\] (0 before the first).
    pub fn last_dt(&self) -> f64 {
        self.last_dt
    }

    /// Entrainable snow left per cell [kg/m2] (row-major over the mesh, as the fields), or
    /// `None` without entrainment.
    pub fn ent_mass(&self) -> Option<&[f64]> {
        self.ent_mass.as_deref()
    }

    /// Progress of the run after the last step, for observers.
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

    /// Total kinetic energy after each step so far \[J\].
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
            blow_up: self.blow_up,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use lawine_terrain::{topo, Mesh};

    fn small() -> Simulation {
        let dem = topo::parabola(600.0, 200.0, 5.0, 200.0, 450.0, 10.0);
        let rel = topo::disc_release(&dem, 60.0, 100.0, 20.0, 1.5);
        let p = Params {
            t_end: 30.0,
            ..Params::default()
        };
        Simulation::new(Scenario::null(Mesh::new(&dem), rel, p)).expect("valid scenario")
    }

    /// The step's kernels see the simulation's choice of instruction set (what the
    /// `instruction_sets` tests switch), and never the AVX-512 copies where the processor
    /// lacks them.
    #[test]
    fn the_avx512_switch_reaches_the_step_context() {
        let mut sim = small();
        sim.avx512 = false;
        assert!(!crate::state::step_ctx!(sim, 0.1).avx512);
        sim.avx512 = true;
        assert_eq!(crate::state::step_ctx!(sim, 0.1).avx512, crate::isa::avx512_available());
    }

    #[test]
    fn take_mass_removes_exactly_what_it_reports_and_the_emptied_particles() {
        let mut sim = small();
        for _ in 0..5 {
            assert!(sim.advance().is_none());
        }
        let n = sim.particles.len();
        let fr: Vec<f64> = (0..n).map(|k| [0.0, 0.25, 0.75, 1.0, 0.1][k % 5]).collect();
        let before = sim.particles.m.clone();
        let ids: Vec<u32> = sim.particles.id.clone();
        let mass0 = sim.particles.total_mass();
        let taken = sim.take_mass(&fr);
        // the survivors, in order, with their exact decrease
        let kept: Vec<usize> = (0..n).filter(|&k| fr[k] < 1.0).collect();
        assert_eq!(sim.particles.len(), kept.len());
        let dec: Vec<f64> = (0..n)
            .map(|k| match kept.iter().position(|&j| j == k) {
                Some(q) => {
                    assert_eq!(sim.particles.id[q], ids[k]);
                    before[k] - sim.particles.m[q]
                }
                None => before[k],
            })
            .collect();
        assert_eq!(taken.to_bits(), crate::sum::sum_fixed(&dec).to_bits());
        for (q, &k) in kept.iter().enumerate() {
            assert_eq!(sim.particles.m[q], before[k] - before[k] * fr[k]);
            // the decrease is exact: added back, it gives the mass before
            let d = before[k] - sim.particles.m[q];
            assert_eq!(sim.particles.m[q] + d, before[k], "exact decrease of particle {k}");
        }
        let mass1 = sim.particles.total_mass();
        assert!(((mass0 - mass1) - taken).abs() <= 1e-12 * mass0);
        assert_eq!(sim.mass_taken(), taken);
        // the run goes on with valid normals
        assert!(sim.advance().is_none());
        assert_eq!(sim.take_mass(&vec![0.0; sim.particles.len()]), 0.0);
    }

    #[test]
    fn advance_unstopped_reports_what_advance_decides() {
        let (mut a, mut b) = (small(), small());
        loop {
            let ra = a.advance();
            let rb = b.advance_unstopped();
            assert_eq!(ra, rb.stop_reason());
            assert_eq!(rb.kinetic_energy.to_bits(), b.ke_log().last().unwrap().to_bits());
            assert_eq!(rb.dt, b.last_dt());
            assert!(rb.dt > 0.0);
            assert_eq!(rb.hard_stop().is_some(), rb.no_particles || rb.end_time);
            if ra.is_some() {
                break;
            }
        }
        assert_eq!(a.ke_log(), b.ke_log());
        assert!(a.ent_mass().is_none());
    }
}
