//! `lawine split DEM RELEASES --out ROOT`: one large DEM and a shapefile of many release areas
//! split into one avalanche directory per group of release areas, as AvaFrame's
//! `com7Regional.splitInputs` does (its documentation, "Regional Input Management"), for
//! `lawine regional ROOT` to run them all.
//!
//! * **Groups**: the release features with the same `group` attribute (text) go to one
//!   directory named after the group; a feature without a `group` value is a group of its own,
//!   named after its `name` attribute, else `rel<N>` (N its record number). Folder names keep
//!   letters, digits, `-`, `_` and `.` (anything else becomes `_`, no leading `.`); a name
//!   already taken (or `Outputs`, where `lawine regional` writes) gets `_2`, `_3`, ...
//! * **Scenarios**: within a group the `scenario` attribute (a comma-separated list, e.g.
//!   `1,all`) puts a feature into the release shapefile `<group>_<scenario>.shp` of each
//!   scenario it lists; the features of the group that list none go to `<group>_NULL.shp`.
//!   A group without any scenario value has one release shapefile, `<group>.shp`.
//! * **Extent**: the bounding box of the group's release features, widened by `--buffer`
//!   (AvaFrame's `bufferSize`, default 2500 m) in each direction, snapped outwards to the DEM's
//!   cells and cut to the DEM: the directory's DEM is that sub-grid of the large DEM, values
//!   bit for bit, same file format and CRS.
//! * Release features keep every attribute (thickness, ci95, ...) and the `.prj`; entrainment
//!   (`--ent`) and resistance (`--res`) features that reach into a directory's extent are
//!   copied there whole, with their attributes (cells outside the DEM are never used).
//!
//! Everything is checked before the first file is written: a buffer that is not a positive
//! distance, an empty release shapefile, a feature outside the DEM, a CRS that differs from the
//! DEM's, an output directory that exists already — each one line naming the file or feature.

use anyhow::{bail, Context, Result};
use geo::BoundingRect;
use lawine_io::{AttrValue, GridGeom, PolygonFeature, Raster};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Options of `lawine split`.
// the field docs are also the `--help` text, where units stay in brackets
#[allow(rustdoc::broken_intra_doc_links)]
#[derive(clap::Args, Clone, Debug)]
pub struct SplitOpts {
    /// the large DEM (.asc or .tif)
    pub dem: PathBuf,
    /// the release areas (polygon shapefile; optional attributes `group` and `scenario`)
    pub releases: PathBuf,
    /// folder to write the avalanche directories to (run them with `lawine regional ROOT`)
    #[arg(long, value_name = "ROOT")]
    pub out: PathBuf,
    /// distance added around each group's release areas in every direction [m] (AvaFrame's bufferSize)
    #[arg(long, value_name = "M", default_value_t = 2500.0)]
    pub buffer: f64,
    /// entrainment areas (polygon shapefile), copied into the directories they reach
    #[arg(long)]
    pub ent: Option<PathBuf>,
    /// resistance areas (polygon shapefile), copied into the directories they reach
    #[arg(long)]
    pub res: Option<PathBuf>,
    /// print nothing
    #[arg(long, short)]
    pub quiet: bool,
}

/// One avalanche directory that [`split`] writes.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitDir {
    /// the avalanche directory (`ROOT/<group>`)
    pub dir: PathBuf,
    /// the group's name as given (or the feature's name)
    pub group: String,
    /// release shapefile stems and the record numbers of their features in the input
    pub scenarios: Vec<(String, Vec<usize>)>,
    /// the DEM columns `first..=last` of the large DEM the directory's DEM holds
    pub cols: (usize, usize),
    /// the DEM rows `first..=last` (row 0 south)
    pub rows: (usize, usize),
    /// entrainment features copied (record numbers)
    pub ent: Vec<usize>,
    /// resistance features copied (record numbers)
    pub res: Vec<usize>,
}

/// A folder name from `s`: letters, digits, `-`, `_`, `.` kept, anything else `_`, no leading `.`.
pub fn folder_name(s: &str) -> String {
    let t: String = s
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' })
        .collect();
    let t = t.trim_start_matches('.').to_string();
    if t.is_empty() {
        "group".into()
    } else {
        t
    }
}

fn text(f: &PolygonFeature, key: &str) -> Option<String> {
    f.attr(key).and_then(AttrValue::as_text)
}

