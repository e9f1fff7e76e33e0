//! `lawine regional ROOT`: every avalanche directory run, a failing one recorded without
//! stopping the others, peak fields merged onto one grid, an empty root refused.

use geo::{Coord, LineString, Polygon};
use lawine::regional::{regional, RegionalOpts};
use lawine::RunOpts;
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs};
use std::path::Path;

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

fn ava(d: &Path, x_rel: f64) {
    std::fs::create_dir_all(d.join("Inputs/REL")).unwrap();
    let dem = topo::inclined(300.0, 150.0, 5.0, 30.0);
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), &dem, &Crs::default()).unwrap();
    let attrs = vec![("thickness".to_string(), AttrValue::Number(1.0))];
    lawine_io::write_polygons(&d.join("Inputs/REL/rel.shp"), &[(square(x_rel, 50.0, 40.0), attrs)], None).unwrap();
}

fn opts(root: &Path) -> RegionalOpts {
    RegionalOpts {
        root: root.to_path_buf(),
        fields: vec!["ppr".into(), "pft".into()],
        merge: vec!["max".into(), "count".into()],
        count_above: 0.0,
        run: RunOpts {
            quiet: true,
            no_report: true,
            set: vec!["t_end=4".into()],
            ..Default::default()
        },
    }
}

#[test]
fn every_directory_runs_a_failure_is_recorded_and_the_fields_are_merged() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path();
    ava(&root.join("a"), 40.0);
    ava(&root.join("c"), 120.0);
    // b: an Inputs/ without a DEM fails, the others still run
    std::fs::create_dir_all(root.join("b/Inputs/REL")).unwrap();
    let r = regional(&opts(root)).unwrap();
    assert_eq!(r.len(), 3);
    assert!(r[0].error.is_none() && r[2].error.is_none());
    assert!(
        r[1].error.as_deref().unwrap().contains("DEM") || r[1].error.as_deref().unwrap().contains("dem"),
        "{:?}",
        r[1].error
    );
    let out = root.join("Outputs/lawine_regional");
    let max = lawine_io::read_raster(&out.join("merged_ppr_max.asc")).unwrap().0;
    let count = lawine_io::read_raster(&out.join("merged_ppr_count.asc")).unwrap().0;
    assert!(out.join("merged_pft_max.asc").is_file());
    // cells reached by one of the two simulations
    assert!(count.data.contains(&1.0));
    let a = lawine_io::read_raster(&r[0].peaks.iter().find(|(f, _)| f == "ppr").unwrap().1)
        .unwrap()
        .0;
    let a_max = a.data.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    let m_max = max.data.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    assert!(m_max >= a_max);
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(", ok, ")).count(), 2, "{csv}");
    assert_eq!(csv.lines().filter(|l| l.contains(", failed, ")).count(), 1, "{csv}");
}

#[test]
fn an_empty_root_is_refused_naming_it() {
    let t = tempfile::tempdir().unwrap();
    let e = format!("{:#}", regional(&opts(t.path())).unwrap_err());
    assert!(
        e.contains(&t.path().display().to_string()) && e.contains("no avalanche directory"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1);
}
