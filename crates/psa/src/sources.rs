//! The source terms of a cloud sub-step (docs/model.md §7.2), applied cell by cell after the
//! transport (operator splitting), in this order: air entrainment (Parker et al. 1987),
//! settling (integrated exactly), basal and top drag (implicit: relaxes the velocity towards
//! the bed's without overshooting), then the dry rule. The injection from the dense flow is
//! added once per dense step by [`crate::cloud::Cloud::step`].

use crate::grid::CloudGrid;
use crate::hyperbolic::Cell;
use crate::params::PsaParams;

/// The coefficients the sources need, from [`PsaParams`] and gravity.
#[derive(Clone, Copy, Debug)]
pub struct Coeffs {
    /// ambient air density \[kg/m³\]
    pub rho_a: f64,
    /// ice density \[kg/m³\]
    pub rho_i: f64,
    /// 1 - rho_a / rho_i
    pub k: f64,
    /// gravity \[m/s²\]
    pub g: f64,
    /// e_w at Ri = 0 \[-\]
    pub ew_max: f64,
    /// settling velocity \[m/s\]
    pub ws: f64,
    /// drag coefficients: over the dense flow, over bare ground, at the top \[-\]
    pub cd_dense: f64,
    /// bare ground
    pub cd_ground: f64,
    /// top
    pub cd_top: f64,
    /// dry rule: minimum excess density \[kg/m³\] and height \[m\]
    pub rho_min: f64,
    /// minimum height
    pub h_min: f64,
}

impl Coeffs {
    /// From the parameters.
    pub fn new(p: &PsaParams, g: f64) -> Self {
        Coeffs {
            rho_a: p.psa_rho_air,
            rho_i: p.psa_rho_ice,
            k: 1.0 - p.psa_rho_air / p.psa_rho_ice,
            g,
            ew_max: p.psa_ew_max,
            ws: p.psa_settling_velocity,
            cd_dense: p.psa_cd_dense,
            cd_ground: p.psa_cd_ground,
            cd_top: p.psa_cd_top,
            rho_min: p.psa_rho_min,
            h_min: p.psa_h_min,
        }
    }
}

/// What the sources of one cell moved in one sub-step \[kg/m²\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SourceSums {
    /// air entrained at the top
    pub air_entrained: f64,
    /// snow settled out (to the deposit)
    pub settled: f64,
    /// snow of emptied cells
    pub dissipated_snow: f64,
    /// mixture (air + snow) of emptied cells
    pub dissipated_mix: f64,
}

impl SourceSums {
    /// Add another's figures.
    pub fn add(&mut self, o: &SourceSums) {
        self.air_entrained += o.air_entrained;
        self.settled += o.settled;
        self.dissipated_snow += o.dissipated_snow;
        self.dissipated_mix += o.dissipated_mix;
    }
    /// Scaled by `a` (the cell area, for kg).
    pub fn scaled(&self, a: f64) -> SourceSums {
        SourceSums {
            air_entrained: self.air_entrained * a,
            settled: self.settled * a,
            dissipated_snow: self.dissipated_snow * a,
            dissipated_mix: self.dissipated_mix * a,
        }
    }
}

/// Parker et al.'s (1987) entrainment coefficient `e_w = e_max / sqrt(1 + 718 Ri^2.4)`
/// (e_max = 0.075 in their fit).
#[inline]
pub fn entrainment_coefficient(ew_max: f64, ri: f64) -> f64 {
    if ri <= 0.0 {
        return ew_max;
    }
    ew_max / (1.0 + 718.0 * ri.powf(2.4)).sqrt()
}

/// Snow left after settling for `dt` at constant air column `h_a` \[m\]: the root of
/// `h_a ln(S/S0) + (S - S0)/rho_i = -w_s dt` (exact for `dS/dt = -w_s S / h`,
/// `h = h_a + S / rho_i`), by Newton's method from the exponential guess.
pub fn settle(s0: f64, h_a: f64, rho_i: f64, ws: f64, dt: f64) -> f64 {
    if s0 <= 0.0 || ws <= 0.0 || dt <= 0.0 {
        return s0;
    }
    if h_a <= 0.0 {
        // pure ice: dS/dt = -w_s rho_i, S >= 0
        return (s0 - ws * rho_i * dt).max(0.0);
    }
    let h0 = h_a + s0 / rho_i;
    let mut s = s0 * (-ws * dt / h0).exp();
    for _ in 0..30 {
        let f = h_a * (s / s0).ln() + (s - s0) / rho_i + ws * dt;
        let d = h_a / s + 1.0 / rho_i;
        let next = (s - f / d).max(0.5 * s);
        let done = (next - s).abs() <= 1e-15 * s;
        s = next;
        if done {
            break;
        }
    }
    s
}

