//! The avalanche with both parts (docs/model.md §7.4): the dense flow steps as it always does,
//! hands snow to the cloud, the cloud follows over the same time step in sub-steps, and the
//! run stops when both parts meet the stop criterion in the same step (Granig et al. 2015).
//! Without the cloud (`psa = false`) an [`Avalanche`] is exactly its dense [`Simulation`].

use crate::suspension::{Binning, DenseView};
use lawine_dfa::stop::StopCriterion;
use lawine_dfa::{BlowUp, Simulation, StopReason};
use lawine_psa::cloud::CloudStep;
use lawine_psa::{Cloud, CloudGrid, Forcing, PsaParamError, PsaParams};
use lawine_terrain::Raster;
use serde::Serialize;
use std::time::Instant;

/// One line of the cloud's log, after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CloudRecord {
    /// time \[s\]
    pub t: f64,
    /// mixture mass in the cloud \[kg\]
    pub mass: f64,
    /// snow suspended in the cloud \[kg\]
    pub snow: f64,
    /// kinetic energy of the cloud \[J\]
    pub kinetic_energy: f64,
    /// snow handed over by the dense flow so far \[kg\]
    pub snow_in: f64,
    /// air entrained so far \[kg\]
    pub air_entrained: f64,
    /// snow settled so far \[kg\]
    pub settled: f64,
    /// snow of emptied cells so far \[kg\]
    pub dissipated: f64,
    /// snow that left the grid so far \[kg\]
    pub lost: f64,
    /// dense mass after the hand-over \[kg\]
    pub dense_mass: f64,
    /// snow budget of both parts: (what is there and what left) − (what came in) \[kg\]
    pub snow_residual: f64,
    /// cloud mixture budget residual \[kg\]
    pub mix_residual: f64,
    /// largest speed along the terrain in the cloud \[m/s\]
    pub max_speed: f64,
    /// farthest distance of the cloud from the release's centre of mass \[m\]
    pub front_distance: f64,
    /// sub-steps of the cloud in this step
    pub substeps: usize,
    /// wet cells of the cloud after the step
    pub wet_cells: usize,
    /// cells of the active window of the last sub-step
    pub window_cells: usize,
    /// the dense flow met its stop criterion at this step (or has no particles)
    pub dense_below: bool,
    /// the cloud met its stop criterion at this step
    pub cloud_below: bool,
}

/// The cloud of a coupled run and what couples it.
pub struct CloudPart {
    /// the cloud
    pub cloud: Cloud,
    binning: Binning,
    forcing: Forcing,
    take: Vec<f64>,
    /// the cloud's stop criterion (kinetic energy against its running maximum)
    pub stop: StopCriterion,
    /// one record per step
    pub log: Vec<CloudRecord>,
    ent_prev: Vec<f64>,
    /// time the dense flow met its own criterion for the last time before the end, or left \[s\]
    pub dense_stopped_at: Option<f64>,
    /// wall time in the hand-over and the cloud \[s\]
    pub wall_s: f64,
    /// where the cloud blew up, if it did
    pub blow_up: Option<BlowUp>,
}

impl CloudPart {
    /// The cloud front's largest speed, the growth over `window_s` seconds of the farthest
    /// distance the cloud has reached so far (the running maximum of
    /// [`CloudRecord::front_distance`], so that cells emptied at the front and fed again do not
    /// make jumps), and the time it was reached (at the end of the window) \[m/s, s\].
    pub fn front_speed(&self, window_s: f64) -> (f64, f64) {
        let mut reach = Vec::with_capacity(self.log.len());
        let mut far: f64 = 0.0;
        for r in &self.log {
            far = far.max(r.front_distance);
            reach.push(far);
        }
        let mut best = (0.0, 0.0);
        let mut k0 = 0;
        for (k, r) in self.log.iter().enumerate() {
            while self.log[k0].t < r.t - window_s {
                k0 += 1;
            }
            let dt = r.t - self.log[k0].t;
            if dt >= 0.5 * window_s && reach[k0] > 0.0 {
                let v = (reach[k] - reach[k0]) / dt;
                if v > best.0 {
                    best = (v, r.t);
                }
            }
        }
        best
    }

    /// Bytes held by the cloud and the coupling's buffers (not the log).
    pub fn heap_bytes(&self) -> usize {
        self.cloud.heap_bytes()
            + self.binning.heap_bytes()
            + self.forcing.heap_bytes()
            + (self.take.capacity() + self.ent_prev.capacity()) * 8
    }
}

