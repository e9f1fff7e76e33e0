//! Run configuration: `lawine.toml`, `--set key=value`, and com1DFA `.ini`
//! override files. Every model key is a field of [`lawine_dfa::Params`]
//! (documented there and in docs/configuration.md); the run keys are
//! `sim_type_list` and `release_scenario`.

use crate::ini_keys::{f, ini_key, parse_bool, split_list, IniKey};
use crate::variation::{parse_value_list, split_th_variation, th_variation_key, ThName, ThStep};
use lawine_dfa::Params;
use lawine_psa::PsaParams;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// A configuration problem: names the source, the key and what to do.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A configuration file could not be read.
    #[error("{}: cannot read: {cause}", path.display())]
    Read {
        /// the file concerned
        path: PathBuf,
        /// the error of the operating system
        cause: std::io::Error,
    },
    /// A TOML file does not parse.
    #[error("{}: not valid TOML: {msg}", path.display())]
    Toml {
        /// the file concerned
        path: PathBuf,
        /// the parser's message
        msg: String,
    },
    /// A key has a bad value or is unknown.
    #[error("{source_name}: key `{key}`: {msg}")]
    Value {
        /// the file or option the value came from
        source_name: String,
        /// the configuration key
        key: String,
        /// what is wrong and what to do
        msg: String,
    },
    /// A line of a com1DFA `.ini` file does not parse.
    #[error("{}: line {line}: cannot parse `{text}` — use `key = value` lines under [SECTION] headers", path.display())]
    Ini {
        /// the file concerned
        path: PathBuf,
        /// 1-based line number
        line: usize,
        /// the line as read
        text: String,
    },
}

/// Everything one `lawine run` needs to know besides the avalanche directory.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// the solver parameters, defaults overridden by the configuration
    pub params: Params,
    /// the powder-snow cloud's keys (`psa = true` switches it on; docs/model.md §7)
    pub psa: PsaParams,
    /// simulation types (`null`, `ent`, `res`, `entres`, `available`)
    pub sim_types: Vec<String>,
    /// release shapefile stems to run; empty = every shapefile in Inputs/REL
    pub release_scenarios: Vec<String>,
    /// warnings to show the user (unknown or ignored keys)
    pub warnings: Vec<String>,
    /// the merged configuration as a TOML table (written to the summary; it names the
    /// simulations through its hash). Without the cloud it holds no `psa` key, so the names
    /// and outputs of dense-only runs are what they were before the cloud existed.
    pub table: Table,
    /// parameter variations (com1DFA's `*Variation` keys, lists of values): each
    /// combination is one simulation ([`RunConfig::members`]); empty = one plain run
    pub variations: Vec<Variation>,
}

/// A parameter variation of a run (crate::variation, com1DFA 2.1's semantics).
#[derive(Clone, Debug, PartialEq)]
pub enum Variation {
    /// a thickness variation: `key` as given (`relThPercentVariation`), one simulation per step
    Thickness {
        /// the key as given
        key: String,
        /// the thickness varied
        th: ThName,
        /// the steps
        steps: Vec<ThStep>,
    },
    /// a list of values of a numeric key (`key` is lawine's, e.g. `samosat_small.mu`)
    Values {
        /// lawine's key
        key: String,
        /// the values, one simulation each
        values: Vec<f64>,
    },
}

/// One simulation set-up of a varied run: its configuration (the varied values set, and a
/// `variation` table naming them, so that its name differs from the plain run's) and the
/// thickness changes applied to the scenario.
#[derive(Clone, Debug)]
pub struct Member {
    /// the configuration of this member (no variations left)
    pub cfg: RunConfig,
    /// thickness changes for the scenario
    pub th: Vec<(ThName, ThStep)>,
    /// the varied parameters and their values (for the summary)
    pub label: serde_json::Value,
}

