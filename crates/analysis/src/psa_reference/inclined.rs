//! The steady 1-D inclined gravity current of the cloud equations
//! (docs/psa.md, verification set-up 4; Ellison & Turner 1959, Britter &
//! Linden 1980, J. Fluid Mech. 99).
//!
//! A constant slope `theta`, bed `b(x) = -x tan(theta)` (x horizontal \[m\],
//! the current flows towards +x), fed at `x = 0` with the height `h0` \[m\]
//! (vertical), the horizontal velocity `u0` \[m/s\] and the excess density
//! `drho0` \[kg/m3\]; no settling, no suspension, air entrainment and ground +
//! top drag on. The steady form of *the same equations* as the cloud solver
//! (horizontal coordinates, `|u|_t = u / cos(theta)`, `g_e = g cos^2(theta)`,
//! `b_x = -tan(theta)`), with the volume flux `q = h u` \[m2/s\] and the
//! conserved `F = drho h u` \[kg/(m s)\] (buoyancy flux `B = g F / rho_a`
//! \[m3/s3\]), `rho = rho_a + F/q`:
//!
//! ```text
//! dq/dx = e_w(Ri) u / cos(theta),              Ri = g F cos^3(theta) / (rho_a u^3)
//! dJ/dx = g_e F tan(theta) / u - (rho C_b + rho_a C_t) u^2 / cos(theta)
//! J(q, u) = rho_a q u + F u + g_e F q / (2 u^2)   (M u^2 + g_e drho h^2 / 2) \[kg/s2\]
//! ```
//!
//! `(q, J)` are integrated with RK4 in x; `u` is recovered from `J` by Newton
//! on the supercritical branch (densimetric Froude number
//! `Fr^2 = rho u^2 / (g_e drho h) > 1`, the larger root). `J(u)` is convex
//! with its minimum at `Fr = 1`: when `J` falls below that minimum the
//! supercritical root is lost (a hydraulic jump) and the integration stops
//! with [`InclinedError::HydraulicJump`].
//!
//! Far downstream the current becomes self-similar: `u` constant, `q`
//! growing linearly, `drho -> 0`. Setting `du/dx = 0`, `rho = rho_a` in the
//! ODE gives, in the true speed `U = u / cos(theta)` and with
//! `C_d = C_b + C_t`,
//!
//! ```text
//! U^3 = B (sin(theta) - k e_w / 2) / (cos(theta) (e_w + C_d)),   Ri = B / U^3
//! ```
//!
//! with `k = 1` (the exact far field of the ODE, [`self_similar_flow`]) or
//! `k = 0` (pressure neglected, [`normal_flow`]). The textbook balance in
//! terrain-following coordinates `U^3 = B sin(theta) / (e_w + C_d)`
//! ([`normal_flow_classical`]) differs by the factor `cos(theta)`: the
//! spec's `E = e_w |u|_t` and `tau = rho C |u|_t u` are per unit horizontal
//! area, i.e. `cos(theta)` times the entrainment and drag per unit terrain
//! area of the classical closure (0.5 % in U at 10 deg, 4.9 % at 30 deg).

use super::{entrainment_coefficient, G, RHO_AIR};

/// Why the steady integration cannot go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InclinedError {
    /// the inlet state is not supercritical
    #[error("the inlet is not supercritical (densimetric Froude number {froude})")]
    SubcriticalInlet {
        /// inlet densimetric Froude number \[-\]
        froude: f64,
    },
    /// the momentum flux fell below its minimum over u: no supercritical root
    #[error("the supercritical root is lost (hydraulic jump) near x = {x} m")]
    HydraulicJump {
        /// horizontal position where it was detected \[m\]
        x: f64,
    },
    /// a parameter out of range
    #[error("invalid input: {0}")]
    Invalid(String),
}

