//! Similarity solution (Hutter et al. 1993): the 5 m and 3 m members, the
//! com1DFA timing of the compared field, and the convergence study.

use super::case::{CaseError, CaseOutput, Level};
use super::common::{advance_to, coulomb, dt_of, error_panel, plane_dem, r4};
use crate::norms::{self, RelErrors};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::simisol::{SimiParams, SimiSolution};
use crate::Record;
use lawine_dfa::params::MassPerParticleMethod;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::Mesh;
use serde_json::{json, Value};
use std::time::Instant;

/// One member of the similarity-solution study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimiConfig {
    /// mesh cell size = kernel radius \[m\]
    pub csz: f64,
    /// particles per kernel at the reference kernel radius (com1DFA `nPPK0`)
    pub n_ppk0: f64,
    /// exponent of the particles per kernel in the kernel radius (com1DFA `aPPK`)
    pub a_ppk: f64,
}

/// Result of one similarity-solution run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SimiRun {
    /// mesh cell size = kernel radius \[m\]
    pub csz: f64,
    /// particles per kernel at the reference kernel radius (`nPPK0`)
    pub n_ppk0: f64,
    /// exponent of the particles per kernel (`aPPK`)
    pub a_ppk: f64,
    /// particles released
    pub n_particles: usize,
    /// time steps taken
    pub steps: usize,
    /// wall time of the run \[s\]
    pub wall_s: f64,
    /// errors of the last field (t = 5 s, 4.98 s on the 3 m mesh) against
    /// the solution at the same time
    pub h: RelErrors,
    /// errors of the momentum `h u` of the last field, at the same time
    pub momentum: RelErrors,
    /// time of the last field \[s\]
    pub t_s: f64,
    /// the same field against the solution at the time AvaFrame 2.1's
    /// `simiSolTest` takes it ([`com1dfa_timing`]): its figures in
    /// docs/verification.md are of this comparison
    pub h_com1dfa_timing: RelErrors,
    /// errors of the momentum at that time
    pub momentum_com1dfa_timing: RelErrors,
    /// that time \[s\]
    pub t_ref_com1dfa_timing: f64,
    /// (t, h L2, h Lmax, momentum L2, momentum Lmax)
    pub errors_over_time: Vec<[f64; 5]>,
    #[serde(skip)]
    profiles: Option<SimiProfiles>,
}

#[derive(Clone, Debug)]
struct SimiProfiles {
    /// along the flow (y = 0): (x, h_num, h_ref, hu_num, hu_ref)
    along: Vec<[f64; 5]>,
    /// across the flow at the analytic centre: (y, h_num, h_ref, hv_num, hv_ref)
    across: Vec<[f64; 5]>,
    /// particles near y = 0: (x, h)
    particles: Vec<(f64, f64)>,
}

const SIMI_T: f64 = 5.0;

/// Run the similarity-solution set-up of docs/verification.md with one
/// mesh / kernel size and particle density.
pub fn run_similarity(cfg: SimiConfig) -> Result<SimiRun, CaseError> {
    run_similarity_with(cfg, |_| {})
}

