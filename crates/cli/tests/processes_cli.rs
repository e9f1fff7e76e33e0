//! The full process model through `lawine run`: secondary release, a dam and
//! the mountain-snow-cover scenario beside the standard one.

use geo::{Coord, LineString, Polygon};
use lawine::run::run_dir;
use lawine::RunOpts;
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs};

fn square(x0: f64, y0: f64, s: f64) -> Polygon<f64> {
    let c = |x, y| Coord { x, y };
    Polygon::new(
        LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

#[test]
fn msc_runs_beside_the_standard_scenario_with_secondary_release_and_dam() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("ava");
    for sub in ["REL", "SECREL", "DAM"] {
        std::fs::create_dir_all(d.join("Inputs").join(sub)).unwrap();
    }
    let dem = topo::inclined(500.0, 150.0, 5.0, 32.0);
    lawine_io::write_asc(&d.join("Inputs/dem.asc"), &dem, &Crs::default()).unwrap();
    lawine_io::write_polygons(
        &d.join("Inputs/REL/rel.shp"),
        &[(square(40.0, 55.0, 40.0), vec![("thickness".into(), AttrValue::Number(1.0))])],
        None,
    )
    .unwrap();
    lawine_io::write_polygons(
        &d.join("Inputs/SECREL/sec.shp"),
        &[(square(180.0, 55.0, 40.0), vec![("thickness".into(), AttrValue::Number(0.8))])],
        None,
    )
    .unwrap();
    // a high dam at x = 400 (line direction +y: flow arrives from its left, AvaFrame's convention)
    let z = 1000.0 - 32f64.to_radians().tan() * 400.0 + 20.0;
    lawine_io::write_lines(
        &d.join("Inputs/DAM/dam.shp"),
        &[(
            vec![[400.0, 2.0, z], [400.0, 148.0, z]],
            vec![("slope".into(), AttrValue::Number(60.0))],
        )],
        None,
    )
    .unwrap();
    let opts = RunOpts {
        quiet: true,
        set: vec![
            "sim_type_list=[\"null\", \"msc\"]".into(),
            "t_end=60".into(),
            "msc_ref_altitude=1000".into(),
            "msc_gradient=0".into(),
            "msc_ref_thickness=0.5".into(),
        ],
        ..Default::default()
    };
    let outs = run_dir(&d, &opts).unwrap();
    assert_eq!(outs.len(), 2);
    let null = outs.iter().find(|o| o.name.ends_with("_null_dfa")).expect("null run");
    let msc = outs.iter().find(|o| o.name.ends_with("_msc_dfa")).expect("msc run");
    // the secondary area was released in both
    assert!(null.summary["mass_secondary_kg"].as_f64().unwrap() > 0.0);
    // MSC: release thickness 0.5 m vertical, slope-normal 0.5 cos 32 deg instead of 1 m
    let (m_null, m_msc) = (
        null.summary["release_mass_kg"].as_f64().unwrap(),
        msc.summary["release_mass_kg"].as_f64().unwrap(),
    );
    let ratio = m_msc / m_null;
    assert!((ratio - 0.5 * 32f64.to_radians().cos()).abs() < 0.02, "release mass ratio {ratio}");
    assert!(
        msc.summary["mass_entrained_kg"].as_f64().unwrap() > 0.0,
        "the snow cover is entrained along the track"
    );
    // the dam holds everything: nothing reached the cells below x = 405
    for o in [null, msc] {
        let pft = o.files.iter().find(|f| f.to_string_lossy().ends_with("_pft.asc")).unwrap();
        let (r, _) = lawine_io::read_raster(pft).unwrap();
        let g = &r.geom;
        let below = (0..g.len())
            .filter(|&c| (c % g.ncols) as f64 * g.csz > 410.0 && r.data[c].is_finite() && r.data[c] > 0.0)
            .count();
        assert_eq!(below, 0, "{}: flow passed the dam", o.name);
    }
    // the report's maps show the secondary release area and the dam crown
    let html = std::fs::read_to_string(d.join("Outputs/lawine/report.html")).unwrap();
    assert!(
        html.contains("Outlines: release, secondary release, dam."),
        "report captions lack the outlines"
    );
    // both sets of outputs sit side by side
    let peak = d.join("Outputs/lawine/peakFiles");
    let names: Vec<String> = std::fs::read_dir(&peak)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().any(|n| n.contains("_null_dfa_ppr")) && names.iter().any(|n| n.contains("_msc_dfa_ppr")),
        "{names:?}"
    );
}
