//! Powder-snow set-up 4 (docs/psa.md): the inclined gravity current (Ellison & Turner 1959;
//! Britter & Linden 1980). A 1-D channel (a strip 3 cells wide, open sides) on a constant
//! slope of 10, 20 and 30 deg, fed at the top by held cells (`Cloud::held`, the two upper
//! columns) with a constant, supercritical, weakly heavy state (`Δρ0 = 0.05 kg/m³`,
//! buoyancy flux `B = g Δρ q / ρ_a = 10 m³/s³`, inlet speed 1.2 times the normal flow), default
//! air entrainment and ground/top drag, no settling, the dry rule's density floor
//! `psa_rho_min` lowered to 1e-4 kg/m³ (the current dilutes downstream; the default 0.01 would
//! empty its cells where Δρ reaches it, ~320 m down the 10 deg channel, and stop the front). Once the front has left the channel
//! through its open lower end and the body behind it is steady, its true speed along the slope
//! and its height at stations are compared with `psa_reference::inclined::InclinedCurrent`
//! (the steady ODE of the same equations, `per_terrain_area: true` as lawine's closure),
//! integrated from the inflow face (between the second held column and the first free one).
//!
//! The front (the outermost wet cell on the centre row) has no head condition (docs/model.md
//! §7.6): its speed, fitted over the second half of its run down the channel, is reported beside
//! the laboratory `1.5 B^(1/3)` and, on 20 deg, its sensitivity to `psa_h_min` (0.01 / 0.1 /
//! 1 m) and to the ground drag (`psa_cd_ground` halved / doubled), without thresholds.

use super::case::{CaseError, CaseOutput, Level};
use super::common::r4;
use crate::norms;
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::psa_reference::inclined::{front_speed_britter_linden, normal_flow, InclinedCurrent, InclinedStation};
use crate::Record;
use lawine_psa::{Cloud, CloudGrid, Forcing, PsaParams};
use lawine_terrain::GridGeom;
use serde_json::json;
use std::time::Instant;

/// body speed and height against the steady ODE (relative, each station and slope)
pub const PSA_INCLINED_THRESHOLD: f64 = 0.03;

const B: f64 = 10.0;
const DRHO0: f64 = 0.05;

/// One run of the channel.
struct Channel {
    slope: f64,
    dx: f64,
    /// station x from the inflow face [m]
    stations: Vec<f64>,
    /// (speed, h) of lawine at the stations
    num: Vec<(f64, f64)>,
    reference: Vec<InclinedStation>,
    /// largest relative change of speed and height at the stations over the last 25 s
    unsteady: f64,
    /// front speed along the slope [m/s]
    front_speed: f64,
    /// (t, front x from the inflow face)
    front: Vec<(f64, f64)>,
    /// centre-row profile at the end: (x from the inflow face, speed, h)
    profile: Vec<(f64, f64, f64)>,
    t_end: f64,
}

