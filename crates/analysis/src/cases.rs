//! The verification cases of `docs/verification.md`. Each builds its own
//! terrain and release, runs the solver, compares with the reference and
//! returns its figures ([`Record`]s), plots and details. Every case has a
//! `Fast` level (seconds, for `cargo test`) and a `Full` level (the
//! com1DFA set-up, for `lawine verify`).

use crate::dambreak::DamBreak;
use crate::energyline::{self, PathPoint};
use crate::norms::{self, RelErrors};
use crate::plot::{Figure, Panel, Series, Style, COLORS};
use crate::simisol::{SimiParams, SimiSolution};
use crate::Record;
use geo::{Coord, LineString, MultiPolygon, Polygon};
use lawine_dfa::params::{FrictionModel, MassPerParticleMethod};
use lawine_dfa::{Params, Scenario, SimError, Simulation};
use lawine_terrain::{topo, GridGeom, Mesh, Raster};
use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;

/// Resolution of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// coarse, seconds: `cargo test`
    Fast,
    /// the com1DFA set-up: `lawine verify`
    Full,
}

/// What one case hands back.
pub struct CaseOutput {
    pub name: &'static str,
    pub records: Vec<Record>,
    /// (file stem, figure)
    pub figures: Vec<(String, Figure)>,
    pub details: Value,
}

impl CaseOutput {
    pub fn passed(&self) -> bool {
        self.records.iter().all(Record::passed)
    }
    /// The figure named `metric` (first match).
    pub fn value(&self, metric: &str) -> Option<f64> {
        self.records.iter().find(|r| r.metric == metric).map(|r| r.value)
    }
}

/// All case names, in the order `verify all` runs them.
pub const CASES: [&str; 5] = ["similarity", "dambreak", "energyline", "flatplane", "rotation"];

/// Run one case by name.
pub fn run_case(name: &str, level: Level) -> Result<CaseOutput, CaseError> {
    match name {
        "similarity" => similarity(level),
        "dambreak" => dambreak(level),
        "energyline" => energy_line(level),
        "flatplane" => flat_plane(level),
        "rotation" => rotation(level),
        _ => Err(CaseError::Unknown(name.to_string())),
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error("unknown verification case `{0}` (known: similarity, dambreak, energyline, flatplane, rotation, all)")]
    Unknown(String),
    #[error("the solver refused the set-up: {0}")]
    Sim(#[from] SimError),
    #[error("{0}")]
    Analysis(String),
}

/// Write the records as a JSON list.
pub fn write_records(path: &Path, records: &[Record]) -> std::io::Result<()> {
    let s = serde_json::to_string_pretty(records).map_err(std::io::Error::other)?;
    std::fs::write(path, s + "\n")
}

// ---------------------------------------------------------------- helpers

/// Plane descending in +x by `slope_deg`, world coordinates of the
/// lower-left cell centre (x0, y0), covering [x0, x1] x [y0, y1].
fn plane_dem(x0: f64, x1: f64, y0: f64, y1: f64, csz: f64, slope_deg: f64) -> Raster<f64> {
    let nc = ((x1 - x0) / csz).round() as usize + 1;
    let nr = ((y1 - y0) / csz).round() as usize + 1;
    let g = GridGeom::new(nc, nr, x0, y0, csz);
    let t = slope_deg.to_radians().tan();
    let mut r = Raster::filled(g.clone(), 0.0);
    for j in 0..nr {
        for i in 0..nc {
            let (x, _) = g.centre(i, j);
            r.set(i, j, 1000.0 - t * x);
        }
    }
    r
}

fn polygon(pts: &[(f64, f64)]) -> MultiPolygon<f64> {
    let mut cs: Vec<Coord<f64>> = pts.iter().map(|&(x, y)| Coord { x, y }).collect();
    cs.push(cs[0]);
    MultiPolygon(vec![Polygon::new(LineString(cs), vec![])])
}

/// Cells whose square touches the polygon's bounding box (grown by one
/// cell) get `th`; the polygon then clips the particles (com1DFA does the
/// same with release polygons), so the release edge is exact on any grid.
fn release_in_box(g: &GridGeom, x0: f64, x1: f64, y0: f64, y1: f64, th: f64) -> Vec<f64> {
    let mut v = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            if x >= x0 - g.csz && x <= x1 + g.csz && y >= y0 - g.csz && y <= y1 + g.csz {
                v[g.idx(i, j)] = th;
            }
        }
    }
    v
}

