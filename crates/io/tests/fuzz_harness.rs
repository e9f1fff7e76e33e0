//! The short fuzz run of `cargo test` (docs/reliability.md, "Fuzzing"):
//! deterministic seeded byte mutations of the seed corpus `fuzz/corpus/<target>/`,
//! 2 000 per target, through the same target functions as libFuzzer
//! (`lawine_io::fuzz`), with the decoders' panic catch off. A panic fails the
//! test and prints the seed and mutation number, so the input can be rebuilt.
//!
//! `cargo test --release -p lawine-io --test fuzz_harness -- --ignored write_seed_corpus`
//! writes the generated part of the seed corpus again.

use geo::{Coord, LineString, Polygon};
use lawine_io::fuzz::{join_parts, run};
use lawine_io::{AttrValue, Crs, GeoKeys, GridGeom, Raster, TifSampleFormat};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn corpus_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(target)
}

fn seeds(target: &str) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(corpus_dir(target))
        .unwrap_or_else(|e| panic!("fuzz/corpus/{target}: {e}"))
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "fuzz/corpus/{target} is empty");
    v
}

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn new(seed: &str) -> Self {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for b in seed.bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
        Rng(h | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const INTERESTING: &[&[u8]] = &[
    b"0",
    b"-1",
    b"1e30",
    b"-1e308",
    b"nan",
    b"inf",
    b"99999999999",
    b"\xff\xff\xff\xff",
    b"\x00\x00\x00\x00",
    b"\x7f\xff\xff\xff",
    b"\x80\x00\x00\x00",
    b"=",
    b"[",
    b"]",
    b"\"",
    b"\n",
    b" ",
    b".",
    b"@@LAWINE@@",
];

/// One to four stacked mutations of `data` (bit flip, byte set, insert,
/// delete, duplicate, interesting token, splice with another seed, truncate).
fn mutate(rng: &mut Rng, data: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = data.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = rng.next() as u8;
            }
            2 => {
                let i = rng.below(n + 1);
                let k = 1 + rng.below(8);
                for _ in 0..k {
                    v.insert(i, rng.next() as u8);
                }
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(64));
                v.drain(i..i + k);
            }
            4 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(256));
                let chunk = v[i..i + k].to_vec();
                let at = rng.below(v.len() + 1);
                v.splice(at..at, chunk);
            }
            5 => {
                let t = INTERESTING[rng.below(INTERESTING.len())];
                let i = rng.below(n + 1);
                let k = rng.below((n - i).min(t.len()) + 1);
                v.splice(i..i + k, t.iter().copied());
            }
            6 if !other.is_empty() => {
                let i = rng.below(n + 1);
                let j = rng.below(other.len());
                v.truncate(i);
                v.extend_from_slice(&other[j..]);
            }
            7 if n > 0 => v.truncate(rng.below(n)),
            _ => {}
        }
        v.truncate(65536);
    }
    v
}

/// `n` mutations of the corpus of `target`; every seed named `seed_ok_*` must be accepted.
fn harness(target: &str, n: usize) {
    let seeds = seeds(target);
    for (name, s) in &seeds {
        let ok = run(target, s).unwrap();
        if name.starts_with("seed_ok_") {
            assert!(ok, "fuzz/corpus/{target}/{name} is a valid input and must be accepted");
        }
    }
    let mut rng = Rng::new(target);
    let t0 = Instant::now();
    let mut slowest = (Duration::ZERO, 0);
    for k in 0..n {
        let a = rng.below(seeds.len());
        let b = rng.below(seeds.len());
        let input = mutate(&mut rng, &seeds[a].1, &seeds[b].1);
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| run(target, &input));
        if r.is_err() {
            let dump = std::env::temp_dir().join(format!("lawine-fuzz-{target}-crash-{k}"));
            let _ = std::fs::write(&dump, &input);
            panic!(
                "target {target} panicked on mutation {k} of {} (input in {})",
                seeds[a].0,
                dump.display()
            );
        }
        slowest = slowest.max((t.elapsed(), k));
    }
    eprintln!(
        "fuzz harness {target}: {n} mutations of {} seeds in {:.2} s, slowest {:.1} ms (mutation {})",
        seeds.len(),
        t0.elapsed().as_secs_f64(),
        slowest.0.as_secs_f64() * 1e3,
        slowest.1
    );
    assert!(
        slowest.0 < Duration::from_secs(1),
        "target {target}: mutation {} took {:?}",
        slowest.1,
        slowest.0
    );
}

const N: usize = 2000;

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
