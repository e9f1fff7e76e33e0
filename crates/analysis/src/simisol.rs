//! Similarity solution for a parabolic cap of granular material gliding
//! down an inclined plane with Coulomb friction (Hutter, Siegel, Savage &
//! Nohguchi 1993, Acta Mech. 100; the form AvaFrame's `simiSolTest` uses).
//!
//! Dimensionless time `t = t_s / T` with `T = sqrt(L_x / g)`. The shape
//! functions `g(t)` (along slope) and `f(t)` (across) obey
//!
//! ```text
//! g'' = 2 B / (g^2 f)
//! f'' = 2 D / (g f^2) - C f' / ((A - C) t)
//! A = sin(zeta), B = eps_x cos(zeta) K_x, C = cos(zeta) tan(delta),
//! D = eps_y^2 / eps_x cos(zeta) K_y, eps = H / L
//! ```
//!
//! with `g(0) = f(0) = 1`, `g'(0) = f'(0) = 0`. Near t = 0 the friction term
//! is singular; for `t < t1 = 0.1` the early-time expansion
//! `g = 1 + B t^2`, `f = 1 + D E t^2` (`E = (A - C)/A`) is used, then RK4.
//! The fields (x along the slope, y across, both \[m\]; h slope-normal):
//!
//! ```text
//! xi = x/L_x - (A - C) t^2 / 2
//! h  = H / (f g) (1 - (xi/g)^2 - (y/(L_y f))^2)      (0 outside)
//! u  = sqrt(g L_x) ((A - C) t + xi g'/g)             (along slope)
//! v  = sqrt(g L_y) y/L_y f'/f                        (across)
//! ```
//!
//! The earth-pressure coefficients are 1 (`flagEarth = False`).

/// Parameters of the similarity solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimiParams {
    /// plane inclination zeta \[deg\]
    pub slope_deg: f64,
    /// bed friction angle delta \[deg\] (`mu = tan(delta)`)
    pub bed_friction_deg: f64,
    /// semi-axes of the release ellipse along and across the slope \[m\]
    pub lx: f64,
    /// semi-axis of the release ellipse across the slope \[m\]
    pub ly: f64,
    /// centre thickness of the release \[m\]
    pub h0: f64,
    /// gravity \[m/s2\]
    pub g: f64,
    /// earth-pressure coefficients (1 = isotropic, com1DFA `flagEarth = False`)
    pub kx: f64,
    /// earth-pressure coefficient across the slope [-]
    pub ky: f64,
}

impl Default for SimiParams {
    /// docs/verification.md: 35 deg plane, 25 deg friction, 80 m semi-axes, 4 m.
    fn default() -> Self {
        SimiParams {
            slope_deg: 35.0,
            bed_friction_deg: 25.0,
            lx: 80.0,
            ly: 80.0,
            h0: 4.0,
            g: 9.81,
            kx: 1.0,
            ky: 1.0,
        }
    }
}

/// The integrated solution up to some end time.
#[derive(Clone, Debug)]
pub struct SimiSolution {
    /// the set-up the solution is of
    pub p: SimiParams,
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    e: f64,
    /// time scale T \[s\]
    pub t_scale: f64,
    /// dimensionless times and states (g, g', f, f')
    ts: Vec<f64>,
    ys: Vec<[f64; 4]>,
}

const T1: f64 = 0.1;
const DT: f64 = 1e-4;

