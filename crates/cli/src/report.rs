//! `Outputs/lawine/report.html`: one self-contained page (maps as PNG data
//! URIs, charts as inline SVG, no external file, script or font) with an
//! index across simulations and, per simulation, maps of ppr, pft and pfv
//! over a hillshade of the DEM with the release (and ENT/RES) outlines and
//! the 1 kPa contour, the mass and kinetic-energy time series and the
//! summary table. Built from the files on disk, so simulations skipped on
//! a re-run appear as well. The maps are also written as PNG files to
//! `Outputs/lawine/plots/`.

pub use crate::html::esc;
use crate::html::{big, fmt, line_chart, num, read_log, txt, Series};
use crate::job::{Ctx, SimOutput};
use crate::render::{self, MapSpec, Outline, Window};
use anyhow::{Context, Result};
use geo::MultiPolygon;
use lawine_dfa::params::StopCritType;
use lawine_io::Raster;
use rayon::prelude::*;
use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The lines of a line shapefile (world x, y); none when it is absent or unreadable
/// (the run itself has read and checked it).
fn lines_of(path: Option<&PathBuf>) -> Vec<Vec<[f64; 2]>> {
    path.and_then(|p| lawine_io::read_lines(p).ok())
        .map(|(f, _)| f.into_iter().map(|l| l.points.iter().map(|q| [q[0], q[1]]).collect()).collect())
        .unwrap_or_default()
}

fn polygons_of(path: Option<&PathBuf>) -> Vec<MultiPolygon<f64>> {
    path.and_then(|p| lawine_io::read_polygons(p).ok())
        .map(|(f, _)| f.into_iter().map(|f| f.polygon).collect())
        .unwrap_or_default()
}

