//! Basal friction laws (model.md §4.4).

use crate::params::{FrictionModel, Params, SamosCoeffs};

/// A friction law resolved for one run (samosATAuto already classified).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction {
    /// samosAT with its calibration set
    SamosAT(SamosCoeffs),
    /// Coulomb: `tau = mu sigma_b`
    Coulomb {
        /// friction coefficient [-]
        mu: f64,
    },
    /// Voellmy: `tau = mu sigma_b + rho g |u|^2 / xi`
    Voellmy {
        /// friction coefficient [-]
        mu: f64,
        /// turbulent friction coefficient \[m/s2\]
        xi: f64,
    },
    /// Voellmy plus a minimum shear stress `tau0`
    VoellmyMinShear {
        /// friction coefficient [-]
        mu: f64,
        /// turbulent friction coefficient \[m/s2\]
        xi: f64,
        /// minimum shear stress \[Pa\]
        tau0: f64,
    },
    /// Coulomb plus a minimum shear stress `tau0`
    CoulombMinShear {
        /// friction coefficient [-]
        mu: f64,
        /// minimum shear stress \[Pa\]
        tau0: f64,
    },
    /// mu and xi per cell
    SpatialVoellmy,
}

/// Natural logarithms of four values at once: `wide`'s vector logarithm (one AVX2 evaluation
/// for the four, where glibc's `log` is a call per value; within one unit in the last place
/// of `f64::ln`, not always its bits). Every lane computes its value
/// alone, so a value gets the same bits in any lane: [`Friction::thickness_term`] (one value)
/// and [`Friction::thickness_terms`] (a block) agree.
#[inline(always)]
fn ln4(v: [f64; 4]) -> [f64; 4] {
    wide::f64x4::from(v).ln().to_array()
}

impl Friction {
    /// Resolve the configured model; `release_volume` \[m3\] classifies samosATAuto.
    /// Returns the law and the name of the set used (e.g. `samosATSmall`).
    pub fn resolve(p: &Params, release_volume: f64) -> (Friction, FrictionModel) {
        let m = match p.frict_model {
            FrictionModel::SamosATAuto => {
                if release_volume < p.vol_class_small {
                    FrictionModel::SamosATSmall
                } else if release_volume < p.vol_class_medium {
                    FrictionModel::SamosATMedium
                } else {
                    FrictionModel::SamosAT
                }
            }
            other => other,
        };
        let f = match m {
            FrictionModel::SamosAT | FrictionModel::SamosATAuto => Friction::SamosAT(p.samosat),
            FrictionModel::SamosATSmall => Friction::SamosAT(p.samosat_small),
            FrictionModel::SamosATMedium => Friction::SamosAT(p.samosat_medium),
            FrictionModel::Coulomb => Friction::Coulomb { mu: p.mu_coulomb },
            FrictionModel::Voellmy => Friction::Voellmy {
                mu: p.mu_voellmy,
                xi: p.xsi_voellmy,
            },
            FrictionModel::VoellmyMinShear => Friction::VoellmyMinShear {
                mu: p.mu_voellmy_min_shear,
                xi: p.xsi_voellmy_min_shear,
                tau0: p.tau0_voellmy_min_shear,
            },
            FrictionModel::CoulombMinShear => Friction::CoulombMinShear {
                mu: p.mu_coulomb_min_shear,
                tau0: p.tau0_coulomb_min_shear,
            },
            FrictionModel::SpatialVoellmy => Friction::SpatialVoellmy,
        };
        (f, m)
    }

    /// Basal shear stress `tau` \[Pa\] for normal stress `sigma_b` \[Pa\], speed
    /// `u` [m/s], thickness `h` \[m\]; `mu_xi` are the cell's spatial values.
    #[inline]
    pub fn tau(&self, rho: f64, g: f64, sigma_b: f64, u: f64, h: f64, mu_xi: (f64, f64)) -> f64 {
        self.tau_with(rho, g, sigma_b, u, self.thickness_term(h), mu_xi)
    }

    /// The part of the law that depends on the thickness `h` alone (SamosAT: the square of
    /// `ln(max(h/R, 1))/kappa + B`; the other laws: 0), for [`Friction::tau_with`]: the
    /// forces compute it for a block of particles at once (the logarithm is a call, a long
    /// chain in the middle of each particle's friction otherwise).
    #[inline]
    pub fn thickness_term(&self, h: f64) -> f64 {
        match *self {
            Friction::SamosAT(c) => {
                let div = ln4([(h * (1.0 / c.r)).max(1.0); 4])[0] * (1.0 / c.kappa) + c.b;
                div * div
            }
            _ => 0.0,
        }
    }

