//! Fuzz targets: one function per reader, each taking arbitrary bytes
//! (docs/reliability.md, "Fuzzing").
//!
//! The same functions are driven by libFuzzer (`fuzz/`, `cargo fuzz run
//! <target>`) and by the seeded mutation harness of `cargo test`
//! (`crates/io/tests/fuzz_harness.rs`). Each writes its input to files in a
//! scratch folder of its own thread (the readers take paths, as lawine uses
//! them) and calls the reader with the panic catch of the third-party
//! decoders switched off, so that any panic is seen. A target returns
//! whether the input was accepted; it never panics on any input — that is
//! what fuzzing checks.

use crate::avadir::{build_scenario, read_terrain, AvaDir};
use crate::config::ConfigBuilder;
use crate::error::CATCH_PANICS;
use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// Separator of the parts of a multi-file input (shapefile, avalanche directory).
pub const SEP: &[u8] = b"@@LAWINE@@";

/// The names of the targets, as `cargo fuzz run NAME` and the corpus folders `fuzz/corpus/NAME` call them.
pub const TARGETS: [&str; 6] = ["asc", "tif", "shp", "toml", "ini", "avadir"];

/// Runs target `name` on `data` (a name of [`TARGETS`]); `None` for an unknown name.
pub fn run(name: &str, data: &[u8]) -> Option<bool> {
    Some(match name {
        "asc" => asc(data),
        "tif" => tif(data),
        "shp" => shp(data),
        "toml" => toml(data),
        "ini" => ini(data),
        "avadir" => avadir(data),
        _ => return None,
    })
}

thread_local! {
    static SCRATCH: RefCell<Option<PathBuf>> = const { RefCell::new(None) };
}

/// An empty scratch folder of this thread (made once, emptied on each call).
fn scratch() -> PathBuf {
    CATCH_PANICS.with(|c| c.set(false));
    let d = SCRATCH.with(|s| {
        s.borrow_mut()
            .get_or_insert_with(|| {
                let base = if Path::new("/dev/shm").is_dir() {
                    PathBuf::from("/dev/shm")
                } else {
                    std::env::temp_dir()
                };
                base.join(format!("lawine-fuzz-{}-{:?}", std::process::id(), std::thread::current().id()).replace(['(', ')'], ""))
            })
            .clone()
    });
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("cannot create the fuzz scratch folder");
    d
}

/// The parts of `data` between [`SEP`]s; missing parts are empty.
pub fn split_parts(data: &[u8], n: usize) -> Vec<&[u8]> {
    let mut out = Vec::with_capacity(n);
    let mut rest = data;
    while out.len() + 1 < n {
        match rest.windows(SEP.len()).position(|w| w == SEP) {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + SEP.len()..];
            }
            None => break,
        }
    }
    out.push(rest);
    while out.len() < n {
        out.push(&[]);
    }
    out
}

/// Joins parts with [`SEP`] (to build seeds of the multi-file targets).
pub fn join_parts(parts: &[&[u8]]) -> Vec<u8> {
    let mut v = vec![];
    for (k, p) in parts.iter().enumerate() {
        if k > 0 {
            v.extend_from_slice(SEP);
        }
        v.extend_from_slice(p);
    }
    v
}

fn put(path: &Path, data: &[u8]) {
    std::fs::write(path, data).expect("cannot write a fuzz input file");
}

/// ESRI ASCII grid: [`crate::read_asc`] on `data` as `dem.asc`.
pub fn asc(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("dem.asc");
    put(&p, data);
    crate::read_asc(&p).is_ok()
}

/// GeoTIFF: [`crate::read_tif`] on `data` as `dem.tif`.
pub fn tif(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("dem.tif");
    put(&p, data);
    crate::read_tif(&p).is_ok()
}

/// Shapefile: `data` is `shp SEP shx SEP dbf SEP prj` (an empty part: no such
/// file); read as polygons, lines and points.
pub fn shp(data: &[u8]) -> bool {
    let d = scratch();
    let parts = split_parts(data, 4);
    let p = d.join("rel.shp");
    put(&p, parts[0]);
    for (ext, part) in [("shx", parts[1]), ("dbf", parts[2]), ("prj", parts[3])] {
        if !part.is_empty() {
            put(&p.with_extension(ext), part);
        }
    }
    let a = crate::read_polygons(&p).is_ok();
    let b = crate::read_lines(&p).is_ok();
    let c = crate::read_points(&p).is_ok();
    a || b || c
}

/// TOML configuration: `data` as `lawine.toml` merged and built, then its
/// lines as `--set KEY=VALUE`s up to the first refused one (8 at most), built.
pub fn toml(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("lawine.toml");
    put(&p, data);
    let ok = ConfigBuilder::new().toml_file(&p).and_then(|b| b.build()).is_ok();
    let text = String::from_utf8_lossy(data);
    let mut b = Some(ConfigBuilder::new());
    for line in text.lines().take(8) {
        b = b.and_then(|b| b.set(line).ok());
    }
    if let Some(b) = b {
        let _ = b.build();
    }
    ok
}

/// com1DFA `.ini` overrides: `data` as `x_com1DFACfg.ini`, merged and built.
pub fn ini(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("x_com1DFACfg.ini");
    put(&p, data);
    ConfigBuilder::new().ini_file(&p).and_then(|b| b.build()).is_ok()
}

/// A whole avalanche directory: `data` is `dem SEP shp SEP shx SEP dbf SEP prj
/// SEP lawine.toml` (the DEM is a GeoTIFF when it starts with `II` or `MM`,
/// else an ESRI ASCII grid; an empty part: no such file). Goes the way of
/// `lawine run` up to the assembled scenario: the configuration, the
/// directory, the DEM onto the computational grid, each release.
pub fn avadir(data: &[u8]) -> bool {
    let d = scratch();
    let parts = split_parts(data, 6);
    let inputs = d.join("Inputs");
    std::fs::create_dir_all(inputs.join("REL")).expect("cannot create the fuzz Inputs folder");
    let dem_name = if parts[0].starts_with(b"II") || parts[0].starts_with(b"MM") {
        "dem.tif"
    } else {
        "dem.asc"
    };
    if !parts[0].is_empty() {
        put(&inputs.join(dem_name), parts[0]);
    }
    let rel = inputs.join("REL/rel.shp");
    if !parts[1].is_empty() {
        put(&rel, parts[1]);
    }
    for (ext, part) in [("shx", parts[2]), ("dbf", parts[3]), ("prj", parts[4])] {
        if !part.is_empty() {
            put(&rel.with_extension(ext), part);
        }
    }
    let mut b = ConfigBuilder::new();
    if !parts[5].is_empty() {
        let t = d.join("lawine.toml");
        put(&t, parts[5]);
        b = match b.toml_file(&t) {
            Ok(b) => b,
            Err(_) => return false,
        };
    }
    let Ok(cfg) = b.build() else { return false };
    let Ok(ava) = AvaDir::discover(&d) else { return false };
    let Ok(terrain) = read_terrain(&ava.dem, &cfg.params) else {
        return false;
    };
    let Ok(rels) = ava.releases(&cfg.release_scenarios) else {
        return false;
    };
    let mut ok = true;
    for r in &rels {
        ok &= build_scenario(&ava.dem, &terrain, r, &cfg.params).is_ok();
        ok &= crate::avadir::release_slope_warnings(r, &terrain, &cfg.params).is_ok();
    }
    ok
}