/// The inclined current: slope, inlet state and closures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InclinedCurrent {
    /// slope angle theta \[deg\] (0 = flat)
    pub slope_deg: f64,
    /// inlet height (vertical) \[m\]
    pub h0: f64,
    /// inlet horizontal velocity \[m/s\]
    pub u0: f64,
    /// inlet excess density \[kg/m3\]
    pub delta_rho0: f64,
    /// ground drag coefficient `C_b` \[-\] (`psa_cd_ground`, default 0.008)
    pub c_b: f64,
    /// top drag coefficient `C_t` \[-\] (`psa_cd_top`, default 1e-4)
    pub c_t: f64,
    /// air entrainment on (`e_w` of Parker et al.) or off (`e_w = 0`)
    pub entrainment: bool,
    /// entrainment and drag per unit terrain area (1/cos θ more per unit horizontal area, as
    /// lawine's cloud has them) or, `false`, per unit horizontal area as psa.md writes them
    pub per_terrain_area: bool,
    /// ambient air density \[kg/m3\]
    pub rho_a: f64,
    /// gravity \[m/s2\]
    pub g: f64,
    /// largest RK4 step in x \[m\]
    pub dx: f64,
}

/// The steady state at one station.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InclinedStation {
    /// horizontal position \[m\]
    pub x: f64,
    /// horizontal velocity u \[m/s\]
    pub u: f64,
    /// true speed along the terrain `u / cos(theta)` \[m/s\]
    pub speed: f64,
    /// cloud height (vertical) \[m\]
    pub h: f64,
    /// excess density \[kg/m3\]
    pub delta_rho: f64,
    /// volume flux `q = h u` \[m2/s\]
    pub q: f64,
    /// momentum flux J \[kg/s2\]
    pub j: f64,
    /// Parker's bulk Richardson number \[-\]
    pub ri: f64,
    /// densimetric Froude number `u sqrt(rho / (g_e drho h))` \[-\]
    pub froude: f64,
}

/// A balanced uniform flow: speed, Richardson number and entrainment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalFlow {
    /// true speed along the terrain U \[m/s\]
    pub speed: f64,
    /// bulk Richardson number `B / U^3` \[-\]
    pub ri: f64,
    /// entrainment coefficient `e_w(Ri)` \[-\]
    pub e_w: f64,
}

impl InclinedCurrent {
    /// A current on `slope_deg` \[deg\] fed with `h0` \[m\], horizontal `u0`
    /// \[m/s\], `delta_rho0` \[kg/m3\]; default closures (C_b = 0.008,
    /// C_t = 1e-4, entrainment on), rho_a = 1 kg/m3, g = 9.81 m/s2, dx = 0.5 m.
    pub fn new(slope_deg: f64, h0: f64, u0: f64, delta_rho0: f64) -> Self {
        InclinedCurrent {
            slope_deg,
            h0,
            u0,
            delta_rho0,
            c_b: 0.008,
            c_t: 1e-4,
            entrainment: true,
            per_terrain_area: true,
            rho_a: RHO_AIR,
            g: G,
            dx: 0.5,
        }
    }

    /// A current fed with the buoyancy flux `b` \[m3/s3\] at the excess density
    /// `delta_rho0` \[kg/m3\] and the inlet true speed `speed0` \[m/s\] (default
    /// closures as [`InclinedCurrent::new`]).
    pub fn from_buoyancy_flux(slope_deg: f64, b: f64, delta_rho0: f64, speed0: f64) -> Self {
        let u0 = speed0 * slope_deg.to_radians().cos();
        let q = RHO_AIR * b / (G * delta_rho0);
        InclinedCurrent::new(slope_deg, q / u0, u0, delta_rho0)
    }

    fn cos(&self) -> f64 {
        self.slope_deg.to_radians().cos()
    }
    fn tan(&self) -> f64 {
        self.slope_deg.to_radians().tan()
    }
    /// `g_e = g cos^2(theta)` \[m/s2\].
    pub fn g_e(&self) -> f64 {
        self.g * self.cos().powi(2)
    }
    /// The conserved `F = drho0 h0 u0` \[kg/(m s)\].
    pub fn f(&self) -> f64 {
        self.delta_rho0 * self.h0 * self.u0
    }
    /// Buoyancy flux `B = g F / rho_a` \[m3/s3\].
    pub fn buoyancy_flux(&self) -> f64 {
        self.g * self.f() / self.rho_a
    }
    /// Total drag coefficient of the weak-density far field `C_b + C_t` \[-\].
    pub fn c_d(&self) -> f64 {
        self.c_b + self.c_t
    }

