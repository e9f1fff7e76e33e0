//! The catalogue of bad input (docs/cli.md, "Bad input lawine recognises"):
//! one case per class, each run by `lawine run` (one-line error naming the
//! file, nothing written: no Outputs/ folder, nothing outside either) and by
//! `lawine run --check` (the same problem in its list). The docs must list
//! every class of this table, and the table every class of the docs.
//!
//! Also here: the plausibility warnings, containment (symbolic links and
//! names that point out of the avalanche directory) and the report that loads
//! nothing from the network.

use geo::{Coord, LineString, Polygon};
use lawine::check::check_dir;
use lawine::run::run_dir;
use lawine::RunOpts;
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs, Raster};
use std::path::{Path, PathBuf};

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

fn dem() -> Raster<f64> {
    topo::inclined(300.0, 150.0, 5.0, 30.0)
}

fn write_dem(d: &Path, r: &Raster<f64>) {
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), r, &Crs::default()).unwrap();
}

fn rel_feats(d: &Path, feats: &[(Polygon<f64>, Option<f64>)]) {
    let f: Vec<_> = feats
        .iter()
        .map(|(p, th)| {
            (
                p.clone(),
                vec![
                    ("thickness".to_string(), th.map(AttrValue::Number).unwrap_or(AttrValue::Null)),
                    ("name".to_string(), AttrValue::Text("slab".into())),
                ],
            )
        })
        .collect();
    lawine_io::write_polygons(&d.join("Inputs/REL/rel.shp"), &f, None).unwrap();
}

/// A small valid avalanche directory `root/ava`: an inclined plane and one release square.
fn valid_dir(root: &Path) -> PathBuf {
    let d = root.join("ava");
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    write_dem(&d, &dem());
    rel_feats(&d, &[(square(40.0, 50.0, 40.0), Some(1.0))]);
    d
}

fn set(kv: &[&str]) -> RunOpts {
    RunOpts {
        quiet: true,
        set: kv.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    }
}

fn quiet() -> RunOpts {
    set(&[])
}

fn write(p: &Path, text: &[u8]) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

fn asc_text(header: &str, rows: usize, cols: usize) -> String {
    let mut s = header.to_string();
    for _ in 0..rows {
        s += &vec!["100"; cols].join(" ");
        s += "\n";
    }
    s
}

fn replace_dem_text(d: &Path, text: &str) {
    write(&d.join("Inputs/dem.asc"), text.as_bytes());
}

fn lines_rel(d: &Path) {
    for f in std::fs::read_dir(d.join("Inputs/REL")).unwrap() {
        std::fs::remove_file(f.unwrap().path()).unwrap();
    }
    lawine_io::write_lines(
        &d.join("Inputs/REL/rel.shp"),
        &[(vec![[0.0, 0.0, 0.0], [50.0, 50.0, 0.0]], vec![])],
        None,
    )
    .unwrap();
}

const EPSG_31287: &str = r#"PROJCS["MGI_Austria_Lambert",GEOGCS["GCS_MGI",DATUM["D_MGI",SPHEROID["Bessel_1841",6377397.155,299.1528128]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],UNIT["Meter",1.0],AUTHORITY["EPSG","31287"]]"#;
const EPSG_4326: &str = r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433],AUTHORITY["EPSG","4326"]]"#;

/// A bad-input class: its name (as in docs/cli.md), how to make it from a
/// valid directory (`root` is the temporary folder that holds `ava/`), the
/// options of the run, and the fragments its one-line message must contain.
struct Case {
    class: &'static str,
    make: fn(&Path, &Path) -> RunOpts,
    want: &'static [&'static str],
}

macro_rules! case {
    ($class:expr, |$d:ident, $root:ident| $body:expr, [$($w:expr),* $(,)?]) => {
        Case { class: $class, make: |$d: &Path, $root: &Path| { let _ = (&$d, &$root); $body }, want: &[$($w),*] }
    };
}