/// [`run_similarity`] with the solver parameters adjusted by `tweak` (for studies).
pub fn run_similarity_with(cfg: SimiConfig, tweak: impl Fn(&mut Params)) -> Result<SimiRun, CaseError> {
    let sp = SimiParams::default();
    let zeta = sp.slope_deg.to_radians();
    let (cz, sz) = (zeta.cos(), zeta.sin());
    let csz = cfg.csz;
    let dem = plane_dem(-150.0, 250.0, -150.0, 150.0, csz, sp.slope_deg);
    let g = dem.geom.clone();
    let mut rel = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            let x1 = x / cz;
            rel[g.idx(i, j)] = (sp.h0 * (1.0 - (x1 / sp.lx).powi(2) - (y / sp.ly).powi(2))).max(0.0);
        }
    }
    let p = Params {
        sph_option: 2,
        visc_option: 1,
        subgrid_mixing_factor: 10.0,
        mass_per_particle_method: MassPerParticleMethod::MPPKR,
        n_ppk0: cfg.n_ppk0,
        a_ppk: cfg.a_ppk,
        sph_kr0: 5.0,
        // simiSol_com1DFACfg.ini (no particle is that heavy here: no effect on the figures)
        threshold_mass_split: 5.0,
        mesh_cell_size: csz,
        sph_kernel_radius: csz,
        ..coulomb(sp.bed_friction_deg.to_radians().tan())
    };
    let mut p = p;
    tweak(&mut p);
    let dt = dt_of(&p);
    let p = Params {
        t_end: SIMI_T + 0.5 * dt,
        ..p
    };
    let sol = SimiSolution::new(sp, SIMI_T + 1.0);
    let start = Instant::now();
    let mut sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, p))?;
    let n_particles = sim.particles.len();
    let n = g.len();
    // errors of the current fields against the solution at `t` (normally `sim.t`)
    let eval = |sim: &Simulation, t: f64| -> (RelErrors, RelErrors, Vec<f64>, [Vec<f64>; 3]) {
        let st = sol.state(t);
        let mut h_ref = vec![0.0; n];
        let mut m_ref = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let (x, y) = g.centre(i, j);
                let k = g.idx(i, j);
                let h = sol.h(&st, t, x / cz, y);
                if h > 0.0 {
                    let (u, v) = sol.velocity(&st, t, x / cz, y);
                    h_ref[k] = h;
                    m_ref[0][k] = h * u * cz;
                    m_ref[1][k] = h * v;
                    m_ref[2][k] = -h * u * sz;
                }
            }
        }
        let cur = sim.fields.current();
        let f = &cur;
        let m_num: Vec<Vec<f64>> = (0..3).map(|c| f.ft.iter().zip(&f.v[c]).map(|(h, v)| h * v).collect()).collect();
        let eh = norms::rel_errors_scalar(&f.ft, &h_ref);
        let em = norms::rel_errors_vector(
            &[&m_num[0], &m_num[1], &m_num[2]],
            &[m_ref[0].as_slice(), m_ref[1].as_slice(), m_ref[2].as_slice()],
        );
        (eh, em, h_ref, m_ref)
    };
    let mut over_time = Vec::new();
    for k in 1..=10 {
        let t = k as f64 * 0.5;
        if !advance_to(&mut sim, t, dt) {
            return Err(CaseError::Analysis(format!("similarity run ended before t = {t} s")));
        }
        let (eh, em, ..) = eval(&sim, sim.t);
        over_time.push([sim.t, eh.l2, eh.lmax, em.l2, em.lmax]);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (eh, em, h_ref, m_ref) = eval(&sim, sim.t);
    let t_ref_c = com1dfa_timing(&sol, sim.t, dt);
    let (eh_c, em_c, ..) = eval(&sim, t_ref_c);
    // profiles along (row nearest y = 0) and across (column nearest the centre)
    let cur = sim.fields.current();
    let f = &cur;
    let j0 = ((0.0 - g.yll) / csz).round() as usize;
    let xc = sol.x_centre(sim.t) * cz;
    let i0 = (((xc - g.xll) / csz).round().max(0.0) as usize).min(g.ncols - 1);
    let mom = |k: usize, r: &[Vec<f64>; 3]| (r[0][k].powi(2) + r[1][k].powi(2) + r[2][k].powi(2)).sqrt();
    let mnum = |k: usize| f.ft[k] * (f.v[0][k].powi(2) + f.v[1][k].powi(2) + f.v[2][k].powi(2)).sqrt();
    let along = (0..g.ncols)
        .map(|i| {
            let k = g.idx(i, j0);
            [g.centre(i, j0).0, f.ft[k], h_ref[k], mnum(k), mom(k, &m_ref)]
        })
        .collect();
    let across = (0..g.nrows)
        .map(|j| {
            let k = g.idx(i0, j);
            [g.centre(i0, j).1, f.ft[k], h_ref[k], mnum(k), mom(k, &m_ref)]
        })
        .collect();
    sim.refresh_particle_h();
    let pp = &sim.particles;
    let particles = (0..pp.len())
        .filter(|&k| (pp.y[k] + g.yll).abs() < 0.5 * csz)
        .map(|k| (pp.x[k] + g.xll, pp.h[k]))
        .collect();
    Ok(SimiRun {
        csz,
        n_ppk0: cfg.n_ppk0,
        a_ppk: cfg.a_ppk,
        n_particles,
        steps: sim.step,
        wall_s,
        h: eh,
        momentum: em,
        t_s: sim.t,
        h_com1dfa_timing: eh_c,
        momentum_com1dfa_timing: em_c,
        t_ref_com1dfa_timing: t_ref_c,
        errors_over_time: over_time,
        profiles: Some(SimiProfiles { along, across, particles }),
    })
}

