//! The AvaFrame avalanche directory convention and the assembly of a
//! solver [`Scenario`] from it, with input validation (issue: bad input gets
//! a one-line error naming the file and the fix).

pub use crate::input_error::InputError;
use crate::plausibility::{cell_slope_deg, short};
pub use crate::plausibility::{
    check_dem_plausible, MAX_CELL_SIZE, MAX_ELEVATION, MAX_GRID_CELLS, MAX_RELEASE_SLOPE_DEG, MAX_RELEASE_THICKNESS, MIN_CELL_SIZE,
    MIN_ELEVATION,
};
use crate::shp::{read_polygons, PolygonFeature};
use geo::{BoundingRect, MultiPolygon};
use lawine_dfa::{Params, Scenario};
use lawine_terrain::{polygon, resample, Crs, Mesh, Raster};
use std::path::{Path, PathBuf};

/// The files of an avalanche directory.
#[derive(Clone, Debug)]
pub struct AvaDir {
    /// the avalanche directory
    pub root: PathBuf,
    /// the DEM (Inputs/*.asc or *.tif)
    pub dem: PathBuf,
    /// release shapefiles, sorted by name
    pub rel: Vec<PathBuf>,
    /// entrainment areas (Inputs/ENT)
    pub ent: Option<PathBuf>,
    /// resistance areas (Inputs/RES)
    pub res: Option<PathBuf>,
    /// secondary release areas (Inputs/SECREL)
    pub secrel: Option<PathBuf>,
    /// dam crown lines (Inputs/DAM)
    pub dam: Option<PathBuf>,
    /// spatial Voellmy rasters (Inputs/RASTERS/*_mu.*, *_xi.*)
    pub mu: Option<PathBuf>,
    /// spatial Voellmy turbulence xi raster (Inputs/RASTERS/*_xi.*) \[m/s2\]
    pub xi: Option<PathBuf>,
    /// release-thickness raster (Inputs/RELTH)
    pub relth: Option<PathBuf>,
    /// mountain snow cover thickness raster (Inputs/MSC)
    pub msc: Option<PathBuf>,
}