    /// Momentum flux `J(q, u) = rho_a q u + F u + g_e F q / (2 u^2)` \[kg/s2\]
    /// for the volume flux `q` \[m2/s\] and the horizontal velocity `u` \[m/s\].
    pub fn momentum_flux(&self, q: f64, u: f64) -> f64 {
        let f = self.f();
        (self.rho_a * q + f) * u + 0.5 * self.g_e() * f * q / (u * u)
    }

    /// Critical horizontal velocity (Fr = 1, the minimum of `J` over u) \[m/s\]
    /// for the volume flux `q` \[m2/s\].
    pub fn critical_velocity(&self, q: f64) -> f64 {
        let f = self.f();
        (self.g_e() * f * q / (self.rho_a * q + f)).cbrt()
    }

    /// The supercritical horizontal velocity u \[m/s\] with `J(q, u) = j`,
    /// Newton from above (J is convex in u) with a bisection safeguard; None
    /// when `j` is below the minimum (no supercritical root).
    pub fn velocity_from_flux(&self, q: f64, j: f64) -> Option<f64> {
        let f = self.f();
        let a = self.rho_a * q + f;
        let c = 0.5 * self.g_e() * f * q;
        let uc = self.critical_velocity(q);
        let jmin = a * uc + c / (uc * uc);
        if !(j.is_finite() && q > 0.0) || j < jmin * (1.0 - 1e-13) {
            return None;
        }
        if c == 0.0 {
            return Some(j / a);
        }
        let (mut lo, mut hi) = (uc, j / a); // J(j/a) >= j
        let mut u = hi;
        for _ in 0..200 {
            let r = a * u + c / (u * u) - j;
            if r > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let d = a - 2.0 * c / (u * u * u);
            let mut un = if d > 0.0 { u - r / d } else { f64::NAN };
            if !(un >= lo && un <= hi) {
                un = 0.5 * (lo + hi);
            }
            let done = (un - u).abs() <= 1e-15 * u || hi - lo <= 1e-15 * u;
            u = un;
            if done {
                break;
            }
        }
        Some(u)
    }

    /// The right-hand side (dq/dx, dJ/dx) at (q, J); None without a
    /// supercritical root.
    fn rhs(&self, q: f64, j: f64) -> Option<(f64, f64, f64)> {
        let u = self.velocity_from_flux(q, j)?;
        let (cos, f) = (self.cos(), self.f());
        let ri = self.g * f * cos.powi(3) / (self.rho_a * u.powi(3));
        let e = if self.entrainment { entrainment_coefficient(ri) } else { 0.0 };
        let rho = self.rho_a + f / q;
        // entrainment and drag act on the terrain-parallel interfaces: per unit horizontal area
        // they are 1/cos θ larger (lawine's model, docs/model.md §7.2); psa.md's literal form
        // without that factor is `per_terrain_area = false`
        let area = if self.per_terrain_area { 1.0 / cos } else { 1.0 };
        let dq = e * u / cos * area;
        let dj = self.g_e() * f * self.tan() / u - (rho * self.c_b + self.rho_a * self.c_t) * u * u / cos * area;
        Some((dq, dj, u))
    }

    fn station(&self, x: f64, q: f64, j: f64, u: f64) -> InclinedStation {
        let (cos, f) = (self.cos(), self.f());
        let h = q / u;
        let delta_rho = f / q;
        let rho = self.rho_a + delta_rho;
        InclinedStation {
            x,
            u,
            speed: u / cos,
            h,
            delta_rho,
            q,
            j,
            ri: self.g * f * cos.powi(3) / (self.rho_a * u.powi(3)),
            froude: u * (rho / (self.g_e() * delta_rho * h)).sqrt(),
        }
    }

