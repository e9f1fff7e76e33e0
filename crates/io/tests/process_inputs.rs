//! Inputs of the full process model: each bad file gets a clear error naming
//! it; good files become the fields the solver needs.

use geo::{Coord, LineString, Polygon};
use lawine_dfa::Params;
use lawine_io::avadir::{build_scenario, read_terrain, AvaDir};
use lawine_io::processes::{load_inputs, scenario_for};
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

fn ava(root: &Path) -> PathBuf {
    let d = root.join("ava");
    for sub in ["REL", "ENT", "RES", "SECREL", "DAM", "RASTERS"] {
        std::fs::create_dir_all(d.join("Inputs").join(sub)).unwrap();
    }
    let dem = topo::inclined(300.0, 150.0, 5.0, 30.0);
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), &dem, &Crs::default()).unwrap();
    lawine_io::write_polygons(
        &d.join("Inputs/REL/rel.shp"),
        &[(square(40.0, 50.0, 40.0), vec![("thickness".into(), AttrValue::Number(1.0))])],
        None,
    )
    .unwrap();
    d
}

fn types(t: &[&str]) -> Vec<String> {
    t.iter().map(|s| s.to_string()).collect()
}

fn load(d: &Path, t: &[&str], p: &Params) -> Result<lawine_io::processes::ProcessInputs, String> {
    let a = AvaDir::discover(d).map_err(|e| e.to_string())?;
    let terrain = read_terrain(&a.dem, p).map_err(|e| e.to_string())?;
    load_inputs(&a, &terrain, &types(t), p).map_err(|e| e.to_string())
}

#[test]
fn entrainment_and_resistance_files_must_be_polygons_on_the_dem() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path());
    lawine_io::write_lines(
        &d.join("Inputs/ENT/ent.shp"),
        &[(vec![[0.0, 0.0, 0.0], [50.0, 50.0, 0.0]], vec![])],
        None,
    )
    .unwrap();
    let e = load(&d, &["ent"], &Params::default()).unwrap_err();
    assert!(e.contains("ent.shp") && e.to_lowercase().contains("polygon"), "{e}");
    for f in std::fs::read_dir(d.join("Inputs/ENT")).unwrap() {
        std::fs::remove_file(f.unwrap().path()).unwrap();
    }
    // no thickness attribute: the configured default applies
    lawine_io::write_polygons(
        &d.join("Inputs/ENT/ent.shp"),
        &[(square(100.0, 20.0, 100.0), vec![("name".into(), AttrValue::Text("e".into()))])],
        None,
    )
    .unwrap();
    let i = load(
        &d,
        &["ent"],
        &Params {
            ent_th_if_missing: 0.4,
            ..Params::default()
        },
    )
    .unwrap();
    let ent = i.ent.unwrap();
    assert!(ent.iter().any(|&h| (h - 0.4).abs() < 1e-12) && ent.iter().all(|&h| h == 0.0 || (h - 0.4).abs() < 1e-12));
    // entThFromFile = False: one thickness for every area, whatever the attribute says
    lawine_io::write_polygons(
        &d.join("Inputs/ENT/ent.shp"),
        &[(square(100.0, 20.0, 100.0), vec![("thickness".into(), AttrValue::Number(0.9))])],
        None,
    )
    .unwrap();
    let fixed = Params {
        ent_th_from_file: false,
        ent_th: Some(0.25),
        ..Params::default()
    };
    let ent = load(&d, &["ent"], &fixed).unwrap().ent.unwrap();
    assert!(ent.iter().any(|&h| h > 0.0) && ent.iter().all(|&h| h == 0.0 || (h - 0.25).abs() < 1e-12));
    let from_file = load(&d, &["ent"], &Params::default()).unwrap().ent.unwrap();
    assert!(from_file.iter().all(|&h| h == 0.0 || (h - 0.9).abs() < 1e-12));
    let e = load(
        &d,
        &["ent"],
        &Params {
            ent_th_from_file: false,
            ..Params::default()
        },
    )
    .unwrap_err();
    assert!(e.contains("ent.shp") && e.contains("ent_th"), "{e}");
    // resistance area outside the DEM
    lawine_io::write_polygons(&d.join("Inputs/RES/res.shp"), &[(square(9000.0, 9000.0, 50.0), vec![])], None).unwrap();
    let e = load(&d, &["res"], &Params::default()).unwrap_err();
    assert!(e.contains("res.shp") && e.contains("outside the DEM"), "{e}");
}