impl RunConfig {
    /// The member with the numeric keys `values` (lawine names) set and the thickness steps
    /// `th`; an error names the key whose value is not valid.
    pub fn member(&self, values: &[(String, f64)], th: Vec<(ThName, ThStep)>) -> Result<Member, ConfigError> {
        let mut table = self.table.clone();
        let mut label = serde_json::Map::new();
        let mut vt = Table::new();
        for (k, v) in values {
            if OPTIONAL_KEYS.contains(&k.as_str()) && !(v.is_finite() && *v > 0.0) {
                return Err(ConfigError::Value {
                    source_name: "variation".into(),
                    key: k.clone(),
                    msg: format!("the varied thickness {v} m is not positive — narrow the variation"),
                });
            }
            set_key(&mut table, k, Value::Float(*v));
            label.insert(k.clone(), serde_json::json!(v));
            vt.insert(k.clone(), Value::Float(*v));
        }
        for (name, step) in &th {
            let j = serde_json::to_value(step).unwrap_or_default();
            label.insert(name.key().into(), j);
            if let Ok(t) = Table::try_from(step) {
                vt.insert(name.key().into(), Value::Table(t));
            }
        }
        let b = ConfigBuilder {
            table,
            warnings: vec![],
            variations: vec![],
        };
        let mut cfg = b.build()?;
        // after build: `variation` is no solver key; it names the member (its hash)
        cfg.table.insert("variation".into(), Value::Table(vt));
        Ok(Member {
            cfg,
            th,
            label: serde_json::Value::Object(label),
        })
    }

    /// Every combination of the variations (com1DFA runs the full product), in the order the
    /// keys were given, the first varying slowest; empty without variations.
    pub fn members(&self) -> Result<Vec<Member>, ConfigError> {
        if self.variations.is_empty() {
            return Ok(vec![]);
        }
        let sizes: Vec<usize> = self
            .variations
            .iter()
            .map(|v| match v {
                Variation::Thickness { steps, .. } => steps.len(),
                Variation::Values { values, .. } => values.len(),
            })
            .collect();
        let total = sizes
            .iter()
            .try_fold(1usize, |a, &n| a.checked_mul(n))
            .filter(|&t| t <= crate::variation::MAX_MEMBERS)
            .ok_or_else(|| ConfigError::Value {
                source_name: "variation".into(),
                key: self
                    .variations
                    .iter()
                    .map(|v| match v {
                        Variation::Thickness { key, .. } | Variation::Values { key, .. } => key.as_str(),
                    })
                    .collect::<Vec<_>>()
                    .join(", "),
                msg: format!(
                    "the variations make {} simulations, more than the {} lawine runs at once — use fewer steps or values",
                    sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" x "),
                    crate::variation::MAX_MEMBERS
                ),
            })?;
        let mut out = Vec::with_capacity(total);
        for mut idx in 0..total {
            let mut pick = vec![0; sizes.len()];
            for d in (0..sizes.len()).rev() {
                pick[d] = idx % sizes[d];
                idx /= sizes[d];
            }
            let mut values = vec![];
            let mut th = vec![];
            for (v, &i) in self.variations.iter().zip(&pick) {
                match v {
                    Variation::Thickness { th: name, steps, .. } => th.push((*name, steps[i].clone())),
                    Variation::Values { key, values: vals } => values.push((key.clone(), vals[i])),
                }
            }
            out.push(self.member(&values, th)?);
        }
        Ok(out)
    }
}

/// Set `key` (`a` or `a.b`) in `table`.
fn set_key(table: &mut Table, key: &str, v: Value) {
    if let Some((a, b)) = key.split_once('.') {
        if let Some(Value::Table(sub)) = table.get_mut(a) {
            sub.insert(b.into(), v);
            return;
        }
        let mut sub = Table::new();
        sub.insert(b.into(), v);
        table.insert(a.into(), Value::Table(sub));
    } else {
        table.insert(key.into(), v);
    }
}

