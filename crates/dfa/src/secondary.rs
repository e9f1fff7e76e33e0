//! Secondary release (model.md §2): an area is released, as new particles, when the flow
//! reaches it; after the position update and before the field update.

use crate::init::place_particles;
use crate::results::SecondaryEvent;
use crate::state::Simulation;

impl Simulation {
    /// The secondary release stage: releases the areas the flow reached
    /// ([`Simulation::release_secondary`]).
    pub(crate) fn stage_secondary(&mut self) {
        if !self.secondary.is_empty() {
            self.release_secondary();
        }
    }

    /// Release every secondary area that has flow (FT > 0) in one of its cells.
    pub(crate) fn release_secondary(&mut self) {
        let mut k = 0;
        while k < self.secondary.len() {
            let hit = self.secondary_trigger[k].iter().any(|&c| self.fields.ft_at(c) > 0.0);
            if !hit {
                k += 1;
                continue;
            }
            let s = self.secondary.remove(k);
            self.secondary_trigger.remove(k);
            let mut th = vec![0.0; self.mesh.ncols * self.mesh.nrows];
            for &c in &s.cells {
                th[c] = s.thickness;
            }
            let polys = s.polygon.clone().map(|p| vec![p]);
            let seed_offset = 1 + self.secondary_events.len() as u64;
            let init = place_particles(&self.mesh, &th, polys.as_deref(), &self.params, self.next_id, seed_offset);
            let np = init.particles.len();
            self.next_id += np as u32;
            let mass = init.particles.total_mass();
            let src = init.particles;
            let pp = &mut self.particles;
            for q in 0..np {
                pp.push(src.x[q], src.y[q], src.z[q], src.m[q], src.h[q], src.id[q]);
            }
            self.mass_secondary += mass;
            self.secondary_events.push(SecondaryEvent {
                name: s.name.clone(),
                t: self.t,
                mass_kg: mass,
                particles: np,
            });
        }
    }
}