    /// [`Friction::thickness_term`] of `h[..n]` into `out[..n]`, in three loops over the
    /// lanes (SamosAT: the products by `1 / R` and `1 / kappa` in vector form, the logarithm
    /// four lanes at a time): the same operations, so the same bits.
    #[inline(always)]
    pub fn thickness_terms<const B: usize>(&self, h: &[f64; B], n: usize, out: &mut [f64; B]) {
        let n = n.min(B);
        match *self {
            Friction::SamosAT(c) => {
                let mut t = [1.0; B];
                let (inv_r, inv_kappa) = (1.0 / c.r, 1.0 / c.kappa);
                for l in 0..B {
                    t[l] = (h[l] * inv_r).max(1.0);
                }
                // four lanes per vector logarithm ([`ln4`]; the lanes past `n` are computed too
                // and not used; a last group of fewer than four padded with ones), copied lane
                // by lane under the constant `B` (no copy of a run-time length, no memmove call)
                for g in (0..B).step_by(4) {
                    let mut v = [1.0; 4];
                    for l in 0..4 {
                        if g + l < B {
                            v[l] = t[g + l];
                        }
                    }
                    let r = ln4(v);
                    for l in 0..4 {
                        if g + l < B {
                            t[g + l] = r[l];
                        }
                    }
                }
                for l in 0..B {
                    let div = t[l] * inv_kappa + c.b;
                    out[l] = div * div;
                }
            }
            _ => out[..n].fill(0.0),
        }
    }

    /// [`Friction::tau`] with its thickness term `th = thickness_term(h)` given (the same bits).
    #[inline]
    pub fn tau_with(&self, rho: f64, g: f64, sigma_b: f64, u: f64, th: f64, mu_xi: (f64, f64)) -> f64 {
        match *self {
            Friction::SamosAT(c) => samosat_tau_with(&c, rho, sigma_b, u, th),
            Friction::Coulomb { mu } => mu * sigma_b,
            Friction::Voellmy { mu, xi } => mu * sigma_b + rho * g * u * u / xi,
            Friction::VoellmyMinShear { mu, xi, tau0 } => mu * sigma_b + rho * g * u * u / xi + tau0,
            Friction::CoulombMinShear { mu, tau0 } => mu * sigma_b + tau0,
            Friction::SpatialVoellmy => mu_xi.0 * sigma_b + rho * g * u * u / mu_xi.1,
        }
    }
}

/// SamosAT: `tau = tau0 + mu sigma (1 + Rs0/(Rs0+Rs)) + rho u^2 / (ln(max(h/R,1))/kappa + B)^2`,
/// `Rs = rho u^2 / (sigma + 0.001)`. Computed with one division instead of three:
/// `Rs0 / (Rs0 + Rs) = s / a` with `s = Rs0 (sigma + 0.001)`, `a = s + rho u^2`, so
/// `tau = (tau0 + mu sigma) + (mu sigma s D + rho u^2 a) / (a D)`, `D` the squared divisor.
#[inline]
pub fn samosat_tau(c: &SamosCoeffs, rho: f64, sigma_b: f64, u: f64, h: f64) -> f64 {
    Friction::SamosAT(*c).tau(rho, 0.0, sigma_b, u, h, (0.0, 1.0))
}

