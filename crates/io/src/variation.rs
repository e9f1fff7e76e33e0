//! Parameter variations as com1DFA 2.1 defines them (AvaFrame documentation,
//! "com1DFA: parameter variation" and "ana4Stats: probAna"; module
//! `avaframe/com1DFA/deriveParameterSet.py`, functions `splitVariationToArraySteps`,
//! `setThicknessValueFromVariation`, `setRangeFromCiVariation`; normal distribution:
//! `avaframe/in1Data/computeFromDistribution.py`, `extractNormalDist`):
//!
//! * `<th>PercentVariation = P$N`: the thickness times N factors evenly spaced from
//!   1 - P/100 to 1 + P/100; `-P$N` from 1 - P/100 to 1, `+P$N` from 1 to 1 + P/100
//!   (one step: the end away from 1).
//! * `<th>RangeVariation = D$N`: the thickness plus N offsets evenly spaced from -D to +D
//!   \[m\]; `-D$N` from -D to 0, `+D$N` from 0 to +D.
//! * `<th>RangeFromCiVariation = ci95$N`: per feature its thickness plus N offsets evenly
//!   spaced from -ci95 to +ci95, ci95 being the feature's shapefile attribute `ci95`
//!   (only with the thickness read from the file).
//! * `<th>DistVariation = normaldistribution$N$CI$MINMAX$ci95$SUPPORT`: N values of a normal
//!   distribution with the thickness as mean and standard deviation CI / 1.96 (build type
//!   `ci95`; `std`: CI itself) — per feature the shapefile's `ci95` when the thickness comes
//!   from the file —, drawn at N evenly spaced probabilities between those of the bounds of
//!   the central MINMAX % interval, by linear interpolation of the CDF tabulated at SUPPORT
//!   points between those bounds.
//!
//! `<th>` is `relTh`, `entTh` or `secondaryRelTh`. A list of values for a numeric key is
//! `a|b|c`, `start:stop:N` (N evenly spaced values) or `ref$P$N` (N values from ref - P %
//! to ref + P %, plus ref when it is not among them).

use serde::Serialize;

/// The thickness a variation changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ThName {
    /// release thickness (`relTh`, `rel_th`)
    Rel,
    /// entrainment thickness (`entTh`, `ent_th`)
    Ent,
    /// secondary release thickness (`secondaryRelTh`, `secondary_rel_th`)
    SecRel,
}

impl ThName {
    /// The com1DFA name (`relTh`, `entTh`, `secondaryRelTh`).
    pub fn ini(&self) -> &'static str {
        match self {
            ThName::Rel => "relTh",
            ThName::Ent => "entTh",
            ThName::SecRel => "secondaryRelTh",
        }
    }
    /// The lawine key (`rel_th`, `ent_th`, `secondary_rel_th`).
    pub fn key(&self) -> &'static str {
        match self {
            ThName::Rel => "rel_th",
            ThName::Ent => "ent_th",
            ThName::SecRel => "secondary_rel_th",
        }
    }
    /// From the com1DFA or lawine name.
    pub fn parse(s: &str) -> Option<ThName> {
        match s {
            "relTh" | "rel_th" => Some(ThName::Rel),
            "entTh" | "ent_th" => Some(ThName::Ent),
            "secondaryRelTh" | "secondary_rel_th" => Some(ThName::SecRel),
            _ => None,
        }
    }
}

/// The kind of a thickness variation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ThKind {
    /// `*PercentVariation`
    Percent,
    /// `*RangeVariation`
    Range,
    /// `*RangeFromCiVariation`
    RangeFromCi,
    /// `*DistVariation`
    Dist,
}

/// A thickness variation key: the com1DFA name (`relThPercentVariation`) or the lawine one
/// (`rel_th_percent_variation`).
pub fn th_variation_key(k: &str) -> Option<(ThName, ThKind)> {
    for th in [ThName::Rel, ThName::Ent, ThName::SecRel] {
        for (kind, ini, toml) in [
            (ThKind::Percent, "PercentVariation", "_percent_variation"),
            (ThKind::RangeFromCi, "RangeFromCiVariation", "_range_from_ci_variation"),
            (ThKind::Range, "RangeVariation", "_range_variation"),
            (ThKind::Dist, "DistVariation", "_dist_variation"),
        ] {
            if k == format!("{}{ini}", th.ini()) || k == format!("{}{toml}", th.key()) {
                return Some((th, kind));
            }
        }
    }
    None
}

