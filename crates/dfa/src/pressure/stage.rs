//! Step 7 on its own (model.md §4.7): the lateral pressure force of every particle, added
//! to the forces, in the two-pass step with sphOption 3 (with mass exchange the pressure reads
//! the masses after entrainment and detrainment; sphOption 3 reads the f64 positions, so it
//! cannot run inside the position pass as the other options do, `position.rs`). The one-pass
//! step computes the same force per block inside its pass (`one_pass.rs`).

use super::particle::pressure_ctx;
use crate::ctx::MIN_LEN;
use crate::state::Simulation;
use rayon::prelude::*;

impl Simulation {
    /// Step 7: the lateral pressure force per particle, added to the forces in `pass.fo`.
    pub(crate) fn stage_pressure(&mut self) {
        let pp = &self.particles;
        let pc = pressure_ctx!(self, [&pp.x, &pp.y, &pp.z, &pp.m], f64);
        let (x, y, m, mesh) = (&pp.x, &pp.y, &pp.m, &self.mesh);
        let (ux, uy, uz) = (&pp.ux, &pp.uy, &pp.uz);
        // the pressure stage runs on its own only with mass exchange, so `g3` is there
        let (f, g3) = (&mut self.pass.fo, &self.pass.g3);
        f[..pp.len()].par_iter_mut().enumerate().with_min_len(MIN_LEN).for_each(|(k, fo)| {
            // the unit normal at the particle (sphOption 3 reads it; as the forces pass has it)
            let nrm = mesh.stencil(x[k], y[k]).map(|s| mesh.normal(&s)).unwrap_or([0.0; 3]);
            let fs = pc.at(k, [x[k], y[k], m[k]], nrm, [ux[k], uy[k], uz[k]], g3[k]);
            for c in 0..3 {
                fo.f[c] += fs[c];
            }
        });
    }
}
