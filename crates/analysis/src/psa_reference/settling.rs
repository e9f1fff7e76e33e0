//! A uniform cloud at rest on flat ground losing its snow by settling
//! (docs/psa.md, verification set-up 3).
//!
//! With `D = w_s S / h` and no other source, `dS/dt = -w_s S / h` and
//! `dM/dt = -w_s S / h`, so the air column `h_a = (M - S)/rho_a` \[m\] stays
//! constant and `h = h_a + S/rho_i`. Separating the variables gives the exact
//! implicit solution
//!
//! ```text
//! h_a ln(S/S0) + (S - S0)/rho_i = -w_s t
//! ```
//!
//! solved for `S` \[kg/m2\] by Newton's method in `y = ln(S/S0)` with a
//! bisection safeguard (the left side is increasing and convex in `y`). The
//! plain exponential `S0 exp(-w_s t / h0)` ignores the shrinking of the
//! ice volume and is off by about 1e-3 relative for the default numbers.

use super::{RHO_AIR, RHO_ICE};

/// The settling cloud: initial state and settling velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settling {
    /// initial cloud height `h0` \[m\]
    pub h0: f64,
    /// initial excess density `drho0` \[kg/m3\]
    pub delta_rho0: f64,
    /// settling velocity `w_s` \[m/s\] (`psa_settling_velocity`)
    pub w_s: f64,
    /// ambient air density `rho_a` \[kg/m3\]
    pub rho_a: f64,
    /// ice density `rho_i` \[kg/m3\]
    pub rho_i: f64,
}

impl Default for Settling {
    /// h0 = 50 m, drho0 = 2 kg/m3, w_s = 0.3 m/s, rho_a = 1, rho_i = 917 kg/m3.
    fn default() -> Self {
        Settling {
            h0: 50.0,
            delta_rho0: 2.0,
            w_s: 0.3,
            rho_a: RHO_AIR,
            rho_i: RHO_ICE,
        }
    }
}

impl Settling {
    /// Initial suspended snow `S0 = drho0 h0 / (1 - rho_a/rho_i)` \[kg/m2\].
    pub fn s0(&self) -> f64 {
        self.delta_rho0 * self.h0 / (1.0 - self.rho_a / self.rho_i)
    }

    /// Initial mixture mass `M0 = rho_a h_a + S0` \[kg/m2\].
    pub fn m0(&self) -> f64 {
        self.rho_a * self.h_air() + self.s0()
    }

    /// Height of the air column `h_a = h0 - S0/rho_i` \[m\] (constant in time).
    pub fn h_air(&self) -> f64 {
        self.h0 - self.s0() / self.rho_i
    }

    /// Suspended snow `S(t)` \[kg/m2\] at time `t` \[s\] (t <= 0: `S0`), the root
    /// of `h_a ln(S/S0) + (S - S0)/rho_i + w_s t = 0` to 1e-14 relative.
    pub fn s_at(&self, t: f64) -> f64 {
        let s0 = self.s0();
        let ha = self.h_air();
        assert!(ha > 0.0, "settling: the cloud must contain air (h_a = {ha} m)");
        if t <= 0.0 || self.w_s == 0.0 {
            return s0;
        }
        let wt = self.w_s * t;
        let c = s0 / self.rho_i;
        // f(y) = h_a y + c (e^y - 1) + w_s t, increasing and convex in y = ln(S/S0)
        let f = |y: f64| ha * y + c * y.exp_m1() + wt;
        // bracket: h <= h0 gives S <= S0 exp(-w_s t/h0); h >= h_a gives S >= S0 exp(-w_s t/h_a)
        let (mut lo, mut hi) = (-wt / ha, -wt / self.h0);
        let mut y = hi;
        for _ in 0..200 {
            let fy = f(y);
            if fy > 0.0 {
                hi = y;
            } else {
                lo = y;
            }
            let mut yn = y - fy / (ha + c * y.exp());
            if !(yn > lo && yn < hi) {
                yn = 0.5 * (lo + hi);
            }
            let done = (yn - y).abs() <= 1e-15 * (1.0 + y.abs()) || hi - lo <= 1e-15 * (1.0 + y.abs());
            y = yn;
            if done {
                break;
            }
        }
        s0 * y.exp()
    }

    /// Cloud height `h(t) = h_a + S(t)/rho_i` \[m\].
    pub fn h_at(&self, t: f64) -> f64 {
        self.h_air() + self.s_at(t) / self.rho_i
    }