const STYLE: &str = r#"
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;margin:0 auto;max-width:1180px;padding:0 24px 48px;color:#1a1a1a;line-height:1.4}
h1{font-size:1.7em;margin:28px 0 4px}h2{font-size:1.3em;margin:0 0 10px;word-break:break-all}
.meta{color:#555;margin:0 0 18px}
table{border-collapse:collapse;font-size:.92em}
td,th{padding:4px 10px;border-bottom:1px solid #ddd;text-align:right;white-space:nowrap}table.index td:first-child{white-space:normal}
th{background:#f3f3f3;text-align:center}td:first-child,th:first-child{text-align:left}
table.index{width:100%;margin-bottom:28px}
section.sim{border-top:3px solid #333;padding-top:18px;margin-top:34px}
.cols{display:flex;flex-wrap:wrap;gap:24px;align-items:flex-start}.charts{display:flex;flex-direction:column;gap:12px}
.maps{display:flex;flex-wrap:wrap;gap:0 22px;align-items:flex-start}figure{margin:14px 0}figure img{max-width:100%;height:auto;border:1px solid #ccc}
figcaption{color:#444;font-size:.9em;margin-top:4px;max-width:520px}
svg.chart{max-width:100%;height:auto;background:#fff;border:1px solid #ddd}
svg .ct{font-size:14px;font-weight:600}svg .tx{font-size:12px;text-anchor:middle;fill:#333}
svg .ty{font-size:12px;text-anchor:end;fill:#333}svg .lg{font-size:12px;fill:#333}
svg .grid{stroke:#e4e4e4;stroke-width:1}svg .frame{fill:none;stroke:#555;stroke-width:1}
code{font-size:.9em;background:#f5f5f5;padding:1px 4px;word-break:break-all}
ul.files{font-size:.85em;color:#444;columns:2}
"#;

/// The simulations of a report with their own section (maps, charts, table); the others of a
/// large run (an ensemble, many variations) get their line in the index only: 1 000 members'
/// maps would make a page of a gigabyte that no browser opens, and their peak files are there.
pub const MAX_SECTIONS: usize = 12;

/// Write `report.html` (and the map PNGs); returns the report's path.
pub fn write_report(ctx: &Ctx, outs: &[SimOutput]) -> Result<PathBuf> {
    write_report_with(ctx, outs, "")
}

/// [`write_report`] with `extra` HTML (e.g. the probability maps of `lawine ensemble`)
/// between the index and the simulations.
pub fn write_report_with(ctx: &Ctx, outs: &[SimOutput], extra: &str) -> Result<PathBuf> {
    let out_dir = &ctx.out_dir;
    let plots = out_dir.join("plots");
    std::fs::create_dir_all(&plots).with_context(|| format!("{}: cannot create the folder — check the permissions", plots.display()))?;
    let dem = &ctx.terrain.dem;
    let g = &dem.geom;
    let hs = ctx.hillshade.get_or_init(|| render::hillshade(dem));
    let ent_polys = polygons_of(ctx.ava.ent.as_ref());
    let res_polys = polygons_of(ctx.ava.res.as_ref());
    let p = &ctx.cfg.params;
    // secondary release areas and dam crowns, where the run uses them
    let secrel_polys = if p.sec_rel_area {
        polygons_of(ctx.ava.secrel.as_ref())
    } else {
        vec![]
    };
    let dam_lines: Vec<Vec<[f64; 2]>> = if p.dam { lines_of(ctx.ava.dam.as_ref()) } else { vec![] };
    let mut index = String::new();
    let mut sections = String::new();
    for (k, o) in outs.iter().enumerate() {
        let s = &o.summary;
        let name = &o.name;
        let own_section = k < MAX_SECTIONS;
        let anchor = format!(
            "sim-{}",
            name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-' && c != '_', "-")
        );
        let ty = txt(s, "sim_type");
        let rel_path = ctx
            .ava
            .rel
            .iter()
            .find(|r| {
                r.file_stem()
                    .map(|x| x.to_string_lossy() == txt(s, "release_scenario"))
                    .unwrap_or(false)
            })
            .cloned();
        let rel_polys = polygons_of(rel_path.as_ref());
        // the rasters the run kept (the values its files hold), else the files
        let read = |res: &str| -> Option<Cow<Raster<f64>>> {
            let kept = o.peaks.iter().find(|(r, _)| *r == res).map(|(_, r)| Cow::Borrowed(r));
            kept.or_else(|| {
                o.peak_file("dfa", res)
                    .and_then(|f| lawine_io::read_raster(&f).ok())
                    .map(|(r, _)| Cow::Owned(r))
            })
            .filter(|r| r.geom.ncols == g.ncols && r.geom.nrows == g.nrows)
        };
        // the three files read side by side (only ppr for a line of the index alone)
        let (ppr, (pft, pfv)) = if own_section {
            rayon::join(|| read("ppr"), || rayon::join(|| read("pft"), || read("pfv")))
        } else {
            (read("ppr"), (None, None))
        };
        let area_1kpa = ppr
            .as_ref()
            .map(|r| r.data.iter().filter(|v| v.is_finite() && **v >= 1.0).count() as f64 * g.csz * g.csz)
            .unwrap_or(f64::NAN);
        let shown = esc(name).replace('_', "_<wbr>");
        let _ = write!(
            index,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            if own_section {
                format!("<a href=\"#{anchor}\">{shown}</a>")
            } else {
                shown
            },
            esc(&txt(s, "release_scenario")),
            esc(&ty),
            esc(&txt(s, "friction_model")),
            big(num(s, "release_volume_m3")),
            fmt(num(s, "max_ppr_kpa"), 1),
            fmt(num(s, "max_pft_m"), 2),
            fmt(num(s, "max_pfv_ms"), 1),
            big(area_1kpa),
            fmt(num(s, "wall_time_s"), 1),
        );
        if !own_section {
            continue;
        }
        // maps
        let mut figures = String::new();
        let reached = |c: usize| ppr.as_ref().is_some_and(|r| r.data[c].is_finite());
        let win = Window::around(g.ncols, g.nrows, reached);
        let win = if rel_polys.is_empty() {
            win
        } else {
            include_polygons(win, g, &rel_polys)
        };
        let mut outlines = vec![Outline {
            polygons: &rel_polys,
            lines: &[],
            color: [0, 0, 0],
            width: 2.6,
            dash: None,
            label: "release",
        }];
        if ty.contains("ent") {
            outlines.push(Outline {
                polygons: &ent_polys,
                lines: &[],
                color: [0, 90, 200],
                width: 2.2,
                dash: Some((8.0, 5.0)),
                label: "entrainment",
            });
        }
        if ty.contains("res") {
            outlines.push(Outline {
                polygons: &res_polys,
                lines: &[],
                color: [0, 120, 40],
                width: 2.2,
                dash: Some((3.0, 4.0)),
                label: "resistance",
            });
        }
        if !secrel_polys.is_empty() {
            outlines.push(Outline {
                polygons: &secrel_polys,
                lines: &[],
                color: [150, 0, 170],
                width: 2.2,
                dash: Some((6.0, 3.0)),
                label: "secondary release",
            });
        }
        if !dam_lines.is_empty() {
            outlines.push(Outline {
                polygons: &[],
                lines: &dam_lines,
                color: [90, 60, 30],
                width: 3.4,
                dash: None,
                label: "dam",
            });
        }
        let maps = [
            (
                "ppr",
                &ppr,
                MapSpec {
                    values: &[],
                    gradient: colorous::YELLOW_ORANGE_RED,
                    gradient_range: (0.12, 1.0),
                    title: "peak pressure ppr",
                    unit: "kPa",
                    contour: Some((1.0, "1 kPa")),
                },
                "Peak pressure ρ|v|² [kPa], maximum over the simulation; the white line is the 1 kPa contour.",
            ),
            (
                "pft",
                &pft,
                MapSpec {
                    values: &[],
                    gradient: colorous::BLUES,
                    gradient_range: (0.25, 1.0),
                    title: "peak flow thickness pft",
                    unit: "m",
                    contour: None,
                },
                "Peak flow thickness [m], slope-normal, maximum over the simulation.",
            ),
            (
                "pfv",
                &pfv,
                MapSpec {
                    values: &[],
                    gradient: colorous::PURPLES,
                    gradient_range: (0.25, 1.0),
                    title: "peak flow velocity pfv",
                    unit: "m/s",
                    contour: None,
                },
                "Peak flow velocity [m/s], maximum over the simulation.",
            ),
        ];
        // the maps rendered and encoded side by side (the rest of the report is light), over the
        // layers they share, drawn once
        let base = crate::map::MapBase::new(dem, hs, win, &outlines);
        let rendered: Vec<_> = maps
            .par_iter()
            .map(|(_, raster, spec, _)| {
                raster.as_ref().map(|r| {
                    let img = crate::map::render_map_on(&base, &MapSpec { values: &r.data, ..*spec });
                    let bytes = img.encode_png();
                    (img, bytes)
                })
            })
            .collect();
        for ((res, _, spec, caption), rendered) in maps.into_iter().zip(rendered) {
            let Some((img, bytes)) = rendered else {
                let _ = write!(figures, "<p>no {res} file found</p>");
                continue;
            };
            lawine_io::write_atomic(&plots.join(format!("{name}_{res}.png")), &bytes)?;
            let drawn: Vec<&str> = outlines
                .iter()
                .filter(|o| !o.polygons.is_empty() || !o.lines.is_empty())
                .map(|o| o.label)
                .collect();
            let _ = write!(
                figures,
                "<figure><img src=\"data:image/png;base64,{}\" width=\"{}\" height=\"{}\" alt=\"{} of {}\"><figcaption>{} Outlines: {}.</figcaption></figure>",
                render::base64(&bytes),
                img.w,
                img.h,
                esc(spec.title),
                esc(name),
                esc(caption),
                esc(&drawn.join(", "))
            );
        }
        // time series
        let mass = read_log(&out_dir.join(format!("mass_{name}.txt")));
        let energy = read_log(&out_dir.join(format!("energy_{name}.txt")));
        let mut charts = String::new();
        if mass.len() >= 4 {
            let mut series = vec![Series {
                label: "mass in the flow [t]",
                color: "#1f4e9c",
                dashed: false,
                x: &mass[0],
                y: mass[1].iter().map(|m| m * 1e-3).collect(),
            }];
            if mass[2].iter().any(|v| *v != 0.0) {
                let mut acc = 0.0;
                series.push(Series {
                    label: "entrained, cumulative [t]",
                    color: "#c0392b",
                    dashed: true,
                    x: &mass[0],
                    y: mass[2]
                        .iter()
                        .map(|v| {
                            acc += v;
                            acc * 1e-3
                        })
                        .collect(),
                });
            }
            if mass[3].iter().any(|v| *v != 0.0) {
                let mut acc = 0.0;
                series.push(Series {
                    label: "detrained, cumulative [t]",
                    color: "#27ae60",
                    dashed: true,
                    x: &mass[0],
                    y: mass[3]
                        .iter()
                        .map(|v| {
                            acc -= v;
                            acc * 1e-3
                        })
                        .collect(),
                });
            }
            charts.push_str(&line_chart("Mass", "time [s]", "mass [t]", &series));
        }
        if energy.len() >= 2 {
            let ke: Vec<f64> = energy[1].iter().map(|e| e * 1e-6).collect();
            let mut series = vec![];
            let mut peak: f64 = 0.0;
            let thr: Vec<f64> = ke
                .iter()
                .map(|e| {
                    peak = peak.max(*e);
                    p.stop_crit * peak
                })
                .collect();
            series.push(Series {
                label: "kinetic energy [MJ]",
                color: "#8e44ad",
                dashed: false,
                x: &energy[0],
                y: ke,
            });
            if p.stop_crit_type == StopCritType::KinEnergy {
                series.push(Series {
                    label: "stop: stop_crit x peak",
                    color: "#777",
                    dashed: true,
                    x: &energy[0],
                    y: thr,
                });
            }
            charts.push_str(&line_chart("Kinetic energy", "time [s]", "kinetic energy [MJ]", &series));
        }
        // summary table
        let rows: Vec<(&str, String)> = vec![
            ("release scenario", esc(&txt(s, "release_scenario"))),
            ("simulation type", esc(&ty)),
            ("friction model", esc(&txt(s, "friction_model"))),
            ("release area [m²]", big(num(s, "release_area_m2"))),
            ("release volume [m³]", big(num(s, "release_volume_m3"))),
            ("release mass [t]", big(num(s, "release_mass_kg") * 1e-3)),
            (
                "particles (start / end)",
                format!("{} / {}", txt(s, "particles_start"), txt(s, "particles_end")),
            ),
            ("mass per particle [kg]", fmt(num(s, "mass_per_particle_kg"), 1)),
            ("time steps", txt(s, "steps")),
            ("simulated time [s]", fmt(num(s, "simulated_time_s"), 1)),
            ("stop reason", esc(&txt(s, "stop_reason").replace('_', " "))),
            ("final mass [t]", big(num(s, "mass_final_kg") * 1e-3)),
            ("mass lost at the DEM border [t]", fmt(num(s, "mass_lost_border_kg") * 1e-3, 1)),
            (
                "entrained / detrained mass [t]",
                format!(
                    "{} / {}",
                    fmt(num(s, "mass_entrained_kg") * 1e-3, 1),
                    fmt(num(s, "mass_detrained_kg") * 1e-3, 1)
                ),
            ),
            ("max peak pressure [kPa]", fmt(num(s, "max_ppr_kpa"), 1)),
            ("max peak flow thickness [m]", fmt(num(s, "max_pft_m"), 2)),
            ("max peak flow velocity [m/s]", fmt(num(s, "max_pfv_ms"), 1)),
            ("area with ppr ≥ 1 kPa [m², planimetric]", big(area_1kpa)),
            (
                "wall / CPU time [s]",
                format!("{} / {}", fmt(num(s, "wall_time_s"), 2), fmt(num(s, "cpu_time_s"), 2)),
            ),
            ("threads", txt(s, "threads")),
        ];
        let mut table = String::from("<table class=\"summary\"><tbody>");
        for (k, v) in rows {
            let _ = write!(table, "<tr><td>{}</td><td>{v}</td></tr>", esc(k));
        }
        table.push_str("</tbody></table>");
        let mut files = String::from("<ul class=\"files\">");
        for f in &o.files {
            let _ = write!(
                files,
                "<li><code>{}</code></li>",
                esc(&f.strip_prefix(out_dir).unwrap_or(f).to_string_lossy())
            );
        }
        files.push_str("</ul>");
        let cloud = crate::report_cloud::section(o, dem, hs, ppr.as_deref(), &outlines, &plots, out_dir, p.stop_crit)?;
        let _ = writeln!(
            sections,
            "<section class=\"sim\" id=\"{anchor}\"><h2>{}</h2><div class=\"cols\"><div>{table}</div><div class=\"charts\">{charts}</div></div><div class=\"maps\">{figures}</div>{cloud}<details><summary>files of this simulation (in <code>{}</code>)</summary>{files}</details></section>",
            esc(name),
            esc(&out_dir.display().to_string())
        );
    }
    if outs.len() > MAX_SECTIONS {
        let _ = writeln!(
            sections,
            "<section class=\"sim\" id=\"more\"><p>The maps, charts and tables of the first {MAX_SECTIONS} of the {} simulations are shown above; the other {} are in the index, and their peak files, logs and summaries in <code>{}</code>.</p></section>",
            outs.len(),
            outs.len() - MAX_SECTIONS,
            esc(&out_dir.display().to_string())
        );
    }
    let root = ctx.ava.root.display().to_string();
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>lawine report: {}</title><style>{STYLE}</style></head><body>\n",
        esc(&root)
    );
    let _ = writeln!(
        html,
        "<h1>lawine report</h1><p class=\"meta\">avalanche directory <code>{}</code> · DEM <code>{}</code> ({} × {} cells of {} m) · {} simulation(s) · lawine {}</p>",
        esc(&root),
        esc(&ctx.ava.dem.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()),
        g.ncols,
        g.nrows,
        g.csz,
        outs.len(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        html,
        "<table class=\"index\"><thead><tr><th>simulation</th><th>release</th><th>type</th><th>friction</th><th>volume [m³]</th><th>max ppr [kPa]</th><th>max pft [m]</th><th>max pfv [m/s]</th><th>ppr ≥ 1 kPa [m²]</th><th>wall [s]</th></tr></thead><tbody>{index}</tbody></table>"
    );
    html.push_str(extra);
    html.push_str(&sections);
    html.push_str("<p class=\"meta\">Maps: peak values over the whole simulation on the computational grid, over a hillshade of the DEM (light from the north-west) with elevation contours; north is up. Blank cells were never reached by the flow.</p>\n</body></html>\n");
    let path = out_dir.join("report.html");
    lawine_io::write_atomic(&path, html.as_bytes())?;
    Ok(path)
}

/// Grow `win` so that it holds the polygons' bounding boxes.
fn include_polygons(win: Window, g: &lawine_io::GridGeom, polys: &[MultiPolygon<f64>]) -> Window {
    use geo::BoundingRect;
    let mut w = win;
    for mp in polys {
        if let Some(b) = mp.bounding_rect() {
            let ci = |x: f64| (((x - g.xll) / g.csz).round().max(0.0) as usize).min(g.ncols - 1);
            let cj = |y: f64| (((y - g.yll) / g.csz).round().max(0.0) as usize).min(g.nrows - 1);
            w.i0 = w.i0.min(ci(b.min().x).saturating_sub(3));
            w.i1 = w.i1.max((ci(b.max().x) + 3).min(g.ncols - 1));
            w.j0 = w.j0.min(cj(b.min().y).saturating_sub(3));
            w.j1 = w.j1.max((cj(b.max().y) + 3).min(g.nrows - 1));
        }
    }
    w
}