fn channel(slope: f64, dx: f64, len: f64, stations: &[f64], tune: impl Fn(&mut PsaParams)) -> Result<Channel, CaseError> {
    let mut p = PsaParams {
        psa: true,
        psa_settling_velocity: 0.0,
        // the far field dilutes (Δρ -> 0 is the self-similar state): the dry rule's default
        // floor of 0.01 kg/m³ would end the current where Δρ reaches it (~320 m down 10 deg)
        psa_rho_min: 1e-4,
        ..PsaParams::default()
    };
    tune(&mut p);
    let n0 = normal_flow(B, slope, p.psa_cd_ground + p.psa_cd_top)
        .ok_or_else(|| CaseError::Analysis(format!("no normal flow on {slope} deg")))?;
    let reference_current = InclinedCurrent {
        c_b: p.psa_cd_ground,
        c_t: p.psa_cd_top,
        per_terrain_area: true,
        dx: 0.25,
        ..InclinedCurrent::from_buoyancy_flux(slope, B, DRHO0, 1.2 * n0.speed)
    };
    let reference = reference_current
        .solve(stations)
        .map_err(|e| CaseError::Analysis(format!("inclined reference on {slope} deg: {e}")))?;
    let (nx, ny) = ((len / dx).round() as usize + 2, 3);
    let tan = slope.to_radians().tan();
    let cos = slope.to_radians().cos();
    let geom = GridGeom::new(nx, ny, 0.0, 0.0, dx);
    let z: Vec<f64> = (0..nx * ny).map(|k| 1000.0 - tan * (k % nx) as f64 * dx).collect();
    let mut c = Cloud::new(CloudGrid::new(geom, &z, 9.81), p);
    let inlet = c.cell_state(reference_current.h0, DRHO0, [reference_current.u0, 0.0]);
    for j in 0..ny {
        for i in 0..2 {
            c.set_cell(j * nx + i, inlet);
            c.held.push((j * nx + i, inlet));
        }
    }
    let x_face = 1.5 * dx; // the inflow face, the reference's x = 0
    let f = Forcing::new(nx, ny);
    let row = nx; // centre row
    let front_of = |c: &Cloud| {
        (0..nx)
            .rev()
            .find(|&i| c.state[row + i][0] > 0.0)
            .map(|i| i as f64 * dx - x_face)
            .unwrap_or(0.0)
    };
    let sample = |c: &Cloud| -> Vec<(f64, f64)> {
        stations
            .iter()
            .map(|&xs| {
                let s = (xs + x_face) / dx;
                let i = s.floor() as usize;
                let w = s - i as f64;
                let at = |i: usize| {
                    let (h, _, u) = c.primitive(row + i);
                    (c.grid.speed_t2(row + i, u[0], u[1]).sqrt(), h)
                };
                let (a, b) = (at(i), at(i + 1));
                ((1.0 - w) * a.0 + w * b.0, (1.0 - w) * a.1 + w * b.1)
            })
            .collect()
    };
    let dt = 0.5;
    let x_end = (nx - 1) as f64 * dx - x_face;
    let mut front = vec![(0.0, 0.0)];
    let mut t_out: Option<f64> = None;
    let t_max = 20.0 * len / n0.speed;
    let mut before = Vec::new();
    loop {
        c.step(dt, &f);
        let xf = front_of(&c);
        if t_out.is_none() {
            front.push((c.t, xf));
            if xf >= x_end - 1e-9 {
                t_out = Some(c.t);
            }
        }
        // after the front has left: 50 s more (signals of the start travel at u - c > 0)
        if let Some(t0) = t_out {
            if before.is_empty() && c.t >= t0 + 25.0 - 1e-9 {
                before = sample(&c);
            }
            if c.t >= t0 + 50.0 - 1e-9 {
                break;
            }
        }
        if c.t > t_max {
            return Err(CaseError::Analysis(format!(
                "{slope} deg: the front did not leave the channel in {t_max} s"
            )));
        }
    }
    let num = sample(&c);
    let unsteady = num
        .iter()
        .zip(&before)
        .map(|(a, b)| ((a.0 - b.0) / a.0).abs().max(((a.1 - b.1) / a.1).abs()))
        .fold(0.0, f64::max);
    // the front speed: a line through its second half down the channel
    let half: Vec<(f64, f64)> = front.iter().copied().filter(|p| p.1 >= 0.5 * x_end && p.1 < x_end - 1e-9).collect();
    let front_speed = norms::linear_fit(&half).map(|(a, _)| a / cos).unwrap_or(f64::NAN);
    let profile = (2..nx)
        .map(|i| {
            let (h, _, u) = c.primitive(row + i);
            (i as f64 * dx - x_face, c.grid.speed_t2(row + i, u[0], u[1]).sqrt(), h)
        })
        .collect();
    Ok(Channel {
        slope,
        dx,
        stations: stations.to_vec(),
        num,
        reference,
        unsteady,
        front_speed,
        front,
        profile,
        t_end: c.t,
    })
}

