//! Energy line test on a parabolic track: the mass-averaged path of a run
//! to rest against the alpha line.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{energy_line_params, mass_path, polygon, r4, release_in_box};
use crate::energyline;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::Record;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::{topo, Mesh};
use serde_json::json;
use std::time::Instant;

/// com1DFA 2.1 on this very set-up (the 5 m parabola DEM and the 200 m x 300 m
/// release below run through AvaFrame's `runEnergyLineTest` settings on the
/// development machine; docs/verification.md): 18 085 particles, 723 steps of
/// 0.1 s, 38 path points, like lawine. The figures once quoted here (543
/// steps, 19 675 particles, RMSE 0.001 m) were of another set-up (evidently
/// AvaFrame's own avaParabola DEM and release).
pub const EL_COM1DFA_ANGLE: f64 = 21.8014;
/// com1DFA 2.1: runout angle minus alpha \[deg\]
pub const EL_COM1DFA_ANGLE_ERR: f64 = 3.6e-5;
/// com1DFA 2.1: runout distance error `s_end - s_intersection` \[m\]
pub const EL_COM1DFA_S_ERR: f64 = -0.0084;
/// com1DFA 2.1: runout elevation error `z_end - z_intersection` \[m\]
pub const EL_COM1DFA_Z_ERR: f64 = 0.0;
/// com1DFA 2.1: RMSE of the velocity altitude `v^2 / 2g` against the energy line \[m\]
pub const EL_COM1DFA_RMSE: f64 = 0.0026;
/// Both runs stop on the flat runout, where the extrapolated profile is level,
/// so the z error is 0 up to rounding in com1DFA and lawine alike: 1 mm allowed
/// (com1DFA's figure on avaParabola)
pub const EL_Z_THRESHOLD: f64 = 0.001;
/// "runout angle to 0.01 deg"
pub const EL_ANGLE_THRESHOLD: f64 = 0.01;

/// Energy line test on a parabolic track (avaParabola-like: drop 2 200 m, mean
/// slope 34 deg; lawine's own DEM and release, on which com1DFA 2.1 was run
/// for the reference figures), Coulomb mu = 0.4, run to rest.
pub fn energy_line(level: Level) -> Result<CaseOutput, CaseError> {
    energy_line_with(level, |_| {})
}

/// [`energy_line`] with the solver parameters adjusted by `tweak` (for studies).
pub fn energy_line_with(level: Level, tweak: impl Fn(&mut Params)) -> Result<CaseOutput, CaseError> {
    let mu = 0.4;
    let csz = match level {
        Level::Fast => 10.0,
        Level::Full => 5.0,
    };
    let drop = 2200.0;
    let l_track = drop / 34f64.to_radians().tan();
    let width = 400.0;
    let dem = topo::parabola(5400.0, width, csz, drop, l_track, 0.0);
    let g = dem.geom.clone();
    let (x0, x1, y0, y1) = (200.0, 400.0, width / 2.0 - 150.0, width / 2.0 + 150.0);
    let rel = release_in_box(&g, x0, x1, y0, y1, 1.0);
    let p = energy_line_params(csz, mu);
    let mut p = p;
    tweak(&mut p);
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p.clone());
    sc.release_polygons = Some(vec![polygon(&[(x0, y0), (x1, y0), (x1, y1), (x0, y1)])]);
    let start = Instant::now();
    let mut sim = Simulation::new(sc)?;
    let n_particles = sim.particles.len();
    let path = mass_path(&mut sim, 2.0, p.t_end);
    let wall_s = start.elapsed().as_secs_f64();
    let umax = (0..sim.particles.len())
        .map(|k| (sim.particles.ux[k].powi(2) + sim.particles.uy[k].powi(2) + sim.particles.uz[k].powi(2)).sqrt())
        .fold(0.0, f64::max);
    let e = energyline::analyse(&path, mu, p.grav_acc, 4.0 * csz)
        .ok_or_else(|| CaseError::Analysis("the mass-averaged path never meets the alpha line".into()))?;
    let records = vec![
        Record::new("energyline", "runout_angle_deg", e.runout_angle_deg, None, Some(EL_COM1DFA_ANGLE)),
        Record::new(
            "energyline",
            "runout_angle_error_deg",
            e.runout_angle_error,
            Some(EL_ANGLE_THRESHOLD),
            Some(EL_COM1DFA_ANGLE_ERR),
        ),
        Record::new(
            "energyline",
            "runout_s_error_m",
            e.runout_s_error,
            Some(EL_COM1DFA_S_ERR.abs()),
            Some(EL_COM1DFA_S_ERR),
        ),
        Record::new(
            "energyline",
            "runout_z_error_m",
            e.runout_z_error,
            Some(EL_Z_THRESHOLD),
            Some(EL_COM1DFA_Z_ERR),
        ),
        Record::new(
            "energyline",
            "rmse_velocity_altitude_m",
            e.rmse_velocity_altitude,
            Some(EL_COM1DFA_RMSE),
            Some(EL_COM1DFA_RMSE),
        ),
        // it must have run to rest
        Record::new("energyline", "max_speed_at_end_m_s", umax, Some(1e-6), None),
    ];
    // plot: profile, energy altitude, alpha line
    let z0 = path[0].z;
    let g2 = 2.0 * p.grav_acc;
    let mut p1 = Panel::new("mass-averaged path", "s [m] (horizontal)", "z [m]")
        .with(Series::new(
            "centre of mass z",
            path.iter().map(|q| (q.s, q.z)).collect(),
            COLORS[0],
            Style::Line,
        ))
        .with(Series::new(
            "z + v^2/2g",
            path.iter().map(|q| (q.s, q.z + q.u2 / g2)).collect(),
            COLORS[1],
            Style::Points,
        ))
        .with(Series::new(
            &format!("alpha line ({:.2} deg)", e.alpha_deg),
            vec![(0.0, z0), (e.s_intersection, z0 - mu * e.s_intersection)],
            COLORS[2],
            Style::Dashed,
        ));
    p1.vlines.push((e.s_intersection, COLORS[2]));
    let p2 = Panel::new("energy altitude - alpha line", "s [m]", "error [m]").with(Series::new(
        "z + v^2/2g - (z0 - mu s)",
        path.iter().map(|q| (q.s, q.z + q.u2 / g2 - (z0 - mu * q.s))).collect(),
        COLORS[1],
        Style::Line,
    ));
    Ok(CaseOutput {
        name: "energyline",
        records,
        figures: vec![(
            "energyline".into(),
            Figure::new(
                &format!("energy line test, mesh {csz} m, {n_particles} particles, mu = {mu}"),
                vec![p1, p2],
                2,
            ),
        )],
        details: json!({"mesh_m": csz, "n_particles": n_particles, "steps": sim.step, "t_end_s": sim.t, "wall_s": r4(wall_s),
                        "result": e, "path": path}),
    })
}