/// One step of a thickness variation: how one simulation changes a thickness.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ThStep {
    /// the thickness times `factor` (percent variation)
    Percent {
        /// the factor
        factor: f64,
    },
    /// the thickness plus `offset` \[m\] (range variation)
    Range {
        /// the offset \[m\]
        offset: f64,
    },
    /// step `step` of `steps` offsets from -ci95 to +ci95 of each feature
    RangeFromCi {
        /// 0-based step
        step: usize,
        /// number of steps
        steps: usize,
    },
    /// value `step` of `steps` drawn from a normal distribution around the thickness
    Dist {
        /// 0-based step
        step: usize,
        /// number of steps
        steps: usize,
        /// the ci95 (or std) when the thickness is not read from a file
        value: Option<f64>,
        /// central interval [%] whose bounds are the extreme values
        min_max_interval: f64,
        /// `ci95` or `std`
        build_type: String,
        /// points of the tabulated CDF
        support: usize,
    },
    /// a latin-hypercube draw: `u` in \[0, 1) scaled between the bounds of the variation
    /// (percent: thickness ± value %; range: ± value \[m\]; rangefromci: ± the feature's ci95)
    Sample {
        /// variation type: `percent`, `range` or `rangefromci`
        kind: String,
        /// the variation value (ignored for rangefromci)
        value: f64,
        /// the unit draw
        u: f64,
    },
}

/// `n` values evenly spaced from `a` to `b` (the last one exactly `b`), as numpy's linspace.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![a],
        _ => {
            let step = (b - a) / (n - 1) as f64;
            (0..n).map(|i| if i == n - 1 { b } else { a + i as f64 * step }).collect()
        }
    }
}

fn num(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("`{s}` is not a number"))
}
/// The most steps one variation key, and the most members one variation or ensemble
/// (the product of its variations, probAna's `nSample`), may make (docs/configuration.md).
pub const MAX_MEMBERS: usize = 10_000;

/// The most points a normal distribution's CDF is tabulated at (`support`).
pub const MAX_SUPPORT: usize = 1_000_000;

fn count(s: &str) -> Result<usize, String> {
    count_up_to(s, MAX_MEMBERS, "number of steps")
}

fn count_up_to(s: &str, max: usize, what: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        Ok(_) => Err(format!("`{}` is not a {what} lawine runs (1 to {max})", s.trim())),
        _ => Err(format!("`{s}` is not a {what} (an integer >= 1)")),
    }
}

/// The steps of a thickness variation value (`50$3`, `ci95$5`, ...), com1DFA's
/// `splitVariationToArraySteps`.
pub fn split_th_variation(kind: ThKind, value: &str) -> Result<Vec<ThStep>, String> {
    let items: Vec<&str> = value.split('$').map(str::trim).collect();
    let fmt = |want: &str| format!("`{value}` is not of the form {want}");
    match kind {
        ThKind::Percent | ThKind::Range => {
            if items.len() != 2 {
                return Err(fmt("VALUE$STEPS (e.g. 50$3, -20$2, +0.5$3)"));
            }
            let n = count(items[1])?;
            let v = num(items[0].trim_start_matches(['+', '-']))?;
            let neg = items[0].starts_with('-');
            let pos = items[0].starts_with('+');
            Ok(if kind == ThKind::Percent {
                let (a, b) = if neg {
                    (1.0 - v / 100.0, if n == 1 { 1.0 - v / 100.0 } else { 1.0 })
                } else if pos {
                    (if n == 1 { 1.0 + v / 100.0 } else { 1.0 }, 1.0 + v / 100.0)
                } else {
                    (1.0 - v / 100.0, 1.0 + v / 100.0)
                };
                linspace(a, b, n).into_iter().map(|factor| ThStep::Percent { factor }).collect()
            } else {
                let (a, b) = if neg {
                    (-v, 0.0)
                } else if pos {
                    (0.0, v)
                } else {
                    (-v, v)
                };
                linspace(a, b, n).into_iter().map(|offset| ThStep::Range { offset }).collect()
            })
        }
        ThKind::RangeFromCi => {
            if items.len() != 2 || !items[0].eq_ignore_ascii_case("ci95") {
                return Err(fmt("ci95$STEPS (e.g. ci95$5)"));
            }
            let steps = count(items[1])?;
            Ok((0..steps).map(|step| ThStep::RangeFromCi { step, steps }).collect())
        }
        ThKind::Dist => {
            if items.len() != 6 || !items[0].eq_ignore_ascii_case("normaldistribution") {
                return Err(fmt(
                    "normaldistribution$STEPS$CI95$MINMAXINTERVAL$ci95$SUPPORT (e.g. normaldistribution$5$0.3$95$ci95$10000)",
                ));
            }
            let steps = count(items[1])?;
            let value = if items[2] == "-" || items[2].is_empty() {
                None
            } else {
                Some(num(items[2])?)
            };
            let min_max_interval = num(items[3])?;
            if !(min_max_interval > 0.0 && min_max_interval < 100.0) {
                return Err(format!("minMaxInterval `{}` must be in (0, 100) %", items[3]));
            }
            let build_type = items[4].to_string();
            if build_type != "ci95" && build_type != "std" {
                return Err(format!("build type `{build_type}`: use ci95 or std"));
            }
            let support = count_up_to(items[5], MAX_SUPPORT, "CDF support")?.max(2);
            Ok((0..steps)
                .map(|step| ThStep::Dist {
                    step,
                    steps,
                    value,
                    min_max_interval,
                    build_type: build_type.clone(),
                    support,
                })
                .collect())
        }
    }
}

