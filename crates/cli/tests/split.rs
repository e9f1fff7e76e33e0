//! `lawine split DEM RELEASES --out ROOT`: groups and scenarios as AvaFrame's splitInputs
//! makes them, each directory's DEM the exact sub-grid of the large one around its releases
//! plus the buffer, the releases with their attributes, entrainment where it reaches; then
//! `lawine regional ROOT` runs them all and a directory gives, bit for bit, what the same
//! directory built by hand gives; bad input refused with one line and nothing written.

use geo::{BoundingRect, Coord, LineString, Polygon};
use lawine::regional::{regional, RegionalOpts};
use lawine::split::{split, SplitOpts};
use lawine::RunOpts;
use lawine_io::{AttrValue, Crs, GridGeom, Raster};
use std::path::{Path, PathBuf};

const WKT: &str = r#"PROJCS["MGI_Austria_Lambert",GEOGCS["GCS_MGI",DATUM["D_MGI",SPHEROID["Bessel_1841",6377397.155,299.1528128]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],UNIT["Meter",1.0],AUTHORITY["EPSG","31287"]]"#;

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

/// A 30° slope falling to +x with ripples across it (so that sub-grids differ), 5 m cells,
/// lower-left cell centre (1002.5, 2002.5), 81 x 61 cells.
fn big_dem() -> Raster<f64> {
    let g = GridGeom::new(81, 61, 1002.5, 2002.5, 5.0);
    let t = 30f64.to_radians().tan();
    let mut data = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            data[g.idx(i, j)] = 1500.0 - t * (x - 1000.0) + 2.0 * ((y - 2000.0) / 17.0).sin();
        }
    }
    Raster { geom: g, data }
}

fn attrs(th: f64, name: &str, group: Option<&str>, scenario: Option<&str>) -> Vec<(String, AttrValue)> {
    let mut a = vec![
        ("thickness".to_string(), AttrValue::Number(th)),
        ("name".to_string(), AttrValue::Text(name.into())),
    ];
    if let Some(g) = group {
        a.push(("group".into(), AttrValue::Text(g.into())));
    }
    if let Some(s) = scenario {
        a.push(("scenario".into(), AttrValue::Text(s.into())));
    }
    a
}

/// The inputs: the large DEM (with a CRS), three releases (two in group `pathA` with scenarios
/// `1,all` and `2,all`, one without group named `lone`) and one entrainment area near pathA.
fn inputs(t: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let crs = Crs {
        wkt: Some(WKT.into()),
        geokeys: None,
    };
    let dem = t.join("big/dem.asc");
    std::fs::create_dir_all(dem.parent().unwrap()).unwrap();
    lawine_io::write_asc(&dem, &big_dem(), &crs).unwrap();
    let rel = t.join("big/releases.shp");
    lawine_io::write_polygons(
        &rel,
        &[
            (square(1040.0, 2040.0, 30.0), attrs(1.0, "relA1", Some("pathA"), Some("1,all"))),
            (square(1040.0, 2090.0, 30.0), attrs(0.8, "relA2", Some("pathA"), Some("2,all"))),
            (square(1045.0, 2240.0, 30.0), attrs(1.2, "lone", None, None)),
        ],
        Some(WKT),
    )
    .unwrap();
    let ent = t.join("big/ent.shp");
    lawine_io::write_polygons(
        &ent,
        &[
            (
                square(1090.0, 2050.0, 40.0),
                vec![("thickness".to_string(), AttrValue::Number(0.3))],
            ),
            (
                square(1350.0, 2280.0, 20.0),
                vec![("thickness".to_string(), AttrValue::Number(0.3))],
            ),
        ],
        Some(WKT),
    )
    .unwrap();
    (dem, rel, ent)
}

