//! Ritter's dam break for the shallow-water equations with reduced gravity
//! (docs/psa.md, verification set-up 1).
//!
//! A heavy layer of constant density on flat ground, no entrainment,
//! suspension, settling or drag: the cloud equations reduce exactly to the
//! shallow-water equations with `g' = g drho / rho` (`rho = rho_a + drho`).
//! Dam at `x = 0`, `h = h0` at rest for `x < 0` at t = 0, dry for `x > 0`:
//!
//! ```text
//! c0 = sqrt(g' h0)
//! x <= -c0 t:            h = h0,                         u = 0
//! -c0 t < x <= 2 c0 t:   h = (2 c0 - x/t)^2 / (9 g'),    u = 2/3 (c0 + x/t)
//! x > 2 c0 t:            h = 0,                          u = 0
//! ```
//!
//! x \[m\], t \[s\], h \[m\], u \[m/s\].

/// Ritter's solution for an initial depth `h0` behind the dam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ritter {
    /// depth behind the dam \[m\]
    pub h0: f64,
    /// reduced gravity `g' = g drho / rho` \[m/s2\]
    pub g_reduced: f64,
}

impl Ritter {
    /// The dam break of a cloud of excess density `delta_rho` \[kg/m3\] in air
    /// of density `rho_a` \[kg/m3\]: `g' = g drho / (rho_a + drho)`, `g` \[m/s2\].
    pub fn from_cloud(h0: f64, delta_rho: f64, rho_a: f64, g: f64) -> Self {
        Ritter {
            h0,
            g_reduced: g * delta_rho / (rho_a + delta_rho),
        }
    }

    /// Wave speed of the undisturbed layer `c0 = sqrt(g' h0)` \[m/s\].
    pub fn c0(&self) -> f64 {
        (self.g_reduced * self.h0).sqrt()
    }

    /// (h \[m\], u \[m/s\]) at position `x` \[m\] and time `t` \[s\] (t <= 0: the
    /// initial state).
    pub fn h_u(&self, x: f64, t: f64) -> (f64, f64) {
        if t <= 0.0 {
            return if x <= 0.0 { (self.h0, 0.0) } else { (0.0, 0.0) };
        }
        let c0 = self.c0();
        let xi = x / t;
        if xi <= -c0 {
            (self.h0, 0.0)
        } else if xi <= 2.0 * c0 {
            ((2.0 * c0 - xi).powi(2) / (9.0 * self.g_reduced), 2.0 / 3.0 * (c0 + xi))
        } else {
            (0.0, 0.0)
        }
    }

    /// Front position `2 c0 t` \[m\] at time `t` \[s\].
    pub fn front(&self, t: f64) -> f64 {
        2.0 * self.c0() * t.max(0.0)
    }

    /// Position of the rarefaction's tail `-c0 t` \[m\] at time `t` \[s\].
    pub fn tail(&self, t: f64) -> f64 {
        -self.c0() * t.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ritter() -> Ritter {
        // docs/psa.md set-up 1: h0 = 20 m, a cloud of 2 kg/m3 excess density
        Ritter::from_cloud(20.0, 2.0, 1.0, 9.81)
    }

    #[test]
    fn reduced_gravity_and_wave_speed() {
        let r = ritter();
        assert!((r.g_reduced - 9.81 * 2.0 / 3.0).abs() < 1e-14);
        assert!((r.c0() - (9.81 * 2.0 / 3.0 * 20.0f64).sqrt()).abs() < 1e-14);
    }

    #[test]
    fn profile_is_continuous_at_both_edges() {
        let r = ritter();
        let t = 7.0;
        let eps = 1e-9;
        let (x1, x2) = (r.tail(t), r.front(t));
        let (ha, ua) = r.h_u(x1 - eps, t);
        let (hb, ub) = r.h_u(x1 + eps, t);
        assert_eq!((ha, ua), (r.h0, 0.0));
        assert!((hb - r.h0).abs() < 1e-8 && ub.abs() < 1e-8, "tail: {hb} {ub}");
        let (hc, _) = r.h_u(x2 - eps, t);
        assert!(hc.abs() < 1e-12, "front: {hc}");
        assert_eq!(r.h_u(x2 + eps, t), (0.0, 0.0));
        // at the dam the depth is 4/9 h0 and the speed 2/3 c0 for all t > 0
        let (h, u) = r.h_u(0.0, t);
        assert!((h - 4.0 / 9.0 * r.h0).abs() < 1e-12 && (u - 2.0 / 3.0 * r.c0()).abs() < 1e-12);
    }

    #[test]
    fn mass_is_conserved_by_quadrature() {
        let r = ritter();
        let t = 7.0;
        let l = 2.0 * r.c0() * t; // L > c0 t
        let (a, b) = (-l, r.front(t));
        // composite Simpson on the fan (smooth) plus the exact plateau
        let n = 20_000;
        let (f0, f1) = (r.tail(t), b);
        let dx = (f1 - f0) / n as f64;
        let mut s = r.h_u(f0, t).0 + r.h_u(f1, t).0;
        for k in 1..n {
            let w = if k % 2 == 1 { 4.0 } else { 2.0 };
            s += w * r.h_u(f0 + k as f64 * dx, t).0;
        }
        let vol = s * dx / 3.0 + r.h0 * (f0 - a);
        assert!((vol - r.h0 * l).abs() < 1e-9 * r.h0 * l, "volume {vol} vs {}", r.h0 * l);
        // the momentum of the fan: d/dt int h u dx = (1/2) g' h0^2 (wall force)
        let mut m = 0.0;
        for k in 1..n {
            let w = if k % 2 == 1 { 4.0 } else { 2.0 };
            let (h, u) = r.h_u(f0 + k as f64 * dx, t);
            m += w * h * u;
        }
        let mom = m * dx / 3.0;
        let exact = 0.5 * r.g_reduced * r.h0 * r.h0 * t;
        assert!((mom - exact).abs() < 1e-9 * exact, "momentum {mom} vs {exact}");
    }

    #[test]
    fn fan_satisfies_the_shallow_water_equations() {
        // central differences of h_t + (h u)_x and (h u)_t + (h u^2 + g' h^2/2)_x
        let r = ritter();
        let (t, d) = (5.0, 1e-4);
        for &x in &[-10.0, 0.0, 15.0, 40.0] {
            let q = |x: f64, t: f64| {
                let (h, u) = r.h_u(x, t);
                (h, h * u, h * u * u + 0.5 * r.g_reduced * h * h)
            };
            let ht = (q(x, t + d).0 - q(x, t - d).0) / (2.0 * d);
            let hux = (q(x + d, t).1 - q(x - d, t).1) / (2.0 * d);
            let hut = (q(x, t + d).1 - q(x, t - d).1) / (2.0 * d);
            let fx = (q(x + d, t).2 - q(x - d, t).2) / (2.0 * d);
            assert!((ht + hux).abs() < 1e-5, "mass residual at {x}: {}", ht + hux);
            assert!((hut + fx).abs() < 1e-4, "momentum residual at {x}: {}", hut + fx);
        }
    }
}