fn dt_of(p: &Params) -> f64 {
    if p.cfl_time_stepping {
        p.c_max * p.mesh_cell_size.min(p.kernel_radius())
    } else {
        p.dt
    }
}

/// Advance until `t` (within half a step). Returns false if the run ended first.
fn advance_to(sim: &mut Simulation, t: f64, dt: f64) -> bool {
    while sim.t < t - 0.5 * dt {
        if sim.advance().is_some() {
            return sim.t >= t - 0.5 * dt;
        }
    }
    true
}

fn coulomb(mu: f64) -> Params {
    Params {
        frict_model: FrictionModel::Coulomb,
        mu_coulomb: mu,
        explicit_friction: 1,
        cfl_time_stepping: true,
        c_max: 0.02,
        stop_crit: 0.0,
        ..Params::default()
    }
}

/// Bilinear sample of a cell-centred field at local coordinates; 0 outside.
fn sample(ncols: usize, nrows: usize, csz: f64, v: &[f64], x: f64, y: f64) -> f64 {
    let (lx, ly) = (x / csz, y / csz);
    let (fx, fy) = (lx.floor(), ly.floor());
    if fx < 0.0 || fy < 0.0 || fx + 1.0 >= ncols as f64 || fy + 1.0 >= nrows as f64 {
        return 0.0;
    }
    let (i, j) = (fx as usize, fy as usize);
    let (dx, dy) = (lx - fx, ly - fy);
    let k = j * ncols + i;
    v[k] * (1.0 - dx) * (1.0 - dy) + v[k + 1] * dx * (1.0 - dy) + v[k + ncols] * (1.0 - dx) * dy + v[k + ncols + 1] * dx * dy
}

fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

// ------------------------------------------------------- similarity solution

/// One member of the similarity-solution study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimiConfig {
    /// mesh cell size = kernel radius [m]
    pub csz: f64,
    pub n_ppk0: f64,
    pub a_ppk: f64,
}

/// Result of one similarity-solution run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SimiRun {
    pub csz: f64,
    pub n_ppk0: f64,
    pub a_ppk: f64,
    pub n_particles: usize,
    pub steps: usize,
    pub wall_s: f64,
    /// errors of the last field (t = 5 s, 4.98 s on the 3 m mesh) against
    /// the solution at the same time
    pub h: RelErrors,
    pub momentum: RelErrors,
    /// time of the last field [s]
    pub t_s: f64,
    /// the same field against the solution at the time AvaFrame 2.1's
    /// `simiSolTest` takes it ([`com1dfa_timing`]): its figures in
    /// docs/verification.md are of this comparison
    pub h_com1dfa_timing: RelErrors,
    pub momentum_com1dfa_timing: RelErrors,
    /// that time [s]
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

/// The time [s] at which AvaFrame 2.1 takes the similarity solution for the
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
pub const SIMI_COM1DFA_H_LMAX: f64 = 0.143;
pub const SIMI_COM1DFA_M_L2: f64 = 0.083;
pub const SIMI_COM1DFA_M_LMAX: f64 = 0.174;

/// com1DFA 2.1 per member (mesh = kernel [m], nPPK0 10, aPPK -0.5, seed 12345),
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

// ------------------------------------------------------------- dam break

/// com1DFA 2.1 (docs/verification.md), 3 m mesh and kernel
pub const DAM_COM1DFA_H_L2: f64 = 0.146;
/// the comparison domain of AvaFrame's damBreak_com1DFACfg.ini
const DAM_X_END: f64 = 220.0;
const DAM_Y: f64 = 50.0;
const DAM_X_BACK: f64 = -120.0;
const DAM_T: f64 = 5.0;

