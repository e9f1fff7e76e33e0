//! Mass exchange between the flow and the ground (model.md §4.5-4.6): the entrainment
//! demand of one particle ([`demand`], called by the forces), and steps 5-6 of the
//! two-pass step, [`Simulation::apply_mass_exchange`]: the demands limited by the snow the
//! cells hold, the entrained and detrained mass applied to the particles with their
//! momentum conserved.

use crate::ctx::PassForces;
use crate::params::Params;
use crate::state::Simulation;

/// Entrainment demand (§4.5) \[kg\] of a particle of basal area `area` \[m2\], basal shear
/// stress `tau` \[Pa\] and speed `um` [m/s] in a cell with `q` > 0 [kg/m2] of entrainable
/// snow, over the time step `dt` \[s\]: erosion (`ent_ero_energy` > 0) or ploughing. Limited
/// later by what the cell holds ([`Simulation::apply_mass_exchange`]).
#[inline(always)]
pub(crate) fn demand(p: &Params, q: f64, area: f64, tau: f64, um: f64, dt: f64) -> f64 {
    if p.ent_ero_energy > 0.0 {
        area * tau * um * dt / p.ent_ero_energy
    } else {
        q * area.sqrt() * um * dt
    }
}

impl Simulation {
    /// Entrainment and detrainment of this step, from the demands the forces pass left
    /// ([`crate::ctx::DemandSink`]): scales the entrainment demand of all particles in a cell
    /// so that together they never take more than the cell holds, updates masses and momentum
    /// (conserved: `u <- u m/(m+dm)`) and the forces, and returns (entrained, detrained) \[kg\].
    pub(crate) fn apply_mass_exchange(&mut self) -> (f64, f64) {
        let mut ent = 0.0;
        let mut det = 0.0;
        let (ent_shear, ent_def) = (self.params.ent_shear_resistance, self.params.ent_def_resistance);
        let (rho, dep_min, vel_min) = (self.params.rho, self.params.dep_min, self.params.vel_mag_min);
        let n = self.particles.len();
        let ([d_ent, d_det], cell, list) = self.scratch.free_f64x2_u32x2(n);
        let PassForces { fo, .. } = &mut self.pass;
        if let Some(em) = self.ent_mass.as_mut() {
            let area = &self.mesh.area;
            // the particles that demand, in particle order (in a free buffer of the permutation):
            // in real runs a few percent or less (avaHelixChannel ent: 0.4 % of the
            // particle-steps), so the loops below visit only them
            // (only in the chunks where the forces pass saw a demand)
            let ch = crate::ctx::FORCE_CHUNK;
            debug_assert_eq!(self.ent_chunks.len(), n.div_ceil(ch));
            let mut nt = 0;
            for (c, _) in self.ent_chunks.iter().enumerate().filter(|(_, &t)| t) {
                for k in c * ch..((c + 1) * ch).min(n) {
                    if d_ent[k] > 0.0 {
                        list[nt] = k as u32;
                        nt += 1;
                    }
                }
            }
            let takers = &list[..nt];
            debug_assert!(takers.iter().copied().eq((0..n as u32).filter(|&k| d_ent[k as usize] > 0.0)));
            // each cell's demand summed in particle order, in a raster of zeros kept between steps
            // (no sort)
            let acc = &mut self.ent_demand;
            if acc.len() != em.len() {
                acc.clear();
                acc.resize(em.len(), 0.0);
            }
            for &k in takers.iter() {
                let k = k as usize;
                acc[cell[k] as usize] += d_ent[k];
            }
            // each cell's demand limited to what it holds (at its first demanding particle the
            // cell's scale replaces its sum, negated: a sum is > 0, a scale's negation <= 0), the
            // demands scaled in place
            for &k in takers.iter() {
                let k = k as usize;
                let c = cell[k] as usize;
                if acc[c] > 0.0 {
                    let d = acc[c];
                    let avail = em[c] * area[c];
                    let scale = if d >= avail {
                        em[c] = 0.0;
                        avail / d
                    } else {
                        em[c] = (avail - d) / area[c];
                        1.0
                    };
                    acc[c] = -scale;
                }
                d_ent[k] *= -acc[c];
            }
            let pp = &mut self.particles;
            for &k in takers.iter() {
                let k = k as usize;
                // the raster back to zeros (a -0.0 left adds as 0.0); only the takers' cells
                // were touched
                acc[cell[k] as usize] = 0.0;
                // (a demand scaled to exactly zero, an underflow, takes nothing)
                if d_ent[k] > 0.0 {
                    let dm = d_ent[k];
                    let m = pp.m[k];
                    let mut u = [pp.ux[k], pp.uy[k], pp.uz[k]];
                    for c in 0..3 {
                        u[c] *= m / (m + dm);
                        // gravity acts on the grown mass
                        fo[k].f[c] *= (m + dm) / m;
                    }
                    // optional energy spent breaking and compacting the entrained snow
                    if ent_shear > 0.0 || ent_def > 0.0 {
                        let area_p = m / (rho * pp.h[k].max(dep_min));
                        let de = area_p * ent_shear + dm * ent_def;
                        let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
                        let dis = (1.0 - de / (0.5 * (m + dm) * (u2 + vel_min))).max(0.0);
                        for c in 0..3 {
                            u[c] *= dis;
                        }
                    }
                    (pp.ux[k], pp.uy[k], pp.uz[k]) = (u[0], u[1], u[2]);
                    pp.m[k] = m + dm;
                    ent += dm;
                }
            }
        }
        if self.res_cells.is_some() {
            let pp = &mut self.particles;
            for k in 0..n {
                if d_det[k] < 0.0 {
                    let m = pp.m[k];
                    let dm = d_det[k].max(-m);
                    let mn = m + dm;
                    // the rest keeps its velocity; forces scale with its mass
                    if mn > 0.0 {
                        for c in 0..3 {
                            fo[k].f[c] *= mn / m;
                        }
                        fo[k].ff *= mn / m;
                    }
                    pp.m[k] = mn;
                    det += dm;
                    // detrained mass left in the cell (dmDet field, kg; negative = lost by the flow)
                    self.fields.dm_det[cell[k] as usize] += dm;
                }
            }
        }
        self.mass_entrained += ent;
        self.mass_detrained += det;
        (ent, det)
    }
}
