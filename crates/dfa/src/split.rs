//! Step 9 of the time step (model.md §4.9): particle splitting (splitOption 0, before the
//! field update: only particles that grew by entrainment exceed the threshold) and
//! splitting with merging (splitOption 1, after the field update: it needs the current
//! neighbour grid and thickness), keeping the particle count per kernel disc in bounds.

use crate::particles::Particles;
use crate::state::Simulation;
use lawine_terrain::normalize;

impl Simulation {
    /// Step 9 before the field update (splitOption 0, with entrainment only): splits the
    /// particles that grew too heavy ([`Simulation::split_particles`]).
    pub(crate) fn stage_split(&mut self) {
        if self.params.split_option == 0 && self.ent_mass.is_some() {
            self.split_particles();
        }
    }

    /// Step 9 after the field update (splitOption 1): splits and merges
    /// ([`Simulation::split_merge`]); returns whether anything changed (the fields must then
    /// be updated again).
    pub(crate) fn stage_split_merge(&mut self) -> bool {
        self.params.split_option == 1 && self.split_merge()
    }

    /// Particles per kernel disc the run aims at (nPPK): MPPKR's target, else
    /// the initial density `n pi r_k^2 / A_total` (com1DFA).
    pub(crate) fn nppk(&self) -> f64 {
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
    pub(crate) fn split_merge(&mut self) -> bool {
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

    /// Split particles heavier than `threshold_mass_split x massPerPart`
    /// into two halves placed `dist_split_part x r_part` ahead and behind
    /// along the velocity (model.md §4.9, `splitOption 0`).
    pub(crate) fn split_particles(&mut self) {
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
    }
}
