//! Exact solution of the dam break on a rough incline with Coulomb
//! friction (Faccanoni & Mangeney 2012, Test 2, case 1.2; the form of
//! AvaFrame's `damBreak`). Coordinates along the slope, `x = 0` at the
//! dam, material `h = h0` behind it at rest at t = 0, dry bed ahead:
//!
//! ```text
//! g_z = g cos(phi), m0 = g_z (tan(phi) - tan(delta)), c0 = sqrt(g_z h0)
//! x <= (m0 t/2 - c0) t:             h = h0, u = m0 t
//! ... < x <= (2 c0 + m0 t/2) t:     h = (2 c0 - x/t + m0 t/2)^2 / (9 g_z),
//!                                   u = 2/3 (c0 + x/t + m0 t)
//! beyond:                           h = 0
//! ```
//!
//! The rarefaction from the back wall of a finite release is not part of
//! the solution; errors are evaluated ahead of [`DamBreak::x_middle`].

/// The dam-break set-up: incline, friction, thickness behind the dam, gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamBreak {
    /// slope angle phi \[deg\]
    pub slope_deg: f64,
    /// Coulomb friction angle delta \[deg\]
    pub friction_deg: f64,
    /// thickness behind the dam \[m\]
    pub h0: f64,
    /// gravity \[m/s2\]
    pub g: f64,
}

impl Default for DamBreak {
    /// docs/verification.md: 22 deg slope, 21 deg friction, 1 m.
    fn default() -> Self {
        DamBreak {
            slope_deg: 22.0,
            friction_deg: 21.0,
            h0: 1.0,
            g: 9.81,
        }
    }
}

impl DamBreak {
    fn gz(&self) -> f64 {
        self.g * self.slope_deg.to_radians().cos()
    }
    /// constant acceleration of gravity minus friction along the slope \[m/s2\]
    pub fn m0(&self) -> f64 {
        self.gz() * (self.slope_deg.to_radians().tan() - self.friction_deg.to_radians().tan())
    }
    /// wave speed behind the dam \[m/s\]
    pub fn c0(&self) -> f64 {
        (self.gz() * self.h0).sqrt()
    }

    /// (h \[m\], u \[m/s\]) at slope coordinate `x` \[m\] and time `t` \[s\].
    pub fn h_u(&self, x: f64, t: f64) -> (f64, f64) {
        let (m0, c0, gz) = (self.m0(), self.c0(), self.gz());
        if t <= 0.0 {
            return if x <= 0.0 { (self.h0, 0.0) } else { (0.0, 0.0) };
        }
        let x1 = (m0 * t / 2.0 - c0) * t;
        let x2 = (2.0 * c0 + m0 * t / 2.0) * t;
        if x <= x1 {
            (self.h0, m0 * t)
        } else if x <= x2 {
            let h = (2.0 * c0 - x / t + m0 * t / 2.0).powi(2) / (9.0 * gz);
            (h, 2.0 / 3.0 * (c0 + x / t + m0 * t))
        } else {
            (0.0, 0.0)
        }
    }

    /// Front position (slope coordinate) \[m\].
    pub fn front(&self, t: f64) -> f64 {
        (2.0 * self.c0() + self.m0() * t / 2.0) * t
    }

    /// Start of the comparison domain (slope coordinate) for a release whose
    /// back wall is at `x_back` (< 0): AvaFrame's `xMiddle`, a third of the way
    /// from the back-wall rarefaction's head to the dam rarefaction's tail.
    pub fn x_middle(&self, t: f64, x_back: f64) -> f64 {
        let (m0, c0) = (self.m0(), self.c0());
        let back_head = x_back + (m0 * t / 2.0 + c0) * t;
        let tail = (m0 * t / 2.0 - c0) * t;
        (2.0 * back_head + tail) / 3.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_ahead_of_the_tail_is_conserved_and_profile_is_continuous() {
        let d = DamBreak::default();
        let t = 5.0;
        // continuity at both ends of the rarefaction
        let x1 = (d.m0() * t / 2.0 - d.c0()) * t;
        let (ha, ua) = d.h_u(x1 - 1e-9, t);
        let (hb, ub) = d.h_u(x1 + 1e-9, t);
        assert!((ha - hb).abs() < 1e-6 && (ua - ub).abs() < 1e-6);
        assert!(d.h_u(d.front(t) - 1e-9, t).0 < 1e-12);
        // volume: the material that left x < x0 (moving frame) fills the rarefaction
        // in the frame falling with m0 t^2/2 the dam region is the classical Ritter fan
        let shift = d.m0() * t * t / 2.0;
        let n = 200_000;
        let (a, b) = (-200.0, d.front(t) + 1.0);
        let dx = (b - a) / n as f64;
        let vol: f64 = (0..n).map(|k| d.h_u(a + (k as f64 + 0.5) * dx, t).0 * dx).sum();
        // exact: h0 * (shift - a) (material from a to the moving dam position)
        assert!((vol - d.h0 * (shift - a)).abs() < 1e-3, "volume {vol} vs {}", d.h0 * (shift - a));
        assert!(d.h_u(0.0, 0.0).0 == 1.0 && d.h_u(1.0, 0.0).0 == 0.0);
    }
}