impl SimiSolution {
    /// Integrate to `t_end_s` seconds. Panics if the material would not
    /// slide (`tan(delta) >= tan(zeta)`): a programming error in the set-up.
    pub fn new(p: SimiParams, t_end_s: f64) -> Self {
        let zeta = p.slope_deg.to_radians();
        let delta = p.bed_friction_deg.to_radians();
        let a = zeta.sin();
        let c = zeta.cos() * delta.tan();
        assert!(a > c, "similarity solution needs a slope steeper than the friction angle");
        let eps_x = p.h0 / p.lx;
        let eps_y = p.h0 / p.ly;
        let b = eps_x * zeta.cos() * p.kx;
        let d = eps_y * eps_y / eps_x * zeta.cos() * p.ky;
        let e = (a - c) / a;
        let t_scale = (p.lx / p.g).sqrt();
        let mut s = SimiSolution {
            p,
            a,
            b,
            c,
            d,
            e,
            t_scale,
            ts: Vec::new(),
            ys: Vec::new(),
        };
        let t_end = (t_end_s / t_scale).max(T1) + DT;
        let mut t = T1;
        let mut y = s.early(T1);
        s.ts.push(t);
        s.ys.push(y);
        while t < t_end {
            y = s.rk4(t, y, DT);
            t += DT;
            s.ts.push(t);
            s.ys.push(y);
        }
        s
    }

    fn early(&self, t: f64) -> [f64; 4] {
        let (b, de) = (self.b, self.d * self.e);
        [1.0 + b * t * t, 2.0 * b * t, 1.0 + de * t * t, 2.0 * de * t]
    }

    fn rhs(&self, t: f64, y: [f64; 4]) -> [f64; 4] {
        let (g, gp, f, fp) = (y[0], y[1], y[2], y[3]);
        let uc = (self.a - self.c) * t;
        [gp, 2.0 * self.b / (g * g * f), fp, 2.0 * self.d / (g * f * f) - self.c * fp / uc]
    }

