//! One map of the report: a peak field in colour over the hillshade of the DEM, elevation
//! contours, the field's own contour, outlines, a colour bar, a scale bar and a legend
//! ([`render_map`]). The parts that do not depend on the field (the hillshade under each
//! pixel, the elevation contours, the outlines) are drawn once per window ([`MapBase`]) and
//! shared by the maps of one simulation ([`render_map_on`]): the same pixels as drawing them on
//! each map, as every drawing operation is an opaque overwrite applied in the same order.

use crate::render::{
    contour_levels, contour_segments, line_pixels, nice_scale, round_length, text_width, tick_label, Image, MapSpec, Outline, Rgb, Window,
};
use lawine_io::Raster;
use rayon::prelude::*;

const FIELD_OPACITY: f64 = 0.82;

/// The field's colour channel `k` over the hillshade's `b` with [`FIELD_OPACITY`], rounded,
/// for every pair (index `256 k + b`): made once, the same expression per pixel as before (a
/// `round` per channel was a library call).
fn colour_blend() -> &'static [u8] {
    static BLEND: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BLEND.get_or_init(|| {
        let a = FIELD_OPACITY;
        (0..256 * 256)
            .map(|kb| (a * (kb / 256) as f64 + (1.0 - a) * (kb % 256) as f64).round() as u8)
            .collect()
    })
}

const MAP_MAX_W: f64 = 900.0;
const MAP_MAX_H: f64 = 560.0;
const TOP: i64 = 30;
const INK: Rgb = [20, 20, 20];

/// What the maps of one window share (the hillshade under each pixel, the elevation contours,
/// the outlines), drawn once ([`MapBase::new`]) for the maps that [`render_map_on`] draws over
/// it.
pub struct MapBase<'a> {
    dem: &'a Raster<f64>,
    win: Window,
    outlines: &'a [Outline<'a>],
    /// pixels per cell
    f: f64,
    /// the map area's width and height \[px\]
    mw: i64,
    mh: i64,
    /// the cell column of each pixel column and the cell row of each pixel row
    cols: Vec<usize>,
    rows: Vec<usize>,
    /// the grey of the hillshade under each pixel of the map area, row by row (255 where the
    /// DEM has no value: white)
    grey: Vec<u8>,
    /// the pixels (x, y, colour) that the elevation contours set, and those the outlines set
    /// (each pixel once, with the colour drawn last)
    contours: Vec<(i64, i64, Rgb)>,
    outline_px: Vec<(i64, i64, Rgb)>,
}

/// The map area's left edge in the image \[px\].
const LEFT: i64 = 10;