#[test]
fn secondary_release_needs_a_thickness() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path());
    lawine_io::write_polygons(
        &d.join("Inputs/SECREL/sec.shp"),
        &[(square(150.0, 50.0, 30.0), vec![("name".into(), AttrValue::Text("s1".into()))])],
        None,
    )
    .unwrap();
    let e = load(&d, &["null"], &Params::default()).unwrap_err();
    assert!(e.contains("sec.shp") && e.contains("secondary_rel_th"), "{e}");
    let i = load(
        &d,
        &["null"],
        &Params {
            secondary_rel_th: Some(0.7),
            ..Params::default()
        },
    )
    .unwrap();
    assert_eq!(i.secondary.len(), 1);
    assert_eq!(i.secondary[0].thickness, 0.7);
    assert_eq!(i.secondary[0].cells.len(), 49); // 7 x 7 centres on the closed square 150..180 x 50..80
                                                // switched off
    let i = load(
        &d,
        &["null"],
        &Params {
            sec_rel_area: false,
            ..Params::default()
        },
    )
    .unwrap();
    assert!(i.secondary.is_empty());
}

#[test]
fn dam_lines_need_z_and_slope() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path());
    let dam = d.join("Inputs/DAM/dam.shp");
    lawine_io::write_polygons(&dam, &[(square(150.0, 50.0, 30.0), vec![])], None).unwrap();
    let e = load(&d, &["null"], &Params::default()).unwrap_err();
    assert!(e.contains("dam.shp"), "{e}");
    lawine_io::write_lines(
        &dam,
        &[(
            vec![[200.0, 140.0, f64::NAN], [200.0, 10.0, f64::NAN]],
            vec![("slope".into(), AttrValue::Number(60.0))],
        )],
        None,
    )
    .unwrap();
    let e = load(&d, &["null"], &Params::default()).unwrap_err();
    assert!(e.contains("dam.shp") && e.contains("PolylineZ"), "{e}");
    lawine_io::write_lines(
        &dam,
        &[(
            vec![[200.0, 140.0, 900.0], [200.0, 10.0, 900.0]],
            vec![("name".into(), AttrValue::Text("d".into()))],
        )],
        None,
    )
    .unwrap();
    let e = load(&d, &["null"], &Params::default()).unwrap_err();
    assert!(e.contains("dam.shp") && e.contains("slope"), "{e}");
    lawine_io::write_lines(
        &dam,
        &[(
            vec![[200.0, 140.0, 900.0], [200.0, 10.0, 900.0]],
            vec![("slope".into(), AttrValue::Number(60.0))],
        )],
        None,
    )
    .unwrap();
    let i = load(&d, &["null"], &Params::default()).unwrap();
    assert_eq!(i.dams.len(), 1);
    assert!(load(
        &d,
        &["null"],
        &Params {
            dam: false,
            ..Params::default()
        }
    )
    .unwrap()
    .dams
    .is_empty());
}

