//! Raster maps for the report: a peak field in colour over a hillshade of
//! the DEM, with elevation contours, polygon outlines (release, ENT, RES),
//! an optional contour of the field (1 kPa on ppr), a colour bar with
//! units and a scale bar, encoded as PNG. Labels use the public-domain 8x8
//! bitmap font of `font8x8`, so a picture is readable on its own.

use geo::MultiPolygon;
use lawine_io::Raster;
use rayon::prelude::*;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// An RGB image, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Image {
    /// width \[px\]
    pub w: usize,
    /// height \[px\]
    pub h: usize,
    /// pixels, row by row from the top
    pub px: Vec<Rgb>,
}

impl Image {
    /// A `w` x `h` image filled with `bg`.
    pub fn new(w: usize, h: usize, bg: Rgb) -> Image {
        Image { w, h, px: vec![bg; w * h] }
    }

    /// Sets pixel (x, y) (x right, y down); outside the image nothing happens.
    #[inline]
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = c;
        }
    }

    /// Pixel (x, y); panics outside the image.
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.px[y * self.w + x]
    }

    /// Fills the `w` x `h` rectangle with top-left corner (x0, y0), clipped to the image.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: Rgb) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x, y, c);
            }
        }
    }

    /// A line of width `width` px; `dash` = (on, off) pixel lengths.
    /// Only pixels inside `clip` (x0, y0, x1, y1) are drawn ([`line_pixels`]).
    #[allow(clippy::too_many_arguments)]
    pub fn line(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        c: Rgb,
        width: f64,
        dash: Option<(f64, f64)>,
        clip: (i64, i64, i64, i64),
        phase: &mut f64,
    ) {
        line_pixels(a, b, width, dash, clip, phase, |x, y| self.set(x, y, c));
    }

    /// Text in the 8x8 font, `scale` px per font pixel, top-left at (x, y).
    pub fn text(&mut self, x: i64, y: i64, s: &str, c: Rgb, scale: i64) {
        use font8x8::UnicodeFonts;
        let mut cx = x;
        for ch in s.chars() {
            let glyph = font8x8::BASIC_FONTS.get(ch).unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill_rect(cx + col * scale, y + row as i64 * scale, scale, scale, c);
                    }
                }
            }
            cx += 8 * scale;
        }
    }

    /// PNG bytes (8-bit RGB).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            // writing into a Vec cannot fail for a well-formed header
            if let Ok(mut w) = enc.write_header() {
                let _ = w.write_image_data(self.px.as_flattened());
            }
        }
        out
    }
}

/// The pixels of a line from `a` to `b`, `width` px wide, `dash` = (on, off) pixel lengths
/// (`phase`: the length drawn before, carried along a polyline), given to `put` in drawing
/// order (a pixel may come more than once); only pixels inside `clip` (x0, y0, x1, y1).
pub fn line_pixels(
    a: (f64, f64),
    b: (f64, f64),
    width: f64,
    dash: Option<(f64, f64)>,
    clip: (i64, i64, i64, i64),
    phase: &mut f64,
    mut put: impl FnMut(i64, i64),
) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    let steps = (len * 2.0).ceil().max(1.0) as usize;
    let r = (width / 2.0).max(0.5);
    let ri = r.ceil() as i64;
    for s in 0..=steps {
        let f = s as f64 / steps as f64;
        let d = *phase + f * len;
        if let Some((on, off)) = dash {
            if d % (on + off) >= on {
                continue;
            }
        }
        let (x, y) = (a.0 + f * dx, a.1 + f * dy);
        for oy in -ri..=ri {
            for ox in -ri..=ri {
                let (px, py) = ((x + ox as f64).round() as i64, (y + oy as f64).round() as i64);
                let (cx, cy) = (px as f64 - x, py as f64 - y);
                if cx * cx + cy * cy <= r * r && px >= clip.0 && py >= clip.1 && px < clip.2 && py < clip.3 {
                    put(px, py);
                }
            }
        }
    }
    *phase += len;
}

/// Width in pixels of `s` in the 8x8 font at `scale`.
pub fn text_width(s: &str, scale: i64) -> i64 {
    s.chars().count() as i64 * 8 * scale
}

