//! `lawine run --check DIR`: validate the configuration and every input
//! of an avalanche directory without simulating, and list every problem
//! found (not only the first), each naming the file, what is wrong and how
//! to fix it.

use crate::RunOpts;
use anyhow::Result;
use geo::BoundingRect;
use lawine_dfa::{Params, Simulation};
use lawine_io::avadir::{build_scenario, check_crs, entrainment_field, read_terrain, resistance_field, AvaDir, Terrain};
use lawine_io::config::ConfigBuilder;
use lawine_terrain::polygon;
use std::path::{Path, PathBuf};

/// What `--check` found.
#[derive(Debug, Default)]
pub struct CheckReport {
    /// input errors: a run would fail on each
    pub problems: Vec<String>,
    /// things a run would warn about
    pub warnings: Vec<String>,
    /// what a run would do, when the inputs are valid
    pub plan: Vec<String>,
}

use lawine_io::avadir::files_with_ext;

fn names(v: &[PathBuf]) -> String {
    v.iter()
        .filter_map(|p| p.file_name())
        .map(|s| s.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Check the configuration sources one by one, then together.
fn check_config(dir: &Path, opts: &RunOpts, rep: &mut CheckReport) -> (Params, Vec<String>, Vec<String>) {
    let toml = opts
        .config
        .clone()
        .or_else(|| Some(dir.join("lawine.toml")).filter(|p| p.is_file()));
    let mut good_toml = None;
    if let Some(t) = &toml {
        match ConfigBuilder::new().toml_file(t) {
            Ok(_) => good_toml = Some(t.clone()),
            Err(e) => rep.problems.push(e.to_string()),
        }
    }
    let mut good_ini = None;
    if let Some(i) = &opts.ini {
        match ConfigBuilder::new().ini_file(i) {
            Ok(_) => good_ini = Some(i.clone()),
            Err(e) => rep.problems.push(e.to_string()),
        }
    }
    let mut good_set = vec![];
    for kv in &opts.set {
        match ConfigBuilder::new().set(kv) {
            Ok(_) => good_set.push(kv.clone()),
            Err(e) => rep.problems.push(e.to_string()),
        }
    }
    if let Err(e) = crate::export::t_steps_from_config(toml.as_deref(), opts.ini.as_deref(), opts.t_steps.as_deref()) {
        rep.problems.push(format!("{e:#}"));
    }
    // together (errors of one source were reported above)
    let mut b = ConfigBuilder::new();
    if let Some(t) = &good_toml {
        b = match b.toml_file(t) {
            Ok(b) => b,
            Err(_) => ConfigBuilder::new(),
        };
    }
    if let Some(i) = &good_ini {
        b = match b.ini_file(i) {
            Ok(b) => b,
            Err(_) => ConfigBuilder::new(),
        };
    }
    for kv in &good_set {
        b = match b.set(kv) {
            Ok(b) => b,
            Err(_) => ConfigBuilder::new(),
        };
    }
    match b.build() {
        Ok(cfg) => {
            rep.warnings.extend(
                cfg.warnings
                    .iter()
                    .filter(|w| !w.contains("`t_steps`") && !w.contains("`tSteps`"))
                    .cloned(),
            );
            (cfg.params, cfg.sim_types, cfg.release_scenarios)
        }
        Err(e) => {
            rep.problems.push(e.to_string());
            (Params::default(), vec!["available".into()], vec![])
        }
    }
}

/// Release thickness of one feature, as `lawine run` determines it.
fn feature_thickness(f: &lawine_io::PolygonFeature, p: &Params) -> Result<f64, String> {
    let from_file = if p.rel_th_from_file {
        f.number("thickness").or_else(|| f.number("d0"))
    } else {
        None
    };
    let th = match (from_file, p.rel_th) {
        (Some(t), _) | (None, Some(t)) => t,
        (None, None) => {
            return Err(
                "has no `thickness` (or `d0`) attribute value and no release thickness is configured — add the attribute in the shapefile or set rel_th (--set rel_th=1.0, or relTh in the .ini)"
                    .into(),
            )
        }
    };
    if !th.is_finite() || th <= 0.0 {
        return Err(format!(
            "release thickness {th} m is not a positive number — fix the `thickness` attribute (metres, slope-normal)"
        ));
    }
    if th > 50.0 {
        return Err(format!(
            "release thickness {th} m is implausible (> 50 m) — check the unit of the `thickness` attribute (metres)"
        ));
    }
    Ok(th)
}

/// Every problem of one release shapefile's features.
fn check_release(rel: &Path, dem: &Path, terrain: &Terrain, p: &Params) -> Vec<String> {
    let mut out = vec![];
    let (feats, prj) = match lawine_io::read_polygons(rel) {
        Ok(x) => x,
        Err(e) => return vec![e.to_string()],
    };
    if let Err(e) = check_crs(rel, prj.as_deref(), dem, &terrain.crs) {
        out.push(e.to_string());
    }
    if feats.is_empty() {
        out.push(format!("{}: holds no polygon — draw the release areas as polygons", rel.display()));
    }
    let g = &terrain.dem.geom;
    let mut owner: Vec<i64> = vec![-1; g.len()];
    for f in &feats {
        let name = f.name.clone().unwrap_or_else(|| format!("{}", f.index));
        let here = |msg: String| format!("{}: feature {}: `{name}` {msg}", rel.display(), f.index);
        if let Err(m) = feature_thickness(f, p) {
            out.push(format!("{}: feature {}: {m}", rel.display(), f.index));
        }
        let cells = polygon::rasterize(g, &f.polygon, p.threshold_point_in_poly);
        if cells.is_empty() {
            let (x0, x1, y0, y1) = g.centre_extent();
            let msg = match f.polygon.bounding_rect() {
                Some(b) if b.max().x < x0 || b.min().x > x1 || b.max().y < y0 || b.min().y > y1 => format!(
                    "lies outside the DEM (feature x {:.1}..{:.1}, y {:.1}..{:.1}; DEM x {x0:.1}..{x1:.1}, y {y0:.1}..{y1:.1}) — check that the shapefile and the DEM use the same CRS",
                    b.min().x,
                    b.max().x,
                    b.min().y,
                    b.max().y
                ),
                _ => "contains no DEM cell centre — enlarge the polygon (cells are assigned by their centre)".into(),
            };
            out.push(here(msg));
            continue;
        }
        let nodata = cells.iter().filter(|&&c| !terrain.dem.data[c].is_finite()).count();
        if nodata > 0 {
            out.push(here(format!(
                "covers {nodata} nodata cell(s) of the DEM — fill the DEM's holes there or move the polygon"
            )));
        }
        if cells
            .iter()
            .any(|&c| c % g.ncols == g.ncols - 1 || c / g.ncols == g.nrows - 1 || c % g.ncols == 0 || c / g.ncols == 0)
        {
            out.push(here(
                "touches the border of the DEM — extend the DEM or move the polygon inwards".into(),
            ));
        }
        let mut overlapped = None;
        for &c in &cells {
            if owner[c] >= 0 && overlapped.is_none() {
                overlapped = Some(owner[c]);
            }
            owner[c] = f.index as i64;
        }
        if let Some(o) = overlapped {
            out.push(here(format!(
                "overlaps feature {o} — features of one file must not overlap; merge or clip them"
            )));
        }
    }
    out
}

/// Validate `dir` as `lawine run` would, collecting every problem.
pub fn check_dir(dir: &Path, opts: &RunOpts) -> CheckReport {
    let opts = &opts.normalised();
    let mut rep = CheckReport::default();
    let (p, sim_types, scenarios) = check_config(dir, opts, &mut rep);
    let inputs = dir.join("Inputs");
    if !inputs.is_dir() {
        rep.problems.push(format!(
            "{}: not an avalanche directory (no Inputs folder) — create it with `lawine init DIR` or point to the folder that holds Inputs/",
            dir.display()
        ));
        return rep;
    }
    // symbolic links out of the avalanche directory (docs/cli.md, "Contained paths")
    rep.problems.extend(lawine_io::avadir::escaping_paths(dir));
    // DEM
    let dems = files_with_ext(&inputs, &["asc", "tif", "tiff"]);
    let mut terrain = None;
    match dems.len() {
        0 => rep.problems.push(format!(
            "{}: no DEM found — put one ESRI ASCII grid (.asc) or GeoTIFF (.tif) in the Inputs folder",
            inputs.display()
        )),
        1 => match read_terrain(&dems[0], &p) {
            Ok(t) => {
                rep.warnings.extend(t.notes.iter().map(|n| format!("{}: {n}", dems[0].display())));
                terrain = Some(t)
            }
            Err(e) => rep.problems.push(e.to_string()),
        },
        n => rep.problems.push(format!(
            "{}: {n} DEMs found ({}) — keep exactly one .asc or .tif in the Inputs folder",
            inputs.display(),
            names(&dems)
        )),
    }
    // release scenarios
    let rel_dir = inputs.join("REL");
    let all_rel = files_with_ext(&rel_dir, &["shp"]);
    if all_rel.is_empty() {
        rep.problems.push(format!(
            "{}: no release shapefile (*.shp) found — draw the release areas as polygons and save them in Inputs/REL",
            rel_dir.display()
        ));
    }
    let mut rels = vec![];
    if scenarios.is_empty() {
        rels = all_rel.clone();
    } else {
        for n in &scenarios {
            match all_rel
                .iter()
                .find(|p| p.file_stem().is_some_and(|s| s.to_string_lossy() == n.as_str()))
            {
                Some(p) => rels.push(p.clone()),
                None => rep.problems.push(format!(
                    "{}: release scenario `{n}` not found (available: {}) — fix releaseScenario / release_scenario",
                    rel_dir.display(),
                    all_rel
                        .iter()
                        .filter_map(|p| p.file_stem())
                        .map(|s| s.to_string_lossy().into_owned())
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            }
        }
    }
    // ENT / RES and the simulation types that need them
    let one = |sub: &str, rep: &mut CheckReport| -> Option<PathBuf> {
        let v = files_with_ext(&inputs.join(sub), &["shp"]);
        if v.len() > 1 {
            rep.warnings.push(format!(
                "{}: {} shapefiles ({}); only the first, {}, is used — merge them into one",
                inputs.join(sub).display(),
                v.len(),
                names(&v),
                names(&v[..1])
            ));
        }
        v.into_iter().next()
    };
    let ent = one("ENT", &mut rep);
    let res = one("RES", &mut rep);
    let mut types: Vec<String> = vec![];
    for t in &sim_types {
        let mut add = |x: &str| {
            if !types.iter().any(|y| y == x) {
                types.push(x.into())
            }
        };
        match t.as_str() {
            "available" => {
                add("null");
                match (ent.is_some(), res.is_some()) {
                    (true, true) => add("entres"),
                    (true, false) => add("ent"),
                    (false, true) => add("res"),
                    _ => {}
                }
            }
            o => add(o),
        }
    }
    if types.is_empty() {
        types.push("null".into());
    }
    for t in &types {
        if t.contains("ent") && ent.is_none() {
            rep.problems.push(format!(
                "{}: sim type `{t}` needs an entrainment shapefile in Inputs/ENT — add one or remove `{t}` from sim_type_list",
                inputs.join("ENT").display()
            ));
        }
        if t.contains("res") && res.is_none() {
            rep.problems.push(format!(
                "{}: sim type `{t}` needs a resistance shapefile in Inputs/RES — add one or remove `{t}` from sim_type_list",
                inputs.join("RES").display()
            ));
        }
    }
    let Some(terrain) = terrain else { return rep };
    let dem = &dems[0];
    let mut process_ok = true;
    if let (Some(e), true) = (&ent, types.iter().any(|t| t.contains("ent"))) {
        if let Err(x) = entrainment_field(e, dem, &terrain, &p) {
            rep.problems.push(x.to_string());
            process_ok = false;
        }
    }
    if let (Some(r), true) = (&res, types.iter().any(|t| t.contains("res"))) {
        if let Err(x) = resistance_field(r, dem, &terrain, &p) {
            rep.problems.push(x.to_string());
            process_ok = false;
        }
    }
    // the other process inputs (secondary release, dams, rasters), as `lawine run` reads them
    let mut process = None;
    if process_ok && !all_rel.is_empty() {
        match AvaDir::discover(dir)
            .map_err(|e| e.to_string())
            .and_then(|ava| lawine_io::processes::load_inputs(&ava, &terrain, &types, &p).map_err(|e| e.to_string()))
        {
            Ok(x) => process = Some(x),
            Err(e) => rep.problems.push(e),
        }
    }
    for rel in &rels {
        let found = check_release(rel, dem, &terrain, &p);
        if !found.is_empty() {
            rep.problems.extend(found);
            continue;
        }
        match lawine_io::avadir::release_slope_warnings(rel, &terrain, &p) {
            Ok(w) => rep.warnings.extend(w),
            Err(e) => rep.problems.push(e.to_string()),
        }
        // the same assembly as `lawine run`, for anything the feature checks above do not cover
        let sc = match build_scenario(dem, &terrain, rel, &p) {
            Err(e) => {
                rep.problems.push(e.to_string());
                continue;
            }
            Ok((sc, _)) => sc,
        };
        let Some(inputs) = &process else { continue };
        for ty in &types {
            let sim = lawine_io::processes::scenario_for(&sc, inputs, ty, rel)
                .map_err(|e| e.to_string())
                .and_then(|sc| Simulation::new(sc).map_err(|e| format!("{}: cannot start the `{ty}` simulation: {e}", rel.display())));
            match sim {
                Err(e) => rep.problems.push(e),
                Ok(sim) => rep.plan.push(format!(
                    "{} ({ty}): {} particles, {:.0} m3, friction {}",
                    rel.display(),
                    sim.particles.len(),
                    sim.release_volume(),
                    sim.friction_model.name()
                )),
            }
        }
    }
    // the variations (com1DFA's *Variation keys, lists of values): every member as `lawine run`
    // builds it (a ci95 variation without the attribute, a thickness made <= 0, ...)
    if let (Ok(cfg), Ok(ava)) = (crate::run::load_config(dir, opts), AvaDir::discover(dir)) {
        let ava_ref = &ava;
        match cfg.members() {
            Err(e) => rep.problems.push(e.to_string()),
            Ok(members) if !members.is_empty() => {
                let before = rep.problems.len();
                for m in &members {
                    let mp = &m.cfg.params;
                    for rel in &rels {
                        let r = build_scenario(dem, &terrain, rel, mp)
                            .map_err(anyhow::Error::from)
                            .and_then(|(mut sc, _)| crate::vary::vary_release(&mut sc, ava_ref, &terrain, rel, mp, &m.th).map(|()| sc));
                        let sc = match r {
                            Err(e) => {
                                rep.problems.push(format!("{e:#}"));
                                continue;
                            }
                            Ok(sc) => sc,
                        };
                        let Some(inputs) = &process else { continue };
                        for ty in &types {
                            let r = lawine_io::processes::scenario_for(&sc, inputs, ty, rel)
                                .map_err(anyhow::Error::from)
                                .and_then(|mut sc| crate::vary::vary_processes(&mut sc, ava_ref, &terrain, mp, &m.th));
                            if let Err(e) = r {
                                rep.problems.push(format!("{e:#}"));
                            }
                        }
                    }
                }
                let mut seen = std::collections::HashSet::new();
                let mut k = 0;
                rep.problems.retain(|p| {
                    k += 1;
                    k <= before || seen.insert(p.clone())
                });
                rep.plan.push(format!(
                    "{} variation(s) of the configuration, each one simulation per release scenario and type",
                    members.len()
                ));
            }
            Ok(_) => {}
        }
    }
    rep
}

/// `lawine run --check DIR`: print the report; an error when there are problems.
pub fn check_cmd(dir: &Path, opts: &RunOpts) -> Result<()> {
    let rep = check_dir(dir, opts);
    for w in &rep.warnings {
        eprintln!("warning: {w}");
    }
    if rep.problems.is_empty() {
        for l in &rep.plan {
            eprintln!("ok: {l}");
        }
        eprintln!(
            "{}: the inputs are valid — run them with `lawine run {}`",
            dir.display(),
            dir.display()
        );
        return Ok(());
    }
    for (k, pr) in rep.problems.iter().enumerate() {
        eprintln!("problem {}: {pr}", k + 1);
    }
    anyhow::bail!(
        "{}: {} problem(s) in the inputs (listed above) — fix them and check again with `lawine run --check {}`",
        dir.display(),
        rep.problems.len(),
        dir.display()
    )
}