fn cases() -> Vec<Case> {
    vec![
        // ---- configuration ----
        case!(
            "unknown --set key",
            |d, r| set(&["no_such_key=1"]),
            ["--set", "no_such_key", "no such key"]
        ),
        case!("--set without =", |d, r| set(&["stop_crit"]), ["--set", "key=value"]),
        case!("value of the wrong type", |d, r| set(&["stop_crit=\"high\""]), ["stop_crit"]),
        case!("parameter out of range", |d, r| set(&["stop_crit=5"]), ["stop_crit"]),
        case!("absurd mesh cell size", |d, r| set(&["mesh_cell_size=-5"]), ["mesh_cell_size"]),
        case!(
            "unknown friction model",
            |d, r| set(&["frict_model=Sticky"]),
            ["frict_model", "Sticky"]
        ),
        case!(
            "unknown simulation type",
            |d, r| set(&["sim_type_list=[\"fast\"]"]),
            ["sim_type_list", "fast"]
        ),
        case!(
            "lawine.toml that is not TOML",
            |d, r| {
                write(&d.join("lawine.toml"), b"stop_crit = = 2\n");
                quiet()
            },
            ["lawine.toml"]
        ),
        case!(
            "lawine.toml value of the wrong type",
            |d, r| {
                write(&d.join("lawine.toml"), b"stop_crit = \"high\"\n");
                quiet()
            },
            ["lawine.toml", "stop_crit"]
        ),
        case!(
            "--config file that does not exist",
            |d, r| RunOpts {
                config: Some(r.join("missing.toml")),
                ..quiet()
            },
            ["missing.toml", "cannot read"]
        ),
        case!(
            "--ini file that does not exist",
            |d, r| RunOpts {
                ini: Some(r.join("missing.ini")),
                ..quiet()
            },
            ["missing.ini", "cannot read"]
        ),
        case!(
            ".ini line without =",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nmuvoellmy 0.2\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "line 2"]
        ),
        case!(
            ".ini section without ]",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL\nmuvoellmy = 0.2\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "line 1"]
        ),
        case!(
            ".ini value that does not parse",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nmuvoellmy = zero point two\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "muvoellmy"]
        ),
        // found while writing the fuzz targets: both aborted lawine (an allocation of 800 GB)
        case!(
            "variation of more than 10 000 steps",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nrelThPercentVariation = 50$99999999999\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["relThPercentVariation", "1 to 10000"]
        ),
        case!(
            "variations making more than 10 000 simulations",
            |d, r| {
                write(
                    &r.join("x_com1DFACfg.ini"),
                    b"[GENERAL]\nmusamosat = 0.1:0.3:200\nrelThRangeVariation = 0.5$100\n",
                );
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["variations make", "200 x 100", "10000"]
        ),
        case!(
            "malformed --t-steps",
            |d, r| RunOpts {
                t_steps: Some("every minute".into()),
                ..quiet()
            },
            ["--t-steps"]
        ),
        case!(
            "release scenario not found",
            |d, r| set(&["release_scenario=[\"relX\"]"]),
            ["REL", "relX", "not found", "available: rel"]
        ),
        case!(
            "release scenario naming a path out (../)",
            |d, r| set(&["release_scenario=[\"../../outside/rel\"]"]),
            ["../../outside/rel", "not found"]
        ),
        case!(
            "release scenario naming an absolute path",
            |d, r| set(&["release_scenario=[\"/etc/passwd\"]"]),
            ["/etc/passwd", "not found"]
        ),
        // ---- the avalanche directory ----
        case!(
            "no Inputs folder",
            |d, r| {
                std::fs::remove_dir_all(d.join("Inputs")).unwrap();
                quiet()
            },
            ["not an avalanche directory", "lawine init"]
        ),
        case!(
            "no DEM",
            |d, r| {
                std::fs::remove_file(d.join("Inputs/dem.asc")).unwrap();
                quiet()
            },
            ["Inputs", "no DEM found"]
        ),
        case!(
            "two DEMs",
            |d, r| {
                std::fs::copy(d.join("Inputs/dem.asc"), d.join("Inputs/dem2.asc")).unwrap();
                quiet()
            },
            ["2 DEMs", "exactly one"]
        ),
        case!(
            "no release shapefile",
            |d, r| {
                for f in std::fs::read_dir(d.join("Inputs/REL")).unwrap() {
                    std::fs::remove_file(f.unwrap().path()).unwrap();
                }
                quiet()
            },
            ["REL", "no release shapefile"]
        ),
        case!(
            "release shapefiles and rasters mixed",
            |d, r| {
                std::fs::copy(d.join("Inputs/dem.asc"), d.join("Inputs/REL/relth.asc")).unwrap();
                quiet()
            },
            ["REL", "both release shapefiles and release rasters"]
        ),
        case!(
            "sim type ent without entrainment file",
            |d, r| set(&["sim_type_list=[\"ent\"]"]),
            ["ENT", "needs an entrainment shapefile"]
        ),
        case!(
            "sim type res without resistance file",
            |d, r| set(&["sim_type_list=[\"res\"]"]),
            ["RES", "needs a resistance shapefile"]
        ),
        case!(
            "DEM symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/dem.asc"), r.join("outside.asc")).unwrap();
                std::os::unix::fs::symlink(r.join("outside.asc"), d.join("Inputs/dem.asc")).unwrap();
                quiet()
            },
            ["dem.asc", "points outside the avalanche directory", "outside.asc"]
        ),
        case!(
            "input folder symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/REL"), r.join("REL_elsewhere")).unwrap();
                std::os::unix::fs::symlink(r.join("REL_elsewhere"), d.join("Inputs/REL")).unwrap();
                quiet()
            },
            ["REL", "points outside the avalanche directory"]
        ),
        case!(
            "sidecar file symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/REL/rel.dbf"), r.join("rel.dbf")).unwrap();
                std::os::unix::fs::symlink(r.join("rel.dbf"), d.join("Inputs/REL/rel.dbf")).unwrap();
                quiet()
            },
            ["rel.dbf", "points outside the avalanche directory"]
        ),
        case!(
            "dangling symlink out of Inputs",
            |d, r| {
                std::os::unix::fs::symlink("/nonexistent/lawine/dem.tif", d.join("Inputs/ghost.tif")).unwrap();
                quiet()
            },
            ["ghost.tif", "points outside the avalanche directory"]
        ),
        // ---- the DEM ----
        case!(
            "DEM that is not text",
            |d, r| {
                write(&d.join("Inputs/dem.asc"), b"\x00\xff\xfe binary");
                quiet()
            },
            ["dem.asc", "not a text file"]
        ),
        case!(
            "DEM header key missing",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\n", 10, 10));
                quiet()
            },
            ["dem.asc", "cellsize", "missing"]
        ),
        case!(
            "unknown DEM header key",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\nfoo 1\n", 10, 10),
                );
                quiet()
            },
            ["dem.asc", "unknown header key 'foo'"]
        ),
        case!(
            "DEM header count not a whole number",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols -3\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 10));
                quiet()
            },
            ["dem.asc", "ncols must be a positive whole number"]
        ),
        case!(
            "DEM with fewer values than the header says",
            |d, r| {
                let t = std::fs::read_to_string(d.join("Inputs/dem.asc")).unwrap();
                replace_dem_text(d, &t[..t.len() / 2]);
                quiet()
            },
            ["dem.asc"]
        ),
        case!(
            "DEM value that is not a number",
            |d, r| {
                let mut t = asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 10);
                t = t.replacen("100 100", "100 abc", 1);
                replace_dem_text(d, &t);
                quiet()
            },
            ["dem.asc", "abc"]
        ),
        case!(
            "DEM header claiming 10^12 cells",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 1000000\nnrows 1000000\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 1, 10),
                );
                quiet()
            },
            ["dem.asc"]
        ),
        case!(
            "corrupt GeoTIFF",
            |d, r| {
                std::fs::remove_file(d.join("Inputs/dem.asc")).unwrap();
                write(&d.join("Inputs/dem.tif"), b"II*\0garbage that is not a tiff");
                quiet()
            },
            ["dem.tif"]
        ),
        case!(
            "DEM of nodata only",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text(
                        "ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\nNODATA_value 100\n",
                        10,
                        10,
                    ),
                );
                quiet()
            },
            ["dem.asc", "only nodata"]
        ),
        case!(
            "DEM smaller than 3 x 3 cells",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 2\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 2));
                quiet()
            },
            ["dem.asc", "at least 3 x 3"]
        ),
        case!(
            "elevation spike (1e30)",
            |d, r| {
                let mut g = dem();
                let k = g.geom.idx(7, 20);
                g.data[k] = 1e30;
                write_dem(d, &g);
                quiet()
            },
            ["dem.asc", "elevation 1e30 m", "column 8", "-500..9000 m"]
        ),
        case!(
            "elevation below -500 m",
            |d, r| {
                let mut g = dem();
                g.data[0] = -11000.0;
                write_dem(d, &g);
                quiet()
            },
            ["dem.asc", "elevation -11000 m", "row 31, column 1", "-500..9000 m"]
        ),
        case!(
            "DEM cell size below 0.1 m",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 0.05\n", 10, 10),
                );
                quiet()
            },
            ["dem.asc", "cell size 0.05 m", "0.1..100 m"]
        ),
        case!(
            "DEM cell size above 100 m",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 250\n", 10, 10));
                quiet()
            },
            ["dem.asc", "cell size 250 m", "0.1..100 m"]
        ),
        case!(
            "computational grid too large",
            |d, r| set(&["mesh_cell_size=0.01"]),
            ["dem.asc", "computational grid would have", "mesh_cell_size"]
        ),
        // ---- the release ----
        case!(
            "truncated release shapefile",
            |d, r| {
                write(&d.join("Inputs/REL/rel.shp"), b"\0\0\x27\x0a short");
                quiet()
            },
            ["rel.shp", "truncated"]
        ),
        case!(
            "release that is not polygons",
            |d, r| {
                lines_rel(d);
                quiet()
            },
            ["rel.shp", "olygon"]
        ),
        case!(
            "attribute table of another shapefile",
            |d, r| {
                let tmp = r.join("two");
                std::fs::create_dir_all(&tmp).unwrap();
                let two = [(square(40.0, 50.0, 20.0), vec![]), (square(100.0, 50.0, 20.0), vec![])];
                lawine_io::write_polygons(&tmp.join("x.shp"), &two, None).unwrap();
                std::fs::copy(tmp.join("x.dbf"), d.join("Inputs/REL/rel.dbf")).unwrap();
                quiet()
            },
            ["rel.dbf", "does not belong"]
        ),
        case!(
            "release outside the DEM",
            |d, r| {
                rel_feats(d, &[(square(5000.0, 5000.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "outside the DEM", "CRS"]
        ),
        case!(
            "release over nodata cells",
            |d, r| {
                let mut g = dem();
                let k = g.geom.idx(12, 14);
                g.data[k] = f64::NAN;
                write_dem(d, &g);
                quiet()
            },
            ["rel.shp", "nodata"]
        ),
        case!(
            "overlapping release features",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(1.0)), (square(60.0, 60.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "overlaps"]
        ),
        case!(
            "release without thickness",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), None)]);
                quiet()
            },
            ["rel.shp", "feature 0", "thickness", "rel_th"]
        ),
        case!(
            "release thickness not positive",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(-1.0))]);
                quiet()
            },
            ["rel.shp", "feature 0", "not a positive number"]
        ),
        case!(
            "release thickness above 50 m",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(60.0))]);
                quiet()
            },
            ["rel.shp", "feature 0", "release thickness 60 m", "> 50 m"]
        ),
        case!(
            "release touching the DEM border",
            |d, r| {
                rel_feats(d, &[(square(-10.0, 50.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "border"]
        ),
        case!(
            "release in another CRS than the DEM",
            |d, r| {
                std::fs::write(d.join("Inputs/dem.prj"), EPSG_31287).unwrap();
                std::fs::write(d.join("Inputs/REL/rel.prj"), EPSG_4326).unwrap();
                quiet()
            },
            ["rel.shp", "EPSG:4326", "EPSG:31287"]
        ),
        // ---- the process inputs ----
        case!(
            "entrainment file that is not polygons",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/ENT")).unwrap();
                lawine_io::write_lines(
                    &d.join("Inputs/ENT/ent.shp"),
                    &[(vec![[0.0, 0.0, 0.0], [50.0, 50.0, 0.0]], vec![])],
                    None,
                )
                .unwrap();
                set(&["sim_type_list=[\"ent\"]"])
            },
            ["ent.shp", "olygon"]
        ),
        case!(
            "resistance area outside the DEM",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/RES")).unwrap();
                lawine_io::write_polygons(&d.join("Inputs/RES/res.shp"), &[(square(5000.0, 5000.0, 40.0), vec![])], None).unwrap();
                set(&["sim_type_list=[\"res\"]"])
            },
            ["res.shp", "outside the DEM"]
        ),
        case!(
            "friction raster on another grid",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/RASTERS")).unwrap();
                let g = topo::inclined(100.0, 50.0, 5.0, 30.0);
                lawine_io::write_asc(&d.join("Inputs/RASTERS/f_mu.asc"), &g, &Crs::default()).unwrap();
                lawine_io::write_asc(&d.join("Inputs/RASTERS/f_xi.asc"), &g, &Crs::default()).unwrap();
                set(&["frict_model=spatialVoellmy"])
            },
            ["f_", "does not match"]
        ),
    ]
}

