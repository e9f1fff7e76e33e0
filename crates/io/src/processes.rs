//! Inputs of the full process model (model.md §2): entrainment, resistance,
//! secondary release, dams, spatial friction rasters, release-thickness and
//! mountain-snow-cover (MSC) rasters, and the scenario of each simulation
//! type (`null`, `ent`, `res`, `entres`, `msc`).

pub use crate::avadir::read_aligned_raster;
use crate::avadir::{entrainment_field, rasterise_features, resistance_field, AvaDir, InputError, Terrain};
use crate::shp::read_lines;
use lawine_dfa::dam::DamLine;
use lawine_dfa::{Params, Scenario, SecondaryRelease};
use lawine_terrain::{polygon, Raster};
use std::path::Path;

/// Everything besides the release that a simulation type may use.
#[derive(Clone, Debug, Default)]
pub struct ProcessInputs {
    /// entrainable snow thickness per cell (Inputs/ENT) \[m\]
    pub ent: Option<Vec<f64>>,
    /// resistance per cell (Inputs/RES): true where obstacles are
    pub res: Option<Vec<bool>>,
    /// secondary release areas (Inputs/SECREL)
    pub secondary: Vec<SecondaryRelease>,
    /// dam crown lines (Inputs/DAM)
    pub dams: Vec<DamLine>,
    /// spatial Voellmy parameters per cell: (mu [-], xi \[m/s2\])
    pub mu_xi: Option<(Vec<f64>, Vec<f64>)>,
    /// release thickness per cell (Inputs/RELTH) \[m\]
    pub relth: Option<Vec<f64>>,
    /// slope-normal MSC thickness per cell \[m\]
    pub msc: Option<Vec<f64>>,
}

/// Secondary release areas from a SECREL shapefile.
pub fn secondary_areas(path: &Path, dem_path: &Path, terrain: &Terrain, p: &Params) -> Result<Vec<SecondaryRelease>, InputError> {
    let (feats, _) = crate::shp::read_polygons(path)?;
    // validates geometry, CRS, extent and overlaps
    rasterise_features(path, dem_path, terrain, p.threshold_point_in_poly, false, |_| Ok(1.0))?;
    let g = &terrain.dem.geom;
    let mut out = vec![];
    for f in feats {
        let th = if p.secondary_rel_th_from_file {
            f.number("thickness").or_else(|| f.number("d0")).or(p.secondary_rel_th)
        } else {
            p.secondary_rel_th
        };
        let Some(th) = th else {
            let msg = if p.secondary_rel_th_from_file {
                "has no `thickness` attribute and no secondary release thickness is configured — add the attribute or set secondary_rel_th"
            } else {
                "secondary_rel_th_from_file is false but no secondary_rel_th is set — set it or take the thickness from the file"
            };
            return Err(InputError::Feature {
                path: path.into(),
                feature: f.index,
                msg: msg.into(),
            });
        };
        if !th.is_finite() || th <= 0.0 || th > 50.0 {
            return Err(InputError::Feature {
                path: path.into(),
                feature: f.index,
                msg: format!("secondary release thickness {th} m must be in (0, 50] m"),
            });
        }
        let mut cells = polygon::rasterize(g, &f.polygon, p.threshold_point_in_poly);
        cells.retain(|&c| terrain.dem.data[c].is_finite());
        let name = f.name.clone().unwrap_or_else(|| format!("{}", f.index));
        out.push(SecondaryRelease {
            name,
            thickness: th,
            cells,
            polygon: Some(f.polygon),
        });
    }
    Ok(out)
}

/// Dam crown lines from a DAM shapefile: PolylineZ (z = crest elevation) with a `slope` attribute \[deg\].
pub fn dam_lines(path: &Path, p: &Params) -> Result<Vec<DamLine>, InputError> {
    let (lines, _) = read_lines(path)?;
    let mut out = vec![];
    for l in lines {
        if l.points.len() < 2 {
            return Err(InputError::Feature {
                path: path.into(),
                feature: l.index,
                msg: "a dam crown line needs at least two vertices".into(),
            });
        }
        if l.points.iter().any(|q| !q[2].is_finite()) {
            return Err(InputError::Feature {
                path: path.into(),
                feature: l.index,
                msg: "has no z values: the crown line's z must be the crest elevation — save the line as PolylineZ".into(),
            });
        }
        let slope = l.number("slope").ok_or_else(|| InputError::Feature {
            path: path.into(),
            feature: l.index,
            msg: "has no `slope` attribute (inclination of the wall face, degrees) — add it".into(),
        })?;
        if !(slope > 0.0 && slope <= 90.0) {
            return Err(InputError::Feature {
                path: path.into(),
                feature: l.index,
                msg: format!("slope {slope} deg must be in (0, 90]"),
            });
        }
        out.push(DamLine {
            name: l.name.clone().unwrap_or_else(|| format!("{}", l.index)),
            points: l.points.clone(),
            slope_deg: slope,
            restitution: p.restitution_coefficient,
        });
    }
    Ok(out)
}