/// Dam break on a 22 deg incline (Faccanoni & Mangeney 2012).
pub fn dambreak(level: Level) -> Result<CaseOutput, CaseError> {
    let db = DamBreak::default();
    let phi = db.slope_deg.to_radians();
    let csz = match level {
        Level::Fast => 5.0,
        Level::Full => 3.0,
    };
    // release: x in [-120, 0] (horizontal), the whole width of the comparison domain
    let dem = plane_dem(-250.0, 300.0, -110.0, 110.0, csz, db.slope_deg);
    let g = dem.geom.clone();
    let rel = release_in_box(&g, DAM_X_BACK, 0.0, -DAM_Y, DAM_Y, db.h0);
    let poly = polygon(&[(DAM_X_BACK, -DAM_Y), (0.0, -DAM_Y), (0.0, DAM_Y), (DAM_X_BACK, DAM_Y)]);
    let p = Params {
        sph_option: 2,
        visc_option: 0,
        mass_per_particle_method: MassPerParticleMethod::MPPKR,
        n_ppk0: 25.0,
        a_ppk: -1.5,
        sph_kr0: 5.0,
        threshold_mass_split: 10.0,
        mesh_cell_size: csz,
        sph_kernel_radius: csz,
        c_max: 0.01,
        ..coulomb(db.friction_deg.to_radians().tan())
    };
    let dt = dt_of(&p);
    let p = Params {
        t_end: DAM_T + 0.5 * dt,
        ..p
    };
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.release_polygons = Some(vec![poly]);
    let start = Instant::now();
    let mut sim = Simulation::new(sc)?;
    let n_particles = sim.particles.len();
    // comparison window (com1DFA getDamExtend: rounded indices, end exclusive)
    let col = |x: f64| (((x - g.xll) / csz).round().max(0.0) as usize).min(g.ncols);
    let row = |y: f64| (((y - g.yll) / csz).round().max(0.0) as usize).min(g.nrows);
    let eval = |sim: &Simulation| -> (RelErrors, RelErrors, f64) {
        let t = sim.t;
        let xm = db.x_middle(t, DAM_X_BACK / phi.cos()) * phi.cos();
        let (c0, c1, r0, r1) = (col(xm), col(DAM_X_END), row(-DAM_Y), row(DAM_Y));
        let cur = sim.fields.current();
        let f = &cur;
        let (mut hn, mut hr, mut mn, mut mr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for j in r0..r1 {
            for i in c0..c1 {
                let k = g.idx(i, j);
                let (x, _) = g.centre(i, j);
                let (h, u) = db.h_u(x / phi.cos(), t);
                let un = f.v[0][k] * phi.cos() - f.v[2][k] * phi.sin();
                hn.push(f.ft[k]);
                hr.push(h);
                mn.push(f.ft[k] * un);
                mr.push(h * u);
            }
        }
        (norms::rel_errors_scalar(&hn, &hr), norms::rel_errors_scalar(&mn, &mr), xm)
    };
    let mut over_time = Vec::new();
    for k in 1..=5 {
        let t = k as f64 * DAM_T / 5.0;
        if !advance_to(&mut sim, t, dt) {
            return Err(CaseError::Analysis(format!("dam break run ended before t = {t} s")));
        }
        let (eh, em, _) = eval(&sim);
        over_time.push([sim.t, eh.l2, eh.lmax, em.l2, em.lmax]);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (eh, em, xm) = eval(&sim);
    let t = sim.t;
    // profile along the centre line
    let cur = sim.fields.current();
    let f = &cur;
    let j0 = row(0.0).min(g.nrows - 1);
    let prof: Vec<[f64; 5]> = (0..g.ncols)
        .map(|i| {
            let k = g.idx(i, j0);
            let (x, _) = g.centre(i, j0);
            let (h, u) = db.h_u(x / phi.cos(), t);
            let un = if f.ft[k] > 0.0 {
                f.v[0][k] * phi.cos() - f.v[2][k] * phi.sin()
            } else {
                0.0
            };
            [x, f.ft[k], h, un, u]
        })
        .collect();
    let c = |a: usize, b: usize| prof.iter().map(|r| (r[a], r[b])).collect::<Vec<_>>();
    let mut p1 = Panel::new(&format!("flow thickness at y = 0, t = {t:.2} s"), "x [m] (horizontal)", "h [m]")
        .with(Series::new("exact", c(0, 2), COLORS[0], Style::Line))
        .with(Series::new("lawine", c(0, 1), COLORS[1], Style::Dashed));
    p1.vlines.push((xm, COLORS[3]));
    p1.vlines.push((DAM_X_END, COLORS[3]));
    let p2 = Panel::new("velocity along the slope at y = 0", "x [m] (horizontal)", "u [m/s]")
        .with(Series::new("exact", c(0, 4), COLORS[0], Style::Line))
        .with(Series::new("lawine", c(0, 3), COLORS[1], Style::Dashed));
    let p3 = error_panel("relative error over time (comparison window)", &over_time);
    let records = vec![
        Record::new("dambreak", "h_l2_rel", eh.l2, Some(DAM_COM1DFA_H_L2), Some(DAM_COM1DFA_H_L2)),
        Record::new("dambreak", "h_lmax_rel", eh.lmax, None, None),
        // com1DFA's momentum error is no physics anchor (docs/verification.md), but no looser than it
        Record::new("dambreak", "hu_l2_rel", em.l2, Some(DAM_COM1DFA_HU_L2), Some(DAM_COM1DFA_HU_L2)),
        Record::new("dambreak", "hu_lmax_rel", em.lmax, None, None),
    ];
    Ok(CaseOutput {
        name: "dambreak",
        records,
        figures: vec![(
            "dambreak".into(),
            Figure::new(
                &format!("dam break (Faccanoni & Mangeney 2012), mesh = kernel {csz} m, {n_particles} particles"),
                vec![p1, p2, p3],
                2,
            ),
        )],
        details: json!({"mesh_m": csz, "n_particles": n_particles, "steps": sim.step, "wall_s": r4(wall_s),
                        "t_s": t, "x_middle_m": xm, "errors_over_time": over_time}),
    })
}

/// com1DFA 2.1's dam-break momentum error (docs/verification.md: not a usable anchor)
pub const DAM_COM1DFA_HU_L2: f64 = 1.13;

// ----------------------------------------------------------- energy line

/// com1DFA 2.1 on this very set-up (the 5 m parabola DEM and the 200 m x 300 m
/// release below run through AvaFrame's `runEnergyLineTest` settings on the
/// development machine; docs/verification.md): 18 085 particles, 723 steps of
/// 0.1 s, 38 path points, like lawine. The figures once quoted here (543
/// steps, 19 675 particles, RMSE 0.001 m) were of another set-up (evidently
/// AvaFrame's own avaParabola DEM and release).
pub const EL_COM1DFA_ANGLE: f64 = 21.8014;
pub const EL_COM1DFA_ANGLE_ERR: f64 = 3.6e-5;
pub const EL_COM1DFA_S_ERR: f64 = -0.0084;
pub const EL_COM1DFA_Z_ERR: f64 = 0.0;
pub const EL_COM1DFA_RMSE: f64 = 0.0026;
/// Both runs stop on the flat runout, where the extrapolated profile is level,
/// so the z error is 0 up to rounding in com1DFA and lawine alike: 1 mm allowed
/// (com1DFA's figure on avaParabola)
pub const EL_Z_THRESHOLD: f64 = 0.001;
/// "runout angle to 0.01 deg"
pub const EL_ANGLE_THRESHOLD: f64 = 0.01;

/// Mass-averaged path of a run to rest, sampled every `every_s` seconds
/// (com1DFA saves particles every 2 s) and at the end. World coordinates.
fn mass_path(sim: &mut Simulation, every_s: f64, t_max: f64) -> Vec<PathPoint> {
    let off = (sim.mesh.xll, sim.mesh.yll);
    let mut path = Vec::new();
    if let Some(p) = energyline::mass_average(&sim.particles, 0.0, off) {
        path.push(p);
    }
    let mut next = every_s;
    loop {
        let stop = sim.advance();
        let last = stop.is_some() || sim.t >= t_max;
        if sim.t >= next - 1e-9 || last {
            if let Some(p) = energyline::mass_average(&sim.particles, sim.t, off) {
                path.push(p);
            }
            while next <= sim.t + 1e-9 {
                next += every_s;
            }
        }
        if last {
            break;
        }
    }
    path
}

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

// ------------------------------------------------------------ flat plane

/// Relative amplitude of the 4-fold (grid-aligned or diagonal) mode of a
/// footprint's radius: `R(theta)` is the 95th percentile of the particle
/// distance from `centre` in 36 sectors of 10 deg; the figure is
/// `sqrt(C4^2 + S4^2) / mean R` of its Fourier coefficients. A disc gives
/// about 0, a square 0.05.
pub fn four_fold_anisotropy(x: &[f64], y: &[f64], centre: (f64, f64)) -> f64 {
    const NB: usize = 36;
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); NB];
    for (&px, &py) in x.iter().zip(y) {
        let (dx, dy) = (px - centre.0, py - centre.1);
        let th = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let b = ((th / std::f64::consts::TAU * NB as f64) as usize).min(NB - 1);
        bins[b].push(dx.hypot(dy));
    }
    let mut r = Vec::with_capacity(NB);
    for b in bins.iter_mut() {
        if b.is_empty() {
            return f64::NAN;
        }
        b.sort_by(f64::total_cmp);
        r.push(b[((b.len() as f64 - 1.0) * 0.95).round() as usize]);
    }
    let r0 = r.iter().sum::<f64>() / NB as f64;
    let (mut c4, mut s4) = (0.0, 0.0);
    for (k, rk) in r.iter().enumerate() {
        let th = (k as f64 + 0.5) / NB as f64 * std::f64::consts::TAU;
        c4 += rk * (4.0 * th).cos();
        s4 += rk * (4.0 * th).sin();
    }
    (2.0 / NB as f64) * c4.hypot(s4) / r0
}