/// Every class: `lawine run` fails with one line holding the fragments and
/// leaves nothing behind; `lawine run --check` lists the problem too.
#[test]
fn every_class_of_bad_input_gets_its_one_line_message_and_nothing_is_written() {
    let mut failures = vec![];
    for c in cases() {
        let t = tempfile::tempdir().unwrap();
        let d = valid_dir(t.path());
        let opts = (c.make)(&d, t.path());
        let before = listing(t.path());
        let e = match run_dir(&d, &opts) {
            Ok(_) => {
                failures.push(format!("{}: ran without error", c.class));
                continue;
            }
            Err(e) => format!("{e:#}"),
        };
        if std::env::var_os("LAWINE_PRINT_CATALOGUE").is_some() {
            eprintln!("CAT\t{}\t{}", c.class, e.replace(&t.path().display().to_string(), ""));
        }
        let mut bad = vec![];
        if e.lines().count() != 1 {
            bad.push("not one line".to_string());
        }
        for w in c.want {
            if !e.contains(w) {
                bad.push(format!("lacks `{w}`"));
            }
        }
        if d.join("Outputs").exists() || listing(t.path()) != before {
            bad.push("something was written".into());
        }
        let rep = check_dir(&d, &opts);
        if !rep.problems.iter().any(|p| p.contains(c.want[0])) {
            bad.push(format!("--check does not list it: {:?}", rep.problems));
        }
        if !bad.is_empty() {
            failures.push(format!("{}: {} — message: {e}", c.class, bad.join(", ")));
        }
    }
    assert!(failures.is_empty(), "{} class(es) fail:\n{}", failures.len(), failures.join("\n"));
}

