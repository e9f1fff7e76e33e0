//! Particle initialisation from a release thickness field (model.md §3).

use crate::params::{MassPerParticleMethod, Params, PartDistribution};
use crate::particles::Particles;
use geo::MultiPolygon;
use lawine_terrain::{polygon, Mesh};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;

/// Result of the initialisation.
pub struct Initialised {
    /// the particles placed in the release cells
    pub particles: Particles,
    /// the target mass per particle \[kg\]
    pub mass_per_part: f64,
    /// release volume `sum(A_cell h)` over release cells \[m3\]
    pub release_volume: f64,
    /// true release area `sum(A_cell)` \[m2\]
    pub release_area: f64,
    /// number of release cells
    pub release_cells: usize,
}

/// Mass per particle for the configured method (com1DFA `getPartInitMethod`).
pub fn mass_per_particle(p: &Params, csz: f64, max_th: f64) -> (f64, f64) {
    let ds = csz.min(p.kernel_radius());
    match p.mass_per_particle_method {
        MassPerParticleMethod::MPPDIR => (p.mass_per_part, 0.0),
        MassPerParticleMethod::MPPDH => (p.rho * ds * ds * p.delta_th, 0.0),
        MassPerParticleMethod::MPPKR => {
            let nppk = (p.n_ppk0 * (ds / p.sph_kr0).powf(p.a_ppk)).round().max(1.0);
            (p.rho * std::f64::consts::PI * ds * ds * max_th / nppk, nppk)
        }
    }
}

/// The most particles one simulation may create: 50 million (about 10 GB at ~200 B each).
pub const MAX_PARTICLES: f64 = 5e7;

/// About how many particles [`place_particles`] creates for `thickness` (the expected count,
/// before the ring of cells around polygons and the split of heavy cells): checked against
/// [`MAX_PARTICLES`] before any is placed, so that no input can make the count overflow.
pub fn particle_estimate(mesh: &Mesh, thickness: &[f64], p: &Params) -> f64 {
    let csz = mesh.csz;
    let max_th = thickness.iter().copied().filter(|h| h.is_finite()).fold(0.0, f64::max);
    let (mpp, nppk) = mass_per_particle(p, csz, max_th);
    thickness
        .iter()
        .zip(&mesh.area)
        .filter(|(h, _)| h.is_finite() && **h > 0.0)
        .map(|(&h, &a)| {
            let n = if p.mass_per_particle_method == MassPerParticleMethod::MPPKR {
                nppk * a / (std::f64::consts::PI * csz * csz)
            } else {
                p.rho * a * h / mpp
            };
            n.max(1.0)
        })
        .sum()
}

