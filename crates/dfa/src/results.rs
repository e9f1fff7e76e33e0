//! What a simulation reports: per step ([`StepInfo`], [`StepReport`]), per run
//! ([`SimResult`], [`MassRecord`], [`SecondaryEvent`]) and why it stopped ([`StopReason`]);
//! the wall time per stage ([`StageTimes`]). Plain data; depends on fields, particles and
//! params only.

use crate::fields::Fields;
use crate::params::FrictionModel;
use crate::particles::Particles;
use serde::Serialize;

/// When a secondary release area was released.
#[derive(Clone, Debug, Serialize)]
pub struct SecondaryEvent {
    /// name of the area
    pub name: String,
    /// time of the release \[s\]
    pub t: f64,
    /// mass released \[kg\]
    pub mass_kg: f64,
    /// particles released
    pub particles: usize,
}

/// Why a run stopped.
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
    /// the flow blew up: a speed beyond [`crate::SPEED_GUARD_MS`] (or the simulation's own
    /// guard) or a non-finite value (model.md §4.11); the run's results are not to be used
    BlowUp,
}

/// Where and when a run blew up (see [`StopReason::BlowUp`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlowUp {
    /// the step after which it was found
    pub step: usize,
    /// time \[s\]
    pub t: f64,
    /// world coordinates of the fastest (or first non-finite) particle or cell \[m\]
    pub x: f64,
    /// world y \[m\]
    pub y: f64,
    /// its speed \[m/s\] (NaN or infinite when that is what was found)
    pub speed: f64,
    /// which part: `dense` or `cloud`
    pub part: &'static str,
    /// what was found, in words
    pub what: String,
}

impl BlowUp {
    /// The one-line message: what, where, when and the likely causes.
    pub fn message(&self) -> String {
        format!(
            "the {} flow blew up after step {} (t = {:.2} s) at x = {:.1}, y = {:.1}: {} — likely causes: a time step too long for the speeds (lower dt, or cfl_time_stepping = true), a spike or a cliff in the DEM there, or parameters outside their physical range",
            self.part, self.step, self.t, self.x, self.y, self.what
        )
    }
}

/// Wall time spent in each stage of the time step, summed over the run \[s\].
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
    /// the thread-time the two threads of the particle passes (the forces, position and
    /// one-pass passes and the SPH pair sums' phases, `balance.rs`) spent not running a chunk:
    /// twice each pass's wall time less its two sides' busy times, summed (0 on one thread,
    /// and not measured on more than two, where rayon splits the passes); its share of the two
    /// threads' time shows how well they are balanced
    pub threads_idle: f64,
    /// parts of `fields`, each timed on the thread that ran it (the field
    /// update runs two pairs side by side: sort + first part of the
    /// permutation beside the scatter, the rest of the permutation beside the
    /// finishing of the cells; on one thread one after the other)
    pub field_parts: FieldPartTimes,
}

/// Time of each part of the field update on the thread that ran it, summed over the run \[s\].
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
    /// thickness, velocity and peaks of the cells with mass (and the cells the flow left
    /// cleared), on the thread that began it (on two threads sharing a cache the permuting
    /// thread, done, finishes rows from the far end: not counted here)
    pub finish: f64,
}

