//! Helpers shared by the verification set-ups: terrain and release
//! builders, the Coulomb parameter sets, time stepping to a given time, the
//! mass-averaged path and the error-over-time panel.

use crate::energyline::{self, PathPoint};
use crate::plot::{Panel, Series, Style, COLORS};
use geo::{Coord, LineString, MultiPolygon, Polygon};
use lawine_dfa::params::{FrictionModel, MassPerParticleMethod};
use lawine_dfa::{Params, Simulation};
use lawine_terrain::{GridGeom, Raster};

/// Plane descending in +x by `slope_deg`, world coordinates of the
/// lower-left cell centre (x0, y0), covering [x0, x1] x [y0, y1].
pub(super) fn plane_dem(x0: f64, x1: f64, y0: f64, y1: f64, csz: f64, slope_deg: f64) -> Raster<f64> {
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

pub(super) fn polygon(pts: &[(f64, f64)]) -> MultiPolygon<f64> {
    let mut cs: Vec<Coord<f64>> = pts.iter().map(|&(x, y)| Coord { x, y }).collect();
    cs.push(cs[0]);
    MultiPolygon(vec![Polygon::new(LineString(cs), vec![])])
}

/// Cells whose square touches the polygon's bounding box (grown by one
/// cell) get `th`; the polygon then clips the particles (com1DFA does the
/// same with release polygons), so the release edge is exact on any grid.
pub(super) fn release_in_box(g: &GridGeom, x0: f64, x1: f64, y0: f64, y1: f64, th: f64) -> Vec<f64> {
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

pub(super) fn dt_of(p: &Params) -> f64 {
    if p.cfl_time_stepping {
        p.c_max * p.mesh_cell_size.min(p.kernel_radius())
    } else {
        p.dt
    }
}

/// Advance until `t` (within half a step). Returns false if the run ended first.
pub(super) fn advance_to(sim: &mut Simulation, t: f64, dt: f64) -> bool {
    while sim.t < t - 0.5 * dt {
        if sim.advance().is_some() {
            return sim.t >= t - 0.5 * dt;
        }
    }
    true
}

pub(super) fn coulomb(mu: f64) -> Params {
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

pub(super) fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// Mass-averaged path of a run to rest, sampled every `every_s` seconds
/// (com1DFA saves particles every 2 s) and at the end. World coordinates.
pub(super) fn mass_path(sim: &mut Simulation, every_s: f64, t_max: f64) -> Vec<PathPoint> {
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

/// Relative errors over time: rows of (t, h L2, h Lmax, hu L2, hu Lmax).
pub(super) fn error_panel(title: &str, rows: &[[f64; 5]]) -> Panel {
    let series = |i: usize| rows.iter().map(|r| (r[0], r[i])).collect();
    Panel::new(title, "t [s]", "error [-]")
        .with(Series::new("h L2", series(1), COLORS[1], Style::Line))
        .with(Series::new("h Lmax", series(2), COLORS[1], Style::Dashed))
        .with(Series::new("hu L2", series(3), COLORS[2], Style::Line))
        .with(Series::new("hu Lmax", series(4), COLORS[2], Style::Dashed))
}

/// Energy-line set-up (docs/verification.md): Coulomb friction, no lateral pressure, no
/// viscosity, no curvature terms, MPPKR particles, run to rest; also used by the rotation case.
pub(super) fn energy_line_params(csz: f64, mu: f64) -> Params {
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

/// The plain shallow-water cloud of the powder-snow set-ups: no entrainment, settling or
/// drag, no dry rule (`psa_h_min = psa_rho_min = 0`).
pub(super) fn psa_inviscid() -> lawine_psa::PsaParams {
    lawine_psa::PsaParams::inviscid()
}

/// Advance a cloud without forcing to `t_end` [s] in steps of `dt` [s] (the last one shorter).
pub(super) fn psa_run_to(cloud: &mut lawine_psa::Cloud, t_end: f64, dt: f64) {
    let f = lawine_psa::Forcing::new(cloud.grid.nx, cloud.grid.ny);
    while cloud.t < t_end - 1e-9 {
        cloud.step(dt.min(t_end - cloud.t), &f);
    }
}

/// A flat cloud grid of `nx` x `ny` cells of `dx` [m], lower-left cell centre (x0, y0), g = 9.81.
pub(super) fn psa_flat_grid(nx: usize, ny: usize, x0: f64, y0: f64, dx: f64) -> lawine_psa::CloudGrid {
    let geom = GridGeom::new(nx, ny, x0, y0, dx);
    lawine_psa::CloudGrid::new(geom, &vec![100.0; nx * ny], 9.81)
}