/// Every file under `root` (to see that a failed run wrote nothing).
fn listing(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut dirs = vec![root.to_path_buf()];
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.filter_map(|e| e.ok()) {
            let p = e.path();
            if std::fs::symlink_metadata(&p).map(|m| m.is_dir()).unwrap_or(false) {
                dirs.push(p.clone());
            }
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The catalogue of docs/cli.md names each class of the table and no other.
#[test]
fn the_catalogue_in_the_docs_lists_every_class() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md")).unwrap();
    let sec = doc
        .split("## Bad input lawine recognises")
        .nth(1)
        .expect("docs/cli.md lacks the catalogue");
    let sec = sec.split("\n## ").next().unwrap();
    let doc_classes: Vec<&str> = sec
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| class") && !l.starts_with("|---"))
        .map(|l| l.trim_start_matches("| ").split(" | ").next().unwrap().trim())
        .collect();
    let table: Vec<&str> = cases().iter().map(|c| c.class).collect();
    for c in &table {
        assert!(doc_classes.contains(c), "docs/cli.md lacks the class `{c}`");
    }
    for c in &doc_classes {
        assert!(
            table.contains(c) || WARNINGS.contains(c),
            "docs/cli.md lists `{c}`, which has no case in tests/catalogue.rs"
        );
    }
    assert!(table.len() >= 40, "{} classes", table.len());
}

/// The classes of the catalogue that are warnings (tested below).
const WARNINGS: [&str; 1] = ["release on terrain steeper than 85°"];

/// A cliff under the release: `--check` and `lawine run` warn, naming the feature, the slope and the bound.
#[test]
fn release_on_terrain_steeper_than_85_degrees_is_a_warning() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    let mut g = dem();
    // a 600 m step between columns 11 and 12 (x 55 / 60 m), under the release (x 40..80)
    for j in 0..g.geom.nrows {
        for i in 12..g.geom.ncols {
            let k = g.geom.idx(i, j);
            g.data[k] -= 600.0;
        }
    }
    for v in g.data.iter_mut() {
        *v += 600.0;
    }
    write_dem(&d, &g);
    let rep = check_dir(&d, &quiet());
    assert!(rep.problems.is_empty(), "{:?}", rep.problems);
    let w: Vec<_> = rep.warnings.iter().filter(|w| w.contains("steeper")).collect();
    assert_eq!(w.len(), 1, "{:?}", rep.warnings);
    let w = w[0];
    assert!(
        w.contains("rel.shp")
            && w.contains("feature 0 `slab`")
            && w.contains("steeper than 85°")
            && w.contains("° at x ")
            && !w.contains('\n'),
        "{w}"
    );
    assert!(!d.join("Outputs").exists());
    // the gentle plane gives no such warning
    write_dem(&d, &dem());
    assert!(!check_dir(&d, &quiet()).warnings.iter().any(|w| w.contains("steeper")));
    // the binary prints it as one warning line
    write_dem(&d, &g);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["run", "--check"])
        .arg(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.lines().any(|l| l.starts_with("warning: ") && l.contains("steeper than 85°")),
        "{err}"
    );
}

