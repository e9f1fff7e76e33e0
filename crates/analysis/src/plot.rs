//! Small PNG line plots: panels of x-y series with axes, ticks, labels and
//! a legend, drawn into an RGB buffer with an 8x8 bitmap font and encoded
//! with `png`. Enough for verification and comparison figures without a
//! plotting framework (docs/design.md: analysis crate dependencies).

use std::path::Path;

/// Line colours that stay distinguishable in print.
pub const COLORS: [[u8; 3]; 6] = [
    [0, 0, 0],
    [214, 39, 40],
    [31, 119, 180],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// a solid line
    Line,
    /// a dashed line
    Dashed,
    /// a marker per point, no line
    Points,
}

/// One curve of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// legend text
    pub label: String,
    /// (x, y) points in data units, in drawing order
    pub pts: Vec<(f64, f64)>,
    /// RGB colour (e.g. one of [`COLORS`])
    pub color: [u8; 3],
    /// line or points
    pub style: Style,
}

impl Series {
    /// A series from its parts.
    pub fn new(label: &str, pts: Vec<(f64, f64)>, color: [u8; 3], style: Style) -> Self {
        Series {
            label: label.to_string(),
            pts,
            color,
            style,
        }
    }
}

/// One set of axes with its series, legend and reference lines.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// title above the axes
    pub title: String,
    /// x axis label (with unit)
    pub xlabel: String,
    /// y axis label (with unit)
    pub ylabel: String,
    /// the curves, drawn in order
    pub series: Vec<Series>,
    /// logarithmic y axis (non-positive values are dropped)
    pub log_y: bool,
    /// logarithmic x axis
    pub log_x: bool,
    /// horizontal and vertical reference lines (value, colour)
    pub hlines: Vec<(f64, [u8; 3])>,
    /// vertical reference lines (x value, colour)
    pub vlines: Vec<(f64, [u8; 3])>,
}

impl Panel {
    /// An empty panel with linear axes.
    pub fn new(title: &str, xlabel: &str, ylabel: &str) -> Self {
        Panel {
            title: title.to_string(),
            xlabel: xlabel.to_string(),
            ylabel: ylabel.to_string(),
            ..Default::default()
        }
    }
    /// The panel with `s` added.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// Panels on a grid, `cols` per row.
#[derive(Clone, Debug)]
pub struct Figure {
    /// title of the whole figure
    pub title: String,
    /// the panels, row by row
    pub panels: Vec<Panel>,
    /// panels per row
    pub cols: usize,
    /// width of one panel \[px\]
    pub panel_w: u32,
    /// height of one panel \[px\]
    pub panel_h: u32,
}

const TOP: i64 = 20;

struct Canvas {
    w: i64,
    h: i64,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Self {
        Canvas {
            w: w as i64,
            h: h as i64,
            px: vec![255; (w * h * 3) as usize],
        }
    }
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < self.w && y < self.h {
            let k = ((y * self.w + x) * 3) as usize;
            self.px[k..k + 3].copy_from_slice(&c);
        }
    }
    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3], scale: i64) {
        let mut cx = x;
        for ch in s.chars() {
            let code = if (ch as u32) < 128 { ch as usize } else { b'?' as usize };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.set(cx + col * scale + dx, y + row as i64 * scale + dy, c);
                            }
                        }
                    }
                }
            }
            cx += 8 * scale;
        }
    }
    fn hline(&mut self, x0: i64, x1: i64, y: i64, c: [u8; 3]) {
        for x in x0.min(x1)..=x0.max(x1) {
            self.set(x, y, c);
        }
    }
    fn vline(&mut self, x: i64, y0: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..=y0.max(y1) {
            self.set(x, y, c);
        }
    }
}

fn text_w(s: &str) -> i64 {
    8 * s.chars().count() as i64
}

/// "Nice" tick positions covering [lo, hi].
fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !span.is_finite() {
        return vec![lo];
    }
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() * step;
    let mut v = Vec::new();
    let mut t = first;
    while t <= hi + step * 1e-9 {
        v.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    v
}

fn fmt_tick(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let dec = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize + usize::from(step * 10f64.powi(-step.log10().floor() as i32) % 1.0 > 1e-6)
    };
    format!("{v:.dec$}", dec = dec.min(6))
}

impl Figure {
    /// A figure of `panels`, `cols` per row, with the default panel size.
    pub fn new(title: &str, panels: Vec<Panel>, cols: usize) -> Self {
        Figure {
            title: title.to_string(),
            panels,
            cols: cols.max(1),
            panel_w: 560,
            panel_h: 380,
        }
    }