/// Standard base64 (RFC 4648, with padding), for data URIs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= ch.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Hillshade in [0, 1] per DEM cell (light from the north-west, 45° up);
/// NaN cells get 1.
pub fn hillshade(dem: &Raster<f64>) -> Vec<f64> {
    let g = &dem.geom;
    let (nc, nr) = (g.ncols, g.nrows);
    let z = |i: usize, j: usize| dem.data[j * nc + i];
    let (az, alt) = (315f64.to_radians(), 45f64.to_radians());
    let l = [az.sin() * alt.cos(), az.cos() * alt.cos(), alt.sin()];
    let mut hs = vec![1.0; nc * nr];
    for j in 0..nr {
        for i in 0..nc {
            let (il, ir) = (i.saturating_sub(1), (i + 1).min(nc - 1));
            let (jd, ju) = (j.saturating_sub(1), (j + 1).min(nr - 1));
            let (zl, zr, zd, zu) = (z(il, j), z(ir, j), z(i, jd), z(i, ju));
            if !(zl.is_finite() && zr.is_finite() && zd.is_finite() && zu.is_finite()) || ir == il || ju == jd {
                continue;
            }
            let dzdx = (zr - zl) / ((ir - il) as f64 * g.csz);
            let dzdy = (zu - zd) / ((ju - jd) as f64 * g.csz);
            let n = [-dzdx, -dzdy, 1.0];
            let nn = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
            hs[j * nc + i] = ((n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / nn).max(0.0);
        }
    }
    hs
}

/// Line segments of the `level` contour of `v` (cell-centre values, NaN
/// A contour segment between two points in cell units.
pub type Segment = ((f64, f64), (f64, f64));

/// treated as `fill`), in cell coordinates (i, j), within the window.
pub fn contour_segments(v: &[f64], ncols: usize, win: Window, level: f64, fill: f64) -> Vec<Segment> {
    contour_levels(v, ncols, win, &[level], fill).pop().unwrap_or_default()
}

/// [`contour_segments`] of several ascending `levels` in one pass over the
/// window: each cell is cut only by the levels between its lowest and highest
/// corner (the same segments, in the same order, as one pass per level).
pub fn contour_levels(v: &[f64], ncols: usize, win: Window, levels: &[f64], fill: f64) -> Vec<Vec<Segment>> {
    debug_assert!(levels.windows(2).all(|w| w[0] < w[1]), "levels ascending");
    let at = |i: usize, j: usize| {
        let x = v[j * ncols + i];
        if x.is_finite() {
            x
        } else {
            fill
        }
    };
    // bands of rows in parallel, their segments joined in row order (the same order as one pass)
    let rows: Vec<usize> = (win.j0..win.j1).collect();
    let parts: Vec<Vec<Vec<Segment>>> = rows.par_chunks(32).map(|js| band_levels(&at, js, win, levels)).collect();
    let mut segs: Vec<Vec<Segment>> = vec![vec![]; levels.len()];
    for part in parts {
        for (s, p) in segs.iter_mut().zip(part) {
            s.extend(p);
        }
    }
    segs
}

/// The segments of `levels` in the cells of rows `js` of `win` ([`contour_levels`]).
fn band_levels(at: &(impl Fn(usize, usize) -> f64 + Sync), js: &[usize], win: Window, levels: &[f64]) -> Vec<Vec<Segment>> {
    let mut segs = vec![vec![]; levels.len()];
    for &j in js {
        for i in win.i0..win.i1 {
            // corners counter-clockwise from the lower left
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let val = c.map(|(a, b)| at(a, b));
            // a level L cuts the cell only if some corner is >= L and some is not: lo < L <= hi
            // (NaN corners, i.e. nodata with a NaN fill, cut nothing: min / max skip them)
            let lo = val.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            let hi = val.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
            let first = levels.partition_point(|&l| l <= lo);
            for (q, &level) in levels.iter().enumerate().skip(first) {
                if level > hi {
                    break;
                }
                cell_segments(c, val, level, &mut segs[q]);
            }
        }
    }
    segs
}

/// The segments of `level` in one cell with corners `c` and values `val`
/// (an edge with a NaN end is not cut: contours stop at nodata).
fn cell_segments(c: [(usize, usize); 4], val: [f64; 4], level: f64, segs: &mut Vec<Segment>) {
    let mut pts = [(0.0, 0.0); 4];
    let mut np = 0;
    for e in 0..4 {
        let (a, b) = (e, (e + 1) % 4);
        let (va, vb) = (val[a], val[b]);
        if !va.is_nan() && !vb.is_nan() && (va >= level) != (vb >= level) {
            let t = (level - va) / (vb - va);
            let (pa, pb) = (c[a], c[b]);
            pts[np] = (
                pa.0 as f64 + t * (pb.0 as f64 - pa.0 as f64),
                pa.1 as f64 + t * (pb.1 as f64 - pa.1 as f64),
            );
            np += 1;
        }
    }
    match np {
        2 => segs.push((pts[0], pts[1])),
        4 => {
            // saddle: pair by the centre value
            let centre = val.iter().sum::<f64>() / 4.0;
            if (centre >= level) == (val[0] >= level) {
                segs.push((pts[0], pts[3]));
                segs.push((pts[1], pts[2]));
            } else {
                segs.push((pts[0], pts[1]));
                segs.push((pts[2], pts[3]));
            }
        }
        _ => {}
    }
}

/// A window of DEM cells, inclusive: columns i0..=i1, rows j0..=j1 (row 0 south).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// first column
    pub i0: usize,
    /// last column
    pub i1: usize,
    /// first row (south)
    pub j0: usize,
    /// last row (north)
    pub j1: usize,
}

