//! The short fuzz run of `cargo test` (docs/reliability.md, "Fuzzing"):
//! deterministic seeded byte mutations of the seed corpus `fuzz/corpus/<target>/`,
//! 2 000 per target, through the same target functions as libFuzzer
//! (`lawine_io::fuzz`), with the decoders' panic catch off. A panic fails the
//! test and prints the seed and mutation number, so the input can be rebuilt.
//!
//! `cargo test --release -p lawine-io --test fuzz_harness -- --ignored write_seed_corpus`
//! writes the generated part of the seed corpus again.

use geo::{Coord, LineString, Polygon};
use lawine_io::fuzz::{join_parts, mutation_harness, run};
use lawine_io::{AttrValue, Crs, GeoKeys, GridGeom, Raster, TifSampleFormat};
use std::path::{Path, PathBuf};

fn corpus_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(target)
}

const N: usize = 2000;

fn harness(target: &str, n: usize) {
    mutation_harness(&corpus_dir(target), target, n, &|d| run(target, d).unwrap());
}

/// A thread's scratch folder, with the files a target wrote into it, is gone when the thread
/// ends: test runs leave nothing in `/dev/shm` or the temporary folder.
#[test]
fn the_scratch_folder_is_removed_when_its_thread_ends() {
    let (dir, existed) = std::thread::spawn(|| {
        assert!(run("asc", b"ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 5\n1 2\n3 4\n").unwrap());
        let d = lawine_io::fuzz::scratch();
        std::fs::write(d.join("left.txt"), b"x").unwrap();
        (d.clone(), d.join("left.txt").is_file())
    })
    .join()
    .unwrap();
    assert!(existed, "{} was not made", dir.display());
    assert!(!dir.exists(), "{} is left after its thread ended", dir.display());
}

#[test]
fn fuzz_asc() {
    harness("asc", N);
}
#[test]
fn fuzz_tif() {
    harness("tif", N);
}
#[test]
fn fuzz_shp() {
    harness("shp", N);
}
#[test]
fn fuzz_toml() {
    harness("toml", N);
}
#[test]
fn fuzz_ini() {
    harness("ini", N);
}
#[test]
fn fuzz_avadir() {
    harness("avadir", N);
}

// ---- the generated part of the seed corpus ----

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

const WKT: &str = r#"PROJCS["MGI_Austria_Lambert",GEOGCS["GCS_MGI",DATUM["D_MGI",SPHEROID["Bessel_1841",6377397.155,299.1528128]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],UNIT["Meter",1.0],AUTHORITY["EPSG","31287"]]"#;

fn inclined(nx: usize, ny: usize, csz: f64) -> Raster<f64> {
    let g = GridGeom::new(nx, ny, 1000.0, 2000.0, csz);
    let mut data = vec![0.0; g.len()];
    for j in 0..ny {
        for i in 0..nx {
            data[g.idx(i, j)] = 1500.0 - 0.6 * csz * i as f64 + 0.01 * j as f64;
        }
    }
    Raster { geom: g, data }
}

/// shp SEP shx SEP dbf SEP prj of the shapefile `p` (absent parts empty).
fn shp_parts(p: &Path) -> Vec<u8> {
    let read = |ext: &str| std::fs::read(p.with_extension(ext)).unwrap_or_default();
    join_parts(&[&read("shp"), &read("shx"), &read("dbf"), &read("prj")])
}

