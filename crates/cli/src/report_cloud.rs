//! The powder-snow cloud's part of a simulation's section in `report.html` (docs/model.md §7):
//! the cloud's peak maps (pressure, height, speed, excess density) beside the dense ones, a map
//! of the larger of the two peak pressures, the cloud's mass and kinetic-energy series and its
//! figures. The cloud's rasters (on their own, coarser grid) are shown on the DEM's cells
//! (the cloud cell holding each cell centre).

use crate::html::{big, esc, fmt, line_chart, num, read_log, Series};
use crate::job::SimOutput;
use crate::render::{self, MapSpec, Outline, Window};
use anyhow::Result;
use lawine_io::Raster;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// A cloud raster on the DEM's cells (nearest cloud cell; NaN outside).
fn on_dem(src: &Raster<f64>, dem: &Raster<f64>) -> Vec<f64> {
    let g = &dem.geom;
    (0..g.len())
        .map(|k| {
            let (x, y) = g.centre(k % g.ncols, k / g.ncols);
            src.geom.cell_of(x, y).map(|(i, j)| src.get(i, j)).unwrap_or(f64::NAN)
        })
        .collect()
}

/// The cloud's subsection of one simulation (empty when the simulation ran without it).
#[allow(clippy::too_many_arguments)]
pub fn section(
    o: &SimOutput,
    dem: &Raster<f64>,
    hs: &[f64],
    dense_ppr: Option<&Raster<f64>>,
    outlines: &[Outline],
    plots: &Path,
    out_dir: &Path,
    stop_crit: f64,
) -> Result<String> {
    let Some(ps) = o.summary.get("psa") else { return Ok(String::new()) };
    let name = &o.name;
    let read = |res: &str| -> Option<Vec<f64>> {
        o.peak_file("psa", res)
            .and_then(|f| lawine_io::read_raster(&f).ok())
            .map(|(r, _)| on_dem(&r, dem))
    };
    let maps_data: Vec<(&str, Option<Vec<f64>>)> = ["ppr", "pft", "pfv", "pden"].par_iter().map(|r| (*r, read(r))).collect();
    let cloud_ppr = maps_data[0].1.clone();
    // the larger of the two peak pressures, per DEM cell [kPa]
    let both: Option<Vec<f64>> = match (dense_ppr, &cloud_ppr) {
        (Some(d), Some(c)) => Some(
            d.data
                .iter()
                .zip(c)
                .map(|(&a, &b)| match (a.is_finite(), b.is_finite()) {
                    (true, true) => a.max(b),
                    (true, false) => a,
                    (false, true) => b,
                    _ => f64::NAN,
                })
                .collect(),
        ),
        (None, Some(c)) => Some(c.clone()),
        _ => None,
    };
    let g = &dem.geom;
    let win = match &both {
        Some(b) => Window::around(g.ncols, g.nrows, |k| b[k].is_finite()),
        None => Window::around(g.ncols, g.nrows, |_| false),
    };
    let spec = |title, unit, gradient, contour| MapSpec {
        values: &[],
        gradient,
        gradient_range: (0.12, 1.0),
        title,
        unit,
        contour,
    };
    let list: Vec<(&str, Option<&Vec<f64>>, MapSpec, &str)> = vec![
        (
            "psa_ppr",
            maps_data[0].1.as_ref(),
            spec("cloud peak pressure", "kPa", colorous::YELLOW_ORANGE_RED, Some((1.0, "1 kPa"))),
            "Powder-snow cloud: peak dynamic pressure ½ρ|u|² [kPa]; the white line is the 1 kPa contour.",
        ),
        (
            "psa_pft",
            maps_data[1].1.as_ref(),
            spec("cloud peak height", "m", colorous::BLUES, None),
            "Powder-snow cloud: peak height [m] (vertical).",
        ),
        (
            "psa_pfv",
            maps_data[2].1.as_ref(),
            spec("cloud peak speed", "m/s", colorous::PURPLES, None),
            "Powder-snow cloud: peak speed along the terrain [m/s].",
        ),
        (
            "psa_pden",
            maps_data[3].1.as_ref(),
            spec("cloud peak excess density", "kg/m3", colorous::GREENS, None),
            "Powder-snow cloud: peak excess density Δρ over the ambient air [kg/m³].",
        ),
        (
            "max_ppr",
            both.as_ref(),
            spec(
                "larger peak pressure of both parts",
                "kPa",
                colorous::YELLOW_ORANGE_RED,
                Some((1.0, "1 kPa")),
            ),
            "The larger of the dense peak pressure and the cloud's, per cell [kPa]; the white line is the 1 kPa contour.",
        ),
    ];
    // over the layers the maps share, drawn once
    let base = crate::map::MapBase::new(dem, hs, win, outlines);
    let rendered: Vec<_> = list
        .par_iter()
        .map(|(_, v, spec, _)| {
            v.map(|v| {
                let img = crate::map::render_map_on(&base, &MapSpec { values: v, ..*spec });
                let bytes = img.encode_png();
                (img, bytes)
            })
        })
        .collect();
    let mut figures = String::new();
    for ((res, _, spec, caption), r) in list.iter().zip(rendered) {
        let Some((img, bytes)) = r else { continue };
        lawine_io::write_atomic(&plots.join(format!("{name}_{res}.png")), &bytes)?;
        let _ = write!(
            figures,
            "<figure><img src=\"data:image/png;base64,{}\" width=\"{}\" height=\"{}\" alt=\"{} of {}\"><figcaption>{}</figcaption></figure>",
            render::base64(&bytes),
            img.w,
            img.h,
            esc(spec.title),
            esc(name),
            esc(caption)
        );
    }
    // series: the cloud's columns of the mass and energy logs
    let mass = read_log(&out_dir.join(format!("mass_{name}.txt")));
    let energy = read_log(&out_dir.join(format!("energy_{name}.txt")));
    let mut charts = String::new();
    if mass.len() >= 11 {
        let t = |c: usize| mass[c].iter().map(|v| v * 1e-3).collect::<Vec<f64>>();
        let series = vec![
            Series {
                label: "snow in the cloud [t]",
                color: "#1f4e9c",
                dashed: false,
                x: &mass[0],
                y: t(5),
            },
            Series {
                label: "suspended, cumulative [t]",
                color: "#c0392b",
                dashed: true,
                x: &mass[0],
                y: t(6),
            },
            Series {
                label: "settled, cumulative [t]",
                color: "#27ae60",
                dashed: true,
                x: &mass[0],
                y: t(7),
            },
            Series {
                label: "dissipated, cumulative [t]",
                color: "#777",
                dashed: true,
                x: &mass[0],
                y: t(8),
            },
        ];
        charts.push_str(&line_chart("Cloud: snow", "time [s]", "snow [t]", &series));
        let series = vec![Series {
            label: "mixture (air + snow) [t]",
            color: "#8e44ad",
            dashed: false,
            x: &mass[0],
            y: t(4),
        }];
        charts.push_str(&line_chart("Cloud: mass of the mixture", "time [s]", "mass [t]", &series));
    }
    if energy.len() >= 3 {
        let ke: Vec<f64> = energy[2].iter().map(|e| e * 1e-6).collect();
        let mut peak: f64 = 0.0;
        let thr: Vec<f64> = ke
            .iter()
            .map(|e| {
                peak = peak.max(*e);
                stop_crit * peak
            })
            .collect();
        let series = vec![
            Series {
                label: "cloud kinetic energy [MJ]",
                color: "#8e44ad",
                dashed: false,
                x: &energy[0],
                y: ke,
            },
            Series {
                label: "stop: stop_crit x peak",
                color: "#777",
                dashed: true,
                x: &energy[0],
                y: thr,
            },
        ];
        charts.push_str(&line_chart("Cloud: kinetic energy", "time [s]", "kinetic energy [MJ]", &series));
    }
    let f = |k: &str| num(ps, k);
    let rows: Vec<(&str, String)> = vec![
        ("cloud cell size [m]", fmt(f("cell_size_m"), 1)),
        ("max cloud height [m]", fmt(f("max_height_m"), 1)),
        ("max cloud speed [m/s]", fmt(f("max_speed_ms"), 1)),
        ("max cloud pressure [kPa]", fmt(f("max_pressure_kpa"), 2)),
        ("max excess density [kg/m³]", fmt(f("max_excess_density_kgm3"), 3)),
        (
            "snow suspended [t] (share of the release)",
            format!(
                "{} ({} %)",
                big(f("snow_suspended_kg") * 1e-3),
                fmt(100.0 * f("snow_suspended_share_of_release"), 2)
            ),
        ),
        (
            "snow settled / dissipated / left the grid [t]",
            format!(
                "{} / {} / {}",
                fmt(f("snow_settled_kg") * 1e-3, 1),
                fmt(f("snow_dissipated_kg") * 1e-3, 1),
                fmt(f("snow_lost_border_kg") * 1e-3, 1)
            ),
        ),
        ("air entrained [t]", big(f("air_entrained_kg") * 1e-3)),
        (
            "runout from the release centre: dense / cloud [m]",
            format!("{} / {}", big(f("dense_runout_m")), big(f("cloud_runout_m"))),
        ),
        ("cloud runout beyond the dense runout [m]", big(f("runout_beyond_dense_m"))),
        (
            "worst snow budget residual [kg]",
            format!("{:.1e}", f("worst_snow_budget_residual_kg")),
        ),
        ("cloud wall time [s]", fmt(f("wall_time_s"), 2)),
    ];
    let mut table = String::from("<table class=\"summary\"><tbody>");
    for (k, v) in rows {
        let _ = write!(table, "<tr><td>{}</td><td>{v}</td></tr>", esc(k));
    }
    table.push_str("</tbody></table>");
    Ok(format!(
        "<h3>Powder-snow cloud</h3><div class=\"cols\"><div>{table}</div><div class=\"charts\">{charts}</div></div><div class=\"maps\">{figures}</div>"
    ))
}