/// Flat plane: a pile of 4 m with flanks of slope mu = 0.1 must stay at
/// rest (friction balances the pressure gradient), without drift and
/// without a preferred grid direction.
pub fn flat_plane(level: Level) -> Result<CaseOutput, CaseError> {
    let (h0, dx_flat, slope, mu) = (4.0, 20.0, 0.1, 0.1);
    let (csz, delta_th, t_end) = match level {
        Level::Fast => (5.0, 0.2, 20.0),
        Level::Full => (5.0, 0.05, 30.0),
    };
    let dem = plane_dem(-200.0, 200.0, -200.0, 200.0, csz, 0.0);
    let g = dem.geom.clone();
    let mut rel = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            rel[g.idx(i, j)] = (h0 - (x.hypot(y) - dx_flat) * slope).clamp(0.0, h0);
        }
    }
    let p = Params {
        sph_option: 2,
        visc_option: 0,
        mass_per_particle_method: MassPerParticleMethod::MPPDH,
        delta_th,
        mesh_cell_size: csz,
        ..coulomb(mu)
    };
    let p = Params { t_end, ..p };
    let start = Instant::now();
    let mut sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, p))?;
    let n_particles = sim.particles.len();
    let (ox, oy) = (g.xll, g.yll);
    let x_start: Vec<f64> = sim.particles.x.clone();
    let y_start: Vec<f64> = sim.particles.y.clone();
    let ids_start: Vec<u32> = sim.particles.id.clone();
    let com = |s: &Simulation| {
        let pp = &s.particles;
        let m: f64 = pp.m.iter().sum();
        let cx = (0..pp.len()).map(|k| pp.m[k] * pp.x[k]).sum::<f64>() / m + ox;
        let cy = (0..pp.len()).map(|k| pp.m[k] * pp.y[k]).sum::<f64>() / m + oy;
        (cx, cy)
    };
    let c0 = com(&sim);
    let ft_peak_start = sim.fields.current().ft.iter().copied().fold(0.0, f64::max);
    let mut umax_t = Vec::new();
    while sim.advance().is_none() {
        if sim.step % 10 == 0 {
            let pp = &sim.particles;
            let u = (0..pp.len())
                .map(|k| (pp.ux[k].powi(2) + pp.uy[k].powi(2)).sqrt())
                .fold(0.0, f64::max);
            umax_t.push((sim.t, u));
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let c1 = com(&sim);
    let pp = &sim.particles;
    let umax = (0..pp.len())
        .map(|k| (pp.ux[k].powi(2) + pp.uy[k].powi(2) + pp.uz[k].powi(2)).sqrt())
        .fold(0.0, f64::max);
    // displacement per particle (ids are stable, order is not)
    let mut start_of = std::collections::HashMap::with_capacity(ids_start.len());
    for (k, id) in ids_start.iter().enumerate() {
        start_of.insert(*id, k);
    }
    let mut disp = 0.0;
    for k in 0..pp.len() {
        if let Some(&s) = start_of.get(&pp.id[k]) {
            disp += (pp.x[k] - x_start[s]).hypot(pp.y[k] - y_start[s]);
        }
    }
    let mean_disp = disp / pp.len().max(1) as f64;
    let drift = (c1.0 - c0.0).hypot(c1.1 - c0.1);
    let ft_peak_end = sim.fields.current().ft.iter().copied().fold(0.0, f64::max);
    let xs: Vec<f64> = pp.x.iter().map(|v| v + ox).collect();
    let ys: Vec<f64> = pp.y.iter().map(|v| v + oy).collect();
    let aniso = four_fold_anisotropy(&xs, &ys, c0);
    // radial profile of the final thickness (5 m bins) and the flank slope
    let nb = 40;
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0.0; nb];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            let r = (x - c0.0).hypot(y - c0.1);
            let b = (r / 5.0) as usize;
            if b < nb {
                sum[b] += sim.fields.ft_at(g.idx(i, j));
                cnt[b] += 1.0;
            }
        }
    }
    let prof: Vec<(f64, f64)> = (0..nb)
        .filter(|&b| cnt[b] > 0.0)
        .map(|b| ((b as f64 + 0.5) * 5.0, sum[b] / cnt[b]))
        .collect();
    // flank: where the initial pile sloped and the profile is well inside the flow
    let flank: Vec<(f64, f64)> = prof.iter().copied().filter(|&(r, h)| r > dx_flat + 5.0 && h > 0.5).collect();
    let flank_slope = norms::linear_fit(&flank).map(|(a, _)| -a).unwrap_or(f64::NAN);
    let records = vec![
        Record::new("flatplane", "max_speed_at_end_m_s", umax, Some(FP_UMAX_THRESHOLD), Some(9e-11)),
        Record::new("flatplane", "centre_of_mass_drift_m", drift, Some(FP_DRIFT_THRESHOLD), None),
        Record::new("flatplane", "mean_particle_displacement_m", mean_disp, Some(2.5), Some(2.5)),
        Record::new("flatplane", "footprint_four_fold_anisotropy", aniso, Some(FP_ANISO_THRESHOLD), None),
        Record::new("flatplane", "flank_slope_over_mu", flank_slope / mu, Some(FP_SLOPE_THRESHOLD), None),
        Record::new("flatplane", "peak_thickness_start_m", ft_peak_start, None, Some(4.36)),
        Record::new("flatplane", "peak_thickness_end_m", ft_peak_end, None, Some(4.02)),
    ];
    let init: Vec<(f64, f64)> = (0..80)
        .map(|k| k as f64)
        .map(|r| (r, (h0 - (r - dx_flat) * slope).clamp(0.0, h0)))
        .collect();
    let p1 = Panel::new("radial thickness profile at the end", "r [m]", "h [m]")
        .with(Series::new("released", init, COLORS[0], Style::Line))
        .with(Series::new("lawine (mean over rings)", prof.clone(), COLORS[1], Style::Dashed));
    let mut p2 = Panel::new("maximum particle speed", "t [s]", "max |u| [m/s]").with(Series::new(
        "lawine",
        umax_t.iter().map(|&(t, u)| (t, u.max(1e-12))).collect(),
        COLORS[1],
        Style::Line,
    ));
    p2.log_y = true;
    Ok(CaseOutput {
        name: "flatplane",
        records,
        figures: vec![(
            "flatplane".into(),
            Figure::new(&format!("flat plane pile, mu = {mu}, {n_particles} particles"), vec![p1, p2], 2),
        )],
        details: json!({"mesh_m": csz, "delta_th_m": delta_th, "n_particles": n_particles, "steps": sim.step, "t_end_s": sim.t,
                        "wall_s": r4(wall_s), "centre_start": [c0.0, c0.1], "centre_end": [c1.0, c1.1],
                        "flank_slope": flank_slope, "radial_profile": prof}),
    })
}