    /// The steady state at the horizontal `stations` \[m\] (ascending, >= 0).
    pub fn solve(&self, stations: &[f64]) -> Result<Vec<InclinedStation>, InclinedError> {
        if !(self.h0 > 0.0 && self.u0 > 0.0 && self.delta_rho0 > 0.0 && self.dx > 0.0) {
            return Err(InclinedError::Invalid("h0, u0, delta_rho0 and dx must be > 0".into()));
        }
        if !(0.0..90.0).contains(&self.slope_deg) {
            return Err(InclinedError::Invalid(format!("slope {} deg outside [0, 90)", self.slope_deg)));
        }
        if stations.iter().any(|&s| s.is_nan() || s < 0.0) || stations.windows(2).any(|w| w[1] < w[0]) {
            return Err(InclinedError::Invalid("stations must be >= 0 and ascending".into()));
        }
        let mut q = self.h0 * self.u0;
        let mut j = self.momentum_flux(q, self.u0);
        let inlet = self.station(0.0, q, j, self.u0);
        if inlet.froude <= 1.0 {
            return Err(InclinedError::SubcriticalInlet { froude: inlet.froude });
        }
        let jump = |x: f64| InclinedError::HydraulicJump { x };
        let mut x = 0.0;
        let mut out = Vec::with_capacity(stations.len());
        for &xs in stations {
            while x < xs {
                let h = self.dx.min(xs - x);
                let k1 = self.rhs(q, j).ok_or(jump(x))?;
                let k2 = self.rhs(q + 0.5 * h * k1.0, j + 0.5 * h * k1.1).ok_or(jump(x))?;
                let k3 = self.rhs(q + 0.5 * h * k2.0, j + 0.5 * h * k2.1).ok_or(jump(x))?;
                let k4 = self.rhs(q + h * k3.0, j + h * k3.1).ok_or(jump(x))?;
                q += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                j += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                x = if xs - x <= self.dx { xs } else { x + h };
            }
            let u = self.velocity_from_flux(q, j).ok_or(jump(x))?;
            out.push(self.station(xs, q, j, u));
        }
        Ok(out)
    }
}

