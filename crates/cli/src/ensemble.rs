//! `lawine ensemble DIR`: com1DFA's probability analysis (AvaFrame `ana4Stats/probAna`,
//! `runAna4ProbAna`; settings of `ana4Stats/probAnaCfg.ini`). The members are drawn from the
//! `[PROBRUN]` settings — `samplingStrategy = 1`: `nSample` sets by latin-hypercube sampling of
//! the `varParList` parameters between their bounds (percent: ref ± value %, range: ref ±
//! value, rangefromci: each feature's thickness ± its `ci95`), seeded by `sampleSeed`;
//! `samplingStrategy = 2`: one parameter at a time in `numberOfSteps` steps (percent, range,
//! rangefromci, normaldistribution), the others at their reference values —, each run as
//! `lawine run` runs a simulation (own name, skipped when complete), and per release scenario
//! and simulation type the fraction of members whose peak field `peakVar` exceeds `peakLim`
//! (com1DFA: `> peakLim`) plus the per-cell mean, min, max, 5th and 95th percentile of the
//! peak fields go to `Outputs/lawine/probability/`.

use crate::job::{Ctx, SimOutput};
use crate::render::{self, MapSpec, Outline, Window};
use crate::RunOpts;
use anyhow::{bail, Context, Result};
use lawine_io::config::{lawine_key, numeric_value, Member, RunConfig};
use lawine_io::variation::{linspace, normal_sample, parse_value_list, split_th_variation, ThKind, ThName, ThStep, MAX_MEMBERS};
use lawine_io::Raster;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `lawine ensemble`.
// the field docs are also the `--help` text, where section names stay in brackets
#[allow(rustdoc::broken_intra_doc_links)]
#[derive(clap::Args, Clone, Debug)]
pub struct EnsembleOpts {
    /// avalanche directory (holds Inputs/)
    pub dir: PathBuf,
    /// com1DFA probAna settings (a probAnaCfg.ini with [GENERAL] peakVar, peakLim and [PROBRUN] varParList, ...); default: the [probana] table of lawine.toml, else probAna's defaults
    #[arg(long)]
    pub probana: Option<PathBuf>,
    #[command(flatten)]
    /// the options of `lawine run`
    pub run: RunOpts,
}

/// The probAna settings (names and defaults of AvaFrame's `probAnaCfg.ini`).
#[derive(Clone, Debug, PartialEq)]
pub struct ProbAna {
    /// where the settings came from (for messages)
    pub source: String,
    /// parameters to vary (`varParList`)
    pub var_par_list: Vec<String>,
    /// per parameter: percent, range, rangefromci or normaldistribution (`variationType`)
    pub variation_type: Vec<String>,
    /// per parameter: the variation value (`variationValue`; `ci95` for rangefromci)
    pub variation_value: Vec<String>,
    /// per parameter: steps for samplingStrategy 2 (`numberOfSteps`)
    pub number_of_steps: Vec<String>,
    /// 1: latin hypercube over all parameters; 2: one at a time (`samplingStrategy`)
    pub sampling_strategy: i64,
    /// sample size for samplingStrategy 1 (`nSample`)
    pub n_sample: usize,
    /// `latin` (`sampleMethod`)
    pub sample_method: String,
    /// seed of the sample (`sampleSeed`)
    pub sample_seed: u64,
    /// peak field of the probability (`peakVar`: ppr, pft or pfv)
    pub peak_var: String,
    /// threshold (`peakLim`, in the unit of the peak field)
    pub peak_lim: f64,
    /// normal distribution: central interval [%] (`minMaxInterval`)
    pub min_max_interval: f64,
    /// normal distribution: `ci95` or `std` (`buildType`)
    pub build_type: String,
    /// normal distribution: CDF support points (`support`)
    pub support: usize,
}

impl Default for ProbAna {
    fn default() -> Self {
        ProbAna {
            source: "probAna defaults".into(),
            var_par_list: vec!["relTh".into(), "musamosat".into()],
            variation_type: vec!["rangefromci".into(), "percent".into()],
            variation_value: vec!["ci95".into(), "30".into()],
            number_of_steps: vec!["20".into(), "20".into()],
            sampling_strategy: 1,
            n_sample: 40,
            sample_method: "latin".into(),
            sample_seed: 12345,
            peak_var: "ppr".into(),
            peak_lim: 1.0,
            min_max_interval: 95.0,
            build_type: "ci95".into(),
            support: 10000,
        }
    }
}