fn opts(dem: &Path, rel: &Path, out: &Path, buffer: f64) -> SplitOpts {
    SplitOpts {
        dem: dem.into(),
        releases: rel.into(),
        out: out.into(),
        buffer,
        ent: None,
        res: None,
        quiet: true,
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn groups_scenarios_and_each_dem_the_exact_sub_grid_with_the_buffer() {
    let t = tempfile::tempdir().unwrap();
    let (dem, rel, ent) = inputs(t.path());
    let root = t.path().join("root");
    // 45 m: pathA's box reaches past the DEM's left and lower edges, lone's past its upper edge
    let buffer = 45.0;
    let o = SplitOpts {
        ent: Some(ent.clone()),
        ..opts(&dem, &rel, &root, buffer)
    };
    let dirs = split(&o).unwrap();
    assert_eq!(names(&root), ["lone", "pathA"]);
    assert_eq!(dirs.len(), 2);
    assert_eq!(
        names(&root.join("pathA/Inputs/REL"))
            .iter()
            .filter(|n| n.ends_with(".shp"))
            .collect::<Vec<_>>(),
        ["pathA_1.shp", "pathA_2.shp", "pathA_all.shp"]
    );
    assert_eq!(
        names(&root.join("lone/Inputs/REL"))
            .iter()
            .filter(|n| n.ends_with(".shp"))
            .collect::<Vec<_>>(),
        ["lone.shp"]
    );
    // features and their attributes
    let read = |p: &str| lawine_io::read_polygons(&root.join(p)).unwrap();
    let (all, prj) = read("pathA/Inputs/REL/pathA_all.shp");
    assert_eq!(prj.as_deref(), Some(WKT));
    assert_eq!(all.iter().map(|f| f.name.clone().unwrap()).collect::<Vec<_>>(), ["relA1", "relA2"]);
    assert_eq!(all.iter().map(|f| f.number("thickness").unwrap()).collect::<Vec<_>>(), [1.0, 0.8]);
    assert_eq!(
        read("pathA/Inputs/REL/pathA_2.shp")
            .0
            .iter()
            .map(|f| f.name.clone().unwrap())
            .collect::<Vec<_>>(),
        ["relA2"]
    );
    let (lone, _) = read("lone/Inputs/REL/lone.shp");
    assert_eq!((lone.len(), lone[0].number("thickness")), (1, Some(1.2)));
    assert_eq!(lone[0].polygon.bounding_rect().unwrap().min(), Coord { x: 1045.0, y: 2240.0 });
    // entrainment: the area near pathA only, whole
    let (e, _) = read("pathA/Inputs/ENT/ent.shp");
    assert_eq!((e.len(), e[0].number("thickness")), (1, Some(0.3)));
    assert!(!root.join("lone/Inputs/ENT").exists());
    // each DEM: the exact sub-grid, covering the releases' box plus the buffer (snapped to cells), CRS kept
    // the large DEM as lawine reads it (the .asc holds the values to its precision)
    let (big, _) = lawine_io::read_raster(&dem).unwrap();
    let bg = &big.geom;
    for (d, (x0, x1, y0, y1)) in [
        ("pathA", (1040.0, 1070.0, 2040.0, 2120.0)),
        ("lone", (1045.0, 1075.0, 2240.0, 2270.0)),
    ] {
        let (r, crs) = lawine_io::read_raster(&root.join(d).join("Inputs/dem.asc")).unwrap();
        assert_eq!(crs.wkt.as_deref(), Some(WKT), "{d}: the CRS is kept");
        let g = &r.geom;
        assert_eq!(g.csz, 5.0);
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let (x, y) = g.centre(i, j);
                let bi = ((x - bg.xll) / 5.0).round() as usize;
                let bj = ((y - bg.yll) / 5.0).round() as usize;
                assert!(((x - bg.xll) / 5.0 - bi as f64).abs() < 1e-9, "{d}: on the big DEM's cells");
                assert_eq!(
                    r.data[g.idx(i, j)].to_bits(),
                    big.data[bg.idx(bi, bj)].to_bits(),
                    "{d}: cell {i},{j}"
                );
            }
        }
        // the extent: the box plus the buffer, widened to whole cells (at most one more), cut to the DEM
        let (cx0, cy0) = (g.xll_corner(), g.yll_corner());
        let (cx1, cy1) = (cx0 + g.ncols as f64 * 5.0, cy0 + g.nrows as f64 * 5.0);
        let (dx0, dy0) = (bg.xll_corner(), bg.yll_corner());
        let (dx1, dy1) = (dx0 + bg.ncols as f64 * 5.0, dy0 + bg.nrows as f64 * 5.0);
        let near = |a: f64, want: f64, lo: f64, hi: f64| {
            let w = want.clamp(lo, hi);
            (a - w).abs() < 5.0 + 1e-9
        };
        assert!(
            cx0 <= (x0 - buffer).max(dx0) + 1e-9 && near(cx0, x0 - buffer, dx0, dx1),
            "{d}: x0 {cx0}"
        );
        assert!(
            cx1 >= (x1 + buffer).min(dx1) - 1e-9 && near(cx1, x1 + buffer, dx0, dx1),
            "{d}: x1 {cx1}"
        );
        assert!(
            cy0 <= (y0 - buffer).max(dy0) + 1e-9 && near(cy0, y0 - buffer, dy0, dy1),
            "{d}: y0 {cy0}"
        );
        assert!(
            cy1 >= (y1 + buffer).min(dy1) - 1e-9 && near(cy1, y1 + buffer, dy0, dy1),
            "{d}: y1 {cy1}"
        );
    }
    let (pa, _) = lawine_io::read_raster(&root.join("pathA/Inputs/dem.asc")).unwrap();
    assert_eq!((pa.geom.xll_corner(), pa.geom.yll_corner()), (bg.xll_corner(), bg.yll_corner()));
    let (lo, _) = lawine_io::read_raster(&root.join("lone/Inputs/dem.asc")).unwrap();
    assert_eq!(
        lo.geom.yll_corner() + lo.geom.nrows as f64 * 5.0,
        bg.yll_corner() + bg.nrows as f64 * 5.0
    );
    // the split directories pass `lawine run --check`
    for d in ["pathA", "lone"] {
        let rep = lawine::check::check_dir(&root.join(d), &RunOpts::default());
        assert!(rep.problems.is_empty(), "{d}: {:?}", rep.problems);
    }
}

