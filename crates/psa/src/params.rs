//! Every parameter of the powder-snow cloud (docs/model.md §7, `../shared/docs/psa.md`), with its
//! default, unit and allowed range. Field names are the snake_case keys of `lawine.toml`
//! (`psa = true` switches the cloud on; the `.ini` section `\[PSA\]` takes the same names).

use serde::{Deserialize, Serialize};

/// The parameters of the powder-snow cloud.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PsaParams {
    /// compute the powder-snow cloud beside the dense flow (key `psa`, default false)
    pub psa: bool,
    /// cell size of the cloud grid \[m\] (default 10; at least the DEM's cell size)
    pub psa_cell_size: f64,
    /// ambient air density rho_a \[kg/m3\] (default 1.0)
    pub psa_rho_air: f64,
    /// density of ice rho_i \[kg/m3\] (default 917)
    pub psa_rho_ice: f64,
    /// dense-flow thickness above which a cloud cell counts as covered by the dense flow \[m\] (default 0.05)
    pub psa_h_min_dense: f64,
    /// suspension coefficient c: Q = c rho_d max(0, |u_d| - u_crit) \[-\] (default 1e-4)
    pub psa_susp_coeff: f64,
    /// dense speed below which no snow is suspended \[m/s\] (default 10)
    pub psa_susp_u_crit: f64,
    /// share of the snow the dense front entrains that goes straight into the cloud \[-\] (default 0)
    pub psa_entrained_fraction: f64,
    /// excess density of the injected mixture \[kg/m3\] (default 10)
    pub psa_rho_inj: f64,
    /// settling velocity w_s of the suspended snow \[m/s\] (default 0.3)
    pub psa_settling_velocity: f64,
    /// basal drag coefficient over the dense flow \[-\] (default 0.04)
    pub psa_cd_dense: f64,
    /// basal drag coefficient over bare ground \[-\] (default 0.008)
    pub psa_cd_ground: f64,
    /// drag coefficient against the air above \[-\] (default 1e-4)
    pub psa_cd_top: f64,
    /// maximum air-entrainment coefficient of Parker et al. (1987), e_w(0) \[-\] (default 0.075; 0 = no entrainment)
    pub psa_ew_max: f64,
    /// a cell whose excess density falls below this is emptied \[kg/m3\] (default 0.01)
    pub psa_rho_min: f64,
    /// a cell whose height falls below this is emptied \[m\] (default 0.1)
    pub psa_h_min: f64,
    /// Courant number of the cloud's sub-steps, in (0, 1] (default 0.45)
    pub psa_cfl: f64,
    /// at most this share of a cell's dense mass is suspended in one dense step \[-\] (default 0.5)
    pub psa_max_take: f64,
}

impl Default for PsaParams {
    fn default() -> Self {
        PsaParams {
            psa: false,
            psa_cell_size: 10.0,
            psa_rho_air: 1.0,
            psa_rho_ice: 917.0,
            psa_h_min_dense: 0.05,
            psa_susp_coeff: 1e-4,
            psa_susp_u_crit: 10.0,
            psa_entrained_fraction: 0.0,
            psa_rho_inj: 10.0,
            psa_settling_velocity: 0.3,
            psa_cd_dense: 0.04,
            psa_cd_ground: 0.008,
            psa_cd_top: 1e-4,
            psa_ew_max: 0.075,
            psa_rho_min: 0.01,
            psa_h_min: 0.1,
            psa_cfl: 0.45,
            psa_max_take: 0.5,
        }
    }
}

/// A cloud parameter outside its physical range: names the key and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}` = {value}: must be {range}")]
pub struct PsaParamError {
    /// the configuration key
    pub key: &'static str,
    /// the value given
    pub value: f64,
    /// the allowed range, in words
    pub range: String,
}

/// The allowed range of a key: (lower, lower included, upper, upper included).
type Range = (f64, bool, f64, bool);

impl PsaParams {
    /// The plain shallow-water cloud (on, but no entrainment, settling, drag or dry rule): the
    /// verification set-ups that reduce the model to the shallow-water equations use it.
    pub fn inviscid() -> Self {
        PsaParams {
            psa: true,
            psa_ew_max: 0.0,
            psa_settling_velocity: 0.0,
            psa_cd_dense: 0.0,
            psa_cd_ground: 0.0,
            psa_cd_top: 0.0,
            psa_rho_min: 0.0,
            psa_h_min: 0.0,
            ..PsaParams::default()
        }
    }

