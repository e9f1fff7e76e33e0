//! The transport part of a cloud sub-step (docs/model.md §7.3): MUSCL reconstruction with the
//! minmod limiter of `h`, `η = h + b`, `Δρ`, `u`, `v`, the face fluxes of [`crate::riemann`]
//! in x and y, and the update of one forward-Euler stage over the active window, with the
//! centred bed-slope term of the second-order hydrostatic reconstruction. Two such stages make
//! the SSP-RK2 (Heun) step of [`crate::cloud`].
//!
//! Rows run in parallel; every cell's arithmetic is the same whatever the thread count, and the
//! sums are per row, added in row order: the results do not depend on the threads.

use crate::grid::CloudGrid;
use crate::riemann::{face_flux, FaceFlux, FaceState, Mixture};
use rayon::prelude::*;

/// Conserved variables of a cell: mixture mass M \[kg/m²\], snow S \[kg/m²\], momentum
/// (Px, Py) \[kg/(m s)\].
pub type Cell = [f64; 4];

/// Primitive variables of a cell: h \[m\], η = h + b \[m\], Δρ \[kg/m³\], u, v \[m/s\].
pub type Prim = [f64; 5];

/// Heights below this are dry in the reconstruction \[m\] (the dry rule empties cells far above it).
pub const H_DRY: f64 = 1e-9;

/// The part of the grid a sub-step updates: cells `[i0, i1) x [j0, j1)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Window {
    /// first column
    pub i0: usize,
    /// one past the last column
    pub i1: usize,
    /// first row
    pub j0: usize,
    /// one past the last row
    pub j1: usize,
}

impl Window {
    /// Columns.
    pub fn width(&self) -> usize {
        self.i1 - self.i0
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.j1 - self.j0
    }
    /// True when it holds no cell.
    pub fn is_empty(&self) -> bool {
        self.i1 <= self.i0 || self.j1 <= self.j0
    }
    /// The window grown by `n` cells on every side, clipped to an `nx` x `ny` grid.
    pub fn grown(&self, n: usize, nx: usize, ny: usize) -> Window {
        Window {
            i0: self.i0.saturating_sub(n),
            i1: (self.i1 + n).min(nx),
            j0: self.j0.saturating_sub(n),
            j1: (self.j1 + n).min(ny),
        }
    }
    /// The smallest window holding both.
    pub fn union(&self, o: &Window) -> Window {
        if self.is_empty() {
            return *o;
        }
        if o.is_empty() {
            return *self;
        }
        Window {
            i0: self.i0.min(o.i0),
            i1: self.i1.max(o.i1),
            j0: self.j0.min(o.j0),
            j1: self.j1.max(o.j1),
        }
    }
}

/// Primitive variables of a conserved state.
#[inline]
pub fn primitive(mx: &Mixture, rho_i: f64, c: &Cell, b: f64) -> Prim {
    let [m, s, px, py] = *c;
    let h = (m - s) / mx.rho_a + s / rho_i;
    if h <= H_DRY || m <= 0.0 {
        return [0.0, b, 0.0, 0.0, 0.0];
    }
    let inv = 1.0 / m;
    [h, h + b, (s * mx.k / h).max(0.0), px * inv, py * inv]
}

#[inline]
fn minmod(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else if a.abs() < b.abs() {
        a
    } else {
        b
    }
}

/// Limited slopes (differences over one cell) of a cell's primitives from its two neighbours
/// along one axis (None = no neighbour: the grid border).
#[inline]
fn slopes(c: &Prim, lo: Option<&Prim>, hi: Option<&Prim>) -> Prim {
    if c[0] <= 0.0 {
        return [0.0; 5];
    }
    let mut s = [0.0; 5];
    let d = |n: Option<&Prim>, q: usize, sign: f64| -> f64 {
        match n {
            None => 0.0,
            // velocity and density of a dry neighbour are not data: no slope from that side
            Some(n) if q >= 2 && n[0] <= 0.0 => 0.0,
            Some(n) => sign * (n[q] - c[q]),
        }
    };
    for q in 0..5 {
        s[q] = minmod(d(lo, q, -1.0), d(hi, q, 1.0));
    }
    s
}