#[test]
fn friction_rasters_must_match_the_dem_extent_and_crs() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path());
    let p = Params {
        frict_model: lawine_dfa::params::FrictionModel::SpatialVoellmy,
        ..Params::default()
    };
    let e = load(&d, &["null"], &p).unwrap_err();
    assert!(e.contains("RASTERS") && e.contains("_mu"), "{e}");
    let (dem, _) = lawine_io::read_raster(&d.join("Inputs/dem.asc")).unwrap();
    let mu = Raster {
        geom: dem.geom.clone(),
        data: vec![0.2; dem.geom.len()],
    };
    let xi = Raster {
        geom: dem.geom.clone(),
        data: vec![2000.0; dem.geom.len()],
    };
    lawine_io::write_asc(&d.join("Inputs/RASTERS/f_mu.asc"), &mu, &Crs::default()).unwrap();
    lawine_io::write_asc(&d.join("Inputs/RASTERS/f_xi.asc"), &xi, &Crs::default()).unwrap();
    let i = load(&d, &["null"], &p).unwrap();
    let (m, x) = i.mu_xi.unwrap();
    assert!(m.iter().all(|&v| v == 0.2) && x.iter().all(|&v| v == 2000.0));
    // another extent
    let mut far = xi.clone();
    far.geom.xll += 5000.0;
    lawine_io::write_asc(&d.join("Inputs/RASTERS/f_xi.asc"), &far, &Crs::default()).unwrap();
    let e = load(&d, &["null"], &p).unwrap_err();
    assert!(e.contains("f_xi.asc") && e.contains("does not match"), "{e}");
    // another CRS
    let wkt = |code: u32| format!("PROJCS[\"x\",GEOGCS[\"y\"],AUTHORITY[\"EPSG\",\"{code}\"]]");
    lawine_io::write_asc(
        &d.join("Inputs/dem.asc"),
        &dem,
        &Crs {
            wkt: Some(wkt(31287)),
            geokeys: None,
        },
    )
    .unwrap();
    lawine_io::write_asc(
        &d.join("Inputs/RASTERS/f_xi.asc"),
        &xi,
        &Crs {
            wkt: Some(wkt(4326)),
            geokeys: None,
        },
    )
    .unwrap();
    let e = load(&d, &["null"], &p).unwrap_err();
    assert!(e.contains("f_xi.asc") && e.contains("EPSG:4326") && e.contains("EPSG:31287"), "{e}");
}

#[test]
fn msc_release_and_entrainment_follow_the_snow_cover_model() {
    let t = tempfile::tempdir().unwrap();
    let d = ava(t.path());
    let p = Params {
        msc_ref_thickness: 1.0,
        msc_ref_altitude: 900.0,
        msc_gradient: 0.1,
        ..Params::default()
    };
    let a = AvaDir::discover(&d).unwrap();
    let terrain = read_terrain(&a.dem, &p).unwrap();
    let inputs = load_inputs(&a, &terrain, &types(&["msc"]), &p).unwrap();
    let (base, _) = build_scenario(&a.dem, &terrain, &a.rel[0], &p).unwrap();
    let sc = scenario_for(&base, &inputs, "msc", &a.rel[0]).unwrap();
    let g = &terrain.dem.geom;
    let cos30 = 30f64.to_radians().cos();
    let c = g.idx(12, 14); // inside the release square 40..80 x 50..90
    let z = terrain.dem.data[c];
    let expect = (1.0 + 0.1 * (z - 900.0) / 100.0) * cos30;
    assert!(
        (sc.release_thickness[c] - expect).abs() < 1e-6,
        "{} vs {expect}",
        sc.release_thickness[c]
    );
    let ent = sc.entrainment_thickness.as_ref().unwrap();
    let c2 = g.idx(40, 14);
    let z2 = terrain.dem.data[c2];
    assert!((ent[c2] - (1.0 + 0.1 * (z2 - 900.0) / 100.0).max(0.0) * cos30).abs() < 1e-6);
    // the standard scenario keeps the shapefile thickness
    let st = scenario_for(&base, &inputs, "null", &a.rel[0]).unwrap();
    assert_eq!(st.release_thickness[c], 1.0);
    assert!(st.entrainment_thickness.is_none());
}