fn describe(f: &PolygonFeature) -> String {
    match &f.name {
        Some(n) => format!("feature {} (`{n}`)", f.index),
        None => format!("feature {}", f.index),
    }
}

/// The groups of the release features: (name as given, folder name, feature positions), in the
/// order of their first feature.
fn groups(feats: &[PolygonFeature]) -> Vec<(String, String, Vec<usize>)> {
    let mut out: Vec<(String, String, Vec<usize>)> = vec![];
    let mut by_group: BTreeMap<String, usize> = BTreeMap::new();
    // `ROOT/Outputs` is where `lawine regional` writes the merged fields
    let mut taken = std::collections::HashSet::from(["outputs".to_string()]);
    let mut unique = |raw: &str| {
        let base = folder_name(raw);
        let mut name = base.clone();
        let mut k = 2;
        while !taken.insert(name.to_ascii_lowercase()) {
            name = format!("{base}_{k}");
            k += 1;
        }
        name
    };
    for (pos, f) in feats.iter().enumerate() {
        match text(f, "group") {
            Some(g) => match by_group.get(&g) {
                Some(&k) => out[k].2.push(pos),
                None => {
                    by_group.insert(g.clone(), out.len());
                    let folder = unique(&g);
                    out.push((g, folder, vec![pos]));
                }
            },
            None => {
                let raw = f.name.clone().unwrap_or_else(|| format!("rel{}", f.index));
                let folder = unique(&raw);
                out.push((raw, folder, vec![pos]));
            }
        }
    }
    out
}

/// The release shapefiles of one group: (stem, feature positions).
fn scenarios(folder: &str, feats: &[PolygonFeature], members: &[usize]) -> Vec<(String, Vec<usize>)> {
    let lists: Vec<Vec<String>> = members
        .iter()
        .map(|&p| {
            text(&feats[p], "scenario")
                .map(|s| s.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect())
                .unwrap_or_default()
        })
        .collect();
    if lists.iter().all(|l| l.is_empty()) {
        return vec![(folder.to_string(), members.to_vec())];
    }
    let mut out: Vec<(String, Vec<usize>)> = vec![];
    let mut null = vec![];
    for (&p, l) in members.iter().zip(&lists) {
        if l.is_empty() {
            null.push(p);
        }
        for s in l {
            let stem = format!("{folder}_{}", folder_name(s));
            match out.iter_mut().find(|(n, _)| *n == stem) {
                Some((_, v)) => {
                    if v.last() != Some(&p) {
                        v.push(p)
                    }
                }
                None => out.push((stem, vec![p])),
            }
        }
    }
    if !null.is_empty() {
        out.push((format!("{folder}_NULL"), null));
    }
    out
}

/// The bounding box (xmin, xmax, ymin, ymax) of features.
fn bbox<'a>(feats: impl Iterator<Item = &'a PolygonFeature>) -> Option<(f64, f64, f64, f64)> {
    let mut b: Option<(f64, f64, f64, f64)> = None;
    for f in feats {
        if let Some(r) = f.polygon.bounding_rect() {
            let (x0, x1, y0, y1) = (r.min().x, r.max().x, r.min().y, r.max().y);
            b = Some(match b {
                None => (x0, x1, y0, y1),
                Some((a0, a1, c0, c1)) => (a0.min(x0), a1.max(x1), c0.min(y0), c1.max(y1)),
            });
        }
    }
    b
}

/// The cells `first..=last` of `n` cells of size `csz` from `origin` (a corner) whose squares
/// meet `[lo, hi]`; None when none does.
fn cell_range(origin: f64, csz: f64, n: usize, lo: f64, hi: f64) -> Option<(usize, usize)> {
    let a = ((lo - origin) / csz).floor().max(0.0);
    let b = ((hi - origin) / csz).ceil() - 1.0;
    let b = b.min(n as f64 - 1.0);
    (a <= b && b >= 0.0 && a < n as f64).then(|| (a as usize, b.max(a) as usize))
}

/// The sub-grid columns `cols`, rows `rows` of `r`, values copied bit for bit.
pub fn sub_grid(r: &Raster<f64>, cols: (usize, usize), rows: (usize, usize)) -> Raster<f64> {
    let g = &r.geom;
    let (nc, nr) = (cols.1 - cols.0 + 1, rows.1 - rows.0 + 1);
    let (x, y) = g.centre(cols.0, rows.0);
    let geom = GridGeom::new(nc, nr, x, y, g.csz);
    let mut data = Vec::with_capacity(nc * nr);
    for j in rows.0..=rows.1 {
        data.extend_from_slice(&r.data[g.idx(cols.0, j)..=g.idx(cols.1, j)]);
    }
    Raster { geom, data }
}

