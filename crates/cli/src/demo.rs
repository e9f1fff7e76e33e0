//! `lawine demo`: an idealised avalanche path generated on the fly.

use crate::RunOpts;
use anyhow::{Context, Result};
use geo::{Coord, LineString, Polygon};
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs};
use std::path::Path;

/// Write the demo avalanche directory: a parabolic track with a channel
/// (drop 600 m over 1 500 m, then a flat runout) and one release polygon.
pub fn write_demo_inputs(out: &Path) -> Result<()> {
    let inputs = out.join("Inputs");
    std::fs::create_dir_all(inputs.join("REL")).with_context(|| format!("{}: cannot create", inputs.display()))?;
    let mut dem = topo::parabola(2500.0, 600.0, 5.0, 600.0, 1500.0, 25.0);
    // georeference it somewhere plausible (local metric coordinates)
    dem.geom.xll = 10_000.0;
    dem.geom.yll = 20_000.0;
    lawine_io::write_asc(&inputs.join("demo_parabola.asc"), &dem, &Crs::default())?;
    // an elliptic release 300 m below the top
    let (xc, yc) = (10_000.0 + 300.0, 20_000.0 + 300.0);
    let ring: Vec<Coord<f64>> = (0..=48)
        .map(|k| {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            Coord {
                x: xc + 80.0 * a.cos(),
                y: yc + 120.0 * a.sin(),
            }
        })
        .collect();
    let poly = Polygon::new(LineString(ring), vec![]);
    lawine_io::write_polygons(
        &inputs.join("REL").join("relDemo.shp"),
        &[(
            poly,
            vec![
                ("name".into(), AttrValue::Text("demo".into())),
                ("thickness".into(), AttrValue::Number(1.0)),
            ],
        )],
        None,
    )?;
    Ok(())
}

/// `lawine demo`: writes a small generated avalanche directory to `out` and runs it with `opts`.
pub fn demo(out: &Path, opts: &RunOpts) -> Result<()> {
    write_demo_inputs(out)?;
    if !opts.quiet {
        eprintln!("demo avalanche directory: {}", out.display());
    }
    let outs = crate::run::run_dir(out, opts)?;
    let results = out.join("Outputs").join("lawine");
    let report = results.join("report.html");
    // where to look (stdout, so that `lawine demo | xargs ...` gets the report)
    println!();
    if report.is_file() && !opts.no_report {
        let abs = std::fs::canonicalize(&report).unwrap_or(report.clone());
        println!("open the report:  file://{}", abs.display());
    }
    for o in &outs {
        if let Some(p) = o
            .files
            .iter()
            .find(|f| f.to_string_lossy().ends_with("_ppr.asc") || f.to_string_lossy().ends_with("_ppr.tif"))
        {
            println!("peak files:       {}  (and _pft, _pfv)", p.display());
        }
    }
    println!("all results:      {}", results.display());
    println!("your own avalanche: `lawine init myAva`, or `lawine topo --help` for generated terrain");
    Ok(())
}
