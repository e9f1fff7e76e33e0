//! Resistance areas (forest, model.md §4.6): the drag and the detrainment demand of one
//! particle in a resistance cell ([`drag_and_detrainment`], called by the forces), and the
//! forest update after the field update ([`Simulation::update_forest`]): a forest hit by
//! flow too fast or too thick is destroyed for the rest of the run. The detrained mass is
//! applied with the entrainment (`entrainment.rs`).

use crate::ctx::StepCtx;
use crate::state::Simulation;
use lawine_terrain::norm;

/// Resistance and detrainment (§4.6, the default model with thresholds) of a particle of
/// mass `m` \[kg\], basal area `area` \[m2\] and speed `um` [m/s] in cell `cell` of the
/// resistance cells `rc`: adds the drag to the friction factor `ff` and returns the
/// detrained mass (<= 0) \[kg\]. Without detrainment the resistance acts at every speed and
/// thickness, as in com1DFA.
#[inline(always)]
pub(crate) fn drag_and_detrainment(ctx: &StepCtx, rc: &[bool], cell: usize, m: f64, area: f64, um: f64, ff: &mut f64) -> f64 {
    let (p, fields, dt) = (ctx.p, ctx.fields, ctx.dt);
    let rho = p.rho;
    let mut dm_det = 0.0;
    if rc[cell] && !p.detrainment {
        if p.explicit_friction == 1 {
            *ff += rho * area * p.c_res_h * um * um;
        } else {
            *ff += rho * area * p.c_res_h * um;
        }
    } else if rc[cell] {
        let fv = norm(fields.v_at(cell));
        let ftc = fields.ft_at(cell);
        let destroyed = fv > p.forest_v_max || ftc > p.forest_th_max;
        if !destroyed {
            if fv <= p.forest_v_min || ftc <= p.forest_th_min {
                if p.detrainment && um > 0.0 {
                    dm_det = (-p.det_k / um * dt * area).max(-m);
                }
            } else if p.explicit_friction == 1 {
                *ff += rho * area * p.c_res_h * um * um;
            } else {
                *ff += rho * area * p.c_res_h * um;
            }
        }
    }
    dm_det
}

impl Simulation {
    /// The forest update after the field update: a forest hit by flow faster than
    /// `forest_v_max` or thicker than `forest_th_max` is destroyed for the rest of the run
    /// (com1DFA removes it from the resistance raster); only with detrainment, as com1DFA
    /// updates the forest only then.
    pub(crate) fn update_forest(&mut self) {
        if let Some(rc) = self.res_cells.as_mut().filter(|_| self.params.detrainment) {
            let (vmax, thmax) = (self.params.forest_v_max, self.params.forest_th_max);
            let f = &self.fields;
            for c in f.covered_cells() {
                if rc[c] && (norm(f.v_at(c)) > vmax || f.ft_at(c) > thmax) {
                    rc[c] = false;
                }
            }
        }
    }
}
