//! Step 10 of the time step (model.md §4.10): the particles counting-sorted by neighbour
//! cell and permuted, and the fields (thickness, velocity, pressure, peaks) scattered from
//! them; the thickness at the particles interpolated back when someone reads it.

use crate::awake::join_awake;
use crate::ctx::MIN_LEN;
use crate::results::FieldPartTimes;
use crate::state::Simulation;
use rayon::prelude::*;
use std::time::Instant;

impl Simulation {
    /// Re-sort the particles by neighbour cell and update the fields. The
    /// scatter runs in the order before the sort (the last sort's, changed only
    /// by the moves of one step, so its bands are still nearly disjoint), at the
    /// same time as the sort; the cells are finished while the particles are
    /// permuted. On one thread the same work runs one part after the other, with
    /// the same sums. Returns the time of each part, on the thread that ran it.
    pub(crate) fn sort_and_update_fields(&mut self) -> FieldPartTimes {
        // travel angle (for pta) only when asked for: it costs an atan per particle
        let travel = self.params.travel_angle;
        if travel {
            let pp = &self.particles;
            let extra = pp.len().saturating_sub(self.ta.len());
            crate::grow::reserve(&mut self.ta, extra);
            (0..pp.len())
                .into_par_iter()
                .with_min_len(MIN_LEN)
                .map(|k| {
                    if pp.s_xy[k] > 0.0 {
                        ((pp.z0(k) - pp.z[k]) / pp.s_xy[k]).atan().to_degrees()
                    } else {
                        0.0
                    }
                })
                .collect_into_vec(&mut self.ta);
        }
        let ta = travel.then_some(&self.ta[..]);
        let (mesh, rho, avx512) = (&self.mesh, self.params.rho, self.avx512);
        self.fields.begin(mesh, &self.particles, &self.grid);
        let (grid, perm, fields, scratch) = (&mut self.grid, &mut self.perm, &mut self.fields, &mut self.scratch);
        // the sort, then the arrays the scatter does not read permuted, beside the scatter
        // (`h` is not permuted: it is interpolated again before it is read, `h_fresh`)
        let (cols, mut cold) = self.particles.split_for_scatter();
        let since = |t: Instant| t.elapsed().as_secs_f64();
        let ((t_sort, t_cold), t_scatter) = join_awake(
            || {
                let t = Instant::now();
                // half the threads: the scatter runs beside it (two threads: the serial sort)
                grid.sort_with(cols.x, cols.y, perm, scratch.free_u32(), rayon::current_num_threads() / 2);
                let t_sort = since(t);
                let t = Instant::now();
                cold.permute(perm, scratch);
                (t_sort, since(t))
            },
            || {
                let t = Instant::now();
                fields.accumulate(mesh, cols, ta, avx512);
                since(t)
            },
        );
        let (particles, scratch, perm, fields) = (&mut self.particles, &mut self.scratch, &self.perm, &mut self.fields);
        // the rest of the permutation beside the finishing of the cells; on two threads that
        // share a cache the permuting one then finishes rows from the far end (the finishing
        // takes about three times as long)
        let permute = || {
            let t = Instant::now();
            particles.permute_scatter_cols(perm, scratch);
            since(t)
        };
        let (t_hot, t_finish) = fields.finish_cells_beside(mesh, rho, avx512, permute);
        // the thickness at the particles comes with the next forces pass (or `refresh_particle_h`)
        self.h_fresh = false;
        FieldPartTimes {
            sort: t_sort,
            permute_cold: t_cold,
            scatter: t_scatter,
            permute_hot: t_hot,
            finish: t_finish,
        }
    }

    /// Interpolate the flow thickness of the current fields at the particles
    /// into `particles.h`, unless it is there already. The time step leaves
    /// `h` at the positions of the last forces pass (before the move): call
    /// this before reading `particles.h` between steps.
    pub fn refresh_particle_h(&mut self) {
        if !self.h_fresh {
            self.fields.particle_h(&self.mesh, &mut self.particles);
            self.h_fresh = true;
        }
    }
}