impl ThStep {
    /// The varied thickness of a feature of thickness `th` \[m\] with the attribute `ci95`
    /// (if any); `from_file`: the thickness comes from the shapefile. An error says what is
    /// missing.
    pub fn apply(&self, th: f64, ci95: Option<f64>, from_file: bool) -> Result<f64, String> {
        let need_ci = || {
            ci95.filter(|c| c.is_finite())
                .ok_or_else(|| "has no `ci95` attribute value, which this variation needs — add it to the shapefile".to_string())
        };
        match self {
            ThStep::Percent { factor } => Ok(th * factor),
            ThStep::Range { offset } => Ok(th + offset),
            ThStep::RangeFromCi { step, steps } => {
                if !from_file {
                    return Err("a ci95 variation needs the thickness from the shapefile (set *_th_from_file = true)".into());
                }
                let ci = need_ci()?;
                Ok(th + linspace(-ci, ci, *steps)[*step])
            }
            ThStep::Dist {
                step,
                steps,
                value,
                min_max_interval,
                build_type,
                support,
            } => {
                let build = if from_file {
                    need_ci()?
                } else {
                    value.ok_or_else(|| {
                        "a normal-distribution variation without the thickness from a file needs the ci95 value in the variation"
                            .to_string()
                    })?
                };
                let s = normal_sample(th, build, build_type, *min_max_interval, *support, *steps)?;
                Ok(s[*step])
            }
            ThStep::Sample { kind, value, u } => {
                let (lb, ub) = match kind.as_str() {
                    "percent" => (th - th * (value / 100.0), th + th * (value / 100.0)),
                    "range" => (th - value, th + value),
                    _ => {
                        if !from_file {
                            return Err("a ci95 variation needs the thickness from the shapefile (set *_th_from_file = true)".into());
                        }
                        let ci = need_ci()?;
                        (th - ci, th + ci)
                    }
                };
                Ok(lb + u * (ub - lb))
            }
        }
    }
}