    /// Width, height and RGB pixels.
    pub fn render(&self) -> (u32, u32, Vec<u8>) {
        let n = self.panels.len().max(1);
        let rows = n.div_ceil(self.cols);
        let cols = self.cols.min(n);
        let w = self.panel_w * cols as u32;
        let h = self.panel_h * rows as u32 + TOP as u32;
        let mut cv = Canvas::new(w, h);
        cv.text((w as i64 - text_w(&self.title)) / 2, 6, &self.title, [0, 0, 0], 1);
        for (k, p) in self.panels.iter().enumerate() {
            let ox = (k % self.cols) as i64 * self.panel_w as i64;
            let oy = (k / self.cols) as i64 * self.panel_h as i64 + TOP;
            draw_panel(&mut cv, p, ox, oy, self.panel_w as i64, self.panel_h as i64);
        }
        (w, h, cv.px)
    }

    /// Write the figure as an 8-bit RGB PNG.
    pub fn save_png(&self, path: &Path) -> std::io::Result<()> {
        let (w, h, px) = self.render();
        let f = std::fs::File::create(path)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(std::io::Error::other)?;
        wr.write_image_data(&px).map_err(std::io::Error::other)?;
        wr.finish().map_err(std::io::Error::other)?;
        Ok(())
    }
}