fn attrs(f: &PolygonFeature) -> Vec<(String, AttrValue)> {
    f.attrs.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
}

/// Read an optional entrainment / resistance shapefile and check its CRS against the DEM's.
fn optional(p: Option<&Path>, dem: &Path, crs: &lawine_io::Crs) -> Result<Option<(Vec<PolygonFeature>, Option<String>)>> {
    let Some(p) = p else { return Ok(None) };
    let (feats, prj) = lawine_io::read_polygons(p)?;
    lawine_io::avadir::check_crs(p, prj.as_deref(), dem, crs)?;
    Ok(Some((feats, prj)))
}

/// `lawine split`: check everything, then write one avalanche directory per group under
/// `--out`; the directories written, in the order of their first release feature.
pub fn split(o: &SplitOpts) -> Result<Vec<SplitDir>> {
    if !(o.buffer.is_finite() && o.buffer > 0.0) {
        bail!(
            "--buffer {}: must be a distance above 0 m (the margin around each group's release areas; default 2500 m)",
            o.buffer
        );
    }
    let (dem, crs) = lawine_io::read_raster(&o.dem)?;
    let (feats, prj) = lawine_io::read_polygons(&o.releases)?;
    if feats.is_empty() {
        bail!(
            "{}: holds no release polygon — draw the release areas as polygons (attributes `group` and `scenario` optional)",
            o.releases.display()
        );
    }
    lawine_io::avadir::check_crs(&o.releases, prj.as_deref(), &o.dem, &crs)?;
    let ent = optional(o.ent.as_deref(), &o.dem, &crs)?;
    let res = optional(o.res.as_deref(), &o.dem, &crs)?;
    let g = &dem.geom;
    let (x0, y0) = (g.xll_corner(), g.yll_corner());
    let (x1, y1) = (x0 + g.ncols as f64 * g.csz, y0 + g.nrows as f64 * g.csz);
    for f in &feats {
        let Some((a0, a1, b0, b1)) = bbox(std::iter::once(f)) else {
            bail!("{}: {} has no vertex — remove it", o.releases.display(), describe(f));
        };
        if a1 <= x0 || a0 >= x1 || b1 <= y0 || b0 >= y1 {
            bail!(
                "{}: {} lies outside the DEM {} (feature x {a0:.1}..{a1:.1}, y {b0:.1}..{b1:.1}; DEM x {x0:.1}..{x1:.1}, y {y0:.1}..{y1:.1}) — check that both use the same CRS or remove the feature",
                o.releases.display(),
                describe(f),
                o.dem.display()
            );
        }
    }
    let ext = o
        .dem
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_else(|| "asc".into());
    let dem_name = format!(
        "{}.{ext}",
        o.dem
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "dem".into())
    );
    let reaching = |src: &Option<(Vec<PolygonFeature>, Option<String>)>, box_: (f64, f64, f64, f64)| -> Vec<usize> {
        let Some((v, _)) = src else { return vec![] };
        (0..v.len())
            .filter(|&k| {
                bbox(std::iter::once(&v[k])).is_some_and(|(a0, a1, b0, b1)| a0 < box_.1 && a1 > box_.0 && b0 < box_.3 && b1 > box_.2)
            })
            .collect()
    };
    let mut plan = vec![];
    for (group, folder, members) in groups(&feats) {
        let (a0, a1, b0, b1) = bbox(members.iter().map(|&p| &feats[p])).expect("every feature has a box (checked above)");
        let b = o.buffer;
        let (Some(cols), Some(rows)) = (
            cell_range(x0, g.csz, g.ncols, a0 - b, a1 + b),
            cell_range(y0, g.csz, g.nrows, b0 - b, b1 + b),
        ) else {
            bail!("{}: group `{group}` lies outside the DEM {}", o.releases.display(), o.dem.display());
        };
        let box_ = (
            x0 + cols.0 as f64 * g.csz,
            x0 + (cols.1 + 1) as f64 * g.csz,
            y0 + rows.0 as f64 * g.csz,
            y0 + (rows.1 + 1) as f64 * g.csz,
        );
        let dir = o.out.join(&folder);
        if dir.exists() {
            bail!(
                "{}: exists already — split into an empty --out folder, or remove it first",
                dir.display()
            );
        }
        plan.push(SplitDir {
            scenarios: scenarios(&folder, &feats, &members),
            dir,
            group,
            cols,
            rows,
            ent: reaching(&ent, box_),
            res: reaching(&res, box_),
        });
    }
    // everything is checked: write
    for d in &plan {
        let inputs = d.dir.join("Inputs");
        std::fs::create_dir_all(inputs.join("REL"))
            .with_context(|| format!("{}: cannot create the folder — check the permissions", inputs.display()))?;
        lawine_io::write_raster(&inputs.join(&dem_name), &sub_grid(&dem, d.cols, d.rows), &crs)?;
        for (stem, members) in &d.scenarios {
            let fs: Vec<_> = members.iter().map(|&p| (feats[p].polygon.clone(), attrs(&feats[p]))).collect();
            lawine_io::write_multipolygons(&inputs.join("REL").join(format!("{stem}.shp")), &fs, prj.as_deref())?;
        }
        for (sub, src, picked, path) in [("ENT", &ent, &d.ent, &o.ent), ("RES", &res, &d.res, &o.res)] {
            let (Some((v, p)), Some(path), false) = (src, path, picked.is_empty()) else {
                continue;
            };
            let folder = inputs.join(sub);
            std::fs::create_dir_all(&folder)
                .with_context(|| format!("{}: cannot create the folder — check the permissions", folder.display()))?;
            let name = path
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| format!("{sub}.shp"));
            let fs: Vec<_> = picked.iter().map(|&k| (v[k].polygon.clone(), attrs(&v[k]))).collect();
            lawine_io::write_multipolygons(&folder.join(name), &fs, p.as_deref())?;
        }
    }
    if !o.quiet {
        for d in &plan {
            eprintln!(
                "{}: {} x {} cells, release {} ({} feature(s)){}{}",
                d.dir.display(),
                d.cols.1 - d.cols.0 + 1,
                d.rows.1 - d.rows.0 + 1,
                d.scenarios.iter().map(|(s, _)| s.as_str()).collect::<Vec<_>>().join(", "),
                d.scenarios.iter().map(|(_, m)| m.len()).sum::<usize>(),
                if d.ent.is_empty() {
                    String::new()
                } else {
                    format!(", {} entrainment area(s)", d.ent.len())
                },
                if d.res.is_empty() {
                    String::new()
                } else {
                    format!(", {} resistance area(s)", d.res.len())
                },
            );
        }
        eprintln!(
            "{} avalanche directories in {} — run them with `lawine regional {}`",
            plan.len(),
            o.out.display(),
            o.out.display()
        );
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_names_stay_inside_root() {
        assert_eq!(folder_name("../etc"), "_etc");
        assert_eq!(folder_name("/abs/path"), "_abs_path");
        assert_eq!(folder_name("..."), "group");
        assert_eq!(folder_name(" Path 1 "), "Path_1");
        assert_eq!(folder_name("a.b-c_d"), "a.b-c_d");
    }

    #[test]
    fn cell_ranges_snap_outwards_and_clip() {
        // cells of 5 m from 0: [2, 12] meets cells 0 (0..5), 1, 2 (10..15)
        assert_eq!(cell_range(0.0, 5.0, 10, 2.0, 12.0), Some((0, 2)));
        assert_eq!(cell_range(0.0, 5.0, 10, 5.0, 10.0), Some((1, 1)));
        assert_eq!(cell_range(0.0, 5.0, 10, -100.0, 1000.0), Some((0, 9)));
        assert_eq!(cell_range(0.0, 5.0, 10, 60.0, 70.0), None);
        assert_eq!(cell_range(0.0, 5.0, 10, -20.0, -1.0), None);
    }

    #[test]
    fn a_sub_grid_is_the_cells_of_the_big_one() {
        let g = GridGeom::new(4, 3, 100.0, 200.0, 10.0);
        let r = Raster {
            geom: g,
            data: (0..12).map(|k| k as f64).collect(),
        };
        let s = sub_grid(&r, (1, 2), (1, 2));
        assert_eq!(s.data, vec![5.0, 6.0, 9.0, 10.0]);
        assert_eq!((s.geom.xll, s.geom.yll, s.geom.ncols, s.geom.nrows), (110.0, 210.0, 2, 2));
    }
}