    /// Every numeric key with its value and allowed range, in the order of the docs.
    pub fn ranges(&self) -> Vec<(&'static str, f64, Range)> {
        let inf = f64::INFINITY;
        vec![
            ("psa_cell_size", self.psa_cell_size, (0.0, false, inf, false)),
            ("psa_rho_air", self.psa_rho_air, (0.0, false, inf, false)),
            ("psa_rho_ice", self.psa_rho_ice, (self.psa_rho_air, false, inf, false)),
            ("psa_h_min_dense", self.psa_h_min_dense, (0.0, true, inf, false)),
            ("psa_susp_coeff", self.psa_susp_coeff, (0.0, true, 1.0, true)),
            ("psa_susp_u_crit", self.psa_susp_u_crit, (0.0, true, inf, false)),
            ("psa_entrained_fraction", self.psa_entrained_fraction, (0.0, true, 1.0, true)),
            ("psa_rho_inj", self.psa_rho_inj, (0.0, false, inf, false)),
            ("psa_settling_velocity", self.psa_settling_velocity, (0.0, true, inf, false)),
            ("psa_cd_dense", self.psa_cd_dense, (0.0, true, inf, false)),
            ("psa_cd_ground", self.psa_cd_ground, (0.0, true, inf, false)),
            ("psa_cd_top", self.psa_cd_top, (0.0, true, inf, false)),
            ("psa_ew_max", self.psa_ew_max, (0.0, true, 1.0, true)),
            ("psa_rho_min", self.psa_rho_min, (0.0, true, inf, false)),
            ("psa_h_min", self.psa_h_min, (0.0, true, inf, false)),
            ("psa_cfl", self.psa_cfl, (0.0, false, 1.0, true)),
            ("psa_max_take", self.psa_max_take, (0.0, false, 1.0, false)),
        ]
    }

    /// Check every key against its physical range; the first one outside is the error.
    /// `dem_cell_size` (the dense mesh's cell size \[m\]) bounds `psa_cell_size` from below.
    pub fn validate(&self, dem_cell_size: Option<f64>) -> Result<(), PsaParamError> {
        for (key, value, (lo, lo_in, hi, hi_in)) in self.ranges() {
            let ok = value.is_finite() && (value > lo || (lo_in && value == lo)) && (value < hi || (hi_in && value == hi));
            if !ok {
                let l = if lo_in {
                    format!("[{}", fmt_bound(lo))
                } else {
                    format!("({}", fmt_bound(lo))
                };
                let h = if hi_in {
                    format!("{}]", fmt_bound(hi))
                } else {
                    format!("{})", fmt_bound(hi))
                };
                return Err(PsaParamError {
                    key,
                    value,
                    range: format!("a finite number in {l}, {h}"),
                });
            }
        }
        if let Some(d) = dem_cell_size {
            if self.psa_cell_size < d * (1.0 - 1e-9) {
                return Err(PsaParamError {
                    key: "psa_cell_size",
                    value: self.psa_cell_size,
                    range: format!("at least the DEM's (mesh's) cell size, {d} m"),
                });
            }
        }
        Ok(())
    }
}

fn fmt_bound(v: f64) -> String {
    if v.is_infinite() {
        "inf".into()
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_off() {
        let p = PsaParams::default();
        assert!(!p.psa);
        p.validate(Some(5.0)).unwrap();
    }

    #[test]
    fn out_of_range_values_name_the_key_and_range() {
        let bad = [
            (
                "psa_settling_velocity",
                PsaParams {
                    psa_settling_velocity: -0.1,
                    ..Default::default()
                },
            ),
            (
                "psa_cfl",
                PsaParams {
                    psa_cfl: 0.0,
                    ..Default::default()
                },
            ),
            (
                "psa_cfl",
                PsaParams {
                    psa_cfl: 1.2,
                    ..Default::default()
                },
            ),
            (
                "psa_rho_air",
                PsaParams {
                    psa_rho_air: -1.0,
                    ..Default::default()
                },
            ),
            (
                "psa_rho_inj",
                PsaParams {
                    psa_rho_inj: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "psa_ew_max",
                PsaParams {
                    psa_ew_max: 2.0,
                    ..Default::default()
                },
            ),
        ];
        for (key, p) in bad {
            let e = p.validate(None).unwrap_err();
            assert_eq!(e.key, key);
            let msg = e.to_string();
            assert!(msg.contains(key) && msg.contains("must be"), "{msg}");
        }
        // CFL of exactly 1 is allowed, a cell smaller than the DEM's is not
        PsaParams {
            psa_cfl: 1.0,
            ..Default::default()
        }
        .validate(None)
        .unwrap();
        let e = PsaParams {
            psa_cell_size: 4.0,
            ..Default::default()
        }
        .validate(Some(5.0))
        .unwrap_err();
        assert_eq!(e.key, "psa_cell_size");
        assert!(e.to_string().contains("5 m"), "{e}");
    }
}