/// The dense flow and, with `psa = true`, the powder-snow cloud.
pub struct Avalanche {
    /// the dense flow
    pub dense: Simulation,
    /// the cloud (None with `psa = false`)
    pub cloud: Option<CloudPart>,
    /// the dense flow has no particles left (the cloud may still move)
    dense_gone: bool,
    /// time of the coupled run \[s\] (the dense flow's while it has particles)
    pub t: f64,
}

impl Avalanche {
    /// The avalanche of a dense simulation with the cloud parameters `psa` (checked here when
    /// `psa.psa` is on: an out-of-range key is an error naming it).
    pub fn new(dense: Simulation, psa: &PsaParams) -> Result<Self, PsaParamError> {
        if psa.psa {
            psa.validate(Some(dense.mesh.csz))?;
        }
        let cloud = psa.psa.then(|| {
            let dem = Raster {
                geom: dense.mesh.geom(),
                data: dense.mesh.z.clone(),
            };
            let grid = CloudGrid::over_dem(&dem, psa.psa_cell_size, dense.params.grav_acc);
            let fraction = dense.params.stop_crit;
            let kind = dense.params.stop_crit_type;
            CloudPart {
                binning: Binning::new(&grid),
                forcing: Forcing::new(grid.nx, grid.ny),
                take: vec![],
                stop: StopCriterion::new(kind, fraction),
                log: vec![],
                ent_prev: dense.ent_mass().map(|e| e.to_vec()).unwrap_or_default(),
                dense_stopped_at: None,
                wall_s: 0.0,
                blow_up: None,
                cloud: {
                    let mut c = Cloud::new(grid, psa.clone());
                    // the front is measured from the release's centre of mass
                    let p = &dense.particles;
                    let m: f64 = p.m.iter().sum();
                    if m > 0.0 {
                        let x = p.x.iter().zip(&p.m).map(|(x, m)| x * m).sum::<f64>() / m;
                        let y = p.y.iter().zip(&p.m).map(|(y, m)| y * m).sum::<f64>() / m;
                        c.origin = (x, y);
                    }
                    c
                },
            }
        });
        let t = dense.t;
        Ok(Avalanche {
            dense,
            cloud,
            dense_gone: false,
            t,
        })
    }

    /// One step of both parts; `Some(reason)` when the run must stop. Without the cloud this
    /// is [`Simulation::advance`].
    pub fn advance(&mut self) -> Option<StopReason> {
        let Some(cp) = self.cloud.as_mut() else {
            let r = self.dense.advance();
            self.t = self.dense.t;
            return r;
        };
        let (dense_below, hard, dt) = if self.dense_gone {
            let dt = self.dense.last_dt().max(1e-3);
            let end = self.t + 2.0 * dt > self.dense.params.t_end * (1.0 + 1e-13);
            cp.forcing.clear();
            (true, end.then_some(StopReason::EndTime), dt)
        } else {
            let rep = self.dense.advance_unstopped();
            if rep.blow_up {
                return Some(StopReason::BlowUp);
            }
            let clock = Instant::now();
            if rep.no_particles {
                self.dense_gone = true;
                cp.forcing.clear();
            } else {
                hand_over(cp, &mut self.dense, rep.dt);
            }
            cp.wall_s += clock.elapsed().as_secs_f64();
            let below = rep.no_particles || rep.dense_stop.is_some();
            (below, rep.end_time.then_some(StopReason::EndTime), rep.dt)
        };
        let clock = Instant::now();
        let cs = cp.cloud.step(dt, &cp.forcing);
        self.t = if self.dense_gone { self.t + dt } else { self.dense.t };
        log_cloud(cp, &self.dense, &cs, self.t);
        cp.wall_s += clock.elapsed().as_secs_f64();
        // the guard: a cloud faster than any avalanche, or not a finite number, ends the run
        let budget_ok = cp
            .log
            .last()
            .is_some_and(|r| r.snow_residual.is_finite() && r.mix_residual.is_finite());
        if cs.max_speed.is_nan()
            || cs.max_speed > self.dense.speed_guard
            || !cs.kinetic_energy.is_finite()
            || !cs.mass.is_finite()
            || !budget_ok
        {
            let (k, v) = cp.cloud.fastest_cell();
            let g = &cp.cloud.grid.geom;
            let (x, y) = g.centre(k % g.ncols, k / g.ncols);
            let what = if v.is_finite() && cs.mass.is_finite() && budget_ok {
                format!(
                    "the cloud moves at {v:.1} m/s, beyond the speed guard of {} m/s",
                    self.dense.speed_guard
                )
            } else {
                "the cloud's state is not a finite number".to_string()
            };
            cp.blow_up = Some(BlowUp {
                step: self.dense.step,
                t: self.t,
                x,
                y,
                speed: v,
                part: "cloud",
                what,
            });
            return Some(StopReason::BlowUp);
        }
        // the joint criterion: both parts below their own running maximum's fraction
        let ke = cs.kinetic_energy;
        if ke > cp.stop.peak {
            cp.stop.peak = ke;
        }
        let cloud_below = ke <= cp.stop.fraction * cp.stop.peak;
        if let Some(r) = cp.log.last_mut() {
            r.dense_below = dense_below;
            r.cloud_below = cloud_below;
        }
        if dense_below && cp.dense_stopped_at.is_none() {
            cp.dense_stopped_at = Some(self.t);
        } else if !dense_below {
            cp.dense_stopped_at = None;
        }
        if dense_below && cloud_below {
            return Some(if self.dense_gone && cp.stop.peak == 0.0 {
                StopReason::NoParticles
            } else {
                StopReason::KineticEnergy
            });
        }
        hard
    }
}