/// Files of `dir` with one of the extensions (case-insensitive), sorted.
pub fn files_with_ext(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .filter(|p| {
                    p.extension()
                        .and_then(|e| e.to_str())
                        .map(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
                        .unwrap_or(false)
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

impl AvaDir {
    /// The files of the avalanche directory `root` (the AvaFrame layout: `root/Inputs/...`).
    pub fn discover(root: &Path) -> Result<AvaDir, InputError> {
        let inputs = root.join("Inputs");
        if !inputs.is_dir() {
            return Err(InputError::NoInputs { dir: root.into() });
        }
        if let Some(m) = escaping_paths(root).into_iter().next() {
            return Err(InputError::Contained { msg: m });
        }
        let dems = files_with_ext(&inputs, &["asc", "tif", "tiff"]);
        let dem = match dems.len() {
            0 => return Err(InputError::NoDem { dir: inputs }),
            1 => dems[0].clone(),
            n => {
                let list = dems
                    .iter()
                    .filter_map(|p| p.file_name())
                    .map(|s| s.to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(InputError::TwoDems { dir: inputs, n, list });
            }
        };
        // release scenarios: shapefiles, or (as in com1DFA 2.1) thickness rasters, one scenario each
        let rel_shp = files_with_ext(&inputs.join("REL"), &["shp"]);
        let rel_ras = files_with_ext(&inputs.join("REL"), &["asc", "tif", "tiff"]);
        if !rel_shp.is_empty() && !rel_ras.is_empty() {
            return Err(InputError::Other {
                path: inputs.join("REL"),
                msg: "holds both release shapefiles and release rasters — keep one kind (com1DFA 2.1 refuses the mix too): \
                      shapefiles with a `thickness` attribute, or thickness rasters on the DEM's grid"
                    .into(),
            });
        }
        let rel = if rel_shp.is_empty() { rel_ras } else { rel_shp };
        if rel.is_empty() {
            return Err(InputError::NoRelease { dir: inputs.join("REL") });
        }
        let one = |sub: &str| files_with_ext(&inputs.join(sub), &["shp"]).into_iter().next();
        let raster_in = |sub: &str, suffix: &str| {
            files_with_ext(&inputs.join(sub), &["asc", "tif", "tiff"])
                .into_iter()
                .find(|p| p.file_stem().map(|s| s.to_string_lossy().ends_with(suffix)).unwrap_or(false))
        };
        Ok(AvaDir {
            root: root.into(),
            dem,
            rel,
            ent: one("ENT"),
            res: one("RES"),
            secrel: one("SECREL"),
            dam: one("DAM"),
            mu: raster_in("RASTERS", "_mu"),
            xi: raster_in("RASTERS", "_xi"),
            relth: raster_in("RELTH", ""),
            msc: raster_in("MSC", ""),
        })
    }

    /// The release shapefiles selected by name (all when `names` is empty).
    pub fn releases(&self, names: &[String]) -> Result<Vec<PathBuf>, InputError> {
        if names.is_empty() {
            return Ok(self.rel.clone());
        }
        names
            .iter()
            .map(|n| {
                self.rel
                    .iter()
                    .find(|p| p.file_stem().map(|s| s.to_string_lossy() == n.as_str()).unwrap_or(false))
                    .cloned()
                    .ok_or_else(|| InputError::NoSuchScenario {
                        dir: self.root.join("Inputs/REL"),
                        name: n.clone(),
                        list: self
                            .rel
                            .iter()
                            .filter_map(|p| p.file_stem())
                            .map(|s| s.to_string_lossy().into_owned())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })
            })
            .collect()
    }

    /// Where lawine writes its outputs: `root/Outputs/lawine`.
    pub fn output_dir(&self) -> PathBuf {
        self.root.join("Outputs").join("lawine")
    }
}

/// The computational terrain read from the DEM.
#[derive(Clone, Debug)]
pub struct Terrain {
    /// the DEM on the computational grid (resampled to `mesh_cell_size` when that differs) \[m\]
    pub dem: Raster<f64>,
    /// the CRS of the DEM, carried to the outputs
    pub crs: Crs,
    /// extension of the DEM file (outputs use the same format)
    pub ext: String,
    /// human-readable notes (e.g. resampling)
    pub notes: Vec<String>,
    /// the mesh of `dem`, built on first use ([`Terrain::mesh`]) and shared by every scenario
    /// and member of a run
    pub mesh_cache: std::sync::OnceLock<std::sync::Arc<Mesh>>,
}

impl Terrain {
    /// The mesh of the DEM, built once and shared (an ensemble of 1 000 members holds one, not
    /// 1 000).
    pub fn mesh(&self) -> std::sync::Arc<Mesh> {
        self.mesh_cache.get_or_init(|| std::sync::Arc::new(Mesh::new(&self.dem))).clone()
    }
}

/// Read the DEM and bring it onto the computational grid.
pub fn read_terrain(path: &Path, p: &Params) -> Result<Terrain, InputError> {
    let (dem, crs) = crate::read_raster(path)?;
    if !dem.data.iter().any(|v| v.is_finite()) {
        return Err(InputError::Other {
            path: path.into(),
            msg: "the DEM holds only nodata values — export it again with elevations".into(),
        });
    }
    check_dem_plausible(path, &dem)?;
    if dem.geom.ncols < 3 || dem.geom.nrows < 3 {
        return Err(InputError::Other {
            path: path.into(),
            msg: "the DEM must have at least 3 x 3 cells".into(),
        });
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("asc").to_ascii_lowercase();
    let ext = if ext == "tiff" { "tif".to_string() } else { ext };
    let mut notes = vec![];
    let resample = (dem.geom.csz - p.mesh_cell_size).abs() > p.mesh_cell_size_threshold;
    // the size of the computational grid, before anything is allocated for it
    let scale = if resample { dem.geom.csz / p.mesh_cell_size } else { 1.0 };
    let cells = (dem.geom.ncols as f64 * scale) * (dem.geom.nrows as f64 * scale);
    if cells.is_nan() || cells > MAX_GRID_CELLS as f64 {
        return Err(InputError::Other {
            path: path.into(),
            msg: format!(
                "the computational grid would have {cells:.2e} cells ({} x {} DEM cells of {} m on a mesh of {} m), more than the {MAX_GRID_CELLS:.0e} lawine allows — set a larger mesh_cell_size or crop the DEM to the avalanche path",
                dem.geom.ncols,
                dem.geom.nrows,
                short(dem.geom.csz),
                short(p.mesh_cell_size)
            ),
        });
    }
    let dem = if resample {
        let g = dem.geom.remeshed(p.mesh_cell_size);
        notes.push(format!(
            "DEM cell size {:.6} m differs from mesh_cell_size {} m: resampled bilinearly from {} x {} to {} x {} cells",
            dem.geom.csz, p.mesh_cell_size, dem.geom.ncols, dem.geom.nrows, g.ncols, g.nrows
        ));
        resample::bilinear(&dem, &g)
    } else {
        dem
    };
    Ok(Terrain {
        dem,
        crs,
        ext,
        notes,
        mesh_cache: Default::default(),
    })
}

/// Warnings for the features of a release shapefile that lie on terrain
/// steeper than [`MAX_RELEASE_SLOPE_DEG`] (a cliff, or a spike in the DEM):
/// one line each, naming the file, the feature, the slope and where.
/// Raster releases have no features and give none.
pub fn release_slope_warnings(rel: &Path, terrain: &Terrain, p: &Params) -> Result<Vec<String>, InputError> {
    if is_raster_release(rel) {
        return Ok(vec![]);
    }
    let (feats, _) = read_polygons(rel)?;
    let g = &terrain.dem.geom;
    let mut out = vec![];
    for f in &feats {
        let cells = polygon::rasterize(g, &f.polygon, p.threshold_point_in_poly);
        let steepest =
            cells
                .iter()
                .filter_map(|&k| cell_slope_deg(&terrain.dem, k).map(|s| (s, k)))
                .fold(None::<(f64, usize)>, |m, (s, k)| match m {
                    Some((ms, _)) if ms >= s => m,
                    _ => Some((s, k)),
                });
        if let Some((s, k)) = steepest.filter(|(s, _)| *s > MAX_RELEASE_SLOPE_DEG) {
            let (x, y) = g.centre(k % g.ncols, k / g.ncols);
            let name = f.name.clone().map(|n| format!(" `{n}`")).unwrap_or_default();
            out.push(format!(
                "{}: feature {}{name}: the terrain under the release is steeper than {MAX_RELEASE_SLOPE_DEG}° ({s:.1}° at x {x:.1}, y {y:.1}) — check the DEM there (a spike or a hole?) and the polygon",
                rel.display(),
                f.index
            ));
        }
    }
    Ok(out)
}

/// Containment (docs/cli.md, "Contained paths"): every entry of `root/Inputs`
/// (and of its sub-folders), and `root/Outputs`, `Outputs/lawine` and the
/// entries of `Outputs/lawine` where they exist, must resolve to a place inside `root`. A symbolic link that
/// points out of the avalanche directory is refused: one message per such
/// entry (empty when all is contained).
pub fn escaping_paths(root: &Path) -> Vec<String> {
    let Ok(base) = root.canonicalize() else { return vec![] };
    let mut out = vec![];
    let mut check = |p: &Path| {
        let Ok(meta) = std::fs::symlink_metadata(p) else {
            return;
        };
        let target = match p.canonicalize() {
            Ok(t) => t,
            // not a link, gone since it was listed: a temporary file another run (or another
            // member of a distributed ensemble) has just renamed — nothing that can point out
            Err(_) if !meta.file_type().is_symlink() => return,
            // a dangling link resolves nowhere: its target is named as the link says
            Err(_) => std::fs::read_link(p).map(|t| p.parent().unwrap_or(p).join(t)).unwrap_or_default(),
        };
        if !target.starts_with(&base) {
            out.push(format!(
                "{}: points outside the avalanche directory (to {}) — lawine reads and writes only inside {}; copy the file or folder into it instead of linking",
                p.display(),
                target.display(),
                root.display()
            ));
        }
    };
    let inputs = root.join("Inputs");
    check(&inputs);
    let mut dirs = vec![inputs];
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        entries.sort();
        for e in entries {
            check(&e);
            let is_real_dir = std::fs::symlink_metadata(&e).map(|m| m.is_dir()).unwrap_or(false);
            if is_real_dir && dirs.len() < 64 {
                dirs.push(e);
            }
        }
    }
    let outputs = root.join("Outputs").join("lawine");
    check(&root.join("Outputs"));
    check(&outputs);
    // the folders lawine writes into (peakFiles, timeSteps, particles, plots) and
    // any other entry: a file under a final name is replaced by the rename, never
    // written through, but a linked folder would be
    if let Ok(rd) = std::fs::read_dir(&outputs) {
        let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        entries.sort();
        for e in entries {
            check(&e);
        }
    }
    out
}

fn epsg_of_wkt(wkt: &str) -> Option<u32> {
    // last AUTHORITY["EPSG","nnnn"] is the one of the whole CRS
    let i = wkt.rfind("AUTHORITY[\"EPSG\",\"")?;
    let rest = &wkt[i + 18..];
    rest.split('"').next()?.parse().ok()
}

fn epsg_of_crs(c: &Crs) -> Option<u32> {
    if let Some(g) = &c.geokeys {
        if let Some(v) = crate::geotiff::geokey_short(&g.directory, 3072) {
            return Some(v as u32);
        }
    }
    c.wkt.as_deref().and_then(epsg_of_wkt)
}

/// Check that a shapefile's CRS agrees with the DEM's, where both are known.
pub fn check_crs(shp: &Path, prj: Option<&str>, dem: &Path, crs: &Crs) -> Result<(), InputError> {
    let (Some(prj), false) = (prj, crs.is_unknown()) else {
        return Ok(());
    };
    if let (Some(a), Some(b)) = (epsg_of_wkt(prj), epsg_of_crs(crs)) {
        if a != b {
            return Err(InputError::Other {
                path: shp.into(),
                msg: format!(
                    "CRS EPSG:{a} differs from the DEM's EPSG:{b} ({}) — reproject the shapefile to the DEM's CRS",
                    dem.display()
                ),
            });
        }
    } else if let Some(w) = &crs.wkt {
        let norm = |s: &str| s.split_whitespace().collect::<String>();
        let name = |s: &str| s.split('"').nth(1).map(|x| x.to_string());
        if norm(w) != norm(prj) && name(w) != name(prj) {
            return Err(InputError::Other {
                path: shp.into(),
                msg: format!(
                    "its .prj names another CRS than the DEM ({}) — reproject the shapefile to the DEM's CRS",
                    dem.display()
                ),
            });
        }
    }
    Ok(())
}

/// Release thickness of one feature (model.md §2): `thickness`, else legacy `d0`, else the configured value.
fn feature_thickness(path: &Path, f: &PolygonFeature, p: &Params) -> Result<f64, InputError> {
    let err = |msg: String| InputError::Feature {
        path: path.into(),
        feature: f.index,
        msg,
    };
    let from_file = if p.rel_th_from_file {
        f.number("thickness").or_else(|| f.number("d0"))
    } else {
        None
    };
    let th = match (from_file, p.rel_th) {
        (Some(t), _) => t,
        (None, Some(t)) => t,
        (None, None) => {
            return Err(err(
                "has no `thickness` (or `d0`) attribute value and no release thickness is configured — add the attribute in the shapefile or set rel_th (--set rel_th=1.0, or relTh in the .ini)".into(),
            ))
        }
    };
    if !th.is_finite() || th <= 0.0 {
        return Err(err(format!(
            "release thickness {th} m is not a positive number — fix the `thickness` attribute (metres, slope-normal)"
        )));
    }
    if th > MAX_RELEASE_THICKNESS {
        return Err(err(format!(
            "release thickness {th} m is implausible (> 50 m) — check the unit of the `thickness` attribute (metres)"
        )));
    }
    Ok(th)
}

/// Polygon features rasterised onto the mesh: per-cell values and masks.
pub struct AreaRaster {
    /// per-cell value of the feature covering the cell (e.g. thickness \[m\]), 0 elsewhere
    pub values: Vec<f64>,
    /// the features' polygons (world coordinates)
    pub polygons: Vec<MultiPolygon<f64>>,
    /// the features' `name` attributes (empty when missing)
    pub names: Vec<String>,
    /// the shapefile's `.prj` text, if any
    pub prj: Option<String>,
}

/// Rasterise polygon features with a value each onto the DEM grid, checking
/// that every feature covers at least one valid cell and that features do
/// not overlap.
/// `release`: nodata under a feature and features touching the DEM border are errors (a released
/// particle needs four valid neighbours); for other areas those cells are skipped.
pub fn rasterise_features(
    path: &Path,
    dem_path: &Path,
    terrain: &Terrain,
    tol: f64,
    release: bool,
    value: impl Fn(&PolygonFeature) -> Result<f64, InputError>,
) -> Result<AreaRaster, InputError> {
    let (feats, prj) = read_polygons(path)?;
    check_crs(path, prj.as_deref(), dem_path, &terrain.crs)?;
    let g = &terrain.dem.geom;
    let mut values = vec![0.0; g.len()];
    let mut owner: Vec<i64> = vec![-1; g.len()];
    let mut polys = vec![];
    let mut names = vec![];
    for f in &feats {
        let v = value(f)?;
        let mut cells = polygon::rasterize(g, &f.polygon, tol);
        if !release {
            cells.retain(|&c| terrain.dem.data[c].is_finite());
        }
        let name = f.name.clone().unwrap_or_else(|| format!("{}", f.index));
        if cells.is_empty() {
            let (x0, x1, y0, y1) = g.centre_extent();
            let where_ = match f.polygon.bounding_rect() {
                Some(b) if b.max().x < x0 || b.min().x > x1 || b.max().y < y0 || b.min().y > y1 => format!(
                    "lies outside the DEM (feature x {:.1}..{:.1}, y {:.1}..{:.1}; DEM x {:.1}..{:.1}, y {:.1}..{:.1}) — check that the shapefile and the DEM use the same CRS",
                    b.min().x,
                    b.max().x,
                    b.min().y,
                    b.max().y,
                    x0,
                    x1,
                    y0,
                    y1
                ),
                _ => "contains no DEM cell centre — enlarge the polygon (cells are assigned by their centre)".into(),
            };
            return Err(InputError::Feature {
                path: path.into(),
                feature: f.index,
                msg: format!("`{name}` {where_}"),
            });
        }
        let nodata = cells.iter().filter(|&&c| !terrain.dem.data[c].is_finite()).count();
        if nodata > 0 {
            return Err(InputError::Feature {
                path: path.into(),
                feature: f.index,
                msg: format!("`{name}` covers {nodata} nodata cell(s) of the DEM — fill the DEM's holes there or move the polygon"),
            });
        }
        // interior of the DEM: a released particle needs four valid neighbours
        if release
            && cells
                .iter()
                .any(|&c| c % g.ncols == g.ncols - 1 || c / g.ncols == g.nrows - 1 || c % g.ncols == 0 || c / g.ncols == 0)
        {
            return Err(InputError::Feature {
                path: path.into(),
                feature: f.index,
                msg: format!("`{name}` touches the border of the DEM — extend the DEM or move the polygon inwards"),
            });
        }
        for &c in &cells {
            if owner[c] >= 0 {
                return Err(InputError::Feature {
                    path: path.into(),
                    feature: f.index,
                    msg: format!(
                        "`{name}` overlaps feature {} — features of one file must not overlap; merge or clip them",
                        owner[c]
                    ),
                });
            }
            owner[c] = f.index as i64;
            values[c] = v;
        }
        polys.push(f.polygon.clone());
        names.push(name);
    }
    Ok(AreaRaster {
        values,
        polygons: polys,
        names,
        prj,
    })
}

/// Build the solver scenario for one release shapefile.
pub fn build_scenario(dem_path: &Path, terrain: &Terrain, rel: &Path, p: &Params) -> Result<(Scenario, AreaRaster), InputError> {
    if is_raster_release(rel) {
        let area = release_raster(dem_path, terrain, rel)?;
        let sc = Scenario::null_shared(terrain.mesh(), area.values.clone(), p.clone());
        return Ok((sc, area));
    }
    let area = rasterise_features(rel, dem_path, terrain, p.threshold_point_in_poly, true, |f| {
        feature_thickness(rel, f, p)
    })?;
    let mut sc = Scenario::null_shared(terrain.mesh(), area.values.clone(), p.clone());
    sc.release_polygons = Some(area.polygons.clone());
    Ok((sc, area))
}

/// Read a raster that must cover the computational grid: same grid as the
/// DEM file (resampled like the DEM when the DEM was resampled), or already
/// on the computational grid.
pub fn read_aligned_raster(path: &Path, dem_path: &Path, terrain: &Terrain) -> Result<Vec<f64>, InputError> {
    let (r, crs) = crate::read_raster(path)?;
    if !crs.is_unknown() && !terrain.crs.is_unknown() {
        if let (Some(a), Some(b)) = (epsg_of_crs(&crs), epsg_of_crs(&terrain.crs)) {
            if a != b {
                return Err(InputError::Other {
                    path: path.into(),
                    msg: format!(
                        "CRS EPSG:{a} differs from the DEM's EPSG:{b} ({}) — reproject the raster to the DEM's CRS",
                        dem_path.display()
                    ),
                });
            }
        }
    }
    let g = &terrain.dem.geom;
    if r.geom.same_as(g) {
        return Ok(r.data);
    }
    // same extent within a few cells (com1DFA resizeThreshold = 3 cells): resample
    let (ax0, ax1, ay0, ay1) = r.geom.centre_extent();
    let (bx0, bx1, by0, by1) = g.centre_extent();
    let tol = 3.0 * g.csz;
    if (ax0 - bx0).abs() <= tol && (ax1 - bx1).abs() <= tol && (ay0 - by0).abs() <= tol && (ay1 - by1).abs() <= tol {
        return Ok(resample::bilinear(&r, g).data);
    }
    Err(InputError::Other {
        path: path.into(),
        msg: format!(
            "extent x {ax0:.1}..{ax1:.1}, y {ay0:.1}..{ay1:.1} (cell {} m) does not match the DEM's x {bx0:.1}..{bx1:.1}, y {by0:.1}..{by1:.1} ({}) — export the raster on the DEM's grid",
            r.geom.csz,
            dem_path.display()
        ),
    })
}

/// A release scenario given as a thickness raster (`Inputs/REL/*.asc|tif`)?
pub fn is_raster_release(rel: &Path) -> bool {
    rel.extension()
        .map(|e| matches!(e.to_string_lossy().to_ascii_lowercase().as_str(), "asc" | "tif" | "tiff"))
        .unwrap_or(false)
}

/// A release thickness raster (slope-normal \[m\], on the DEM's grid or within
/// three cells of it): every cell with a thickness > 0 is released, with no
/// polygon to clip the particles to (as com1DFA 2.1 does for raster releases).
fn release_raster(dem_path: &Path, terrain: &Terrain, rel: &Path) -> Result<AreaRaster, InputError> {
    let v = read_aligned_raster(rel, dem_path, terrain)?;
    let g = &terrain.dem.geom;
    let mut values = vec![0.0; g.len()];
    for (c, &h) in v.iter().enumerate() {
        if !(h.is_finite() && h > 0.0) {
            continue;
        }
        let (i, j) = (c % g.ncols, c / g.ncols);
        let on_border = i == 0 || j == 0 || i + 1 == g.ncols || j + 1 == g.nrows;
        if !terrain.dem.data[c].is_finite() || on_border {
            let (x, y) = g.centre(i, j);
            return Err(InputError::Other {
                path: rel.into(),
                msg: format!(
                    "release thickness {h} m at x {x:.1}, y {y:.1}, {} — released snow needs valid DEM cells around it: set the raster to 0 there",
                    if on_border { "on the DEM's border" } else { "where the DEM has no data" }
                ),
            });
        }
        if h > 50.0 {
            return Err(InputError::Other {
                path: rel.into(),
                msg: format!("release thickness {h} m at cell ({i}, {j}) is not in (0, 50] m — check the raster's unit (metres)"),
            });
        }
        values[c] = h;
    }
    if values.iter().all(|&h| h <= 0.0) {
        return Err(InputError::Other {
            path: rel.into(),
            msg: "has no cell with a release thickness > 0 — a release raster holds the slope-normal thickness in metres".into(),
        });
    }
    let name = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(AreaRaster {
        values,
        polygons: vec![],
        names: vec![name],
        prj: None,
    })
}

/// Entrainable thickness per cell from an ENT shapefile (`thickness`
/// attribute, else `ent_th_if_missing`).
pub fn entrainment_field(ent: &Path, dem_path: &Path, terrain: &Terrain, p: &Params) -> Result<Vec<f64>, InputError> {
    if !p.ent_th_from_file && p.ent_th.is_none() {
        return Err(InputError::Other {
            path: ent.into(),
            msg: "ent_th_from_file is false but no ent_th is set — set ent_th (entTh) or take the thickness from the file".into(),
        });
    }
    let a = rasterise_features(ent, dem_path, terrain, p.threshold_point_in_poly, false, |f| {
        let th = match (p.ent_th_from_file, p.ent_th) {
            (false, Some(t)) => t,
            _ => f.number("thickness").unwrap_or(p.ent_th_if_missing),
        };
        if !th.is_finite() || th < 0.0 {
            return Err(InputError::Feature {
                path: ent.into(),
                feature: f.index,
                msg: format!("entrainment thickness {th} m is not >= 0 — fix the `thickness` attribute"),
            });
        }
        Ok(th)
    })?;
    Ok(a.values)
}

/// Resistance cells from a RES shapefile.
pub fn resistance_field(res: &Path, dem_path: &Path, terrain: &Terrain, p: &Params) -> Result<Vec<bool>, InputError> {
    let a = rasterise_features(res, dem_path, terrain, p.threshold_point_in_poly, false, |_| Ok(1.0))?;
    Ok(a.values.iter().map(|&v| v > 0.0).collect())
}