/// Outputs/ (or Outputs/lawine) linked to a folder outside: refused before anything is written there.
#[test]
fn an_outputs_folder_linked_outside_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    let elsewhere = t.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, d.join("Outputs")).unwrap();
    let e = match run_dir(&d, &quiet()) {
        Ok(_) => panic!("ran"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        e.contains("Outputs") && e.contains("points outside the avalanche directory") && e.lines().count() == 1,
        "{e}"
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "nothing written outside");
    assert!(check_dir(&d, &quiet()).problems.iter().any(|p| p.contains("points outside")));
    // Outputs/lawine/peakFiles linked outside
    std::fs::remove_file(d.join("Outputs")).unwrap();
    std::fs::create_dir_all(d.join("Outputs/lawine")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, d.join("Outputs/lawine/peakFiles")).unwrap();
    let e = match run_dir(&d, &quiet()) {
        Ok(_) => panic!("ran"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        e.contains("peakFiles") && e.contains("points outside the avalanche directory"),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "nothing written outside");
    std::fs::remove_dir_all(d.join("Outputs")).unwrap();
    // a link that stays inside the avalanche directory is fine
    std::fs::create_dir_all(d.join("results")).unwrap();
    std::os::unix::fs::symlink(d.join("results"), d.join("Outputs")).unwrap();
    assert_eq!(run_dir(&d, &set(&["t_end=1"])).map(|o| o.len()).ok(), Some(1));
    assert!(d.join("results/lawine/report.html").is_file());
}

/// The report loads nothing: no src, href or url() to the network or another host.
#[test]
fn the_report_loads_nothing_from_the_network() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    assert!(run_dir(&d, &set(&["t_end=2"])).is_ok());
    let html = std::fs::read_to_string(d.join("Outputs/lawine/report.html")).unwrap();
    let low = html.to_ascii_lowercase();
    let mut refs = vec![];
    for attr in ["src=", "href=", "url(", "@import", "srcset=", "action=", "poster=", "data="] {
        let mut rest = low.as_str();
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let v = rest.trim_start_matches(['"', '\'', ' ']);
            refs.push(v.chars().take(40).collect::<String>());
        }
    }
    assert!(!refs.is_empty(), "the report has images (data: URIs) and links");
    for r in &refs {
        assert!(
            r.starts_with('#') || r.starts_with("data:") || r.starts_with("plots/") || r.starts_with("peakfiles/"),
            "the report refers to `{r}`"
        );
        assert!(!r.starts_with("//") && !r.contains("://"), "the report loads `{r}`");
    }
    assert!(
        !low.contains("<script") && !low.contains("<iframe") && !low.contains("<link"),
        "no scripts, frames or links"
    );
    // nothing anywhere in it names an http(s) address but the SVG/XML namespaces
    for (i, _) in low.match_indices("http") {
        let s: String = low[i..].chars().take(40).collect();
        assert!(s.starts_with("http://www.w3.org/"), "the report holds `{s}`");
    }
}