    fn rk4(&self, t: f64, y: [f64; 4], h: f64) -> [f64; 4] {
        let add = |y: [f64; 4], k: [f64; 4], s: f64| [y[0] + s * k[0], y[1] + s * k[1], y[2] + s * k[2], y[3] + s * k[3]];
        let k1 = self.rhs(t, y);
        let k2 = self.rhs(t + h / 2.0, add(y, k1, h / 2.0));
        let k3 = self.rhs(t + h / 2.0, add(y, k2, h / 2.0));
        let k4 = self.rhs(t + h, add(y, k3, h));
        let mut o = y;
        for i in 0..4 {
            o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        o
    }

    /// (g, g', f, f') at `t_s` seconds (dimensionless derivatives).
    pub fn state(&self, t_s: f64) -> [f64; 4] {
        let t = t_s / self.t_scale;
        if t <= T1 {
            return self.early(t.max(0.0));
        }
        let k = (((t - T1) / DT).floor() as usize).min(self.ts.len() - 1);
        // one RK4 step from the stored point just before t lands exactly on t
        self.rk4(self.ts[k], self.ys[k], t - self.ts[k])
    }

    /// A - C: the dimensionless acceleration of the centre.
    pub fn a_minus_c(&self) -> f64 {
        self.a - self.c
    }

    /// The time \[s\] at which AvaFrame 2.1's `simiSolTest` takes this solution
    /// when it compares a field labelled `t_s`: it stores the solution every
    /// 0.01 s (early-time expansion from 0 to `t1 T`, then the ODE from `t1 T`
    /// on: `mainSimilaritySol`, simiSolTest.py:91-94, 107-108, 395-396) and
    /// takes the first stored time `>= t_s` (`np.searchsorted`,
    /// simiSolTest.py:795), i.e. up to 0.01 s after `t_s`.
    pub fn com1dfa_sample_time(&self, t_s: f64) -> f64 {
        const STEP: f64 = 0.01;
        const TOL: f64 = 1e-9;
        let t1 = T1 * self.t_scale;
        if t_s <= 0.0 {
            0.0
        } else if t_s <= t1 {
            ((t_s / STEP - TOL).ceil() * STEP).min(t1)
        } else {
            t1 + ((t_s - t1) / STEP - TOL).ceil() * STEP
        }
    }

    /// Position of the centre along the slope \[m\] at `t_s`.
    pub fn x_centre(&self, t_s: f64) -> f64 {
        let t = t_s / self.t_scale;
        self.p.lx * (self.a - self.c) / 2.0 * t * t
    }

    /// Flow thickness (slope-normal) \[m\] at slope coordinates (x, y) \[m\].
    pub fn h(&self, st: &[f64; 4], t_s: f64, x: f64, y: f64) -> f64 {
        let t = t_s / self.t_scale;
        let (g, f) = (st[0], st[2]);
        let xi = x / self.p.lx - (self.a - self.c) / 2.0 * t * t;
        let eta = y / self.p.ly;
        let h = self.p.h0 / (f * g) * (1.0 - (xi / g).powi(2) - (eta / f).powi(2));
        h.max(0.0)
    }

    /// Velocity along and across the slope \[m/s\] at slope coordinates (x, y).
    pub fn velocity(&self, st: &[f64; 4], t_s: f64, x: f64, y: f64) -> (f64, f64) {
        let t = t_s / self.t_scale;
        let (g, gp, f, fp) = (st[0], st[1], st[2], st[3]);
        let xi = x / self.p.lx - (self.a - self.c) / 2.0 * t * t;
        let u = (self.p.g * self.p.lx).sqrt() * ((self.a - self.c) * t + xi * gp / g);
        let v = (self.p.g * self.p.ly).sqrt() * (y / self.p.ly) * fp / f;
        (u, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn early_and_integrated_solutions_join_and_spread() {
        let s = SimiSolution::new(SimiParams::default(), 6.0);
        let t1 = T1 * s.t_scale;
        let a = s.state(t1 * 0.999_999);
        let b = s.state(t1 * 1.000_001);
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() < 1e-5, "component {i}: {} vs {}", a[i], b[i]);
        }
        // the cap spreads in both directions and accelerates along the slope
        let st = s.state(5.0);
        assert!(st[0] > 1.05 && st[1] > 0.0 && st[2] > 1.0);
        // centre of mass at t = 5 s: L_x (A - C)/2 t^2
        let xc = s.x_centre(5.0);
        assert!((xc - 80.0 * s.a_minus_c() / 2.0 * (5.0 / s.t_scale).powi(2)).abs() < 1e-9);
        assert!(xc > 20.0 && xc < 30.0, "xc {xc}");
        // velocity at the centre is (A - C) t sqrt(g L)
        let (u, v) = s.velocity(&st, 5.0, xc, 0.0);
        assert!((u - s.a_minus_c() * 5.0 / s.t_scale * (9.81f64 * 80.0).sqrt()).abs() < 1e-9);
        assert_eq!(v, 0.0);
    }

    #[test]
    fn com1dfa_samples_its_solution_on_a_0_01_s_grid() {
        let s = SimiSolution::new(SimiParams::default(), 6.0);
        let t1 = T1 * s.t_scale;
        // AvaFrame 2.1 compares the 5 m run's last field (labelled 5.10 s) with 5.1056 s
        assert!((s.com1dfa_sample_time(5.1) - (t1 + 482.0 * 0.01)).abs() < 1e-12);
        assert!((s.com1dfa_sample_time(5.1) - 5.105_569).abs() < 1e-5);
        assert!((s.com1dfa_sample_time(5.04) - 5.045_569).abs() < 1e-5);
        // on a stored time it is that time; early times are 0.01 s steps up to t1 T
        assert!((s.com1dfa_sample_time(t1 + 0.03) - (t1 + 0.03)).abs() < 1e-12);
        assert!((s.com1dfa_sample_time(0.105) - 0.11).abs() < 1e-12);
        assert!((s.com1dfa_sample_time(t1 - 1e-4) - t1).abs() < 1e-12);
        assert_eq!(s.com1dfa_sample_time(0.0), 0.0);
    }

    #[test]
    fn stepping_finer_changes_nothing() {
        // the RK4 step is converged: half a step further from the stored
        // point and back agrees with the direct evaluation
        let s = SimiSolution::new(SimiParams::default(), 5.0);
        let st = s.state(4.321);
        let st2 = s.rk4(4.321 / s.t_scale, st, 0.5e-4);
        let direct = s.state(4.321 + 0.5e-4 * s.t_scale);
        for i in 0..4 {
            assert!((st2[i] - direct[i]).abs() < 1e-12);
        }
    }
}