pub const FP_UMAX_THRESHOLD: f64 = 1e-6;
pub const FP_DRIFT_THRESHOLD: f64 = 0.1;
pub const FP_ANISO_THRESHOLD: f64 = 0.01;
/// the flanks at rest may not be steeper than friction holds (slope / mu)
pub const FP_SLOPE_THRESHOLD: f64 = 1.05;

// -------------------------------------------------------------- rotation

/// Release rectangle (world corners) at angle `theta_deg` around the bowl centre.
fn rotated_release(c: (f64, f64), r0: f64, half_radial: f64, half_tangential: f64, theta_deg: f64) -> Vec<(f64, f64)> {
    let (s, co) = theta_deg.to_radians().sin_cos();
    [
        (-half_radial, -half_tangential),
        (half_radial, -half_tangential),
        (half_radial, half_tangential),
        (-half_radial, half_tangential),
    ]
    .iter()
    .map(|&(a, b)| {
        let (u, v) = (r0 + a, b);
        (c.0 + u * co - v * s, c.1 + u * s + v * co)
    })
    .collect()
}

/// Rotation: the same release at 0, 120 and 225 deg in a bowl; results
/// rotated back must coincide (footprint IoU; runout of the mass-averaged
/// path). com1DFA's set-up: Coulomb mu = 0.45, no lateral pressure, no
/// curvature terms, run to rest.
pub fn rotation(level: Level) -> Result<CaseOutput, CaseError> {
    let mu = 0.45;
    let csz = match level {
        Level::Fast => 10.0,
        Level::Full => 5.0,
    };
    let size = 1000.0;
    let dem = topo::bowl(size, csz, 250.0, 500.0);
    let g = dem.geom.clone();
    let c = (size / 2.0, size / 2.0);
    let (r0, hr, ht) = (380.0, 20.0, 60.0);
    let p = energy_line_params(csz, mu);
    let angles = [0.0, 120.0, 225.0];
    let mut runs = Vec::new();
    let start = Instant::now();
    for &th in &angles {
        let corners = rotated_release(c, r0, hr, ht, th);
        let mut rel = vec![0.0; g.len()];
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let (x, y) = g.centre(i, j);
                let (dx, dy) = (x - c.0, y - c.1);
                let (s, co) = th.to_radians().sin_cos();
                let (u, v) = (dx * co + dy * s - r0, -dx * s + dy * co);
                if u.abs() <= hr + csz && v.abs() <= ht + csz {
                    rel[g.idx(i, j)] = 1.0;
                }
            }
        }
        let mut sc = Scenario::null(Mesh::new(&dem), rel, p.clone());
        sc.release_polygons = Some(vec![polygon(&corners)]);
        let mut sim = Simulation::new(sc)?;
        let path = mass_path(&mut sim, 2.0, p.t_end);
        let e = energyline::analyse(&path, mu, p.grav_acc, 4.0 * csz);
        runs.push((th, sim.fields.pft.clone(), e, sim.particles.len(), path));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let thr = 0.1;
    let s_thr = match level {
        Level::Fast => ROT_S_THRESHOLD_FAST,
        Level::Full => ROT_S_THRESHOLD,
    };
    let (nc, nr) = (g.ncols, g.nrows);
    let reference = &runs[0].1;
    let mut records = Vec::new();
    let mut details = Vec::new();
    let e0 = runs[0].2;
    for (th, pft, e, n, _) in runs.iter().skip(1) {
        // rotate back: the cell p of the reference corresponds to R(theta) p in this run
        let (s, co) = th.to_radians().sin_cos();
        let (mut inter, mut uni) = (0usize, 0usize);
        for j in 0..nr {
            for i in 0..nc {
                let (x, y) = ((i as f64) * csz - c.0, (j as f64) * csz - c.1);
                let (qx, qy) = (c.0 + x * co - y * s, c.1 + x * s + y * co);
                let b = sample(nc, nr, csz, pft, qx, qy) > thr;
                let a = reference[j * nc + i] > thr;
                inter += (a && b) as usize;
                uni += (a || b) as usize;
            }
        }
        let iou = if uni > 0 { inter as f64 / uni as f64 } else { 0.0 };
        records.push(Record::at_least(
            "rotation",
            &format!("footprint_iou_{th}_vs_0"),
            iou,
            ROT_IOU_THRESHOLD,
            None,
        ));
        if let (Some(a), Some(b)) = (e0, e) {
            records.push(Record::new(
                "rotation",
                &format!("runout_s_diff_{th}_vs_0_m"),
                b.s_end - a.s_end,
                Some(s_thr),
                None,
            ));
            records.push(Record::new(
                "rotation",
                &format!("runout_angle_diff_{th}_vs_0_deg"),
                b.runout_angle_deg - a.runout_angle_deg,
                Some(ROT_ANGLE_THRESHOLD),
                None,
            ));
        } else {
            records.push(Record::new(
                "rotation",
                &format!("runout_s_diff_{th}_vs_0_m"),
                f64::NAN,
                Some(s_thr),
                None,
            ));
        }
        details.push(json!({"angle_deg": th, "n_particles": n, "iou": iou, "energy_line": e}));
    }
    if let Some(a) = e0 {
        records.push(Record::new(
            "rotation",
            "runout_angle_error_0_deg",
            a.runout_angle_error,
            Some(ROT_ANGLE_THRESHOLD),
            None,
        ));
    }
    // plot: mass-averaged paths, rotated back, in the bowl plane
    let mut p1 = Panel::new("mass-averaged paths rotated back to 0 deg", "x [m]", "y [m]");
    let mut p2 = Panel::new("profiles of the mass-averaged paths", "s [m]", "z [m]");
    for (k, (th, _, _, _, path)) in runs.iter().enumerate() {
        let (s, co) = (-th.to_radians()).sin_cos();
        let pts = path
            .iter()
            .map(|q| {
                let (x, y) = (q.x - c.0, q.y - c.1);
                (x * co - y * s, x * s + y * co)
            })
            .collect();
        let st = if k == 0 { Style::Line } else { Style::Dashed };
        p1.series.push(Series::new(&format!("{th} deg"), pts, COLORS[k], st));
        p2.series.push(Series::new(
            &format!("{th} deg"),
            path.iter().map(|q| (q.s, q.z)).collect(),
            COLORS[k],
            st,
        ));
    }
    Ok(CaseOutput {
        name: "rotation",
        records,
        figures: vec![(
            "rotation".into(),
            Figure::new(&format!("rotation test in a bowl, mesh {csz} m, mu = {mu}"), vec![p1, p2], 2),
        )],
        details: json!({"mesh_m": csz, "footprint_pft_threshold_m": thr, "wall_s": r4(wall_s),
                        "reference_energy_line": e0, "rotated": details}),
    })
}

