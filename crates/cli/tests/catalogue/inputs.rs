//! Helpers of the catalogue: a valid avalanche directory on generated terrain and the
//! pieces the cases break it with.

use geo::{Coord, LineString, Polygon};
use lawine::RunOpts;
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs, Raster};
use std::path::{Path, PathBuf};

pub(crate) fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

pub(crate) fn dem() -> Raster<f64> {
    topo::inclined(300.0, 150.0, 5.0, 30.0)
}

pub(crate) fn write_dem(d: &Path, r: &Raster<f64>) {
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), r, &Crs::default()).unwrap();
}

pub(crate) fn rel_feats(d: &Path, feats: &[(Polygon<f64>, Option<f64>)]) {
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
pub(crate) fn valid_dir(root: &Path) -> PathBuf {
    let d = root.join("ava");
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    write_dem(&d, &dem());
    rel_feats(&d, &[(square(40.0, 50.0, 40.0), Some(1.0))]);
    d
}

pub(crate) fn set(kv: &[&str]) -> RunOpts {
    RunOpts {
        quiet: true,
        set: kv.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    }
}

pub(crate) fn quiet() -> RunOpts {
    set(&[])
}

pub(crate) fn write(p: &Path, text: &[u8]) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

pub(crate) fn asc_text(header: &str, rows: usize, cols: usize) -> String {
    let mut s = header.to_string();
    for _ in 0..rows {
        s += &vec!["100"; cols].join(" ");
        s += "\n";
    }
    s
}

pub(crate) fn replace_dem_text(d: &Path, text: &str) {
    write(&d.join("Inputs/dem.asc"), text.as_bytes());
}

pub(crate) fn lines_rel(d: &Path) {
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

pub(crate) const EPSG_31287: &str = r#"PROJCS["MGI_Austria_Lambert",GEOGCS["GCS_MGI",DATUM["D_MGI",SPHEROID["Bessel_1841",6377397.155,299.1528128]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],UNIT["Meter",1.0],AUTHORITY["EPSG","31287"]]"#;
pub(crate) const EPSG_4326: &str = r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433],AUTHORITY["EPSG","4326"]]"#;