#[test]
#[ignore = "writes the seed corpus; run by hand"]
fn write_seed_corpus() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let put = |target: &str, name: &str, data: &[u8]| {
        let d = corpus_dir(target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), data).unwrap();
    };
    // rasters
    let mut dem = inclined(12, 9, 5.0);
    let crs = Crs {
        wkt: Some(WKT.into()),
        geokeys: None,
    };
    lawine_io::write_asc(&t.join("a.asc"), &dem, &Crs::default()).unwrap();
    put("asc", "seed_ok_plain.asc", &std::fs::read(t.join("a.asc")).unwrap());
    dem.data[7] = f64::NAN;
    lawine_io::write_asc(&t.join("b.asc"), &dem, &Crs::default()).unwrap();
    put("asc", "seed_ok_nodata.asc", &std::fs::read(t.join("b.asc")).unwrap());
    put(
        "asc",
        "seed_ok_center.asc",
        b"NCOLS 4\nNROWS 3\nXLLCENTER 0.5\nYLLCENTER -2.5\nCELLSIZE 1\nNODATA_value nan\n1 2 3 4\n5 nan 7 8\n9 10 11 12\n",
    );
    put(
        "asc",
        "seed_ok_oneline.asc",
        b"ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 2.5\n1 2 3 4 5 6 7 8 9\n",
    );
    for (k, fmt) in [TifSampleFormat::F32, TifSampleFormat::F64].into_iter().enumerate() {
        let p = t.join(format!("d{k}.tif"));
        lawine_io::write_tif_as(&p, &dem, &Crs::default(), fmt).unwrap();
        put("tif", &format!("seed_ok_f{}.tif", 32 * (k + 1)), &std::fs::read(&p).unwrap());
    }
    let gk = Crs {
        wkt: None,
        geokeys: Some(GeoKeys {
            directory: vec![1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 31287],
            doubles: vec![],
            ascii: "MGI / Austria Lambert|".into(),
        }),
    };
    lawine_io::write_tif(&t.join("g.tif"), &inclined(6, 5, 10.0), &gk).unwrap();
    put("tif", "seed_ok_geokeys.tif", &std::fs::read(t.join("g.tif")).unwrap());
    // shapefiles
    let attrs = |th: f64, name: &str| {
        vec![
            ("thickness".to_string(), AttrValue::Number(th)),
            ("name".to_string(), AttrValue::Text(name.into())),
        ]
    };
    let p = t.join("poly.shp");
    lawine_io::write_polygons(
        &p,
        &[
            (square(1010.0, 2010.0, 15.0), attrs(1.0, "rel A")),
            (square(1030.0, 2012.0, 10.0), attrs(0.5, "b")),
        ],
        Some(WKT),
    )
    .unwrap();
    put("shp", "seed_ok_polygons", &shp_parts(&p));
    let l = t.join("line.shp");
    lawine_io::write_lines(
        &l,
        &[(vec![[0.0, 0.0, 1.0], [5.0, 5.0, 2.0], [9.0, 3.0, 0.0]], attrs(2.0, "dam"))],
        None,
    )
    .unwrap();
    put("shp", "seed_ok_lines", &shp_parts(&l));
    let q = t.join("pts.shp");
    lawine_io::write_points(&q, &[([1.0, 2.0, 3.0], attrs(1.0, "p")), ([4.0, 5.0, 6.0], vec![])], None).unwrap();
    put("shp", "seed_ok_points", &shp_parts(&q));
    // configuration
    put(
        "toml",
        "seed_ok_keys.toml",
        b"frict_model = \"Voellmy\"\nmuvoellmy = 0.2\nxsivoellmy = 2000.0\nmesh_cell_size = 5.0\nstop_crit = 0.02\nsim_type_list = [\"null\", \"ent\"]\nrel_th = 1.5\n",
    );
    put("toml", "seed_ok_empty.toml", b"# nothing\n");
    put(
        "toml",
        "seed_ok_psa.toml",
        b"psa = true\nt_end = 120.0\nrelease_scenario = [\"rel\"]\n",
    );
    put(
        "ini",
        "seed_ok_general.ini",
        b"[GENERAL]\nmuvoellmy = 0.2\nfrictModel = Voellmy\nrelTh = 1.0\nsimTypeList = null|ent\n\n[PSA]\npsa = True\n",
    );
    // whole avalanche directories
    let ava_dem = inclined(24, 16, 5.0);
    lawine_io::write_asc(&t.join("ava.asc"), &ava_dem, &Crs::default()).unwrap();
    let r = t.join("rel.shp");
    lawine_io::write_polygons(&r, &[(square(1030.0, 2020.0, 25.0), attrs(1.0, "rel"))], None).unwrap();
    let rel = |f: &str| std::fs::read(r.with_extension(f)).unwrap_or_default();
    let dem_asc = std::fs::read(t.join("ava.asc")).unwrap();
    put(
        "avadir",
        "seed_ok_asc",
        &join_parts(&[&dem_asc, &rel("shp"), &rel("shx"), &rel("dbf"), b"", b"mesh_cell_size = 5.0\n"]),
    );
    lawine_io::write_tif(&t.join("ava.tif"), &ava_dem, &crs).unwrap();
    lawine_io::write_polygons(&r, &[(square(1030.0, 2020.0, 25.0), attrs(1.0, "rel"))], Some(WKT)).unwrap();
    put(
        "avadir",
        "seed_ok_tif",
        &join_parts(&[
            &std::fs::read(t.join("ava.tif")).unwrap(),
            &rel("shp"),
            &rel("shx"),
            &rel("dbf"),
            &rel("prj"),
            b"",
        ]),
    );
}