/// The value of a numeric key (`a` or `a.b`) in `table`, if set.
pub fn numeric_value(table: &Table, key: &str) -> Option<f64> {
    let v = match key.split_once('.') {
        Some((a, b)) => table.get(a)?.as_table()?.get(b)?,
        None => table.get(key)?,
    };
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// True for a numeric key of the configuration (`a` or `a.b`; float-valued, or one of the
/// optional thickness keys).
pub fn is_numeric_key(key: &str) -> bool {
    if OPTIONAL_KEYS.contains(&key) {
        return true;
    }
    let t = default_table();
    let v = match key.split_once('.') {
        Some((a, b)) => t.get(a).and_then(|x| x.as_table()).and_then(|x| x.get(b)),
        None => t.get(key),
    };
    matches!(v, Some(Value::Float(_)))
}

/// lawine's name of a com1DFA `.ini` key, or the key itself when it is lawine's.
pub fn lawine_key(k: &str) -> Option<String> {
    if is_numeric_key(k) {
        return Some(k.to_string());
    }
    match ini_key(k) {
        IniKey::Map(ours, _) => Some(ours.to_string()),
        _ => None,
    }
}

/// Keys of [`Params`] that are unset by default (all floats).
const OPTIONAL_KEYS: [&str; 3] = ["rel_th", "secondary_rel_th", "ent_th"];

/// The default configuration as a TOML table.
pub fn default_table() -> Table {
    // built once: serialising the defaults is the dearest part of a small configuration
    static DEFAULTS: std::sync::OnceLock<Table> = std::sync::OnceLock::new();
    DEFAULTS
        .get_or_init(|| {
            let mut t = Table::try_from(Params::default()).unwrap_or_default();
            t.insert("sim_type_list".into(), Value::Array(vec![Value::String("available".into())]));
            t.insert("release_scenario".into(), Value::Array(vec![]));
            if let Ok(p) = Table::try_from(PsaParams::default()) {
                t.extend(p);
            }
            t
        })
        .clone()
}

/// True for the keys of the powder-snow cloud ([`PsaParams`]).
fn is_psa_key(k: &str) -> bool {
    k == "psa" || k.starts_with("psa_")
}

/// Builder that merges sources in order: defaults, file, ini, --set.
#[derive(Debug)]
pub struct ConfigBuilder {
    table: Table,
    warnings: Vec<String>,
    variations: Vec<Variation>,
}

impl Default for ConfigBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl ConfigBuilder {
    /// A builder with the defaults only.
    pub fn new() -> Self {
        ConfigBuilder {
            table: default_table(),
            warnings: vec![],
            variations: vec![],
        }
    }

    /// Merge a `lawine.toml` file.
    pub fn toml_file(mut self, path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|cause| ConfigError::Read { path: path.into(), cause })?;
        let t: Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Toml {
            path: path.into(),
            msg: e.message().to_string(),
        })?;
        let name = path.display().to_string();
        self.merge_table(&name, t)?;
        Ok(self)
    }

    /// A thickness variation key or a list for a numeric key becomes a [`Variation`]; true
    /// when taken.
    fn take_variation(&mut self, src: &str, key: &str, v: &Value) -> Result<bool, ConfigError> {
        let err = |msg: String| ConfigError::Value {
            source_name: src.into(),
            key: key.into(),
            msg,
        };
        if let Some((th, kind)) = th_variation_key(key) {
            let Value::String(s) = v else {
                return Err(err(format!("expected a variation string such as \"50$3\", got {v}")));
            };
            if s.trim().is_empty() {
                return Ok(true);
            }
            let steps = split_th_variation(kind, s).map_err(err)?;
            self.variations
                .retain(|x| !matches!(x, Variation::Thickness { th: t, .. } if *t == th));
            self.variations.push(Variation::Thickness {
                key: key.into(),
                th,
                steps,
            });
            return Ok(true);
        }
        if !is_numeric_key(key) {
            return Ok(false);
        }
        let values = match v {
            Value::Array(a) => a
                .iter()
                .map(|x| {
                    x.as_float()
                        .or_else(|| x.as_integer().map(|i| i as f64))
                        .ok_or_else(|| err(format!("expected numbers, got {x}")))
                })
                .collect::<Result<Vec<f64>, _>>()?,
            Value::String(s) => match parse_value_list(s) {
                Some(r) => r.map_err(err)?,
                None => return Ok(false),
            },
            _ => return Ok(false),
        };
        if values.is_empty() {
            return Err(err("an empty list of values".into()));
        }
        self.variations
            .retain(|x| !matches!(x, Variation::Values { key: k, .. } if k == key));
        self.variations.push(Variation::Values { key: key.into(), values });
        Ok(true)
    }

    fn merge_table(&mut self, src: &str, t: Table) -> Result<(), ConfigError> {
        for (k, v) in t {
            if k == "probana" {
                continue; // the settings of `lawine ensemble`, read there
            }
            if let Value::Table(sub) = &v {
                if self.table.get(&k).is_some_and(|d| d.is_table()) {
                    let mut rest = Table::new();
                    for (sk, sv) in sub {
                        if !self.take_variation(src, &format!("{k}.{sk}"), sv)? {
                            rest.insert(sk.clone(), sv.clone());
                        }
                    }
                    self.merge_inner(src, k, Value::Table(rest))?;
                    continue;
                }
            }
            if self.take_variation(src, &k, &v)? {
                continue;
            }
            self.merge_inner(src, k, v)?;
        }
        Ok(())
    }

    fn merge_inner(&mut self, src: &str, k: String, v: Value) -> Result<(), ConfigError> {
        {
            match (self.table.get_mut(&k), v) {
                (Some(Value::Table(dst)), Value::Table(sub)) => {
                    for (sk, sv) in sub {
                        if dst.contains_key(&sk) {
                            let want = dst.get(&sk).cloned();
                            dst.insert(sk.clone(), coerce(src, &format!("{k}.{sk}"), want.as_ref(), sv)?);
                        } else {
                            self.warnings.push(format!("{src}: unknown key `{k}.{sk}` ignored"));
                        }
                    }
                }
                (Some(old), v) => {
                    let want = old.clone();
                    *old = coerce(src, &k, Some(&want), v)?;
                }
                (None, v) if OPTIONAL_KEYS.contains(&k.as_str()) => {
                    let v = coerce(src, &k, Some(&Value::Float(0.0)), v)?;
                    self.table.insert(k, v);
                }
                (None, _) => self
                    .warnings
                    .push(format!("{src}: unknown key `{k}` ignored (see docs/configuration.md for the keys)")),
            }
        }
        Ok(())
    }

    /// Apply one `key=value` (`--set`). The value is TOML (`0.2`, `true`,
    /// `"Coulomb"`); a bare word is taken as a string.
    pub fn set(mut self, kv: &str) -> Result<Self, ConfigError> {
        let src = format!("--set {kv}");
        let Some((k, v)) = kv.split_once('=') else {
            return Err(ConfigError::Value {
                source_name: src,
                key: kv.into(),
                msg: "expected key=value".into(),
            });
        };
        let (k, v) = (k.trim(), v.trim());
        let val = parse_scalar(v);
        let mut t = Table::new();
        if let Some((a, b)) = k.split_once('.') {
            let mut sub = Table::new();
            sub.insert(b.into(), val);
            t.insert(a.into(), Value::Table(sub));
        } else {
            t.insert(k.into(), val);
        }
        let before = self.warnings.len();
        self.merge_table(&src, t)?;
        if self.warnings.len() > before {
            // an unknown --set key is an error: the user typed it on purpose
            self.warnings.truncate(before);
            return Err(ConfigError::Value {
                source_name: "--set".into(),
                key: k.into(),
                msg: "no such key — see docs/configuration.md for the keys".into(),
            });
        }
        Ok(self)
    }

    /// Merge a com1DFA `.ini` override file (e.g. `avaKot_com1DFACfg.ini`).
    pub fn ini_file(mut self, path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|cause| ConfigError::Read { path: path.into(), cause })?;
        let src = path.display().to_string();
        let mut section = String::new();
        for (no, line) in text.lines().enumerate() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') || l.starts_with(';') {
                continue;
            }
            if l.starts_with('[') {
                if !l.ends_with(']') {
                    return Err(ConfigError::Ini {
                        path: path.into(),
                        line: no + 1,
                        text: l.into(),
                    });
                }
                section = l[1..l.len() - 1].trim().to_string();
                continue;
            }
            let Some((k, v)) = l.split_once('=').or_else(|| l.split_once(':')) else {
                return Err(ConfigError::Ini {
                    path: path.into(),
                    line: no + 1,
                    text: l.into(),
                });
            };
            let (k, v) = (k.trim(), v.trim());
            let here = format!("{src} [{section}]");
            if section.eq_ignore_ascii_case("PSA") {
                if v.is_empty() {
                    continue;
                }
                let val = psa_ini_value(k, v).map_err(|msg| ConfigError::Value {
                    source_name: here.clone(),
                    key: k.into(),
                    msg,
                })?;
                let mut t = Table::new();
                t.insert(k.into(), val);
                self.merge_table(&here, t)?;
                continue;
            }
            if th_variation_key(k).is_some() {
                self.take_variation(&here, k, &Value::String(v.into()))?;
                continue;
            }
            match ini_key(k) {
                IniKey::Map(ours, conv) => {
                    if v.is_empty() {
                        continue; // com1DFA: empty = not set
                    }
                    // a list of values (`a|b`, `start:stop:n`, `ref$percent$n`) for a numeric key
                    let taken = self.take_variation(&here, ours, &Value::String(v.into())).map_err(|e| match e {
                        ConfigError::Value { source_name, msg, .. } => ConfigError::Value {
                            source_name,
                            key: k.into(),
                            msg,
                        },
                        o => o,
                    })?;
                    if taken {
                        continue;
                    }
                    let val = conv(v).map_err(|msg| ConfigError::Value {
                        source_name: here.clone(),
                        key: k.into(),
                        msg,
                    })?;
                    let mut t = Table::new();
                    if let Some((a, b)) = ours.split_once('.') {
                        let mut sub = Table::new();
                        sub.insert(b.into(), val);
                        t.insert(a.into(), Value::Table(sub));
                    } else {
                        t.insert(ours.into(), val);
                    }
                    self.merge_table(&here, t)?;
                }
                IniKey::Ignored(why) => self.warnings.push(format!("{here}: `{k}` is not used by lawine ({why}); ignored")),
                IniKey::Unknown => self.warnings.push(format!("{here}: unknown key `{k}` ignored")),
            }
        }
        Ok(self)
    }

    /// The configuration: defaults, then the sources in the order they were added; unknown keys and bad values are errors.
    pub fn build(self) -> Result<RunConfig, ConfigError> {
        let mut pt = self.table.clone();
        let sim = pt.remove("sim_type_list");
        let rel = pt.remove("release_scenario");
        let psa_table: Table = pt
            .iter()
            .filter(|(k, _)| is_psa_key(k))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        pt.retain(|k, _| !is_psa_key(k));
        let psa: PsaParams = psa_table.try_into().map_err(|e: toml::de::Error| ConfigError::Value {
            source_name: "configuration".into(),
            key: "psa".into(),
            msg: e.message().to_string(),
        })?;
        let mut table = self.table.clone();
        if !psa.psa {
            table.retain(|k, _| !is_psa_key(k));
        }
        let params: Params = pt.clone().try_into().map_err(|e: toml::de::Error| {
            // serde names no key for e.g. an unknown enum variant: find the key that fails alone
            let mut base = default_table();
            base.retain(|k, _| !is_psa_key(k) && k != "sim_type_list" && k != "release_scenario");
            let key = pt
                .iter()
                .find(|(k, v)| {
                    let mut t = base.clone();
                    t.insert((*k).clone(), (*v).clone());
                    t.try_into::<Params>().is_err()
                })
                .map(|(k, _)| k.clone())
                .unwrap_or_else(|| "?".into());
            ConfigError::Value {
                source_name: "configuration".into(),
                key,
                msg: e.message().to_string(),
            }
        })?;
        params.validate().map_err(|e| ConfigError::Value {
            source_name: "configuration".into(),
            key: e.key.into(),
            msg: format!("{} (value {})", e.why, e.value),
        })?;
        // the cloud's cells no finer than the dense mesh's (checked again against the mesh built)
        psa.validate(psa.psa.then_some(params.mesh_cell_size))
            .map_err(|e| ConfigError::Value {
                source_name: "configuration".into(),
                key: e.key.into(),
                msg: format!("must be {} (value {})", e.range, e.value),
            })?;
        let strings = |v: Option<Value>, key: &str| -> Result<Vec<String>, ConfigError> {
            match v {
                None => Ok(vec![]),
                Some(Value::String(s)) => Ok(split_list(&s)),
                Some(Value::Array(a)) => a
                    .into_iter()
                    .map(|x| match x {
                        Value::String(s) => Ok(s),
                        o => Err(ConfigError::Value {
                            source_name: "configuration".into(),
                            key: key.into(),
                            msg: format!("expected strings, got {o}"),
                        }),
                    })
                    .collect(),
                Some(o) => Err(ConfigError::Value {
                    source_name: "configuration".into(),
                    key: key.into(),
                    msg: format!("expected a list of strings, got {o}"),
                }),
            }
        };
        let sim_types = strings(sim, "sim_type_list")?;
        for s in &sim_types {
            if !["null", "ent", "res", "entres", "available", "msc"].contains(&s.as_str()) {
                return Err(ConfigError::Value {
                    source_name: "configuration".into(),
                    key: "sim_type_list".into(),
                    msg: format!("unknown simulation type `{s}` — use null, ent, res, entres, msc or available"),
                });
            }
        }
        let release_scenarios = strings(rel, "release_scenario")?
            .into_iter()
            .map(|s| s.trim_end_matches(".shp").to_string())
            .collect();
        Ok(RunConfig {
            params,
            psa,
            sim_types,
            release_scenarios,
            warnings: self.warnings,
            table,
            variations: self.variations,
        })
    }
}