/// Mountain snow cover (Granig et al. 2015): vertical thickness
/// `h_ref + gradient (z - z_ref)/100`, clipped at 0, turned slope-normal
/// with `cos(slope) = n_z`; or the MSC raster (taken as slope-normal).
pub fn msc_field(ava: &AvaDir, terrain: &Terrain, p: &Params) -> Result<Vec<f64>, InputError> {
    if let Some(r) = &ava.msc {
        let v = read_aligned_raster(r, &ava.dem, terrain)?;
        return Ok(v.into_iter().map(|h| if h.is_finite() && h > 0.0 { h } else { 0.0 }).collect());
    }
    let mesh = terrain.mesh();
    Ok(terrain
        .dem
        .data
        .iter()
        .enumerate()
        .map(|(c, &z)| {
            if !z.is_finite() {
                return 0.0;
            }
            let hv = (p.msc_ref_thickness + p.msc_gradient * (z - p.msc_ref_altitude) / 100.0).max(0.0);
            let nz = 1.0 / (mesh.nx[c] * mesh.nx[c] + mesh.ny[c] * mesh.ny[c] + 1.0).sqrt();
            hv * nz
        })
        .collect())
}

/// Read every process input that one of `types` needs.
pub fn load_inputs(ava: &AvaDir, terrain: &Terrain, types: &[String], p: &Params) -> Result<ProcessInputs, InputError> {
    let mut out = ProcessInputs::default();
    let wants = |s: &str| types.iter().any(|t| t.contains(s));
    if let (Some(e), true) = (&ava.ent, wants("ent")) {
        out.ent = Some(entrainment_field(e, &ava.dem, terrain, p)?);
    }
    if let (Some(r), true) = (&ava.res, wants("res")) {
        out.res = Some(resistance_field(r, &ava.dem, terrain, p)?);
    }
    if let (Some(s), true) = (&ava.secrel, p.sec_rel_area) {
        out.secondary = secondary_areas(s, &ava.dem, terrain, p)?;
    }
    if let (Some(d), true) = (&ava.dam, p.dam) {
        out.dams = dam_lines(d, p)?;
    }
    if p.frict_model == lawine_dfa::params::FrictionModel::SpatialVoellmy {
        let (Some(mu), Some(xi)) = (&ava.mu, &ava.xi) else {
            return Err(InputError::Other {
                path: ava.root.join("Inputs/RASTERS"),
                msg: "frict_model spatialVoellmy needs two rasters, *_mu and *_xi — add them or choose another friction model".into(),
            });
        };
        let m = read_aligned_raster(mu, &ava.dem, terrain)?;
        let x = read_aligned_raster(xi, &ava.dem, terrain)?;
        if let Some(c) = x.iter().position(|v| v.is_finite() && *v <= 0.0) {
            return Err(InputError::Other {
                path: xi.clone(),
                msg: format!("xi must be > 0 (cell {c} has {}) — fix the raster", x[c]),
            });
        }
        out.mu_xi = Some((
            m.into_iter().map(|v| if v.is_finite() { v } else { 0.0 }).collect(),
            x.into_iter().map(|v| if v.is_finite() { v } else { 1e12 }).collect(),
        ));
    }
    if let Some(r) = &ava.relth {
        out.relth = Some(read_aligned_raster(r, &ava.dem, terrain)?);
    }
    if wants("msc") {
        out.msc = Some(msc_field(ava, terrain, p)?);
    }
    Ok(out)
}

/// The scenario of one simulation type, from the release-only scenario.
pub fn scenario_for(base: &Scenario, inputs: &ProcessInputs, sim_type: &str, rel_path: &Path) -> Result<Scenario, InputError> {
    let mut sc = base.clone();
    sc.secondary = inputs.secondary.clone();
    sc.dams = inputs.dams.clone();
    sc.mu_xi = inputs.mu_xi.clone();
    if let Some(rt) = &inputs.relth {
        // release thickness from the raster inside the release polygons
        for (c, th) in sc.release_thickness.iter_mut().enumerate() {
            if *th > 0.0 {
                let v = rt[c];
                if !(v.is_finite() && v > 0.0) {
                    return Err(InputError::Other {
                        path: rel_path.into(),
                        msg: format!("cell {c} of the release has no positive thickness in the Inputs/RELTH raster ({v}) — fix the raster or the polygon"),
                    });
                }
                *th = v;
            }
        }
    }
    match sim_type {
        "ent" => sc.entrainment_thickness = inputs.ent.clone(),
        "res" => sc.resistance = inputs.res.clone(),
        "entres" => {
            sc.entrainment_thickness = inputs.ent.clone();
            sc.resistance = inputs.res.clone();
        }
        "msc" => {
            let h = inputs.msc.clone().unwrap_or_default();
            for (c, th) in sc.release_thickness.iter_mut().enumerate() {
                if *th > 0.0 {
                    *th = h[c];
                }
            }
            if !sc.release_thickness.iter().any(|&t| t > 0.0) {
                return Err(InputError::Other {
                    path: rel_path.into(),
                    msg: "the mountain snow cover is 0 m everywhere in the release area — raise msc_ref_thickness or check the MSC raster"
                        .into(),
                });
            }
            sc.entrainment_thickness = Some(h);
            sc.resistance = inputs.res.clone();
        }
        _ => {}
    }
    Ok(sc)
}

/// A raster on the computational grid from per-cell values (for outputs).
pub fn on_grid(terrain: &Terrain, v: Vec<f64>) -> Raster<f64> {
    Raster {
        geom: terrain.dem.geom.clone(),
        data: v,
    }
}