/// Steps 2-3 of the coupled step: bin the particles, take the suspended snow from them.
fn hand_over(cp: &mut CloudPart, dense: &mut Simulation, dt: f64) {
    let p = &cp.cloud.params;
    if p.psa_entrained_fraction > 0.0 {
        if let Some(ent) = dense.ent_mass() {
            let mesh = &dense.mesh;
            for (c, (&before, &after)) in cp.ent_prev.iter().zip(ent).enumerate() {
                if before > after {
                    let (i, j) = (c % mesh.ncols, c / mesh.ncols);
                    let kg = (before - after) * mesh.area[c] * p.psa_entrained_fraction;
                    cp.binning
                        .add_entrained(&cp.cloud.grid, i as f64 * mesh.csz, j as f64 * mesh.csz, kg);
                }
            }
            cp.ent_prev.clear();
            cp.ent_prev.extend_from_slice(ent);
        }
    }
    let pp = &dense.particles;
    let view = DenseView {
        x: &pp.x,
        y: &pp.y,
        m: &pp.m,
        ux: &pp.ux,
        uy: &pp.uy,
        uz: &pp.uz,
        rho: dense.params.rho,
    };
    let handed = cp
        .binning
        .hand_over(&cp.cloud.grid, &cp.cloud.params, &view, dt, &mut cp.forcing, &mut cp.take);
    if handed > 0.0 {
        dense.take_mass(&cp.take);
    }
}

/// The cloud's log line and both budgets after a step.
fn log_cloud(cp: &mut CloudPart, dense: &Simulation, cs: &CloudStep, t: f64) {
    let b = cp.cloud.budget;
    let (mass, snow) = (cs.mass, cs.snow);
    let dense_mass = dense.particles.total_mass();
    // snow: everything that is there or left, against everything that came in
    let there = dense_mass + dense.mass_lost() + dense.mass_detrained + snow + b.settled + b.dissipated_snow + b.lost_snow - b.held_snow
        + (dense.mass_taken() - b.snow_in);
    let came = dense.mass_initial() + dense.mass_entrained + dense.mass_secondary;
    let mix_there = mass + b.settled + b.dissipated_mix + b.lost_mix - b.held_mix;
    let mix_came = b.snow_in + b.air_in + b.air_entrained;
    cp.log.push(CloudRecord {
        t,
        mass,
        snow,
        kinetic_energy: cs.kinetic_energy,
        snow_in: b.snow_in,
        air_entrained: b.air_entrained,
        settled: b.settled,
        dissipated: b.dissipated_snow,
        lost: b.lost_snow,
        dense_mass,
        snow_residual: there - came,
        mix_residual: mix_there - mix_came,
        max_speed: cs.max_speed,
        front_distance: cs.front_distance,
        substeps: cs.substeps,
        wet_cells: cs.wet_cells,
        window_cells: cs.window_cells,
        dense_below: false,
        cloud_below: false,
    });
}