fn split(v: &str) -> Vec<String> {
    v.split('|').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect()
}

impl ProbAna {
    fn set(&mut self, key: &str, v: &str) -> Result<bool, String> {
        let int = |v: &str| v.trim().parse::<i64>().map_err(|_| format!("`{v}` is not an integer"));
        let flt = |v: &str| v.trim().parse::<f64>().map_err(|_| format!("`{v}` is not a number"));
        match key {
            "varParList" | "var_par_list" => self.var_par_list = split(v),
            "variationType" | "variation_type" => self.variation_type = split(v),
            "variationValue" | "variation_value" => self.variation_value = split(v),
            "numberOfSteps" | "number_of_steps" => self.number_of_steps = split(v),
            "samplingStrategy" | "sampling_strategy" => self.sampling_strategy = int(v)?,
            "nSample" | "n_sample" => self.n_sample = usize::try_from(int(v)?).map_err(|_| format!("`{v}` is not a sample size"))?,
            "sampleMethod" | "sample_method" => self.sample_method = v.trim().to_string(),
            "sampleSeed" | "sample_seed" => self.sample_seed = int(v)? as u64,
            "peakVar" | "peak_var" => self.peak_var = v.trim().to_string(),
            "peakLim" | "peak_lim" => self.peak_lim = flt(v)?,
            "minMaxInterval" | "min_max_interval" => self.min_max_interval = flt(v)?,
            "buildType" | "build_type" => self.build_type = v.trim().to_string(),
            "support" => self.support = usize::try_from(int(v)?).map_err(|_| format!("`{v}` is not a count"))?,
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Read a probAna `.ini` (sections GENERAL, PROBRUN, in1Data_computeFromDistribution_override;
    /// other keys, e.g. of PLOT, are ignored).
    pub fn from_ini(path: &Path) -> Result<ProbAna> {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
        let mut p = ProbAna {
            source: path.display().to_string(),
            ..ProbAna::default()
        };
        let mut section = String::new();
        for (no, line) in text.lines().enumerate() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') || l.starts_with(';') {
                continue;
            }
            if l.starts_with('[') && l.ends_with(']') {
                section = l[1..l.len() - 1].trim().to_string();
                continue;
            }
            let Some((k, v)) = l.split_once('=') else {
                bail!(
                    "{}: line {}: cannot parse `{l}` — use `key = value` lines under [SECTION] headers",
                    path.display(),
                    no + 1
                );
            };
            if !["GENERAL", "PROBRUN", "in1Data_computeFromDistribution_override"].contains(&section.as_str()) {
                continue;
            }
            let (k, v) = (k.trim(), v.trim());
            p.set(k, v)
                .map_err(|m| anyhow::anyhow!("{}: [{section}] key `{k}`: {m}", path.display()))?;
        }
        Ok(p)
    }

    /// Read the `[probana]` table of a lawine.toml (snake_case keys; lists as arrays or `a|b`).
    pub fn from_toml(path: &Path) -> Result<Option<ProbAna>> {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
        let t: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{}: not valid TOML: {}", path.display(), e.message()))?;
        let Some(tab) = t.get("probana").and_then(|v| v.as_table()) else {
            return Ok(None);
        };
        let mut p = ProbAna {
            source: format!("{} [probana]", path.display()),
            ..ProbAna::default()
        };
        for (k, v) in tab {
            let s = match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Array(a) => a
                    .iter()
                    .map(|x| match x {
                        toml::Value::String(s) => s.clone(),
                        o => o.to_string(),
                    })
                    .collect::<Vec<_>>()
                    .join("|"),
                o => o.to_string(),
            };
            let known = p.set(k, &s).map_err(|m| anyhow::anyhow!("{}: key `probana.{k}`: {m}", p.source))?;
            if !known {
                bail!("{}: unknown key `probana.{k}` — see docs/configuration.md (probana)", p.source);
            }
        }
        Ok(Some(p))
    }