impl FieldPartTimes {
    pub(crate) fn add(&mut self, o: FieldPartTimes) {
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
    /// time after the step \[s\]
    pub t: f64,
    /// mass of the particles after the step \[kg\]
    pub current: f64,
    /// mass entrained in the step \[kg\] (>= 0)
    pub entrained: f64,
    /// mass detrained in the step \[kg\] (<= 0)
    pub detrained: f64,
}

/// Progress of one step, for observers.
#[derive(Clone, Copy, Debug)]
pub struct StepInfo {
    /// steps done
    pub step: usize,
    /// simulated time \[s\]
    pub t: f64,
    /// particles now
    pub n_particles: usize,
    /// total kinetic energy after the last step \[J\]
    pub kinetic_energy: f64,
    /// running maximum of the stop criterion's measure (kinetic energy \[J\] or flowing mass \[kg\])
    pub peak_kinetic_energy: f64,
    /// mass of the particles \[kg\]
    pub mass: f64,
}

/// What a finished simulation hands back.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// current and peak fields at the end
    pub fields: Fields,
    /// the mass log, one record per step
    pub mass_log: Vec<MassRecord>,
    /// total kinetic energy after each step \[J\]
    pub ke_log: Vec<f64>,
    /// why the run stopped
    pub stop_reason: StopReason,
    /// steps done
    pub steps: usize,
    /// simulated time at the end \[s\]
    pub t_end: f64,
    /// particles at the start
    pub n_particles_start: usize,
    /// particles at the end
    pub n_particles_end: usize,
    /// mass at the start \[kg\]
    pub mass_initial: f64,
    /// mass at the end \[kg\]
    pub mass_final: f64,
    /// mass removed at the DEM border or at nodata \[kg\]
    pub mass_lost_border: f64,
    /// total entrained mass \[kg\] (>= 0)
    pub mass_entrained: f64,
    /// total detrained mass \[kg\] (<= 0)
    pub mass_detrained: f64,
    /// mass released by secondary release areas \[kg\]
    pub mass_secondary: f64,
    /// the secondary releases, in order
    pub secondary_events: Vec<SecondaryEvent>,
    /// wall time per solver stage \[s\]
    pub stage_times: StageTimes,
    /// the configured friction model
    pub friction_model: FrictionModel,
    /// volume of the primary release \[m3\]
    pub release_volume: f64,
    /// true area of the primary release \[m2\]
    pub release_area: f64,
    /// target mass per particle \[kg\]
    pub mass_per_part: f64,
    /// the particles at the end (their `h` at the final positions)
    pub particles: Particles,
    /// where the run blew up, with `stop_reason` [`StopReason::BlowUp`]
    pub blow_up: Option<BlowUp>,
}

/// What one step of [`crate::Simulation::advance_unstopped`] reports: the measures of the
/// dense stop criterion and whether the run must stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// the time step of this step \[s\]
    pub dt: f64,
    /// total kinetic energy of the dense flow after the step \[J\]
    pub kinetic_energy: f64,
    /// mass moving faster than `u_flowing_threshold` after the step \[kg\]
    pub flowing_mass: f64,
    /// `Some(KineticEnergy)` or `Some(MassFlowing)` (after `stop_crit_type`) when the dense
    /// flow's own criterion is met at this step; never set when no particle is left
    pub dense_stop: Option<StopReason>,
    /// every particle left the domain (a hard stop)
    pub no_particles: bool,
    /// the next step would pass `t_end` (a hard stop)
    pub end_time: bool,
    /// the flow blew up in this step (the hardest stop)
    pub blow_up: bool,
}

impl StepReport {
    /// Why the dense flow on its own stops after this step, as [`crate::Simulation::advance`]
    /// returns it: no particles, else its criterion, else the end time.
    pub fn stop_reason(&self) -> Option<StopReason> {
        if self.blow_up {
            Some(StopReason::BlowUp)
        } else if self.no_particles {
            Some(StopReason::NoParticles)
        } else if self.dense_stop.is_some() {
            self.dense_stop
        } else if self.end_time {
            Some(StopReason::EndTime)
        } else {
            None
        }
    }

    /// The hard stop reached at this step, whatever the stop criteria say: no particles,
    /// else the end time.
    pub fn hard_stop(&self) -> Option<StopReason> {
        if self.blow_up {
            Some(StopReason::BlowUp)
        } else if self.no_particles {
            Some(StopReason::NoParticles)
        } else if self.end_time {
            Some(StopReason::EndTime)
        } else {
            None
        }
    }
}