/// Place particles in every cell with `thickness > 0` (slope-normal \[m\]).
/// With `polygons` (world coordinates) particles outside all of them (by
/// more than `threshold_point_in_poly`) are dropped, as com1DFA does, so the
/// released mass follows the polygon outline rather than the cell squares.
pub fn place_particles(
    mesh: &Mesh,
    thickness: &[f64],
    polygons: Option<&[MultiPolygon<f64>]>,
    p: &Params,
    first_id: u32,
    seed_offset: u64,
) -> Initialised {
    let csz = mesh.csz;
    let max_th = thickness.iter().copied().fold(0.0, f64::max);
    let (mpp, nppk) = mass_per_particle(p, csz, max_th);
    let mut rng = Pcg64::seed_from_u64(p.seed.wrapping_add(seed_offset));
    let mut parts = Particles::default();
    let mut vol = 0.0;
    let mut area = 0.0;
    let mut cells = 0;
    let mut id = first_id;
    // With polygons, com1DFA places particles in every cell within sqrt(2) cells of
    // the outline and keeps those inside it, so the released mass follows the outline,
    // not the cell squares: here the ring of cells around the release cells gets the
    // largest neighbouring thickness, and the polygon test below drops what is outside.
    let ring = polygons.is_some();
    let placed: Vec<f64> = if ring {
        let (nc, nr) = (mesh.ncols, mesh.nrows);
        let mut v = thickness.to_vec();
        debug_assert_eq!(v.len(), nc * nr);
        // rows side by side (each cell reads `thickness` only)
        v.par_chunks_mut(nc).enumerate().for_each(|(j, row)| {
            for i in 0..nc {
                let c = j * nc + i;
                if thickness[c] > 0.0 {
                    continue;
                }
                let mut hmax: f64 = 0.0;
                for dj in -1i64..=1 {
                    for di in -1i64..=1 {
                        let (ii, jj) = (i as i64 + di, j as i64 + dj);
                        if ii >= 0 && jj >= 0 && (ii as usize) < nc && (jj as usize) < nr {
                            let h = thickness[jj as usize * nc + ii as usize];
                            if h.is_finite() {
                                hmax = hmax.max(h);
                            }
                        }
                    }
                }
                row[i] = hmax;
            }
        });
        v
    } else {
        thickness.to_vec()
    };
    for j in 0..mesh.nrows {
        for i in 0..mesh.ncols {
            let c = j * mesh.ncols + i;
            let h = placed[c];
            if h <= 0.0 || !h.is_finite() {
                continue;
            }
            let a = mesh.area[c];
            if thickness[c] > 0.0 {
                cells += 1;
                vol += a * h;
                area += a;
            }
            let mcell = p.rho * a * h;
            let mut pos: Vec<(f64, f64)> = Vec::new();
            match p.init_part_dist_type {
                PartDistribution::Random => {
                    let nf = if p.mass_per_particle_method == MassPerParticleMethod::MPPKR {
                        nppk * a / (std::f64::consts::PI * csz * csz)
                    } else {
                        mcell / mpp
                    };
                    let mut n = nf.floor() as usize;
                    if rng.random::<f64>() < nf - n as f64 {
                        n += 1;
                    }
                    n = n.max(1);
                    if mcell / n as f64 / mpp >= p.threshold_mass_split {
                        n += 1;
                    }
                    for _ in 0..n {
                        let rx: f64 = rng.random();
                        let ry: f64 = rng.random();
                        pos.push((csz * (rx - 0.5 + i as f64), csz * (ry - 0.5 + j as f64)));
                    }
                }
                PartDistribution::Uniform | PartDistribution::Semirandom => {
                    let n1 = ((mcell / mpp).sqrt().ceil() as usize).max(1);
                    let d = csz / n1 as f64;
                    for a_ in 0..n1 {
                        for b_ in 0..n1 {
                            let mut px = csz * (i as f64 - 0.5) + d * (b_ as f64 + 0.5);
                            let mut py = csz * (j as f64 - 0.5) + d * (a_ as f64 + 0.5);
                            if p.init_part_dist_type == PartDistribution::Semirandom {
                                px += (rng.random::<f64>() - 0.5) * d;
                                py += (rng.random::<f64>() - 0.5) * d;
                            }
                            pos.push((px, py));
                        }
                    }
                }
            }
            let mp = mcell / pos.len() as f64;
            let np_cell = pos.len() as f64;
            for (px, py) in pos {
                if let Some(polys) = polygons {
                    let (xw, yw) = (px + mesh.xll, py + mesh.yll);
                    if !polys.iter().any(|poly| polygon::point_in(poly, xw, yw, p.threshold_point_in_poly)) {
                        continue;
                    }
                }
                let Some(s) = mesh.valid_stencil(px, py) else { continue };
                // MPPKR (com1DFA): m = rho * A_part * h(x), with the release thickness
                // interpolated at the particle, so a varying release is resolved inside a cell
                let m = if p.mass_per_particle_method == MassPerParticleMethod::MPPKR {
                    let hp = s.scalar(mesh.ncols, &placed);
                    p.rho * (a / np_cell) * hp
                } else {
                    mp
                };
                if m <= 0.0 {
                    continue;
                }
                parts.push(px, py, mesh.elevation(&s), m, h, id);
                id += 1;
            }
        }
    }
    // with polygons the released volume is what the particles carry (com1DFA)
    if ring {
        vol = parts.total_mass() / p.rho;
    }
    Initialised {
        particles: parts,
        mass_per_part: mpp,
        release_volume: vol,
        release_area: area,
        release_cells: cells,
    }
}