pub const ROT_IOU_THRESHOLD: f64 = 0.9;
pub const ROT_S_THRESHOLD: f64 = 1.0;
/// on the 10 m mesh of the fast variant
pub const ROT_S_THRESHOLD_FAST: f64 = 5.0;
pub const ROT_ANGLE_THRESHOLD: f64 = 0.01;

/// Relative errors over time: rows of (t, h L2, h Lmax, hu L2, hu Lmax).
fn error_panel(title: &str, rows: &[[f64; 5]]) -> Panel {
    let series = |i: usize| rows.iter().map(|r| (r[0], r[i])).collect();
    Panel::new(title, "t [s]", "error [-]")
        .with(Series::new("h L2", series(1), COLORS[1], Style::Line))
        .with(Series::new("h Lmax", series(2), COLORS[1], Style::Dashed))
        .with(Series::new("hu L2", series(3), COLORS[2], Style::Line))
        .with(Series::new("hu Lmax", series(4), COLORS[2], Style::Dashed))
}

/// Energy-line set-up (docs/verification.md): Coulomb friction, no lateral pressure, no
/// viscosity, no curvature terms, MPPKR particles, run to rest; also used by the rotation case.
fn energy_line_params(csz: f64, mu: f64) -> Params {
    Params {
        sph_option: 0,
        visc_option: 0,
        curv_acc_in_friction: 0,
        curv_acc_in_tangent: 0,
        curv_acc_in_gradient: 0,
        mass_per_particle_method: MassPerParticleMethod::MPPKR,
        mesh_cell_size: csz,
        sph_kernel_radius: csz,
        t_end: 400.0,
        ..coulomb(mu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anisotropy_tells_a_square_from_a_disc() {
        let n = 200;
        let (mut xs, mut ys, mut xd, mut yd) = (vec![], vec![], vec![], vec![]);
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64 - 99.5, j as f64 - 99.5);
                xs.push(x);
                ys.push(y);
                if x.hypot(y) < 100.0 {
                    xd.push(x);
                    yd.push(y);
                }
            }
        }
        let sq = four_fold_anisotropy(&xs, &ys, (0.0, 0.0));
        let di = four_fold_anisotropy(&xd, &yd, (0.0, 0.0));
        assert!(sq > 0.04, "square {sq}");
        assert!(di < 0.005, "disc {di}");
    }

    #[test]
    fn rotated_release_keeps_its_shape() {
        let a = rotated_release((0.0, 0.0), 100.0, 10.0, 30.0, 0.0);
        let b = rotated_release((0.0, 0.0), 100.0, 10.0, 30.0, 90.0);
        for (p, q) in a.iter().zip(&b) {
            assert!((q.0 + p.1).abs() < 1e-9 && (q.1 - p.0).abs() < 1e-9);
        }
    }
}