    /// Check the settings; an error names the source and the key.
    pub fn validate(&self) -> Result<()> {
        let src = &self.source;
        if self.var_par_list.is_empty() {
            bail!("{src}: key `varParList`: no parameter to vary — list them separated by |, e.g. relTh|musamosat");
        }
        let n = self.var_par_list.len();
        if n > 64 {
            bail!("{src}: key `varParList`: {n} parameters — lawine varies at most 64 at once");
        }
        if self.variation_type.len() != n || self.variation_value.len() != n {
            bail!("{src}: keys `variationType` and `variationValue`: one value per parameter of varParList ({n}) is needed");
        }
        match self.sampling_strategy {
            1 => {
                if !self.sample_method.eq_ignore_ascii_case("latin") {
                    bail!("{src}: key `sampleMethod`: `{}` is not supported — use latin", self.sample_method);
                }
                if self.n_sample == 0 || self.n_sample > MAX_MEMBERS {
                    bail!(
                        "{src}: key `nSample`: {} is not a sample size lawine runs — use 1 to {MAX_MEMBERS}",
                        self.n_sample
                    );
                }
            }
            2 => {
                if self.number_of_steps.len() != n {
                    bail!("{src}: key `numberOfSteps`: one value per parameter of varParList ({n}) is needed");
                }
                let total = self
                    .number_of_steps
                    .iter()
                    .map(|s| s.trim().parse::<usize>().unwrap_or(0))
                    .fold(0usize, usize::saturating_add);
                if total > MAX_MEMBERS {
                    bail!("{src}: key `numberOfSteps`: {total} members in all, more than the {MAX_MEMBERS} lawine runs at once — use fewer steps");
                }
            }
            o => bail!("{src}: key `samplingStrategy`: `{o}` is not an option — use 1 (latin hypercube) or 2 (one at a time)"),
        }
        for (t, v) in self.variation_type.iter().zip(&self.variation_value) {
            let t = t.to_ascii_lowercase();
            let ok = match self.sampling_strategy {
                1 => ["percent", "range", "rangefromci"].contains(&t.as_str()),
                _ => ["percent", "range", "rangefromci", "normaldistribution"].contains(&t.as_str()),
            };
            if !ok {
                bail!(
                    "{src}: key `variationType`: `{t}` is not a variation type — use percent, range, rangefromci{}",
                    if self.sampling_strategy == 2 {
                        " or normaldistribution"
                    } else {
                        " (normaldistribution only with samplingStrategy = 2)"
                    }
                );
            }
            if (t == "rangefromci") != v.eq_ignore_ascii_case("ci95") {
                bail!("{src}: key `variationValue`: `{v}` — rangefromci takes ci95 as its value and only it does");
            }
            if t != "rangefromci" && !(t == "normaldistribution" && v == "-") && v.parse::<f64>().is_err() {
                bail!("{src}: key `variationValue`: `{v}` is not a number");
            }
        }
        if !["ppr", "pft", "pfv"].contains(&self.peak_var.as_str()) {
            bail!(
                "{src}: key `peakVar`: `{}` is not a peak field of lawine — use ppr, pft or pfv",
                self.peak_var
            );
        }
        if !self.peak_lim.is_finite() {
            bail!("{src}: key `peakLim`: must be a number");
        }
        Ok(())
    }