fn parse_scalar(v: &str) -> Value {
    let doc = format!("x = {v}");
    match doc.parse::<Table>() {
        Ok(mut t) => t.remove("x").unwrap_or(Value::String(v.into())),
        Err(_) => Value::String(v.trim_matches('"').into()),
    }
}

/// Convert `v` to the type of `want`, or explain.
fn coerce(src: &str, key: &str, want: Option<&Value>, v: Value) -> Result<Value, ConfigError> {
    let err = |msg: String| ConfigError::Value {
        source_name: src.into(),
        key: key.into(),
        msg,
    };
    match (want, v) {
        (Some(Value::Float(_)), Value::Integer(i)) => Ok(Value::Float(i as f64)),
        (Some(Value::Float(_)), Value::Float(f)) => Ok(Value::Float(f)),
        (Some(Value::Float(_)), Value::String(s)) => s
            .trim()
            .parse::<f64>()
            .map(Value::Float)
            .map_err(|_| err(format!("`{s}` is not a number"))),
        (Some(Value::Integer(_)), Value::Integer(i)) => Ok(Value::Integer(i)),
        (Some(Value::Integer(_)), Value::Float(f)) if f.fract() == 0.0 => Ok(Value::Integer(f as i64)),
        (Some(Value::Integer(_)), Value::String(s)) => s
            .trim()
            .parse::<i64>()
            .map(Value::Integer)
            .map_err(|_| err(format!("`{s}` is not an integer"))),
        (Some(Value::Boolean(_)), Value::Boolean(b)) => Ok(Value::Boolean(b)),
        (Some(Value::Boolean(_)), Value::String(s)) => parse_bool(&s).map(Value::Boolean).map_err(err),
        (Some(Value::Boolean(_)), Value::Integer(i)) if i == 0 || i == 1 => Ok(Value::Boolean(i == 1)),
        (Some(Value::String(_)), Value::String(s)) => Ok(Value::String(s)),
        (Some(Value::Array(_)), Value::Array(a)) => Ok(Value::Array(a)),
        (Some(Value::Array(_)), Value::String(s)) => Ok(Value::Array(split_list(&s).into_iter().map(Value::String).collect())),
        (None, v) => Ok(v), // optional key (e.g. rel_th) absent from defaults
        (Some(w), v) => Err(err(format!("expected a {} but got `{v}`", w.type_str()))),
    }
}

/// A value of the `[PSA]` section (lawine's key names): a boolean for `psa`, else a number.
fn psa_ini_value(k: &str, v: &str) -> Result<Value, String> {
    match default_table().get(k) {
        Some(Value::Boolean(_)) => parse_bool(v).map(Value::Boolean),
        Some(_) => f(v),
        None => Err("no such key of the powder-snow cloud — see docs/configuration.md".into()),
    }
}

#[cfg(test)]
mod tests;
