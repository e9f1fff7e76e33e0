//! Pieces of the HTML report shared by its sections (`report.rs`, `report_cloud.rs`): escaping
//! and number formatting, the text logs read back into columns, and inline SVG line charts.

use crate::render;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number of a JSON object (NaN when absent).
pub fn num(v: &Value, k: &str) -> f64 {
    v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// A JSON value as text (`-` when absent).
pub fn txt(v: &Value, k: &str) -> String {
    match v.get(k) {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None => "-".into(),
        Some(o) => o.to_string().trim_matches('"').to_string(),
    }
}

/// A number with `dec` decimals (`-` when not finite).
pub fn fmt(x: f64, dec: usize) -> String {
    if x.is_finite() {
        format!("{x:.dec$}")
    } else {
        "-".into()
    }
}

/// Thousands separated by a thin space, for big numbers.
pub fn big(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let s = format!("{:.0}", x.abs());
    let mut out = String::new();
    for (k, ch) in s.chars().enumerate() {
        if k > 0 && (s.len() - k) % 3 == 0 {
            out.push('\u{2009}');
        }
        out.push(ch);
    }
    if x < 0.0 {
        format!("-{out}")
    } else {
        out
    }
}

/// Read a `time, a, b, ...` text log into columns.
pub fn read_log(path: &Path) -> Vec<Vec<f64>> {
    let Ok(text) = std::fs::read_to_string(path) else { return vec![] };
    let mut cols: Vec<Vec<f64>> = vec![];
    for line in text.lines().skip(1) {
        let vals: Vec<f64> = line.split(',').filter_map(|s| s.trim().parse().ok()).collect();
        if cols.is_empty() {
            cols = vec![vec![]; vals.len()];
        }
        if vals.len() == cols.len() {
            for (c, v) in cols.iter_mut().zip(vals) {
                c.push(v);
            }
        }
    }
    cols
}

/// A series of a chart.
pub struct Series<'a> {
    /// legend text
    pub label: &'a str,
    /// CSS colour, e.g. `#1f4e9c`
    pub color: &'a str,
    /// dashed line
    pub dashed: bool,
    /// x values (axis units)
    pub x: &'a [f64],
    /// y values, one per x (axis units)
    pub y: Vec<f64>,
}

/// An inline SVG line chart with axes, ticks and a legend.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let (w, h) = (600.0, 270.0);
    let (ml, mr, mt, mb) = (64.0, 16.0, 46.0, 44.0);
    let (pw, ph) = (w - ml - mr, h - mt - mb);
    let xmax = series
        .iter()
        .flat_map(|s| s.x.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let ymax = series
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let ymin = series
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::min);
    let (xtop, xstep) = render::nice_scale(xmax);
    let (ytop, ystep) = render::nice_scale(ymax.max(-ymin));
    let ybot = if ymin < 0.0 { -((-ymin / ystep).ceil() * ystep) } else { 0.0 };
    let sx = |x: f64| ml + x / xtop * pw;
    let sy = |y: f64| mt + ph - (y - ybot) / (ytop - ybot) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg class=\"chart\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" role=\"img\" aria-label=\"{}\">",
        esc(title)
    );
    let _ = write!(s, "<text x=\"{ml}\" y=\"17\" class=\"ct\">{}</text>", esc(title));
    // grid and ticks
    let mut k = 0.0;
    while k <= xtop * (1.0 + 1e-9) {
        let x = sx(k);
        let _ = write!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{mt}\" x2=\"{x:.1}\" y2=\"{:.1}\" class=\"grid\"/><text x=\"{x:.1}\" y=\"{:.1}\" class=\"tx\">{}</text>",
            mt + ph,
            mt + ph + 16.0,
            render::tick_label(k, xstep)
        );
        k += xstep;
    }
    let mut k = ybot;
    while k <= ytop * (1.0 + 1e-9) + 1e-12 {
        let y = sy(k);
        let _ = write!(
            s,
            "<line x1=\"{ml}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" class=\"grid\"/><text x=\"{:.1}\" y=\"{:.1}\" class=\"ty\">{}</text>",
            ml + pw,
            ml - 6.0,
            y + 4.0,
            render::tick_label(k, ystep)
        );
        k += ystep;
    }
    let _ = write!(s, "<rect x=\"{ml}\" y=\"{mt}\" width=\"{pw}\" height=\"{ph}\" class=\"frame\"/>");
    let _ = write!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" class=\"tx\">{}</text>",
        ml + pw / 2.0,
        h - 6.0,
        esc(x_label)
    );
    let _ = write!(
        s,
        "<text transform=\"translate(14 {:.1}) rotate(-90)\" class=\"tx\">{}</text>",
        mt + ph / 2.0,
        esc(y_label)
    );
    // series, at most ~800 points each; legend in the top margin
    let mut lx = ml;
    for (n, se) in series.iter().enumerate() {
        let len = se.x.len().min(se.y.len());
        let every = len.div_ceil(800).max(1);
        let mut pts = String::new();
        for k in (0..len).step_by(every).chain(std::iter::once(len.saturating_sub(1))) {
            if k < len && se.x[k].is_finite() && se.y[k].is_finite() {
                let _ = write!(pts, "{:.1},{:.1} ", sx(se.x[k]), sy(se.y[k]));
            }
        }
        let dash = if se.dashed { " stroke-dasharray=\"6 4\"" } else { "" };
        let _ = write!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{dash}/>",
            pts.trim_end(),
            se.color
        );
        let _ = n;
        let ly = mt - 10.0;
        let _ = write!(
            s,
            "<line x1=\"{lx:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\" class=\"lg\">{}</text>",
            ly - 4.0,
            lx + 22.0,
            ly - 4.0,
            se.color,
            lx + 28.0,
            ly,
            esc(se.label)
        );
        lx += 28.0 + 6.6 * se.label.chars().count() as f64 + 18.0;
    }
    s.push_str("</svg>");
    s
}