/// [`samosat_tau`] with `div2 = (ln(max(h/R,1))/kappa + B)^2` given.
#[inline]
fn samosat_tau_with(c: &SamosCoeffs, rho: f64, sigma_b: f64, u: f64, div2: f64) -> f64 {
    let ru2 = rho * u * u;
    let s = c.rs0 * (sigma_b + 0.001);
    let (a, smu) = (s + ru2, sigma_b * c.mu);
    (c.tau0 + smu) + (smu * s * div2 + ru2 * a) / (a * div2)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn samosat_at_rest_is_twice_coulomb_and_decays_with_speed() {
        let c = Params::default().samosat;
        let sigma = 200.0 * 9.81 * 1.0;
        let t0 = samosat_tau(&c, 200.0, sigma, 0.0, 1.0);
        assert!((t0 - 2.0 * c.mu * sigma).abs() < 1e-9);
        // at high speed the Coulomb part tends to mu*sigma, the turbulent term grows with u^2
        let u = 30.0;
        let t = samosat_tau(&c, 200.0, sigma, u, 1.0);
        let rs = 200.0 * u * u / (sigma + 0.001);
        let div = (1.0f64 / 0.05).ln() / 0.43 + 4.13;
        let exp = sigma * c.mu * (1.0 + 0.222 / (0.222 + rs)) + 200.0 * u * u / (div * div);
        assert!((t - exp).abs() < 1e-9);
    }
    /// The one-division form of SamosAT's shear stress is model.md's formula, `tau0 + mu sigma
    /// (1 + Rs0 / (Rs0 + Rs)) + rho u^2 / D` with `Rs = rho u^2 / (sigma + 0.001)` and `D =
    /// (ln(max(h / R, 1)) / kappa + B)^2` written with its three divisions, to rounding: at rest,
    /// slow and fast, thin and thick (below and above `R`), with `tau0`, on all three
    /// parameter sets.
    #[test]
    fn samosat_one_division_form_is_the_models_formula() {
        let p = Params::default();
        let (mut n, mut worst) = (0, 0.0f64);
        for mut c in [p.samosat, p.samosat_small, p.samosat_medium] {
            for tau0 in [0.0, 1500.0] {
                c.tau0 = tau0;
                for sigma in [0.0, 1e-3, 3.7, 2000.0, 8.0e4] {
                    for u in [0.0, 1e-4, 0.8, 7.0, 30.0, 65.0] {
                        for h in [1e-3, 0.04, 0.2, 1.0, 3.5, 12.0] {
                            let rho = 200.0;
                            let rs = rho * u * u / (sigma + 0.001);
                            let d = (h / c.r).max(1.0).ln() / c.kappa + c.b;
                            let model = c.tau0 + c.mu * sigma * (1.0 + c.rs0 / (c.rs0 + rs)) + rho * u * u / (d * d);
                            let t = samosat_tau(&c, rho, sigma, u, h);
                            let rel = (t - model).abs() / model.abs().max(1e-300);
                            worst = worst.max(rel);
                            assert!(
                                rel < 1e-13 || (model == 0.0 && t == 0.0),
                                "{c:?} sigma {sigma} u {u} h {h}: {t} vs {model}"
                            );
                            n += 1;
                        }
                    }
                }
            }
        }
        assert!(n == 3 * 2 * 5 * 6 * 6 && worst < 1e-13, "{worst}");
    }

    /// The vector logarithm lies within one unit in the last place of the standard library's
    /// (itself within one of the exact value) over the thickness term's range (`h / R` from 1
    /// to 10^5), is exact at 1, and gives a value the same bits in every lane.
    #[test]
    fn vector_logarithm_is_within_one_ulp_and_lane_independent() {
        assert_eq!(ln4([1.0; 4]), [0.0; 4]);
        let (mut x, mut worst, mut n) = (1.0f64, 0u64, 0);
        while x < 1e5 {
            let v = [x, x * (1.0 + 1e-9), x.next_up(), x * 1.7];
            let r = ln4(v);
            for l in 0..4 {
                worst = worst.max((r[l].to_bits() as i64 - v[l].ln().to_bits() as i64).unsigned_abs());
                let mut w = [2.0; 4];
                w[3 - l] = v[l];
                assert_eq!(ln4(w)[3 - l].to_bits(), r[l].to_bits(), "lane {l} of {x}");
            }
            (x, n) = (x * 1.000_73, n + 1);
        }
        assert!(n > 10_000 && worst <= 1, "{worst} ulps");
    }

    /// The block's thickness terms are `thickness_term`'s bit for bit (thicknesses below and
    /// above `R`, blocks of every length up to 32).
    #[test]
    fn block_thickness_terms_match_one_by_one() {
        let p = Params::default();
        for f in [Friction::SamosAT(p.samosat), Friction::Voellmy { mu: 0.2, xi: 1000.0 }] {
            for n in 0..=32 {
                let h: [f64; 32] = std::array::from_fn(|l| 0.001 + 0.37 * l as f64 * (l % 5) as f64);
                let mut out = [f64::NAN; 32];
                f.thickness_terms(&h, n, &mut out);
                for l in 0..n {
                    assert_eq!(out[l].to_bits(), f.thickness_term(h[l]).to_bits(), "{f:?} lane {l} of {n}");
                }
            }
        }
    }

    #[test]
    fn auto_classification_by_volume() {
        let p = Params::default();
        assert_eq!(Friction::resolve(&p, 21_640.0).1, FrictionModel::SamosATSmall);
        assert_eq!(Friction::resolve(&p, 52_796.0).1, FrictionModel::SamosATMedium);
        assert_eq!(Friction::resolve(&p, 171_923.0).1, FrictionModel::SamosAT);
    }
}
