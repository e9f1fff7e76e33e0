//! The thickness changes of a variation member ([`lawine_io::variation::ThStep`], com1DFA
//! 2.1's `*PercentVariation`, `*RangeVariation`, `*RangeFromCiVariation`, `*DistVariation`)
//! applied to a scenario: per feature of the release, entrainment and secondary-release
//! shapefiles, with the feature's `ci95` attribute where the variation needs it. A step with
//! the reference value (factor 1, offset 0) gives the plain run's thickness bit for bit.

use anyhow::{bail, Result};
use lawine_dfa::{Params, Scenario};
use lawine_io::avadir::{is_raster_release, rasterise_features, AvaDir, InputError, Terrain, MAX_RELEASE_THICKNESS};
use lawine_io::variation::{ThName, ThStep};
use lawine_io::PolygonFeature;
use std::path::Path;

fn describe(name: ThName, step: &ThStep) -> String {
    let what = match step {
        ThStep::Percent { factor } => format!("factor {factor}"),
        ThStep::Range { offset } => format!("offset {offset} m"),
        ThStep::RangeFromCi { step, steps } => format!("ci95 step {} of {steps}", step + 1),
        ThStep::Dist { step, steps, .. } => format!("normal distribution value {} of {steps}", step + 1),
        ThStep::Sample { kind, value, u } => format!("{kind} {value} sampled at {u:.3}"),
    };
    format!("the {} variation ({what})", name.ini())
}

/// The varied thickness of feature `f` (base `th`), or an error naming the file, the feature
/// and the variation.
fn varied(
    path: &Path,
    f: &PolygonFeature,
    name: ThName,
    step: &ThStep,
    th: f64,
    from_file: bool,
    allow_zero: bool,
) -> Result<f64, InputError> {
    let err = |msg: String| InputError::Feature {
        path: path.into(),
        feature: f.index,
        msg,
    };
    let v = step
        .apply(th, f.number("ci95"), from_file)
        .map_err(|m| err(format!("{}: {m}", describe(name, step))))?;
    if !v.is_finite() || v < 0.0 || (v == 0.0 && !allow_zero) {
        return Err(err(format!(
            "{} makes the thickness {v} m (from {th} m), which is not positive — narrow the variation",
            describe(name, step)
        )));
    }
    // the bound of a plain release (or secondary release) thickness; found by fuzzing: a factor
    // of 1e20 made so many particles that their count overflowed
    if name != ThName::Ent && v > MAX_RELEASE_THICKNESS {
        return Err(err(format!(
            "{} makes the thickness {v} m (from {th} m), above the plausible {MAX_RELEASE_THICKNESS} m — narrow the variation",
            describe(name, step)
        )));
    }
    Ok(v)
}

/// Apply the release-thickness steps of `th` to the scenario of release file `rel`.
pub fn vary_release(sc: &mut Scenario, ava: &AvaDir, terrain: &Terrain, rel: &Path, p: &Params, th: &[(ThName, ThStep)]) -> Result<()> {
    for (name, step) in th.iter().filter(|(n, _)| *n == ThName::Rel) {
        if is_raster_release(rel) {
            bail!(
                "{}: {} — a release thickness raster has no features to vary; vary rel_th with a shapefile release",
                rel.display(),
                describe(*name, step)
            );
        }
        let area = rasterise_features(rel, &ava.dem, terrain, p.threshold_point_in_poly, true, |f| {
            let file = if p.rel_th_from_file {
                f.number("thickness").or_else(|| f.number("d0"))
            } else {
                None
            };
            let base = file.or(p.rel_th).ok_or_else(|| InputError::Feature {
                path: rel.into(),
                feature: f.index,
                msg: "has no `thickness` attribute and no rel_th is set".into(),
            })?;
            varied(rel, f, *name, step, base, file.is_some(), false)
        })?;
        sc.release_thickness = area.values;
    }
    Ok(())
}

/// Apply the entrainment and secondary-release steps of `th` to a scenario of one simulation type.
pub fn vary_processes(sc: &mut Scenario, ava: &AvaDir, terrain: &Terrain, p: &Params, th: &[(ThName, ThStep)]) -> Result<()> {
    for (name, step) in th {
        match name {
            ThName::Rel => {}
            ThName::Ent => {
                let (Some(ent), Some(_)) = (ava.ent.as_ref(), sc.entrainment_thickness.as_ref()) else {
                    continue; // com1DFA: entTh variations only for the ent and entres types
                };
                let a = rasterise_features(ent, &ava.dem, terrain, p.threshold_point_in_poly, false, |f| {
                    let (base, from_file) = match (p.ent_th_from_file, p.ent_th) {
                        (false, Some(t)) => (t, false),
                        _ => (
                            f.number("thickness").unwrap_or(p.ent_th_if_missing),
                            f.number("thickness").is_some(),
                        ),
                    };
                    varied(ent, f, *name, step, base, from_file, true)
                })?;
                sc.entrainment_thickness = Some(a.values);
            }
            ThName::SecRel => {
                let Some(path) = ava.secrel.as_ref().filter(|_| !sc.secondary.is_empty()) else {
                    continue;
                };
                let (feats, _) = lawine_io::read_polygons(path)?;
                for (s, f) in sc.secondary.iter_mut().zip(&feats) {
                    let file = if p.secondary_rel_th_from_file {
                        f.number("thickness").or_else(|| f.number("d0"))
                    } else {
                        None
                    };
                    s.thickness = varied(path, f, *name, step, s.thickness, file.is_some(), false)?;
                }
            }
        }
    }
    Ok(())
}
