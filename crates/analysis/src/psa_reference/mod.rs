//! Independent reference solutions for the powder-snow cloud (PSA) of
//! `docs/psa.md`, computed here and never by the cloud solver itself.
//!
//! The cloud is a depth-averaged variable-density gravity current with the
//! conserved variables (per unit *horizontal* area) `M = rho h` \[kg/m2\],
//! `S` (suspended snow) \[kg/m2\] and `P = M u` \[kg/(m s)\], the height
//! `h = (M - S)/rho_a + S/rho_i` \[m\] and the excess density
//! `drho = S (1 - rho_a/rho_i) / h` \[kg/m3\].
//!
//! * [`ritter`]: Ritter's dam break with reduced gravity `g' = g drho / rho`
//!   (verification set-up 1).
//! * [`settling`]: a uniform cloud at rest losing its snow by settling, the
//!   exact implicit solution solved by safeguarded Newton (set-up 3).
//! * [`inclined`]: the steady 1-D inclined gravity current of the same
//!   equations integrated as an ODE in x (RK4), the pressure-neglected
//!   normal-flow balance and Britter & Linden's front-speed relation
//!   (set-up 4).
//! * [`radial`]: a fine 1-D axisymmetric finite-volume solution of the
//!   collapse of a cylinder of heavy fluid (set-up 5).
//!
//! Units are SI throughout: m, s, kg; angles in degrees where a field name
//! ends in `_deg`.

#![warn(missing_docs)]

pub mod inclined;
pub mod radial;
pub mod ritter;
pub mod settling;

/// Density of ice `rho_i` \[kg/m3\] (docs/psa.md).
pub const RHO_ICE: f64 = 917.0;
/// Default ambient air density `rho_a` \[kg/m3\] (docs/psa.md).
pub const RHO_AIR: f64 = 1.0;
/// Gravity \[m/s2\], the value the rest of the crate uses.
pub const G: f64 = 9.81;

/// Parker, Fukushima & Pantin's (1986/1987) air-entrainment coefficient
/// `e_w(Ri) = 0.075 / sqrt(1 + 718 Ri^2.4)` \[-\] for the bulk Richardson
/// number `Ri` \[-\] (negative `Ri` is treated as 0).
pub fn entrainment_coefficient(ri: f64) -> f64 {
    0.075 / (1.0 + 718.0 * ri.max(0.0).powf(2.4)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entrainment_coefficient_limits() {
        assert_eq!(entrainment_coefficient(0.0), 0.075);
        assert_eq!(entrainment_coefficient(-1.0), 0.075);
        // Ri = 1: 0.075 / sqrt(719)
        assert!((entrainment_coefficient(1.0) - 0.075 / 719f64.sqrt()).abs() < 1e-15);
        // decreasing in Ri
        assert!(entrainment_coefficient(0.1) > entrainment_coefficient(0.2));
    }
}