fn ppr_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let peak = dir.join("Outputs/lawine/peakFiles");
    let mut v: Vec<(String, Vec<u8>)> = names(&peak)
        .into_iter()
        .filter(|n| n.ends_with("_ppr.asc"))
        .map(|n| (n.clone(), std::fs::read(peak.join(&n)).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn regional_runs_the_split_directories_as_directories_built_by_hand() {
    let t = tempfile::tempdir().unwrap();
    let (dem, rel, _) = inputs(t.path());
    let root = t.path().join("root");
    let dirs = split(&opts(&dem, &rel, &root, 30.0)).unwrap();
    let run = RunOpts {
        quiet: true,
        no_report: true,
        set: vec!["t_end=3".into()],
        ..Default::default()
    };
    let r = regional(&RegionalOpts {
        root: root.clone(),
        fields: vec!["ppr".into()],
        merge: vec!["max".into()],
        count_above: 0.0,
        run: run.clone(),
    })
    .unwrap();
    assert_eq!(r.len(), 2);
    assert!(r.iter().all(|d| d.error.is_none()), "{:?}", r);
    // pathA: three scenarios, lone: one
    assert_eq!(r.iter().map(|d| d.simulations).collect::<Vec<_>>(), [1, 3]);
    // `lone` built by hand: the big DEM's cells from its columns and rows, the feature again
    let lone = dirs.iter().find(|d| d.group == "lone").unwrap();
    let (big, _) = lawine_io::read_raster(&dem).unwrap();
    let (c, w) = (lone.cols, lone.rows);
    let g = GridGeom::new(
        c.1 - c.0 + 1,
        w.1 - w.0 + 1,
        big.geom.xll + c.0 as f64 * 5.0,
        big.geom.yll + w.0 as f64 * 5.0,
        5.0,
    );
    let mut data = vec![];
    for j in w.0..=w.1 {
        for i in c.0..=c.1 {
            data.push(big.data[big.geom.idx(i, j)]);
        }
    }
    let hand = t.path().join("hand/lone");
    std::fs::create_dir_all(hand.join("Inputs/REL")).unwrap();
    let crs = Crs {
        wkt: Some(WKT.into()),
        geokeys: None,
    };
    lawine_io::write_asc(&hand.join("Inputs/dem.asc"), &Raster { geom: g, data }, &crs).unwrap();
    lawine_io::write_polygons(
        &hand.join("Inputs/REL/lone.shp"),
        &[(
            square(1045.0, 2240.0, 30.0),
            vec![
                ("name".to_string(), AttrValue::Text("lone".into())),
                ("thickness".to_string(), AttrValue::Number(1.2)),
            ],
        )],
        Some(WKT),
    )
    .unwrap();
    lawine::run::run_dir(&hand, &run).unwrap();
    let a = ppr_files(&root.join("lone"));
    let b = ppr_files(&hand);
    assert_eq!(a.len(), 1);
    assert!(
        a == b,
        "the split directory and the one built by hand give the same ppr, bit for bit"
    );
    // the merged maximum covers every release
    let (m, _) = lawine_io::read_raster(&root.join("Outputs/lawine_regional/merged_ppr_max.asc")).unwrap();
    for (x, y) in [(1055.0, 2055.0), (1055.0, 2105.0), (1060.0, 2255.0)] {
        let i = ((x - m.geom.xll) / m.geom.csz).round() as usize;
        let j = ((y - m.geom.yll) / m.geom.csz).round() as usize;
        let v = m.data[m.geom.idx(i, j)];
        assert!(v.is_finite() && v > 0.0, "merged ppr at the release ({x}, {y}): {v}");
    }
}

/// An empty shapefile: the header of `from`'s files without records.
fn empty_shapefile(from: &Path, to: &Path) {
    let mut shp = std::fs::read(from.with_extension("shp")).unwrap();
    shp.truncate(100);
    shp[24..28].copy_from_slice(&50u32.to_be_bytes());
    std::fs::write(to.with_extension("shp"), &shp).unwrap();
    std::fs::write(to.with_extension("shx"), &shp).unwrap();
    let mut dbf = std::fs::read(from.with_extension("dbf")).unwrap();
    let header = u16::from_le_bytes([dbf[8], dbf[9]]) as usize;
    dbf.truncate(header);
    dbf[4..8].copy_from_slice(&0u32.to_le_bytes());
    dbf.push(0x1a);
    std::fs::write(to.with_extension("dbf"), &dbf).unwrap();
}

#[test]
fn bad_input_is_refused_with_one_line_and_nothing_is_written() {
    let t = tempfile::tempdir().unwrap();
    let (dem, rel, _) = inputs(t.path());
    let root = t.path().join("root");
    let err = |o: &SplitOpts| format!("{:#}", split(o).unwrap_err());
    let one_line = |e: &str, want: &[&str]| {
        assert_eq!(e.lines().count(), 1, "{e}");
        for w in want {
            assert!(e.contains(w), "`{w}` not in: {e}");
        }
        assert!(!root.exists(), "nothing is written: {e}");
    };
    for b in [0.0, -5.0, f64::NAN] {
        one_line(&err(&opts(&dem, &rel, &root, b)), &["--buffer", "above 0 m"]);
    }
    // a feature outside the DEM, named
    let far = t.path().join("far.shp");
    lawine_io::write_polygons(
        &far,
        &[
            (square(1040.0, 2040.0, 30.0), attrs(1.0, "in", None, None)),
            (square(9000.0, 9000.0, 30.0), attrs(1.0, "far away", None, None)),
        ],
        None,
    )
    .unwrap();
    one_line(
        &err(&opts(&dem, &far, &root, 30.0)),
        &["far.shp", "feature 1 (`far away`)", "outside the DEM", "dem.asc"],
    );
    // an empty shapefile
    let empty = t.path().join("empty.shp");
    empty_shapefile(&rel, &empty);
    one_line(&err(&opts(&dem, &empty, &root, 30.0)), &["empty.shp", "no polygon"]);
    // a release in another CRS than the DEM's
    let other = t.path().join("other.shp");
    let wgs = r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433],AUTHORITY["EPSG","4326"]]"#;
    lawine_io::write_polygons(&other, &[(square(1040.0, 2040.0, 30.0), attrs(1.0, "in", None, None))], Some(wgs)).unwrap();
    one_line(&err(&opts(&dem, &other, &root, 30.0)), &["other.shp", "EPSG:4326", "EPSG:31287"]);
    // group names cannot leave ROOT
    let sneaky = t.path().join("sneaky.shp");
    lawine_io::write_polygons(
        &sneaky,
        &[
            (square(1040.0, 2040.0, 30.0), attrs(1.0, "x", Some("../../escape"), None)),
            (square(1040.0, 2140.0, 30.0), attrs(1.0, "y", Some("Outputs"), None)),
        ],
        None,
    )
    .unwrap();
    let d = split(&opts(&dem, &sneaky, &root, 30.0)).unwrap();
    assert_eq!(d[0].dir, root.join("_.._escape"));
    // ROOT/Outputs is lawine regional's
    assert_eq!(names(&root), ["Outputs_2", "_.._escape"]);
    assert!(!t.path().join("escape").exists());
    // a second split into the same folder is refused before writing
    let e = err(&opts(&dem, &sneaky, &root, 30.0));
    assert!(e.contains("exists already"), "{e}");
}