/// The time \[s\] at which AvaFrame 2.1 takes the similarity solution for the
/// last field of a run that ended at `t_last` with step `dt`. com1DFA writes
/// that field labelled `t_last + dt` (its loop has already advanced `t` when
/// it exports the final fields: com1DFA.py:2315 and 2416; the intermediate
/// saves `tSteps = 0:1` stop at 4 s, fileHandlerUtils.py:380), `simiSolTest`
/// picks the first field labelled `>= tSave = 5 s` (simiSolTest.py:673-677),
/// i.e. that one, and compares it with the solution at the first stored time
/// `>=` its label ([`SimiSolution::com1dfa_sample_time`]). On the 5 m member
/// the field at 5.00 s meets the solution at 5.1056 s, on the 3 m member the
/// field at 4.98 s the solution at 5.0456 s.
pub fn com1dfa_timing(sol: &SimiSolution, t_last: f64, dt: f64) -> f64 {
    sol.com1dfa_sample_time(t_last + dt)
}

/// com1DFA 2.1 on the 5 m member as `simiSolTest` reports it, i.e. with the
/// solution taken 0.1056 s after the field ([`com1dfa_timing`];
/// docs/verification.md): [`SIMI_COM1DFA_OWN_TIMING`]`[0]`
pub const SIMI_COM1DFA_H_L2: f64 = 0.070;
/// com1DFA 2.1, 5 m member: relative Lmax error of the thickness [-]
pub const SIMI_COM1DFA_H_LMAX: f64 = 0.143;
/// com1DFA 2.1, 5 m member: relative L2 error of the momentum [-]
pub const SIMI_COM1DFA_M_L2: f64 = 0.083;
/// com1DFA 2.1, 5 m member: relative Lmax error of the momentum [-]
pub const SIMI_COM1DFA_M_LMAX: f64 = 0.174;

/// com1DFA 2.1 per member (mesh = kernel \[m\], nPPK0 10, aPPK -0.5, seed 12345),
/// measured on the development machine (docs/verification.md): relative
/// (h L2, h Lmax, hu L2, hu Lmax) of its last field against the solution at the
/// same time (t = 5.00 s on 5 m, 4.98 s on 3 m)
pub const SIMI_COM1DFA_SAME_TIME: [(f64, [f64; 4]); 2] = [(5.0, [0.0799, 0.1458, 0.0987, 0.1957]), (3.0, [0.0656, 0.1045, 0.0868, 0.1529])];
/// the same com1DFA fields as `simiSolTest` reports them ([`com1dfa_timing`])
pub const SIMI_COM1DFA_OWN_TIMING: [(f64, [f64; 4]); 2] = [
    (
        5.0,
        [SIMI_COM1DFA_H_L2, SIMI_COM1DFA_H_LMAX, SIMI_COM1DFA_M_L2, SIMI_COM1DFA_M_LMAX],
    ),
    (3.0, [0.0576, 0.1022, 0.0739, 0.1395]),
];

fn com1dfa_member(table: &[(f64, [f64; 4])], csz: f64) -> Option<[f64; 4]> {
    table.iter().find(|(c, _)| (c - csz).abs() < 1e-9).map(|(_, v)| *v)
}