/// The sources of cell `k` for a sub-step `dt`; `bed` is the horizontal velocity of the dense
/// flow when it covers the cell, `fed` whether the dense flow fed the cell in this dense step
/// (exempt from the dry rule: a cloud must be able to start in a dry cell). Returns the snow
/// settled to the deposit \[kg/m²\] inside `sums`.
#[inline]
pub fn apply(c: &mut Cell, grid: &CloudGrid, k: usize, bed: Option<[f64; 2]>, fed: bool, dt: f64, co: &Coeffs, sums: &mut SourceSums) {
    let [mut m, mut s, mut px, mut py] = *c;
    if m <= 0.0 && s == 0.0 && px == 0.0 && py == 0.0 {
        return;
    }
    let h = (m - s) / co.rho_a + s / co.rho_i;
    if m > 0.0 && s >= 0.0 && h > 0.0 {
        let (u0, v0) = (px / m, py / m);
        let q2 = grid.speed_t2(k, u0, v0);
        // air entrainment at the top: mass without momentum
        if co.ew_max > 0.0 && q2 > 1e-24 {
            let q = q2.sqrt();
            let drho = s * co.k / h;
            let ri = co.g * drho * h * grid.cos_t[k] / (co.rho_a * q2);
            // per unit horizontal area: the interface is 1/cos θ larger
            let dm = co.rho_a * entrainment_coefficient(co.ew_max, ri) * q * dt / grid.cos_t[k];
            m += dm;
            sums.air_entrained += dm;
        }
        // the entrained air enters at rest: same momentum, more mass, a slower cloud
        let (u, v) = (px / m, py / m);
        // settling: snow leaves with the cloud's velocity (u unchanged)
        if co.ws > 0.0 && s > 0.0 {
            let h_a = (m - s) / co.rho_a;
            let s1 = settle(s, h_a, co.rho_i, co.ws, dt);
            let ds = s - s1;
            s = s1;
            m -= ds;
            sums.settled += ds;
        }
        // drag, implicit: u -> (u + dt k_b u_b) / (1 + dt (k_b + k_t))
        let h = (m - s) / co.rho_a + s / co.rho_i;
        let (ub, cb) = match bed {
            Some(b) => (b, co.cd_dense),
            None => ([0.0, 0.0], co.cd_ground),
        };
        let (ru, rv) = (u - ub[0], v - ub[1]);
        // stresses on the terrain-parallel interfaces, per unit horizontal area: 1/cos θ
        let ic = 1.0 / grid.cos_t[k];
        let kb = cb * grid.speed_t2(k, ru, rv).sqrt() * ic / h;
        let kt = co.rho_a * co.cd_top * grid.speed_t2(k, u, v).sqrt() * ic / m;
        let den = 1.0 + dt * (kb + kt);
        let un = (u + dt * kb * ub[0]) / den;
        let vn = (v + dt * kb * ub[1]) / den;
        px = m * un;
        py = m * vn;
        // the dry rule
        let drho = s * co.k / h;
        if fed || (h >= co.h_min && drho >= co.rho_min) {
            *c = [m, s, px, py];
            return;
        }
    }
    sums.dissipated_snow += s;
    sums.dissipated_mix += m;
    *c = [0.0; 4];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settling_meets_its_exact_relation() {
        let (s0, h_a, rho_i, ws) = (120.0, 50.0, 917.0, 0.3);
        let mut s = s0;
        for _ in 0..100 {
            s = settle(s, h_a, rho_i, ws, 0.5);
        }
        let lhs = h_a * (s / s0).ln() + (s - s0) / rho_i;
        assert!((lhs + ws * 50.0).abs() < 1e-10, "{lhs}");
        // the plain exponential differs
        let expo = s0 * (-ws * 50.0 / (h_a + s0 / rho_i)).exp();
        assert!((expo - s).abs() / s > 1e-4);
    }

    #[test]
    fn entrainment_coefficient_is_parkers() {
        assert_eq!(entrainment_coefficient(0.075, 0.0), 0.075);
        let e = entrainment_coefficient(0.075, 1.0);
        assert!((e - 0.075 / 719f64.sqrt()).abs() < 1e-15);
        assert!(entrainment_coefficient(0.075, 10.0) < entrainment_coefficient(0.075, 0.5));
    }

    #[test]
    fn entrained_air_enters_at_rest() {
        use lawine_terrain::GridGeom;
        let grid = CloudGrid::new(GridGeom::new(3, 3, 0.0, 0.0, 10.0), &[0.0; 9], 9.81);
        let p = PsaParams {
            psa_settling_velocity: 0.0,
            psa_cd_ground: 0.0,
            psa_cd_top: 0.0,
            ..PsaParams::default()
        };
        let co = Coeffs::new(&p, 9.81);
        // 10 m of cloud at 0.5 kg/m3, 5 m/s: Ri is small, the top entrains air
        let (h, drho, u) = (10.0, 0.05, 5.0);
        let (m, sn) = ((co.rho_a + drho) * h, drho * h / co.k);
        let mut c = [m, sn, m * u, 0.0];
        let mut sums = SourceSums::default();
        apply(&mut c, &grid, 4, None, false, 0.1, &co, &mut sums);
        assert!(sums.air_entrained > 0.0);
        assert!((c[0] - (m + sums.air_entrained)).abs() < 1e-12);
        // momentum unchanged, so the velocity drops by the mass ratio
        assert!((c[2] - m * u).abs() < 1e-12 * m * u, "{} vs {}", c[2], m * u);
        assert!(c[2] / c[0] < u);
    }
}