    /// Mixture mass `M(t) = rho_a h_a + S(t)` \[kg/m2\].
    pub fn m_at(&self, t: f64) -> f64 {
        self.rho_a * self.h_air() + self.s_at(t)
    }

    /// Excess density `drho(t) = S (1 - rho_a/rho_i) / h` \[kg/m3\].
    pub fn delta_rho_at(&self, t: f64) -> f64 {
        self.s_at(t) * (1.0 - self.rho_a / self.rho_i) / self.h_at(t)
    }

    /// Settled snow `S0 - S(t)` \[kg/m2\] (what goes to the deposit raster).
    pub fn deposit_at(&self, t: f64) -> f64 {
        self.s0() - self.s_at(t)
    }

    /// The plain exponential `S0 exp(-w_s t / h0)` \[kg/m2\] (constant height;
    /// an approximation, for comparison only).
    pub fn s_exponential(&self, t: f64) -> f64 {
        self.s0() * (-self.w_s * t.max(0.0) / self.h0).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RK4 on dS/dt = -w_s S / (h_a + S/rho_i) with `n` steps to `t`.
    fn rk4(p: &Settling, t: f64, n: usize) -> f64 {
        let ha = p.h_air();
        let rhs = |s: f64| -p.w_s * s / (ha + s / p.rho_i);
        let dt = t / n as f64;
        let mut s = p.s0();
        for _ in 0..n {
            let k1 = rhs(s);
            let k2 = rhs(s + 0.5 * dt * k1);
            let k3 = rhs(s + 0.5 * dt * k2);
            let k4 = rhs(s + dt * k3);
            s += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        s
    }

    #[test]
    fn initial_state_is_consistent() {
        let p = Settling::default();
        assert!((p.h_at(0.0) - p.h0).abs() < 1e-12);
        assert!((p.delta_rho_at(0.0) - p.delta_rho0).abs() < 1e-13);
        // h = (M - S)/rho_a + S/rho_i holds at any time
        let t = 300.0;
        let h = (p.m_at(t) - p.s_at(t)) / p.rho_a + p.s_at(t) / p.rho_i;
        assert!((h - p.h_at(t)).abs() < 1e-12);
    }

    #[test]
    fn exact_relation_holds_and_matches_rk4() {
        let p = Settling::default();
        for &t in &[1.0, 10.0, 100.0, 500.0, 2000.0] {
            let s = p.s_at(t);
            let res = p.h_air() * (s / p.s0()).ln() + (s - p.s0()) / p.rho_i + p.w_s * t;
            assert!(res.abs() < 1e-12 * p.h0, "residual at {t}: {res}");
            let r = rk4(&p, t, 20_000);
            assert!((s - r).abs() < 1e-11 * s, "t = {t}: implicit {s} vs RK4 {r}");
        }
    }

    #[test]
    fn plain_exponential_is_off_by_about_1e_3() {
        let p = Settling::default();
        // t = 250 s: tau = w_s t / h0 = 1.5
        let t = 250.0;
        let (s, e) = (p.s_at(t), p.s_exponential(t));
        let rel = (e - s) / s;
        // the shrinking height makes the exact decay faster: S < exponential
        assert!(rel > 1e-3 && rel < 2e-3, "relative difference {rel}");
        // first order in delta = S0/rho_i: ln(e/s) = (delta/h0) (tau - 1 + exp(-tau))
        let (delta, tau) = (p.s0() / p.rho_i, p.w_s * t / p.h0);
        let estimate = delta / p.h0 * (tau - 1.0 + (-tau).exp());
        assert!((rel / estimate - 1.0).abs() < 0.01, "{rel} vs first-order {estimate}");
    }

    #[test]
    fn pure_air_column_limit_and_monotonicity() {
        // rho_i -> infinity: exactly exponential with h_a = h0
        let p = Settling {
            rho_i: 1e30,
            ..Settling::default()
        };
        let t = 250.0;
        assert!((p.s_at(t) - p.s_exponential(t)).abs() < 1e-13 * p.s_exponential(t));
        let q = Settling::default();
        let mut prev = q.s0();
        for k in 1..50 {
            let s = q.s_at(k as f64 * 40.0);
            assert!(s < prev && s > 0.0);
            prev = s;
        }
        assert!((q.deposit_at(t) + q.s_at(t) - q.s0()).abs() < 1e-12 * q.s0());
    }
}