fn simi_plot(run: &SimiRun, title: &str) -> Figure {
    let pr = run.profiles.as_ref().expect("profiles kept for plotting");
    let col = |v: &[[f64; 5]], a: usize, b: usize| v.iter().map(|r| (r[a], r[b])).collect::<Vec<_>>();
    let p1 = Panel::new("flow thickness along the flow (y = 0), t = 5 s", "x [m]", "h [m]")
        .with(Series::new("analytic", col(&pr.along, 0, 2), COLORS[0], Style::Line))
        .with(Series::new("lawine (mesh)", col(&pr.along, 0, 1), COLORS[1], Style::Dashed))
        .with(Series::new("particles", pr.particles.clone(), COLORS[2], Style::Points));
    let p2 = Panel::new("flow thickness across the flow (centre)", "y [m]", "h [m]")
        .with(Series::new("analytic", col(&pr.across, 0, 2), COLORS[0], Style::Line))
        .with(Series::new("lawine", col(&pr.across, 0, 1), COLORS[1], Style::Dashed));
    let p3 = Panel::new("momentum |h u| along the flow", "x [m]", "|h u| [m2/s]")
        .with(Series::new("analytic", col(&pr.along, 0, 4), COLORS[0], Style::Line))
        .with(Series::new("lawine", col(&pr.along, 0, 3), COLORS[1], Style::Dashed));
    let et = &run.errors_over_time;
    let p4 = error_panel("relative error over time", et);
    Figure::new(title, vec![p1, p2, p3, p4], 2)
}

/// Similarity solution: the 5 m member (both levels; it takes a second)
/// and, at `Full`, the 3 m member; com1DFA 2.1 was measured on both. Each
/// figure twice: against the solution at the field's own time, and at the
/// time com1DFA's `simiSolTest` takes it ([`com1dfa_timing`]: 0.1056 s later
/// on 5 m), the comparison its reported figures are of.
pub fn similarity(level: Level) -> Result<CaseOutput, CaseError> {
    let mut members = vec![SimiConfig {
        csz: 5.0,
        n_ppk0: 10.0,
        a_ppk: -0.5,
    }];
    if level == Level::Full {
        members.push(SimiConfig {
            csz: 3.0,
            n_ppk0: 10.0,
            a_ppk: -0.5,
        });
    }
    let mut records = Vec::new();
    let mut figures = Vec::new();
    let mut runs = Vec::new();
    for m in &members {
        let run = run_similarity(*m)?;
        let tag = format!("{}m", m.csz);
        // like with like, each threshold is com1DFA's own figure on the same member:
        // lawine's field against the solution at its own time, with com1DFA's figure
        // of the same comparison, and against the solution at the time com1DFA's
        // simiSolTest takes it, with the figure simiSolTest reports
        let same = com1dfa_member(&SIMI_COM1DFA_SAME_TIME, m.csz);
        let own = com1dfa_member(&SIMI_COM1DFA_OWN_TIMING, m.csz);
        let names = ["h_l2_rel", "h_lmax_rel", "hu_l2_rel", "hu_lmax_rel"];
        let values = [run.h.l2, run.h.lmax, run.momentum.l2, run.momentum.lmax];
        let values_c = [
            run.h_com1dfa_timing.l2,
            run.h_com1dfa_timing.lmax,
            run.momentum_com1dfa_timing.l2,
            run.momentum_com1dfa_timing.lmax,
        ];
        for i in 0..4 {
            let c = same.map(|v| v[i]);
            records.push(Record::new("similarity", &format!("{}_{tag}", names[i]), values[i], c, c));
        }
        for i in 0..4 {
            let c = own.map(|v| v[i]);
            records.push(Record::new(
                "similarity",
                &format!("{}_{tag}_com1dfa_timing", names[i]),
                values_c[i],
                c,
                c,
            ));
        }
        figures.push((
            format!("similarity_{tag}"),
            simi_plot(
                &run,
                &format!("similarity solution, mesh = kernel {} m, {} particles", m.csz, run.n_particles),
            ),
        ));
        runs.push(run);
    }
    Ok(CaseOutput {
        name: "similarity",
        records,
        figures,
        details: json!({ "t_s": SIMI_T, "runs": runs }),
    })
}