/// The state at the face of a cell at `side` = -0.5 (low) or +0.5 (high), normal velocity
/// component `n` (3 = u for x-faces, 4 = v for y-faces).
#[inline]
fn face(p: &Prim, s: &Prim, side: f64, n: usize) -> FaceState {
    let t = 7 - n;
    FaceState {
        h: (p[0] + side * s[0]).max(0.0),
        eta: p[1] + side * s[1],
        drho: (p[2] + side * s[2]).max(0.0),
        un: p[n] + side * s[n],
        ut: p[t] + side * s[t],
    }
}

/// Scratch arrays of one stage over the window (kept between sub-steps).
#[derive(Default)]
pub struct Scratch {
    /// primitives over the window and a ring of one cell, row-major, (w + 2) x (h + 2)
    prim: Vec<Prim>,
    /// slopes in x and y per window cell
    sx: Vec<Prim>,
    sy: Vec<Prim>,
    /// x-faces: (w + 1) per window row; y-faces: w per face row, h + 1 rows
    fx: Vec<FaceFlux>,
    fy: Vec<FaceFlux>,
    /// border outflow per window row
    losses: Vec<(f64, f64)>,
}

impl Scratch {
    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.prim.capacity() + self.sx.capacity() + self.sy.capacity()) * std::mem::size_of::<Prim>()
            + (self.fx.capacity() + self.fy.capacity()) * std::mem::size_of::<FaceFlux>()
    }
}

/// What a stage's fluxes carry out through the grid border, `dt` times the outflow summed over
/// the border faces: (mixture kg, snow kg).
pub type BorderLoss = (f64, f64);

/// The columns of each window row a stage works on, window-relative `[lo, hi)`: the wet cells
/// of the nine rows around it grown by [`SPAN_MARGIN`] columns (empty: `lo >= hi`). A cell
/// outside its row's span is dry and stays dry for the sub-step (a front moves at most two
/// cells in the two stages), so its fluxes are zero and it is skipped.
pub type Spans = [(usize, usize)];

/// Rows and columns of margin around the wet cells of a span (two cells a front can move in a
/// sub-step, one the reconstruction reads, one to spare).
pub const SPAN_MARGIN: usize = 4;

/// The hull of the spans of window rows `a..=b` (clipped to the window's rows).
#[inline]
fn hull(spans: &Spans, a: i64, b: i64) -> (usize, usize) {
    let (mut lo, mut hi) = (usize::MAX, 0);
    for r in a.max(0)..=b.min(spans.len() as i64 - 1) {
        let (l, h) = spans[r as usize];
        if l < h {
            lo = lo.min(l);
            hi = hi.max(h);
        }
    }
    (lo, hi)
}