impl<'a> MapBase<'a> {
    /// The shared layers of the maps of `dem` (hillshade `hs`) in `win` with `outlines`.
    pub fn new(dem: &'a Raster<f64>, hs: &[f64], win: Window, outlines: &'a [Outline<'a>]) -> MapBase<'a> {
        let g = &dem.geom;
        let nc = g.ncols;
        let f = (MAP_MAX_W / win.ncols() as f64).min(MAP_MAX_H / win.nrows() as f64).min(12.0);
        let mw = (win.ncols() as f64 * f).round() as i64;
        let mh = (win.nrows() as f64 * f).round() as i64;
        let us: Vec<f64> = (0..mw).map(|px| win.i0 as f64 - 0.5 + (px as f64 + 0.5) / f).collect();
        let cols: Vec<usize> = us.iter().map(|&u| (u.round().max(0.0) as usize).min(nc - 1)).collect();
        let vs: Vec<f64> = (0..mh).map(|py| win.j1 as f64 + 0.5 - (py as f64 + 0.5) / f).collect();
        let rows: Vec<usize> = vs.iter().map(|&v| (v.round().max(0.0) as usize).min(g.nrows - 1)).collect();
        let mut grey = vec![255u8; (mw * mh) as usize];
        if mw > 0 {
            grey.par_chunks_mut(mw as usize).enumerate().for_each(|(py, row)| {
                let (v, j) = (vs[py], rows[py]);
                for (px, s) in row.iter_mut().enumerate() {
                    let shade = if dem.data[j * nc + cols[px]].is_finite() {
                        bilinear(hs, nc, g.nrows, us[px], v)
                    } else {
                        f64::NAN
                    };
                    if shade.is_finite() {
                        *s = (105.0 + 150.0 * shade).clamp(0.0, 255.0) as u8;
                    }
                }
            });
        }
        let mut base = MapBase {
            dem,
            win,
            outlines,
            f,
            mw,
            mh,
            cols,
            rows,
            grey,
            contours: vec![],
            outline_px: vec![],
        };
        let mut layer = Layer::new(mw, mh);
        base.draw_elevation_contours(&mut layer);
        base.contours = layer.take();
        base.draw_outlines(&mut layer);
        base.outline_px = layer.take();
        base
    }

    /// Cell coordinates (continuous, cell centres at integers) -> pixel.
    fn to_px(&self, u: f64, v: f64) -> (f64, f64) {
        (
            LEFT as f64 + (u - (self.win.i0 as f64 - 0.5)) * self.f,
            TOP as f64 + ((self.win.j1 as f64 + 0.5) - v) * self.f,
        )
    }

    /// The map area: the lines' clip.
    fn clip(&self) -> (i64, i64, i64, i64) {
        (LEFT, TOP, LEFT + self.mw, TOP + self.mh)
    }

    /// Elevation contours every `dz` metres (thick every fifth).
    fn draw_elevation_contours(&self, layer: &mut Layer) {
        let (win, dem) = (self.win, self.dem);
        let nc = dem.geom.ncols;
        let zs = (win.j0..=win.j1)
            .flat_map(|j| (win.i0..=win.i1).map(move |i| dem.data[j * nc + i]))
            .filter(|z| z.is_finite());
        let (zmin, zmax) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
        if zmax <= zmin {
            return;
        }
        let (_, dz) = nice_scale((zmax - zmin) / 3.0);
        let mut levels = vec![];
        let mut level = (zmin / dz).ceil() * dz;
        while level <= zmax {
            levels.push(level);
            level += dz;
        }
        for (level, segs) in levels.iter().zip(contour_levels(&dem.data, nc, win, &levels, f64::NAN)) {
            let thick = ((level / dz).round() as i64) % 5 == 0;
            let col = if thick { [95, 95, 95] } else { [135, 135, 135] };
            for (a, b) in segs {
                let mut ph = 0.0;
                let (a, b) = (self.to_px(a.0, a.1), self.to_px(b.0, b.1));
                line_pixels(a, b, if thick { 1.4 } else { 0.8 }, None, self.clip(), &mut ph, |x, y| {
                    layer.set(x, y, col)
                });
            }
        }
    }

    /// The outlines (release, ENT, RES, secondary release areas, dams).
    fn draw_outlines(&self, layer: &mut Layer) {
        let g = &self.dem.geom;
        let (xll, yll, csz) = (g.xll, g.yll, g.csz);
        let mut draw = |pts: &mut dyn Iterator<Item = (f64, f64)>, o: &Outline| {
            let mut ph = 0.0;
            let mut last: Option<(f64, f64)> = None;
            for p in pts {
                let p = self.to_px((p.0 - xll) / csz, (p.1 - yll) / csz);
                if let Some(a) = last {
                    line_pixels(a, p, o.width, o.dash, self.clip(), &mut ph, |x, y| layer.set(x, y, o.color));
                }
                last = Some(p);
            }
        };
        for o in self.outlines {
            for mp in o.polygons {
                for poly in &mp.0 {
                    for ring in std::iter::once(poly.exterior()).chain(poly.interiors()) {
                        draw(&mut ring.0.iter().map(|c| (c.x, c.y)), o);
                    }
                }
            }
            for line in o.lines {
                draw(&mut line.iter().map(|c| (c[0], c[1])), o);
            }
        }
    }
}

/// The pixels a set of lines sets inside the map area, each with the colour drawn last.
struct Layer {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    px: Vec<Option<Rgb>>,
}

impl Layer {
    fn new(mw: i64, mh: i64) -> Layer {
        Layer {
            x0: LEFT,
            y0: TOP,
            w: mw,
            h: mh,
            px: vec![None; (mw.max(0) * mh.max(0)) as usize],
        }
    }

    /// Pixel (x, y) of the image set to `c` (the lines' clip keeps them in the map area).
    fn set(&mut self, x: i64, y: i64, c: Rgb) {
        let (dx, dy) = (x - self.x0, y - self.y0);
        if (0..self.w).contains(&dx) && (0..self.h).contains(&dy) {
            self.px[(dy * self.w + dx) as usize] = Some(c);
        }
    }

    /// The pixels set so far (x, y, colour), row by row; the layer emptied.
    fn take(&mut self) -> Vec<(i64, i64, Rgb)> {
        let mut out = vec![];
        for (k, p) in self.px.iter_mut().enumerate() {
            if let Some(c) = p.take() {
                let k = k as i64;
                out.push((self.x0 + k % self.w, self.y0 + k / self.w, c));
            }
        }
        out
    }
}

/// Render one map of `spec` over the hillshade `hs` of `dem` in `win`.
pub fn render_map(dem: &Raster<f64>, hs: &[f64], win: Window, spec: &MapSpec, outlines: &[Outline]) -> Image {
    render_map_on(&MapBase::new(dem, hs, win, outlines), spec)
}

/// Render one map of `spec` over the shared layers `base` (the same pixels as [`render_map`]
/// with the base's DEM, hillshade, window and outlines).
pub fn render_map_on(base: &MapBase, spec: &MapSpec) -> Image {
    let (dem, win, outlines) = (base.dem, base.win, base.outlines);
    let g = &dem.geom;
    let nc = g.ncols;
    let (f, mw, mh) = (base.f, base.mw, base.mh);
    let bar_h = mh.max(180);
    let left = LEFT;
    let right_w = 150i64;
    // the colour bar sits right of the map, or right of the title when that is wider
    let bar_left = left + mw.max(text_width(spec.title, 2) + 8);
    let w = bar_left + right_w;
    let bottom_h = 30 + LEGEND_ROW * legend_rows(w, left, win, g.csz, f, spec, outlines);
    let h = TOP + bar_h + bottom_h;
    let mut img = Image::new(w as usize, h as usize, [255, 255, 255]);
    let vmax_data = spec.values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
    let (vmax, step) = nice_scale(vmax_data);
    let (g0, g1) = spec.gradient_range;
    let colour = |v: f64| -> Rgb {
        let t = (v / vmax).clamp(0.0, 1.0);
        let c = spec.gradient.eval_continuous(g0 + (g1 - g0) * t);
        [c.r, c.g, c.b]
    };
    let clip = base.clip();
    // the colour of each cell of the window once (a pixel row crosses each cell for `f` pixels
    // and `f` pixel rows share a cell row: the gradient's spline was most of the drawing); the
    // pixels' cells outside it, if rounding gives one, are coloured on the spot
    let (wi, wj) = (win.i1 + 1 - win.i0, win.j1 + 1 - win.j0);
    let mut cell_rgb: Vec<Rgb> = vec![[0; 3]; wi * wj];
    cell_rgb.par_chunks_mut(wi).enumerate().for_each(|(dj, row)| {
        let c0 = (win.j0 + dj) * nc + win.i0;
        for (di, k) in row.iter_mut().enumerate() {
            let val = spec.values[c0 + di];
            if val.is_finite() {
                *k = colour(val);
            }
        }
    });
    let colour_of = |i: usize, j: usize, val: f64| -> Rgb {
        if (win.i0..=win.i1).contains(&i) && (win.j0..=win.j1).contains(&j) {
            cell_rgb[(j - win.j0) * wi + (i - win.i0)]
        } else {
            colour(val)
        }
    };
    let blend = colour_blend();
    // field over the hillshade's grey, rows in parallel (the report's maps are drawn side by
    // side too, but there are three of them for two or more threads)
    let wu = w as usize;
    img.px[TOP as usize * wu..(TOP + mh) as usize * wu]
        .par_chunks_mut(wu)
        .enumerate()
        .for_each(|(py, row)| {
            let j = base.rows[py];
            let greys = &base.grey[py * mw as usize..(py + 1) * mw as usize];
            for (px, (&i, &s)) in base.cols.iter().zip(greys).enumerate() {
                let val = spec.values[j * nc + i];
                row[(left + px as i64) as usize] = if val.is_finite() {
                    let k = colour_of(i, j, val);
                    [0, 1, 2].map(|q| blend[k[q] as usize * 256 + s as usize])
                } else {
                    [s, s, s]
                };
            }
        });
    // elevation contours
    for &(x, y, c) in &base.contours {
        img.set(x, y, c);
    }
    // contour of the field
    if let Some((level, _)) = spec.contour {
        for (a, b) in contour_segments(spec.values, nc, win, level, 0.0) {
            let mut ph = 0.0;
            img.line(
                base.to_px(a.0, a.1),
                base.to_px(b.0, b.1),
                [255, 255, 255],
                2.2,
                None,
                clip,
                &mut ph,
            );
        }
    }
    // outlines
    for &(x, y, c) in &base.outline_px {
        img.set(x, y, c);
    }
    // frame
    for (a, b) in [((0, 0), (mw, 0)), ((mw, 0), (mw, mh)), ((mw, mh), (0, mh)), ((0, mh), (0, 0))] {
        let mut ph = 0.0;
        let p = |q: (i64, i64)| {
            (
                (left + q.0) as f64 - 0.5 * (q.0 == mw) as i64 as f64,
                (TOP + q.1) as f64 - 0.5 * (q.1 == mh) as i64 as f64,
            )
        };
        img.line(p(a), p(b), INK, 1.0, None, (0, 0, w, h), &mut ph);
    }
    // title
    img.text(left, 8, spec.title, INK, 2);
    // colour bar
    let bx = bar_left + 18;
    let by = TOP;
    let bw = 18;
    for y in 0..bar_h {
        let t = 1.0 - (y as f64 + 0.5) / bar_h as f64;
        let c = colour(t * vmax);
        img.fill_rect(bx, by + y, bw, 1, c);
    }
    for (a, b) in [
        ((bx, by), (bx + bw, by)),
        ((bx + bw, by), (bx + bw, by + bar_h)),
        ((bx + bw, by + bar_h), (bx, by + bar_h)),
        ((bx, by + bar_h), (bx, by)),
    ] {
        let mut ph = 0.0;
        img.line(
            (a.0 as f64, a.1 as f64),
            (b.0 as f64, b.1 as f64),
            INK,
            1.0,
            None,
            (0, 0, w, h),
            &mut ph,
        );
    }
    let nt = (vmax / step).round() as i64;
    for k in 0..=nt {
        let v = k as f64 * step;
        let y = by + bar_h - ((v / vmax) * bar_h as f64).round() as i64;
        img.fill_rect(bx + bw, y, 5, 1, INK);
        img.text(bx + bw + 8, (y - 7).clamp(by - 2, by + bar_h - 12), &tick_label(v, step), INK, 2);
    }
    img.text(bx, 8, spec.unit, INK, 2);
    // legend: scale bar, contour and outlines, wrapped into rows (see `legend`)
    let csz = g.csz;
    let (scale_label, _) = scale_bar(win, csz, f);
    let mut lx = left + legend_scale_width(&scale_label, win, csz, f) + 28;
    let mut ly = TOP + bar_h + 18;
    {
        let len_m = round_length(win.ncols() as f64 * csz / 4.0);
        let lpx = (len_m / csz * f).round() as i64;
        img.fill_rect(left, ly + 4, lpx, 4, INK);
        img.fill_rect(left, ly, 2, 12, INK);
        img.fill_rect(left + lpx - 2, ly, 2, 12, INK);
        img.text(left + lpx + 8, ly - 1, &scale_label, INK, 2);
    }
    for item in legend_items(spec, outlines) {
        let iw = 38 + text_width(item.label, 2);
        if lx + iw > w - 16 {
            lx = left;
            ly += LEGEND_ROW;
        }
        let mut ph = 0.0;
        if item.halo {
            img.fill_rect(lx - 2, ly - 2, 34, 16, [150, 150, 150]);
        }
        img.line(
            (lx as f64, ly as f64 + 6.0),
            (lx as f64 + 30.0, ly as f64 + 6.0),
            item.color,
            item.width,
            item.dash,
            (0, 0, w, h),
            &mut ph,
        );
        img.text(lx + 38, ly - 1, item.label, INK, 2);
        lx += iw + 26;
    }
    img
}

const LEGEND_ROW: i64 = 24;

struct LegendItem<'a> {
    label: &'a str,
    color: Rgb,
    width: f64,
    dash: Option<(f64, f64)>,
    halo: bool,
}

fn legend_items<'a>(spec: &'a MapSpec, outlines: &'a [Outline]) -> Vec<LegendItem<'a>> {
    let mut v = vec![];
    if let Some((_, label)) = spec.contour {
        v.push(LegendItem {
            label,
            color: [255, 255, 255],
            width: 2.2,
            dash: None,
            halo: true,
        });
    }
    for o in outlines.iter().filter(|o| !o.polygons.is_empty() || !o.lines.is_empty()) {
        v.push(LegendItem {
            label: o.label,
            color: o.color,
            width: o.width,
            dash: o.dash,
            halo: false,
        });
    }
    v
}

/// The scale bar's label and length in pixels.
fn scale_bar(win: Window, csz: f64, f: f64) -> (String, i64) {
    let len_m = round_length(win.ncols() as f64 * csz / 4.0);
    let label = if len_m >= 1000.0 {
        format!("{} km", len_m / 1000.0)
    } else {
        format!("{len_m} m")
    };
    (label, (len_m / csz * f).round() as i64)
}

fn legend_scale_width(label: &str, win: Window, csz: f64, f: f64) -> i64 {
    scale_bar(win, csz, f).1 + 8 + text_width(label, 2)
}

/// Rows the legend needs in an image `w` pixels wide.
fn legend_rows(w: i64, left: i64, win: Window, csz: f64, f: f64, spec: &MapSpec, outlines: &[Outline]) -> i64 {
    let (label, _) = scale_bar(win, csz, f);
    let mut lx = left + legend_scale_width(&label, win, csz, f) + 28;
    let mut rows = 1;
    for item in legend_items(spec, outlines) {
        let iw = 38 + text_width(item.label, 2);
        if lx + iw > w - 16 {
            lx = left;
            rows += 1;
        }
        lx += iw + 26;
    }
    rows
}

fn bilinear(v: &[f64], nc: usize, nr: usize, u: f64, w: f64) -> f64 {
    let u = u.clamp(0.0, (nc - 1) as f64);
    let w = w.clamp(0.0, (nr - 1) as f64);
    let (i, j) = (
        (u.floor() as usize).min(nc.saturating_sub(2)),
        (w.floor() as usize).min(nr.saturating_sub(2)),
    );
    let (a, b) = (u - i as f64, w - j as f64);
    let at = |i: usize, j: usize| v[(j.min(nr - 1)) * nc + i.min(nc - 1)];
    (1.0 - a) * (1.0 - b) * at(i, j) + a * (1.0 - b) * at(i + 1, j) + (1.0 - a) * b * at(i, j + 1) + a * b * at(i + 1, j + 1)
}

#[cfg(test)]
mod tests;