/// Convergence study: sweep kernel radius (= mesh size) and particles per
/// kernel; the observed order is the least-squares slope of log(error)
/// against log(r_k) (and against log(1/N) for the particle count).
pub fn similarity_convergence(level: Level) -> Result<CaseOutput, CaseError> {
    let (radii, nppk0): (Vec<f64>, Vec<f64>) = match level {
        Level::Fast => (vec![10.0, 7.5, 5.0], vec![10.0]),
        Level::Full => (vec![10.0, 7.5, 5.0, 3.75, 2.5], vec![10.0, 20.0, 30.0]),
    };
    let mut runs = Vec::new();
    for &n in &nppk0 {
        for &r in &radii {
            runs.push(run_similarity(SimiConfig {
                csz: r,
                n_ppk0: n,
                a_ppk: -0.5,
            })?);
        }
    }
    let mut records = Vec::new();
    let mut panel_h = Panel::new("flow thickness error at t = 5 s", "kernel radius [m]", "relative L2 error [-]");
    panel_h.log_x = true;
    panel_h.log_y = true;
    let mut panel_m = Panel::new("momentum error at t = 5 s", "kernel radius [m]", "relative L2 error [-]");
    panel_m.log_x = true;
    panel_m.log_y = true;
    for (c, &n) in nppk0.iter().enumerate() {
        let sel: Vec<&SimiRun> = runs.iter().filter(|r| r.n_ppk0 == n).collect();
        let h: Vec<f64> = sel.iter().map(|r| r.csz).collect();
        let eh: Vec<f64> = sel.iter().map(|r| r.h.l2).collect();
        let em: Vec<f64> = sel.iter().map(|r| r.momentum.l2).collect();
        let oh = norms::observed_order(&h, &eh).unwrap_or(f64::NAN);
        let om = norms::observed_order(&h, &em).unwrap_or(f64::NAN);
        // reported, not judged: the order is what the study is for (docs/verification.md)
        records.push(Record::new(
            "similarity_convergence",
            &format!("order_h_l2_rk_nppk0_{n}"),
            oh,
            None,
            None,
        ));
        records.push(Record::new(
            "similarity_convergence",
            &format!("order_hu_l2_rk_nppk0_{n}"),
            om,
            None,
            None,
        ));
        let col = COLORS[(c + 1) % COLORS.len()];
        panel_h.series.push(Series::new(
            &format!("nPPK0 {n} (order {oh:.2})"),
            h.iter().copied().zip(eh).collect(),
            col,
            Style::Line,
        ));
        panel_m.series.push(Series::new(
            &format!("nPPK0 {n} (order {om:.2})"),
            h.iter().copied().zip(em).collect(),
            col,
            Style::Line,
        ));
    }
    // against the particle count (all members)
    let inv_n: Vec<f64> = runs.iter().map(|r| 1.0 / r.n_particles as f64).collect();
    let eh: Vec<f64> = runs.iter().map(|r| r.h.l2).collect();
    let on = norms::observed_order(&inv_n, &eh).unwrap_or(f64::NAN);
    records.push(Record::new(
        "similarity_convergence",
        "order_h_l2_vs_1_over_n_particles",
        on,
        None,
        None,
    ));
    for r in &runs {
        records.push(Record::new(
            "similarity_convergence",
            &format!("h_l2_rel_rk{}_nppk0_{}", r.csz, r.n_ppk0),
            r.h.l2,
            None,
            None,
        ));
    }
    let table: Vec<Value> = runs
        .iter()
        .map(|r| {
            json!({"kernel_radius_m": r.csz, "n_ppk0": r.n_ppk0, "a_ppk": r.a_ppk, "n_particles": r.n_particles,
                         "steps": r.steps, "wall_s": r4(r.wall_s), "h_l2": r.h.l2, "h_lmax": r.h.lmax,
                         "hu_l2": r.momentum.l2, "hu_lmax": r.momentum.lmax})
        })
        .collect();
    Ok(CaseOutput {
        name: "similarity_convergence",
        records,
        figures: vec![(
            "similarity_convergence".into(),
            Figure::new("similarity solution: convergence (aPPK -0.5)", vec![panel_h, panel_m], 2),
        )],
        details: json!({ "runs": table }),
    })
}