fn draw_panel(cv: &mut Canvas, p: &Panel, ox: i64, oy: i64, pw: i64, ph: i64) {
    let (l, r, t, b) = (ox + 74, ox + pw - 14, oy + 22, oy + ph - 40);
    let black = [0, 0, 0];
    cv.text(ox + (pw - text_w(&p.title)) / 2, oy + 4, &p.title, black, 1);
    let fx = |v: f64| {
        if p.log_x {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let fy = |v: f64| {
        if p.log_y {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in &p.series {
        for &(x, y) in &s.pts {
            let (x, y) = (fx(x), fy(y));
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    for &(v, _) in &p.hlines {
        let v = fy(v);
        if v.is_finite() {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
    }
    for &(v, _) in &p.vlines {
        let v = fx(v);
        if v.is_finite() {
            x0 = x0.min(v);
            x1 = x1.max(v);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        if b - a > 0.0 {
            (a - 0.04 * (b - a), b + 0.04 * (b - a))
        } else {
            (a - 0.5 * a.abs().max(1.0), b + 0.5 * b.abs().max(1.0))
        }
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let sx = |v: f64| l + ((v - x0) / (x1 - x0) * (r - l) as f64).round() as i64;
    let sy = |v: f64| b - ((v - y0) / (y1 - y0) * (b - t) as f64).round() as i64;
    let grey = [225, 225, 225];
    // grid, ticks, labels
    let xt = if p.log_x { decade_ticks(x0, x1) } else { ticks(x0, x1, 6) };
    let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
    for &v in &xt {
        let px_ = sx(v);
        cv.vline(px_, t, b, grey);
        cv.vline(px_, b, b + 4, black);
        let s = if p.log_x {
            fmt_tick(10f64.powf(v), 10f64.powf(v))
        } else {
            fmt_tick(v, xstep)
        };
        cv.text(px_ - text_w(&s) / 2, b + 7, &s, black, 1);
    }
    let yt = if p.log_y { decade_ticks(y0, y1) } else { ticks(y0, y1, 6) };
    let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
    for &v in &yt {
        let py_ = sy(v);
        cv.hline(l, r, py_, grey);
        cv.hline(l - 4, l, py_, black);
        let s = if p.log_y {
            fmt_tick(10f64.powf(v), 10f64.powf(v))
        } else {
            fmt_tick(v, ystep)
        };
        cv.text(l - 7 - text_w(&s), py_ - 4, &s, black, 1);
    }
    cv.text(l + (r - l - text_w(&p.xlabel)) / 2, b + 22, &p.xlabel, black, 1);
    cv.text(ox + 4, t - 12, &p.ylabel, black, 1);
    // reference lines
    let in_box = |x: i64, y: i64| x >= l && x <= r && y >= t && y <= b;
    for &(v, c) in &p.hlines {
        let v = fy(v);
        if v.is_finite() {
            let py_ = sy(v);
            for x in l..=r {
                if (x / 4) % 2 == 0 && in_box(x, py_) {
                    cv.set(x, py_, c);
                }
            }
        }
    }
    for &(v, c) in &p.vlines {
        let v = fx(v);
        if v.is_finite() {
            let px_ = sx(v);
            for y in t..=b {
                if (y / 4) % 2 == 0 && in_box(px_, y) {
                    cv.set(px_, y, c);
                }
            }
        }
    }
    // series
    for s in &p.series {
        let pts: Vec<Option<(i64, i64)>> = s
            .pts
            .iter()
            .map(|&(x, y)| {
                let (x, y) = (fx(x), fy(y));
                (x.is_finite() && y.is_finite()).then(|| (sx(x), sy(y)))
            })
            .collect();
        match s.style {
            Style::Points => {
                for (px_, py_) in pts.iter().flatten().copied() {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            if in_box(px_ + dx, py_ + dy) {
                                cv.set(px_ + dx, py_ + dy, s.color);
                            }
                        }
                    }
                }
            }
            Style::Line | Style::Dashed => {
                let mut count = 0i64;
                for w in pts.windows(2) {
                    if let (Some(a), Some(bb)) = (w[0], w[1]) {
                        segment(cv, a, bb, s.color, s.style == Style::Dashed, &mut count, (l, r, t, b));
                    }
                }
            }
        }
    }
    // frame
    cv.hline(l, r, t, black);
    cv.hline(l, r, b, black);
    cv.vline(l, t, b, black);
    cv.vline(r, t, b, black);
    // legend (top right, inside)
    let labelled: Vec<&Series> = p.series.iter().filter(|s| !s.label.is_empty()).collect();
    if !labelled.is_empty() {
        let lw = labelled.iter().map(|s| text_w(&s.label)).max().unwrap_or(0) + 34;
        let lx = r - lw - 6;
        let mut ly = t + 6;
        for x in lx - 2..r - 4 {
            for y in ly - 3..ly + 12 * labelled.len() as i64 {
                cv.set(x, y, [255, 255, 255]);
            }
        }
        for s in labelled {
            match s.style {
                Style::Points => {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            cv.set(lx + 12 + dx, ly + 4 + dy, s.color);
                        }
                    }
                }
                _ => {
                    for x in lx..lx + 24 {
                        if s.style == Style::Line || (x / 4) % 2 == 0 {
                            cv.set(x, ly + 4, s.color);
                            cv.set(x, ly + 5, s.color);
                        }
                    }
                }
            }
            cv.text(lx + 30, ly, &s.label, black, 1);
            ly += 12;
        }
    }
}

fn decade_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut v: Vec<f64> = (lo.ceil() as i64..=hi.floor() as i64).map(|e| e as f64).collect();
    if v.len() < 2 {
        // less than a decade: 1-2-5 steps in log space
        v.clear();
        for e in lo.floor() as i64..=hi.ceil() as i64 {
            for m in [1.0f64, 2.0, 5.0] {
                let t = (m * 10f64.powi(e as i32)).log10();
                if t >= lo && t <= hi {
                    v.push(t);
                }
            }
        }
    }
    v
}

fn segment(cv: &mut Canvas, a: (i64, i64), b: (i64, i64), c: [u8; 3], dashed: bool, count: &mut i64, bx: (i64, i64, i64, i64)) {
    let (mut x, mut y) = a;
    let dx = (b.0 - a.0).abs();
    let dy = -(b.1 - a.1).abs();
    let sx = if a.0 < b.0 { 1 } else { -1 };
    let sy = if a.1 < b.1 { 1 } else { -1 };
    let mut err = dx + dy;
    // cap the work for absurd coordinates
    let mut steps = 0;
    loop {
        *count += 1;
        if (!dashed || (*count / 6) % 2 == 0) && x >= bx.0 && x <= bx.1 && y >= bx.2 && y <= bx.3 {
            cv.set(x, y, c);
            cv.set(x, y + 1, c);
            cv.set(x + 1, y, c);
        }
        if (x == b.0 && y == b.1) || steps > 100_000 {
            break;
        }
        steps += 1;
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_png_with_curves_in_their_colours() {
        let pts: Vec<(f64, f64)> = (0..50).map(|k| (k as f64, (k as f64 / 5.0).sin())).collect();
        let p = Panel::new("sine", "x [m]", "y [-]").with(Series::new("sin", pts, COLORS[1], Style::Line));
        let f = Figure::new("test", vec![p.clone(), p], 2);
        let (w, h, px) = f.render();
        assert_eq!((w, h), (1120, 380 + TOP as u32));
        let red = px.chunks(3).filter(|c| c == &[214, 39, 40]).count();
        assert!(red > 500, "red pixels {red}");
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("a.png");
        f.save_png(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }

    #[test]
    fn ticks_are_nice() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(fmt_tick(0.25, 0.25), "0.25");
        assert_eq!(fmt_tick(2.0, 0.5), "2.0");
        assert_eq!(fmt_tick(200.0, 100.0), "200");
    }
}