impl Window {
    /// Bounding box of the cells where `mark` holds, plus a margin of 12 %
    /// and 6 cells, clipped to the grid; the whole grid when none does.
    pub fn around(ncols: usize, nrows: usize, mark: impl Fn(usize) -> bool) -> Window {
        let (mut i0, mut i1, mut j0, mut j1) = (usize::MAX, 0, usize::MAX, 0);
        for j in 0..nrows {
            for i in 0..ncols {
                if mark(j * ncols + i) {
                    i0 = i0.min(i);
                    i1 = i1.max(i);
                    j0 = j0.min(j);
                    j1 = j1.max(j);
                }
            }
        }
        if i0 == usize::MAX {
            return Window {
                i0: 0,
                i1: ncols - 1,
                j0: 0,
                j1: nrows - 1,
            };
        }
        let mi = ((i1 - i0) as f64 * 0.12) as usize + 6;
        let mj = ((j1 - j0) as f64 * 0.12) as usize + 6;
        Window {
            i0: i0.saturating_sub(mi),
            i1: (i1 + mi).min(ncols - 1),
            j0: j0.saturating_sub(mj),
            j1: (j1 + mj).min(nrows - 1),
        }
    }
    /// Columns in the window.
    pub fn ncols(&self) -> usize {
        self.i1 - self.i0 + 1
    }
    /// Rows in the window.
    pub fn nrows(&self) -> usize {
        self.j1 - self.j0 + 1
    }
}

/// An outline to draw over the map.
pub struct Outline<'a> {
    /// polygons to outline (world coordinates)
    pub polygons: &'a [MultiPolygon<f64>],
    /// open lines (world x, y), e.g. dam crowns
    pub lines: &'a [Vec<[f64; 2]>],
    /// line colour
    pub color: Rgb,
    /// line width \[px\]
    pub width: f64,
    /// dash pattern (on, off) \[px\]; None = solid
    pub dash: Option<(f64, f64)>,
    /// legend text
    pub label: &'a str,
}

/// One map: which values, how coloured, what labels.
pub struct MapSpec<'a> {
    /// per DEM cell, NaN where the flow never was
    pub values: &'a [f64],
    /// colour map of the values
    pub gradient: colorous::Gradient,
    /// part of the gradient used (avoids near-white ends)
    pub gradient_range: (f64, f64),
    /// title inside the picture, e.g. "peak pressure ppr"
    pub title: &'a str,
    /// unit for the colour bar, e.g. "kPa"
    pub unit: &'a str,
    /// a contour of the values (level, label), e.g. (1.0, "1 kPa")
    pub contour: Option<(f64, &'a str)>,
}

/// A "nice" upper bound of a colour scale and its tick step (5 ticks or fewer).
pub fn nice_scale(max: f64) -> (f64, f64) {
    if !(max.is_finite() && max > 0.0) {
        return (1.0, 0.2);
    }
    let raw = max / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * p);
    ((max / step - 1e-9).ceil().max(1.0) * step, step)
}

/// Format a tick value with as many decimals as `step` needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let dec = (0..5usize)
        .find(|&d| {
            let x = step * 10f64.powi(d as i32);
            (x - x.round()).abs() < 1e-6 * x.abs().max(1.0)
        })
        .unwrap_or(4);
    format!("{v:.dec$}")
}

/// A round length (1, 2 or 5 x 10^k) of at most `target`.
pub fn round_length(target: f64) -> f64 {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0].iter().map(|m| m * p).find(|l| *l <= target).unwrap_or(p)
}

/// Opacity of the field's colours over the hillshade.
#[cfg(test)]
mod tests;