/// Solves `U^3 = B (sin(theta) - k e_w/2) / (c (e_w + C_d))` for the
/// Ri-consistent U (Ri = B/U^3): the fixed point in Ri is found by bisection
/// (its residual is increasing in Ri since e_w decreases).
fn balance(b: f64, slope_deg: f64, c_d: f64, k: f64, c: f64) -> Option<NormalFlow> {
    let s = slope_deg.to_radians().sin();
    if !(b > 0.0 && s - 0.5 * k * 0.075 > 0.0 && c_d >= 0.0) {
        return None;
    }
    let target = |ri: f64| {
        let e = entrainment_coefficient(ri);
        c * (e + c_d) / (s - 0.5 * k * e)
    };
    let (mut lo, mut hi) = (0.0, target(0.0) + 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid - target(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-16 * hi {
            break;
        }
    }
    let ri = 0.5 * (lo + hi);
    Some(NormalFlow {
        speed: (b / ri).cbrt(),
        ri,
        e_w: entrainment_coefficient(ri),
    })
}

/// Pressure-neglected normal flow of *these* equations (horizontal
/// coordinates): `U^3 = B sin(theta) / (cos(theta) (e_w + C_d))`, U the true
/// speed \[m/s\], for the buoyancy flux `b` \[m3/s3\], the slope `slope_deg`
/// \[deg\] (> 2.2) and the drag coefficient `c_d` \[-\] (`C_b + C_t` for weak
/// drho). None without a solution.
pub fn normal_flow(b: f64, slope_deg: f64, c_d: f64) -> Option<NormalFlow> {
    balance(b, slope_deg, c_d, 0.0, slope_deg.to_radians().cos())
}

/// The textbook pressure-neglected balance in terrain-following coordinates
/// `U^3 = B sin(theta) / (e_w + C_d)` \[m/s\] (docs/psa.md; Ellison & Turner),
/// arguments as [`normal_flow`].
pub fn normal_flow_classical(b: f64, slope_deg: f64, c_d: f64) -> Option<NormalFlow> {
    balance(b, slope_deg, c_d, 0.0, 1.0)
}

/// The exact self-similar far field of the steady ODE (pressure kept):
/// `U^3 = B (sin(theta) - e_w/2) / (cos(theta) (e_w + C_d))` \[m/s\],
/// arguments as [`normal_flow`].
pub fn self_similar_flow(b: f64, slope_deg: f64, c_d: f64) -> Option<NormalFlow> {
    balance(b, slope_deg, c_d, 1.0, slope_deg.to_radians().cos())
}

/// Britter & Linden's (1980) laboratory front speed `U_f = 1.5 B^(1/3)`
/// \[m/s\] with its band `(1.3, 1.7) B^(1/3)`, for the buoyancy flux `b`
/// \[m3/s3\]: returns (U_f, lower, upper).
pub fn front_speed_britter_linden(b: f64) -> (f64, f64, f64) {
    let s = b.cbrt();
    (1.5 * s, 1.3 * s, 1.7 * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frictionless(slope_deg: f64) -> InclinedCurrent {
        InclinedCurrent {
            c_b: 0.0,
            c_t: 0.0,
            entrainment: false,
            ..InclinedCurrent::new(slope_deg, 10.0, 5.0, 0.05)
        }
    }

    #[test]
    fn velocity_from_flux_inverts_momentum_flux_on_the_supercritical_branch() {
        let c = InclinedCurrent::new(20.0, 10.0, 5.0, 0.05);
        let q = 50.0;
        let uc = c.critical_velocity(q);
        for &u in &[1.01 * uc, 1.5 * uc, 3.0 * uc, 20.0 * uc] {
            let back = c.velocity_from_flux(q, c.momentum_flux(q, u)).unwrap();
            assert!((back - u).abs() < 1e-12 * u, "{u} -> {back}");
        }
        // a subcritical u maps back to its supercritical partner (same J, u > uc)
        let j = c.momentum_flux(q, 0.7 * uc);
        let up = c.velocity_from_flux(q, j).unwrap();
        assert!(up > uc && (c.momentum_flux(q, up) - j).abs() < 1e-12 * j);
        // below the minimum: no root
        assert!(c.velocity_from_flux(q, 0.999 * c.momentum_flux(q, uc)).is_none());
        // Fr = 1 at the critical velocity
        let s = c.station(0.0, q, c.momentum_flux(q, uc), uc);
        assert!((s.froude - 1.0).abs() < 1e-12, "Fr {}", s.froude);
    }

    #[test]
    fn everything_off_on_flat_ground_keeps_the_inlet_state() {
        let c = frictionless(0.0);
        let st = c.solve(&[0.0, 100.0, 1000.0]).unwrap();
        for s in &st {
            assert!((s.u - 5.0).abs() < 1e-12 && (s.h - 10.0).abs() < 1e-12 && (s.delta_rho - 0.05).abs() < 1e-15);
        }
    }

    #[test]
    fn frictionless_slope_obeys_bernoulli() {
        // q and rho constant: 1/2 rho u^2 + g_e drho (h + b) = const, b = -x tan(theta);
        // the velocity from that relation by bisection on the supercritical branch
        for &deg in &[10.0f64, 20.0, 30.0] {
            let c = frictionless(deg);
            let (q, dr) = (c.h0 * c.u0, c.delta_rho0);
            let rho = c.rho_a + dr;
            let tan = deg.to_radians().tan();
            let bern = |u: f64, x: f64| 0.5 * rho * u * u + c.g_e() * dr * (q / u - x * tan);
            let e0 = bern(c.u0, 0.0);
            let xs = [0.0, 50.0, 200.0, 1000.0];
            let st = c.solve(&xs).unwrap();
            for (s, &x) in st.iter().zip(&xs) {
                let (mut lo, mut hi) = (c.critical_velocity(q), 1e3);
                for _ in 0..200 {
                    let m = 0.5 * (lo + hi);
                    if bern(m, x) > e0 {
                        hi = m;
                    } else {
                        lo = m;
                    }
                }
                assert!((s.u - lo).abs() < 1e-9 * lo, "{deg} deg, x = {x}: ODE {} vs Bernoulli {lo}", s.u);
                assert!((s.q - q).abs() < 1e-12 * q, "q conserved");
            }
            // it accelerates
            assert!(st[3].u > st[1].u && st[1].u > st[0].u);
        }
    }

    #[test]
    fn drag_on_flat_ground_ends_in_a_hydraulic_jump() {
        let c = InclinedCurrent::new(0.0, 10.0, 5.0, 0.05);
        match c.solve(&[10.0, 1e6]) {
            Err(InclinedError::HydraulicJump { x }) => assert!(x > 10.0 && x < 1e6, "x = {x}"),
            other => panic!("expected a hydraulic jump, got {other:?}"),
        }
        // a subcritical inlet is refused
        let slow = InclinedCurrent::new(20.0, 10.0, 0.1, 1.0);
        assert!(matches!(slow.solve(&[1.0]), Err(InclinedError::SubcriticalInlet { .. })));
    }

    #[test]
    fn normal_flow_balances() {
        let c_d = 0.0081;
        for &deg in &[10.0f64, 20.0, 30.0] {
            let th = deg.to_radians();
            let b = 10.0;
            let n = normal_flow(b, deg, c_d).unwrap();
            let cl = normal_flow_classical(b, deg, c_d).unwrap();
            let ss = self_similar_flow(b, deg, c_d).unwrap();
            let r = |u: f64, s: f64| u.powi(3) * (entrainment_coefficient(b / u.powi(3)) + c_d) / (b * s);
            assert!((r(n.speed, th.sin() / th.cos()) - 1.0).abs() < 1e-12);
            assert!((r(cl.speed, th.sin()) - 1.0).abs() < 1e-12);
            let e = ss.e_w;
            assert!((r(ss.speed, (th.sin() - 0.5 * e) / th.cos()) - 1.0).abs() < 1e-12);
            assert!(ss.speed < n.speed && cl.speed < n.speed);
            // docs/psa.md: about 1.8-2.2 B^(1/3) at 10-30 deg
            let k = cl.speed / b.cbrt();
            assert!(k > 1.7 && k < 2.2, "{deg} deg: U = {k} B^(1/3)");
        }
    }

    #[test]
    fn far_field_approaches_the_normal_flow() {
        let c_d = 0.008 + 1e-4;
        for &deg in &[10.0f64, 20.0, 30.0] {
            let mut ks = Vec::new();
            for &b in &[1.0f64, 10.0, 50.0] {
                let n = normal_flow(b, deg, c_d).unwrap();
                let ss = self_similar_flow(b, deg, c_d).unwrap();
                let cl = normal_flow_classical(b, deg, c_d).unwrap();
                // inlet 20 % faster than the balance, weakly heavy (drho/rho_a = 0.05)
                // the balances below are of psa.md's literal (per horizontal area) closure
                let c = InclinedCurrent {
                    dx: 1.0,
                    per_terrain_area: false,
                    ..InclinedCurrent::from_buoyancy_flux(deg, b, 0.05, 1.2 * n.speed)
                };
                assert!((c.buoyancy_flux() - b).abs() < 1e-12 * b);
                let st = c.solve(&[200.0, 1e3, 4e3]).unwrap();
                let far = st[2];
                let k = far.speed / b.cbrt();
                eprintln!(
                    "{deg} deg B {b}: U/B^(1/3) at 0.2/1/4 km {:.4} {:.4} {k:.4}; normal {:.4} self-similar {:.4} classical {:.4}; \
                     h {:.0} m drho {:.2e} Ri {:.4} Fr {:.2}",
                    st[0].speed / b.cbrt(),
                    st[1].speed / b.cbrt(),
                    n.speed / b.cbrt(),
                    ss.speed / b.cbrt(),
                    cl.speed / b.cbrt(),
                    far.h,
                    far.delta_rho,
                    far.ri,
                    far.froude
                );
                assert!(k > 1.5 && k < 2.5, "U/B^(1/3) = {k}");
                // the pressure term slows the far field by about 1 %: within a few % of the normal flow
                let rel = far.speed / n.speed - 1.0;
                assert!(rel < 0.0 && rel > -0.03, "{deg} deg, B {b}: {} vs normal {}", far.speed, n.speed);
                // and it converges onto the exact self-similar state
                assert!(
                    (far.speed / ss.speed - 1.0).abs() < 1e-3,
                    "{deg} deg, B {b}: {} vs {}",
                    far.speed,
                    ss.speed
                );
                assert!(far.froude > 1.0);
                ks.push(k);
            }
            // U / B^(1/3) does not depend on B (the far field forgets the inlet scale)
            assert!((ks[0] - ks[2]).abs() < 1e-3 * ks[0], "{ks:?}");
        }
        // faster on steeper slopes
        let k = |deg: f64| self_similar_flow(1.0, deg, c_d).unwrap().speed;
        assert!(k(10.0) < k(20.0) && k(20.0) < k(30.0));
        // Britter & Linden: the front at 1.5 (1.3..1.7) B^(1/3)
        let (uf, lo, hi) = front_speed_britter_linden(8.0);
        assert!((uf - 3.0).abs() < 1e-12 && (lo - 2.6).abs() < 1e-12 && (hi - 3.4).abs() < 1e-12);
    }
}