    /// The members of the ensemble for the base configuration `cfg`; an error names the key.
    pub fn members(&self, cfg: &RunConfig) -> Result<Vec<Member>> {
        self.validate()?;
        let src = &self.source;
        enum Par {
            Th(ThName),
            Key(String, f64),
        }
        let mut pars = vec![];
        for (i, name) in self.var_par_list.iter().enumerate() {
            if let Some(th) = ThName::parse(name) {
                pars.push(Par::Th(th));
                continue;
            }
            let Some(key) = lawine_key(name).filter(|k| lawine_io::config::is_numeric_key(k)) else {
                bail!("{src}: key `varParList`: `{name}` is not a numeric parameter of lawine — use relTh, entTh, secondaryRelTh, a com1DFA name (musamosat, musamosatsmall, ...) or a lawine key (samosat_small.mu)");
            };
            let Some(r) = numeric_value(&cfg.table, &key) else {
                bail!("{src}: key `varParList`: `{name}` has no reference value in the configuration — set it");
            };
            if self.variation_type[i].eq_ignore_ascii_case("rangefromci") {
                bail!("{src}: key `variationType`: rangefromci is only for relTh, entTh and secondaryRelTh, not `{name}`");
            }
            pars.push(Par::Key(key, r));
        }
        let mk = |values: Vec<(String, f64)>, th: Vec<(ThName, ThStep)>| cfg.member(&values, th).map_err(|e| anyhow::anyhow!("{src}: {e}"));
        let mut out = vec![];
        if self.sampling_strategy == 1 {
            let sample = latin_hypercube(self.n_sample, pars.len(), self.sample_seed);
            for row in sample {
                let mut values = vec![];
                let mut th = vec![];
                for (j, par) in pars.iter().enumerate() {
                    let kind = self.variation_type[j].to_ascii_lowercase();
                    let val = self.variation_value[j].parse::<f64>().unwrap_or(0.0);
                    match par {
                        Par::Th(t) => th.push((
                            *t,
                            ThStep::Sample {
                                kind,
                                value: val,
                                u: row[j],
                            },
                        )),
                        Par::Key(k, r) => {
                            let (lb, ub) = if kind == "percent" {
                                (r - r * (val / 100.0), r + r * (val / 100.0))
                            } else {
                                (r - val, r + val)
                            };
                            values.push((k.clone(), lb + row[j] * (ub - lb)));
                        }
                    }
                }
                out.push(mk(values, th)?);
            }
        } else {
            for (j, par) in pars.iter().enumerate() {
                let kind = self.variation_type[j].to_ascii_lowercase();
                let val = &self.variation_value[j];
                let steps = &self.number_of_steps[j];
                let bad = |m: String| anyhow::anyhow!("{src}: key `numberOfSteps` / `variationValue` of `{}`: {m}", self.var_par_list[j]);
                match par {
                    Par::Th(t) => {
                        let (k, spec) = match kind.as_str() {
                            "percent" => (ThKind::Percent, format!("{val}${steps}")),
                            "range" => (ThKind::Range, format!("{val}${steps}")),
                            "rangefromci" => (ThKind::RangeFromCi, format!("ci95${steps}")),
                            _ => (
                                ThKind::Dist,
                                format!(
                                    "normaldistribution${steps}${val}${}${}${}",
                                    self.min_max_interval, self.build_type, self.support
                                ),
                            ),
                        };
                        for s in split_th_variation(k, &spec).map_err(bad)? {
                            out.push(mk(vec![], vec![(*t, s)])?);
                        }
                    }
                    Par::Key(key, r) => {
                        let n = steps
                            .parse::<usize>()
                            .ok()
                            .filter(|&n| n >= 1)
                            .ok_or_else(|| bad(format!("`{steps}` is not a number of steps")))?;
                        let v: f64 = val.parse().map_err(|_| bad(format!("`{val}` is not a number")))?;
                        let values = match kind.as_str() {
                            "percent" => parse_value_list(&format!("{r}${v}${n}")).unwrap_or(Ok(vec![*r])).map_err(bad)?,
                            "range" if val.starts_with(['+', '-']) => linspace(r + v, *r, n),
                            "range" => linspace(r - v, r + v, n),
                            _ => normal_sample(*r, v, &self.build_type, self.min_max_interval, self.support, n).map_err(bad)?,
                        };
                        for x in values {
                            out.push(mk(vec![(key.clone(), x)], vec![])?);
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

/// A latin-hypercube sample of `n` points in \[0, 1)^`d` (as scipy's `qmc.LatinHypercube`
/// with scrambling: per dimension a random permutation of the `n` strata, a uniform draw in
/// each), from a PCG-64 generator seeded with `seed`.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut cols = Vec::with_capacity(d);
    for _ in 0..d {
        let mut perm: Vec<usize> = (0..n).collect();
        perm.shuffle(&mut rng);
        let col: Vec<f64> = perm.iter().map(|&k| (k as f64 + rng.random::<f64>()) / n as f64).collect();
        cols.push(col);
    }
    (0..n).map(|i| cols.iter().map(|c| c[i]).collect()).collect()
}

/// The `q`-quantile of sorted values (numpy's default, linear interpolation).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The probability and statistics rasters of one group of members (same release scenario
/// and simulation type), in the order: probability, mean, min, max, p05, p95.
pub fn statistics(fields: &[Vec<f64>], lim: f64) -> [Vec<f64>; 6] {
    let n = fields[0].len();
    let m = fields.len() as f64;
    let mut out: [Vec<f64>; 6] = Default::default();
    for o in out.iter_mut() {
        o.reserve(n);
    }
    let mut col = Vec::with_capacity(fields.len());
    for c in 0..n {
        col.clear();
        // a cell never reached (NaN) counts as 0
        col.extend(fields.iter().map(|f| if f[c].is_finite() { f[c] } else { 0.0 }));
        let exceed = col.iter().filter(|&&v| v > lim).count() as f64;
        out[0].push(exceed / m);
        col.sort_by(f64::total_cmp);
        let max = col[col.len() - 1];
        let reached = max > 0.0;
        let nan_if = |v: f64| if reached { v } else { f64::NAN };
        out[1].push(nan_if(col.iter().sum::<f64>() / m));
        out[2].push(nan_if(col[0]));
        out[3].push(nan_if(max));
        out[4].push(nan_if(quantile(&col, 0.05)));
        out[5].push(nan_if(quantile(&col, 0.95)));
    }
    out
}

/// The statistics of [`statistics`] that a group `rel`_`ty` writes, in their order: the file
/// name stems under `probability/` (without extension) for peak field `var` and limit `lim`.
pub fn group_names(rel: &str, ty: &str, var: &str, lim: f64) -> [String; 6] {
    [
        format!("{rel}_{ty}_prob_{var}_lim{lim}"),
        format!("{rel}_{ty}_{var}_mean"),
        format!("{rel}_{ty}_{var}_min"),
        format!("{rel}_{ty}_{var}_max"),
        format!("{rel}_{ty}_{var}_p05"),
        format!("{rel}_{ty}_{var}_p95"),
    ]
}

/// Write the six rasters of one group (release scenario `rel`, simulation type `ty`) into
/// `dir` on grid `geom` with `crs`, as `ext` (asc or tif); returns the paths in the order of
/// [`statistics`].
#[allow(clippy::too_many_arguments)]
pub fn write_group(
    dir: &Path,
    rel: &str,
    ty: &str,
    var: &str,
    lim: f64,
    stats: &[Vec<f64>; 6],
    geom: &lawine_io::GridGeom,
    crs: &lawine_io::Crs,
    ext: &str,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder — check the permissions", dir.display()))?;
    let mut paths = vec![];
    for (name, data) in group_names(rel, ty, var, lim).iter().zip(stats.iter()) {
        let p = dir.join(format!("{name}.{ext}"));
        let r = Raster {
            geom: geom.clone(),
            data: data.clone(),
        };
        lawine_io::write_raster(&p, &r, crs)?;
        paths.push(p);
    }
    Ok(paths)
}

/// Write the probability rasters of every group and return the report's HTML section.
pub fn write_probability(ctx: &Ctx, outs: &[SimOutput], pa: &ProbAna) -> Result<String> {
    let dir = ctx.out_dir.join("probability");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create the folder — check the permissions", dir.display()))?;
    // groups in job order
    let mut groups: Vec<((String, String), Vec<&SimOutput>)> = vec![];
    for o in outs {
        let key = (
            o.summary["release_scenario"].as_str().unwrap_or("").to_string(),
            o.summary["sim_type"].as_str().unwrap_or("").to_string(),
        );
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(o),
            None => groups.push((key, vec![o])),
        }
    }
    let t = ctx.terrain;
    let g = &t.dem.geom;
    let hs = render::hillshade(&t.dem);
    let mut html = String::from("<section class=\"sim\" id=\"probability\"><h2>Ensemble: probability maps</h2>");
    let _ = write!(
        html,
        "<p class=\"meta\">{} member(s) from {} · P = fraction of members with {} &gt; {} ({}) · the line is the P = 0.95 contour · rasters in <code>probability/</code></p>",
        outs.len(),
        html_esc(&pa.source),
        pa.peak_var,
        pa.peak_lim,
        if pa.peak_var == "ppr" { "kPa" } else if pa.peak_var == "pft" { "m" } else { "m/s" }
    );
    for ((rel, ty), members) in &groups {
        let mut fields = vec![];
        for o in members {
            let f = o
                .peak_file("dfa", &pa.peak_var)
                .with_context(|| format!("{}: no {} peak file", o.name, pa.peak_var))?;
            let (r, _) = lawine_io::read_raster(&f)?;
            if r.geom.ncols != g.ncols || r.geom.nrows != g.nrows {
                bail!("{}: not on the grid of the DEM", f.display());
            }
            fields.push(r.data);
        }
        let stats = statistics(&fields, pa.peak_lim);
        write_group(&dir, rel, ty, &pa.peak_var, pa.peak_lim, &stats, g, &t.crs, &t.ext)?;
        // the map: P over the hillshade, blank where 0, with the 0.95 contour
        let prob: Vec<f64> = stats[0].iter().map(|&v| if v > 0.0 { v } else { f64::NAN }).collect();
        let rel_path = ctx
            .ava
            .rel
            .iter()
            .find(|r| r.file_stem().is_some_and(|s| s.to_string_lossy() == *rel));
        let polys: Vec<_> = rel_path
            .and_then(|p| lawine_io::read_polygons(p).ok())
            .map(|(f, _)| f.into_iter().map(|f| f.polygon).collect())
            .unwrap_or_default();
        let win = Window::around(g.ncols, g.nrows, |c| prob[c].is_finite());
        let unit = match pa.peak_var.as_str() {
            "ppr" => "kPa",
            "pft" => "m",
            _ => "m/s",
        };
        let title = format!("probability {} > {} {unit}", pa.peak_var, pa.peak_lim);
        let spec = MapSpec {
            values: &prob,
            gradient: colorous::VIRIDIS,
            gradient_range: (0.0, 1.0),
            title: &title,
            unit: "-",
            contour: Some((0.95, "P = 0.95")),
        };
        let outlines = [Outline {
            polygons: &polys,
            lines: &[],
            color: [0, 0, 0],
            width: 2.6,
            dash: None,
            label: "release",
        }];
        let img = crate::map::render_map(&t.dem, &hs, win, &spec, &outlines);
        let bytes = img.encode_png();
        lawine_io::write_atomic(&dir.join(format!("{rel}_{ty}_prob.png")), &bytes)?;
        let area95 = stats[0].iter().filter(|&&v| v >= 0.95).count() as f64 * g.csz * g.csz;
        let _ = write!(
            html,
            "<h3>{} · {} · {} members</h3><figure><img src=\"data:image/png;base64,{}\" width=\"{}\" height=\"{}\" alt=\"probability map of {}\"><figcaption>Probability that {} exceeds {}; P ≥ 0.95 on {:.0} m².</figcaption></figure>",
            html_esc(rel),
            html_esc(ty),
            members.len(),
            render::base64(&bytes),
            img.w,
            img.h,
            html_esc(rel),
            pa.peak_var,
            pa.peak_lim,
            area95
        );
    }
    html.push_str("</section>");
    Ok(html)
}

fn html_esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// What an ensemble needs before its members run: the options, the configuration, the probAna
/// settings and the members, every setting checked.
struct Setup {
    opts: RunOpts,
    cfg: RunConfig,
    pa: ProbAna,
    members: Vec<Member>,
}

fn setup(o: &EnsembleOpts) -> Result<Setup> {
    let opts = o.run.normalised();
    if let Some(g) = opts.speed_guard.filter(|g| !(g.is_finite() && *g > 0.0)) {
        bail!(
            "--speed-guard {g}: must be a speed above 0 m/s (default {} m/s)",
            lawine_dfa::SPEED_GUARD_MS
        );
    }
    if let Some(n) = opts.threads {
        let _ = rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global();
    }
    let dir = &o.dir;
    let cfg = crate::run::load_config(dir, &opts)?;
    if opts.only_jobs.is_none() {
        for w in cfg.warnings.iter().filter(|w| !w.contains("`t_steps`") && !w.contains("`tSteps`")) {
            eprintln!("warning: {w}");
        }
    }
    if !cfg.variations.is_empty() {
        bail!("configuration: variation keys (*Variation, lists of values) are for `lawine run`; `lawine ensemble` draws its members from the probAna settings — remove them");
    }
    let toml = opts
        .config
        .clone()
        .or_else(|| Some(dir.join("lawine.toml")).filter(|p| p.is_file()));
    let pa = match (&o.probana, &toml) {
        (Some(p), _) => ProbAna::from_ini(p)?,
        (None, Some(t)) => ProbAna::from_toml(t)?.unwrap_or_default(),
        (None, None) => ProbAna::default(),
    };
    let members = pa.members(&cfg)?;
    Ok(Setup { opts, cfg, pa, members })
}

/// `lawine ensemble DIR`: the members of the probAna settings, every one checked before the
/// first runs, then run (`--jobs N` at a time; complete ones skipped) and the probability maps.
pub fn ensemble(o: &EnsembleOpts) -> Result<Vec<SimOutput>> {
    let Setup { opts, cfg, pa, members } = setup(o)?;
    if !opts.quiet {
        eprintln!("ensemble: {} member(s) from {}", members.len(), pa.source);
    }
    crate::run::run_members(&o.dir, &opts, &cfg, members, |ctx, outs| write_probability(ctx, outs, &pa))
}

/// The plan of an ensemble run elsewhere, one job per task (`lawine.dask.ensemble`): every
/// input of every member checked as `lawine ensemble` checks them, nothing run.
#[derive(Clone, Debug)]
pub struct EnsemblePlan {
    /// the jobs in order (release scenario, member, simulation type); a job's index selects it
    /// in [`ensemble_job`]
    pub jobs: Vec<crate::run::PlannedJob>,
    /// the peak field of the probability (`peakVar`)
    pub peak_var: String,
    /// its threshold (`peakLim`)
    pub peak_lim: f64,
    /// where the members' outputs and the probability rasters go (`DIR/Outputs/lawine`)
    pub out_dir: PathBuf,
    /// where the settings came from
    pub source: String,
}

/// Check the ensemble `o` and list its jobs ([`EnsemblePlan`]); runs nothing.
pub fn ensemble_plan(o: &EnsembleOpts) -> Result<EnsemblePlan> {
    let Setup { opts, cfg, pa, members } = setup(o)?;
    let jobs = crate::run::plan_members(&o.dir, &opts, &cfg, members)?;
    Ok(EnsemblePlan {
        jobs,
        peak_var: pa.peak_var,
        peak_lim: pa.peak_lim,
        out_dir: o.dir.join("Outputs").join("lawine"),
        source: pa.source,
    })
}

/// Run job `index` of the ensemble `o` alone (its outputs as `lawine ensemble` writes them,
/// skipped when complete) and return it with its `peakVar` peak raster as written.
pub fn ensemble_job(o: &EnsembleOpts, index: usize) -> Result<(SimOutput, Raster<f64>, lawine_io::Crs, String)> {
    let mut o = o.clone();
    o.run.only_jobs = Some(vec![index]);
    o.run.quiet = true;
    let Setup { opts, cfg, pa, members } = setup(&o)?;
    let mut outs = crate::run::run_members(&o.dir, &opts, &cfg, members, |_, _| Ok(String::new()))?;
    let Some(out) = outs.pop() else {
        bail!("{}: job {index} of the ensemble did not run", o.dir.display());
    };
    let f = out
        .peak_file("dfa", &pa.peak_var)
        .with_context(|| format!("{}: no {} peak file", out.name, pa.peak_var))?;
    let (r, crs) = lawine_io::read_raster(&f)?;
    let ext = f
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "asc".into());
    Ok((out, r, crs, ext))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_has_one_point_per_stratum() {
        let s = latin_hypercube(10, 2, 7);
        for d in 0..2 {
            let mut strata: Vec<usize> = s.iter().map(|r| (r[d] * 10.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(s, latin_hypercube(10, 2, 7));
        assert_ne!(s, latin_hypercube(10, 2, 8));
    }

    #[test]
    fn statistics_count_exceedance_and_percentiles() {
        let f: Vec<Vec<f64>> = (0..5).map(|i| vec![i as f64, f64::NAN]).collect();
        let s = statistics(&f, 1.5);
        assert_eq!(s[0], vec![0.6, 0.0]);
        assert_eq!(s[1][0], 2.0);
        assert_eq!((s[2][0], s[3][0]), (0.0, 4.0));
        assert!((s[4][0] - 0.2).abs() < 1e-12 && (s[5][0] - 3.8).abs() < 1e-12);
        assert!(s[1][1].is_nan());
    }
}