/// Standard normal CDF.
pub fn norm_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Standard normal quantile (Acklam's rational approximation, refined by one Halley step).
pub fn norm_ppf(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let pl = 0.02425;
    let x = if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let e = norm_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

/// `n` values of a normal distribution (com1DFA's `extractNormalDist`): mean `mean`, standard
/// deviation `build / 1.96` (`build_type` ci95) or `build` (std); the CDF tabulated at `support`
/// points between the bounds of the central `min_max_interval` % interval, and `n` values at
/// evenly spaced probabilities between the tabulated first and last, by linear interpolation.
pub fn normal_sample(mean: f64, build: f64, build_type: &str, min_max_interval: f64, support: usize, n: usize) -> Result<Vec<f64>, String> {
    let std = match build_type {
        "ci95" => build / 1.96,
        "std" => build,
        o => return Err(format!("build type `{o}`: use ci95 or std")),
    };
    if !(std.is_finite() && std > 0.0) {
        return Err(format!("the spread {build} of the normal distribution must be > 0"));
    }
    if support > MAX_SUPPORT || n > MAX_MEMBERS {
        return Err(format!(
            "{n} values from a CDF of {support} points: lawine draws at most {MAX_MEMBERS} values from at most {MAX_SUPPORT} points"
        ));
    }
    let z = norm_ppf(0.5 + min_max_interval / 200.0);
    let x = linspace(mean - z * std, mean + z * std, support.max(2));
    let cdf: Vec<f64> = x.iter().map(|&v| norm_cdf((v - mean) / std)).collect();
    let probs = linspace(cdf[0], cdf[cdf.len() - 1], n);
    Ok(probs
        .into_iter()
        .map(|q| {
            // first tabulated point with cdf >= q
            let k = cdf.partition_point(|&c| c < q).clamp(1, cdf.len() - 1);
            let (c0, c1) = (cdf[k - 1], cdf[k]);
            let t = if c1 > c0 { (q - c0) / (c1 - c0) } else { 0.0 };
            x[k - 1] + t * (x[k] - x[k - 1])
        })
        .collect())
}

/// A list of values for a numeric key: `a|b|c`, `start:stop:N` or `ref$P$N`; None when the
/// text holds no list (a single value).
pub fn parse_value_list(v: &str) -> Option<Result<Vec<f64>, String>> {
    let v = v.trim();
    if v.contains('|') {
        return Some(v.split('|').map(num).collect());
    }
    if v.contains(':') {
        let p: Vec<&str> = v.split(':').collect();
        if p.len() != 3 {
            return Some(Err(format!("`{v}` is not of the form START:STOP:STEPS")));
        }
        return Some((|| Ok(linspace(num(p[0])?, num(p[1])?, count(p[2])?)))());
    }
    if v.contains('$') {
        let p: Vec<&str> = v.split('$').collect();
        if p.len() != 3 {
            return Some(Err(format!("`{v}` is not of the form REF$PERCENT$STEPS")));
        }
        return Some((|| {
            let (r, pc, n) = (num(p[0])?, num(p[1])?, count(p[2])?);
            let mut vals = linspace(r * (1.0 - pc / 100.0), r * (1.0 + pc / 100.0), n);
            if !vals.contains(&r) {
                vals.push(r);
            }
            Ok(vals)
        })());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_and_range_steps_follow_com1dfa() {
        let f = |v| split_th_variation(ThKind::Percent, v).unwrap();
        assert_eq!(
            f("50$3"),
            vec![
                ThStep::Percent { factor: 0.5 },
                ThStep::Percent { factor: 1.0 },
                ThStep::Percent { factor: 1.5 }
            ]
        );
        assert_eq!(f("-20$2"), vec![ThStep::Percent { factor: 0.8 }, ThStep::Percent { factor: 1.0 }]);
        assert_eq!(f("+20$1"), vec![ThStep::Percent { factor: 1.2 }]);
        let r = split_th_variation(ThKind::Range, "0.5$3").unwrap();
        assert_eq!(r[0], ThStep::Range { offset: -0.5 });
        assert_eq!(r[2], ThStep::Range { offset: 0.5 });
        let c = split_th_variation(ThKind::RangeFromCi, "ci95$5").unwrap();
        assert_eq!(c[4].apply(1.0, Some(0.2), true).unwrap(), 1.2);
        assert!(c[0].apply(1.0, None, true).unwrap_err().contains("ci95"));
        assert!(split_th_variation(ThKind::Percent, "50").is_err());
    }

    #[test]
    fn normal_distribution_is_symmetric_and_spans_the_interval() {
        let s = normal_sample(1.0, 0.3, "ci95", 95.0, 10000, 5).unwrap();
        assert!((s[2] - 1.0).abs() < 1e-9, "{s:?}");
        // the bounds are mean -+ 1.959964 std = mean -+ 0.29999 (std = ci95 / 1.96)
        assert!((s[0] - 0.7).abs() < 1e-5 && (s[4] - 1.3).abs() < 1e-5, "{s:?}");
        assert!((norm_ppf(0.975) - 1.959963984540054).abs() < 1e-12);
    }

    #[test]
    fn value_lists() {
        assert_eq!(parse_value_list("0.1|0.2").unwrap().unwrap(), vec![0.1, 0.2]);
        assert_eq!(parse_value_list("1:2:3").unwrap().unwrap(), vec![1.0, 1.5, 2.0]);
        assert_eq!(parse_value_list("0.2$50$2").unwrap().unwrap(), vec![0.1, 0.30000000000000004, 0.2]);
        assert!(parse_value_list("0.2").is_none());
    }
}