/// The inclined gravity current on 10, 20 and 30 deg against the steady ODE.
pub fn psa_inclined(level: Level) -> Result<CaseOutput, CaseError> {
    let (dx, len, stations): (f64, f64, Vec<f64>) = match level {
        Level::Fast => (4.0, 400.0, vec![50.0, 100.0, 200.0]),
        Level::Full => (2.0, 600.0, vec![50.0, 100.0, 200.0, 300.0, 400.0]),
    };
    let start = Instant::now();
    let name = "psa_inclined";
    let mut records = Vec::new();
    let mut runs = Vec::new();
    let scale = B.cbrt();
    let (uf_lab, _, _) = front_speed_britter_linden(B);
    for slope in [10.0, 20.0, 30.0] {
        let ch = channel(slope, dx, len, &stations, |_| {})?;
        let mut es: f64 = 0.0;
        let mut eh: f64 = 0.0;
        for (n, r) in ch.num.iter().zip(&ch.reference) {
            es = es.max(((n.0 - r.speed) / r.speed).abs());
            eh = eh.max(((n.1 - r.h) / r.h).abs());
        }
        let s = slope as i64;
        records.push(Record::new(
            name,
            &format!("speed_rel_err_{s}deg"),
            es,
            Some(PSA_INCLINED_THRESHOLD),
            None,
        ));
        records.push(Record::new(
            name,
            &format!("h_rel_err_{s}deg"),
            eh,
            Some(PSA_INCLINED_THRESHOLD),
            None,
        ));
        records.push(Record::new(name, &format!("unsteadiness_last_25s_{s}deg"), ch.unsteady, None, None));
        records.push(Record::new(
            name,
            &format!("body_speed_over_b13_{s}deg"),
            ch.num.last().map(|n| n.0).unwrap_or(f64::NAN) / scale,
            None,
            None,
        ));
        records.push(Record::new(
            name,
            &format!("front_speed_over_b13_{s}deg"),
            ch.front_speed / scale,
            None,
            None,
        ));
        runs.push(ch);
    }
    records.push(Record::new(name, "britter_linden_front_over_b13", uf_lab / scale, None, None));
    // sensitivity of the front on 20 deg
    let mut sens = Vec::new();
    let variants: [(&str, f64, f64); 4] = [
        ("h_min_0.01m", 0.01, 1.0),
        ("h_min_1m", 1.0, 1.0),
        ("cd_ground_half", 0.1, 0.5),
        ("cd_ground_double", 0.1, 2.0),
    ];
    for (label, hmin, cdf) in variants {
        let ch = channel(20.0, dx, len, &stations[..1], |p| {
            p.psa_h_min = hmin;
            p.psa_cd_ground *= cdf;
        })?;
        records.push(Record::new(
            name,
            &format!("front_speed_over_b13_20deg_{label}"),
            ch.front_speed / scale,
            None,
            None,
        ));
        sens.push(json!({"variant": label, "front_speed_m_s": ch.front_speed, "t_end_s": ch.t_end}));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let mut p1 = Panel::new("true speed along the slope", "x from the inlet [m] (horizontal)", "|u|_t [m/s]");
    let mut p2 = Panel::new("cloud height", "x from the inlet [m] (horizontal)", "h [m]");
    let mut p3 = Panel::new("front position", "t [s]", "x_front [m]");
    for (k, ch) in runs.iter().enumerate() {
        let col = COLORS[k + 1];
        let xs: Vec<f64> = (0..=(len / 5.0) as usize)
            .map(|i| i as f64 * 5.0)
            .filter(|&x| x <= len - 10.0)
            .collect();
        let full_ref = InclinedCurrent {
            per_terrain_area: true,
            dx: 0.5,
            ..InclinedCurrent::from_buoyancy_flux(
                ch.slope,
                B,
                DRHO0,
                1.2 * normal_flow(B, ch.slope, 0.008 + 1e-4).map(|n| n.speed).unwrap_or(1.0),
            )
        }
        .solve(&xs)
        .unwrap_or_default();
        let lbl = format!("{} deg", ch.slope);
        p1 = p1
            .with(Series::new(
                &format!("{lbl} lawine"),
                ch.profile.iter().map(|p| (p.0, p.1)).collect(),
                col,
                Style::Line,
            ))
            .with(Series::new(
                &format!("{lbl} ODE"),
                full_ref.iter().map(|s| (s.x, s.speed)).collect(),
                col,
                Style::Dashed,
            ));
        p2 = p2
            .with(Series::new(
                &format!("{lbl} lawine"),
                ch.profile.iter().map(|p| (p.0, p.2)).collect(),
                col,
                Style::Line,
            ))
            .with(Series::new(
                &format!("{lbl} ODE"),
                full_ref.iter().map(|s| (s.x, s.h)).collect(),
                col,
                Style::Dashed,
            ));
        p3 = p3.with(Series::new(&lbl, ch.front.clone(), col, Style::Line));
    }
    Ok(CaseOutput {
        name,
        records,
        figures: vec![(
            name.into(),
            Figure::new(
                &format!("inclined gravity current, B = {B} m3/s3, drho0 = {DRHO0} kg/m3, dx = {dx} m"),
                vec![p1, p2, p3],
                2,
            ),
        )],
        details: json!({"dx_m": dx, "channel_m": len, "buoyancy_flux_m3_s3": B, "delta_rho0": DRHO0, "wall_s": r4(wall_s),
            "runs": runs.iter().map(|ch| json!({"slope_deg": ch.slope, "dx_m": ch.dx, "t_end_s": ch.t_end, "front_speed_m_s": ch.front_speed,
                "stations": ch.stations.iter().zip(ch.num.iter().zip(&ch.reference)).map(|(x, (n, r))| json!({
                    "x_m": x, "speed": n.0, "speed_ode": r.speed, "h": n.1, "h_ode": r.h, "delta_rho_ode": r.delta_rho, "froude_ode": r.froude})).collect::<Vec<_>>()})).collect::<Vec<_>>(),
            "front_sensitivity_20deg": sens}),
    })
}