/// One forward-Euler stage over the window: `dst = base_weight * base + (1 - base_weight) *
/// (src + dt L(src))`, cell by cell inside the window's row spans (cells outside are dry and
/// untouched). `base` is read only where `base_weight > 0` (the last stage of SSP-RK2,
/// `base = U^n`, weight ½); `src` and `dst` may not alias, `base` and `dst` may. Every value a
/// stage reads was written by it: the scratch arrays outside the spans are never read.
pub fn stage(
    grid: &CloudGrid,
    mx: &Mixture,
    rho_i: f64,
    w: Window,
    spans: &Spans,
    src: &[Cell],
    dst: &mut [Cell],
    base_weight: f64,
    dt: f64,
    sc: &mut Scratch,
) -> BorderLoss {
    let (nx, ny) = (grid.nx, grid.ny);
    let (ww, wh) = (w.width(), w.height());
    debug_assert_eq!(spans.len(), wh);
    let pw = ww + 2;
    let in_span = |wj: usize, wi: usize| {
        let (l, h) = spans[wj];
        wi >= l && wi < h
    };
    // 1: primitives over the spans of the row and its two neighbours, grown by one column
    // (prim row rj is window row rj - 1; the ring outside the grid is dry)
    sc.prim.resize(pw * (wh + 2), [0.0; 5]);
    sc.prim.par_chunks_mut(pw).enumerate().for_each(|(rj, row)| {
        let wj = rj as i64 - 1;
        let (lo, hi) = hull(spans, wj - 1, wj + 1);
        if lo >= hi {
            return;
        }
        let j = w.j0 as i64 + wj;
        // prim column ri is window column ri - 1
        for ri in lo..(hi + 2).min(pw) {
            let i = w.i0 as i64 + ri as i64 - 1;
            row[ri] = if i < 0 || j < 0 || i >= nx as i64 || j >= ny as i64 {
                [0.0; 5]
            } else {
                let k = j as usize * nx + i as usize;
                primitive(mx, rho_i, &src[k], grid.b[k])
            };
        }
    });
    // 2: limited slopes per cell of a span
    sc.sx.resize(ww * wh, [0.0; 5]);
    sc.sy.resize(ww * wh, [0.0; 5]);
    let prim = &sc.prim;
    sc.sx
        .par_chunks_mut(ww)
        .zip(sc.sy.par_chunks_mut(ww))
        .enumerate()
        .for_each(|(wj, (rx, ry))| {
            let j = w.j0 + wj;
            let (lo, hi) = spans[wj];
            for wi in lo..hi {
                let i = w.i0 + wi;
                let q = (wj + 1) * pw + wi + 1;
                let c = &prim[q];
                rx[wi] = slopes(c, (i > 0).then(|| &prim[q - 1]), (i + 1 < nx).then(|| &prim[q + 1]));
                ry[wi] = slopes(c, (j > 0).then(|| &prim[q - pw]), (j + 1 < ny).then(|| &prim[q + pw]));
            }
        });
    const FLAT: Prim = [0.0; 5];
    // 3: face fluxes. x-faces of window row wj: face f between columns i0+f-1 and i0+f, for
    // the faces of the span's cells
    sc.fx.resize((ww + 1) * wh, FaceFlux::default());
    sc.fy.resize(ww * (wh + 1), FaceFlux::default());
    let (sx, sy) = (&sc.sx, &sc.sy);
    let ge = &grid.ge;
    sc.fx.par_chunks_mut(ww + 1).enumerate().for_each(|(wj, row)| {
        let j = w.j0 + wj;
        let (lo, hi) = spans[wj];
        if lo >= hi {
            return;
        }
        let slope = |wi: usize| if in_span(wj, wi) { &sx[wj * ww + wi] } else { &FLAT };
        for f in lo..=hi {
            let i = w.i0 + f; // the cell right of the face
            let (left, right) = (f.checked_sub(1), (f < ww).then_some(f));
            row[f] = match (left, right) {
                (Some(l), Some(r)) => {
                    let (pl, pr) = (&prim[(wj + 1) * pw + l + 1], &prim[(wj + 1) * pw + r + 1]);
                    let fl = face(pl, slope(l), 0.5, 3);
                    let fr = face(pr, slope(r), -0.5, 3);
                    face_flux(mx, &fl, &fr, ge[j * nx + i - 1], ge[j * nx + i])
                }
                // the grid's west border: an open outflow (the ghost mirrors the face state,
                // with no inflow)
                (None, Some(r)) if w.i0 == 0 => {
                    let pr = &prim[(wj + 1) * pw + r + 1];
                    let fr = face(pr, slope(r), -0.5, 3);
                    let g = FaceState { un: fr.un.min(0.0), ..fr };
                    let k = j * nx + i;
                    face_flux(mx, &g, &g, ge[k], ge[k])
                }
                (Some(l), None) if w.i1 == nx => {
                    let pl = &prim[(wj + 1) * pw + l + 1];
                    let fl = face(pl, slope(l), 0.5, 3);
                    let g = FaceState { un: fl.un.max(0.0), ..fl };
                    let k = j * nx + i - 1;
                    face_flux(mx, &g, &g, ge[k], ge[k])
                }
                _ => FaceFlux::default(),
            };
        }
    });
    // y-faces of face row fj (between window rows fj - 1 and fj): the columns of both spans
    sc.fy.par_chunks_mut(ww).enumerate().for_each(|(fj, row)| {
        let (lo, hi) = hull(spans, fj as i64 - 1, fj as i64);
        if lo >= hi {
            return;
        }
        let j = w.j0 + fj; // the row above the face
        let (below, above) = (fj.checked_sub(1), (fj < wh).then_some(fj));
        let slope = |wj: usize, wi: usize| if in_span(wj, wi) { &sy[wj * ww + wi] } else { &FLAT };
        for wi in lo..hi {
            let i = w.i0 + wi;
            row[wi] = match (below, above) {
                (Some(l), Some(r)) => {
                    let (pl, pr) = (&prim[(l + 1) * pw + wi + 1], &prim[(r + 1) * pw + wi + 1]);
                    let fl = face(pl, slope(l, wi), 0.5, 4);
                    let fr = face(pr, slope(r, wi), -0.5, 4);
                    face_flux(mx, &fl, &fr, ge[(j - 1) * nx + i], ge[j * nx + i])
                }
                (None, Some(r)) if w.j0 == 0 => {
                    let pr = &prim[(r + 1) * pw + wi + 1];
                    let fr = face(pr, slope(r, wi), -0.5, 4);
                    let g = FaceState { un: fr.un.min(0.0), ..fr };
                    let k = j * nx + i;
                    face_flux(mx, &g, &g, ge[k], ge[k])
                }
                (Some(l), None) if w.j1 == ny => {
                    let pl = &prim[(l + 1) * pw + wi + 1];
                    let fl = face(pl, slope(l, wi), 0.5, 4);
                    let g = FaceState { un: fl.un.max(0.0), ..fl };
                    let k = (j - 1) * nx + i;
                    face_flux(mx, &g, &g, ge[k], ge[k])
                }
                _ => FaceFlux::default(),
            };
        }
    });
    // 4: the update, row by row over the spans; border losses per row, added in row order
    let (fx, fy) = (&sc.fx, &sc.fy);
    let r = dt / grid.dx;
    let rows = &mut dst[w.j0 * nx..w.j1 * nx];
    rows.par_chunks_mut(nx)
        .enumerate()
        .map(|(wj, drow)| {
            let j = w.j0 + wj;
            let (lo, hi) = spans[wj];
            if lo >= hi {
                return (0.0, 0.0);
            }
            for wi in lo..hi {
                let i = w.i0 + wi;
                let k = j * nx + i;
                let c = src[k];
                let (fw, fe) = (&fx[wj * (ww + 1) + wi], &fx[wj * (ww + 1) + wi + 1]);
                let (fs, fnn) = (&fy[wj * ww + wi], &fy[(wj + 1) * ww + wi]);
                let p = &prim[(wj + 1) * pw + wi + 1];
                let (ax, ay) = (&sx[wj * ww + wi], &sy[wj * ww + wi]);
                // centred bed-slope terms: -g_e (Δρ h)_mean (b_high - b_low) / dx per axis
                let g = ge[k];
                let (scx, scy) = if p[0] > 0.0 {
                    let dh_x = p[2] * p[0] + 0.25 * ax[2] * ax[0];
                    let dh_y = p[2] * p[0] + 0.25 * ay[2] * ay[0];
                    (-g * dh_x * (ax[1] - ax[0]), -g * dh_y * (ay[1] - ay[0]))
                } else {
                    (0.0, 0.0)
                };
                let new = [
                    c[0] - r * (fe.m - fw.m + fnn.m - fs.m),
                    c[1] - r * (fe.s - fw.s + fnn.s - fs.s),
                    c[2] - r * (fe.pn_left - fw.pn_right + fnn.pt - fs.pt) + r * scx,
                    c[3] - r * (fnn.pn_left - fs.pn_right + fe.pt - fw.pt) + r * scy,
                ];
                let d = &mut drow[i];
                if base_weight > 0.0 {
                    let b0 = *d;
                    for q in 0..4 {
                        d[q] = base_weight * b0[q] + (1.0 - base_weight) * new[q];
                    }
                } else {
                    *d = new;
                }
            }
            // outflow through the grid border in this row [kg per m of face per s]; the
            // border faces were computed where the span reaches the border
            let mut lm = 0.0;
            let mut ls = 0.0;
            if w.i0 == 0 && lo == 0 {
                let f = &fx[wj * (ww + 1)];
                lm -= f.m;
                ls -= f.s;
            }
            if w.i1 == nx && hi == ww {
                let f = &fx[wj * (ww + 1) + ww];
                lm += f.m;
                ls += f.s;
            }
            if wj == 0 && w.j0 == 0 {
                for wi in lo..hi {
                    lm -= fy[wi].m;
                    ls -= fy[wi].s;
                }
            }
            if wj + 1 == wh && w.j1 == ny {
                for wi in lo..hi {
                    lm += fy[wh * ww + wi].m;
                    ls += fy[wh * ww + wi].s;
                }
            }
            (lm, ls)
        })
        .collect_into_vec(&mut sc.losses);
    let (mut lm, mut ls) = (0.0, 0.0);
    for &(a, b) in &sc.losses {
        lm += a;
        ls += b;
    }
    // kg: per metre of face and second, times the face length and the stage's time step (the
    // caller weighs the stages: SSP-RK2 loses half of each)
    let scale = dt * grid.dx;
    (lm * scale, ls * scale)
}
