//! Particle -> mesh fields and peak fields (model.md §4.10). Work is
//! limited to the cells that hold mass (no whole-DEM work per step).
//!
//! The bilinear scatter runs in parallel without atomics and without
//! depending on the thread count: the particles (sorted by neighbour-grid
//! cell, row by row) are cut into bands of `BAND_ROWS` neighbour-grid rows;
//! the mesh rows a band writes to are known from its lowest and highest `y`,
//! and bands two apart never share a mesh row. So all even bands scatter at
//! once into disjoint slices of the grid, then all odd bands: each cell sums
//! its contributions in an order fixed by the particle order alone.
//!
//! Which cells hold mass is not listed cell by cell: each band returns the
//! box of cells its stencils reached, the boxes give a column span per mesh
//! row, and the finishing scans those spans (and the last step's, to clear
//! the cells the flow left) row by row.

use crate::awake::join_awake;
use crate::neighbours::{NeighbourGrid, SharedSlice};
use crate::particles::{Particles, ScatterCols};
use finish::{finish_run, CellRun, FinishCtx};
use lawine_terrain::Mesh;
use rayon::prelude::*;
use stencil_sums::add_stencil;

/// Neighbour-grid rows per scatter band: two kernel radii (with `r_k = csz` a band
/// touches 4 mesh rows, so bands two apart are disjoint).
const BAND_ROWS: usize = 2 * crate::neighbours::REACH;

/// Fewest particles for the parallel scatter (below, one thread scatters
/// them faster than two can be started).
const SCATTER_PAR_MIN: usize = 8192;

/// Whether the scatter's bands and the finishing of the cells stay on one thread: on two
/// threads whose cores do not share one last-level cache (`llc.rs`; unknown counts as not).
/// The solver runs the scatter beside the sort and the finishing beside the permutation,
/// each on the pool's other thread, so one core keeps the accumulators in its cache from the
/// scatter through the finishing to the next scatter. On two cores of two core complexes,
/// shared work moved their lines from one complex to the other in every step
/// (avaHelixChannel ent two threads: scatter 0.196 -> 0.167 s, field update 0.328 -> 0.317;
/// `lawine topo inclined` field update 0.175 -> 0.141); on two cores under one L3 the shared
/// finishing is faster (field update 1.121 -> 0.971 s and 0.200 -> 0.175; performance.md
/// round 22). With more threads the bands and rows are shared. `LAWINE_FIELDS_ON_ONE_CORE`
/// in the environment decides instead (`0`: shared, anything else: on one core), for
/// side-by-side timing. The schedule only: the same bits either way.
fn on_one_core() -> bool {
    static APART: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    rayon::current_num_threads() <= 2
        && *APART.get_or_init(|| match std::env::var_os("LAWINE_FIELDS_ON_ONE_CORE") {
            Some(v) => v != "0",
            None => crate::llc::shared() != Some(true),
        })
}

/// Fewest mesh rows per task when finishing on more than two threads (the finishing runs
/// beside the permutation of the particles, and rayon balances the two: the thread that
/// permuted takes the rows still left, so the pieces must be small enough to be left; with 48
/// rows a small flow's finishing was one piece, run alone while the other thread waited:
/// inclined terrain 0.079 -> 0.058 s finishing with 8 on two threads, performance.md round 21,
/// before the finishing stayed on one core there, [`on_one_core`]).
const FINISH_MIN_ROWS: usize = 8;

/// Rows per chunk of the finishing where two threads share it ([`Fields::finish_cells_beside`]).
const FINISH_CHUNK_ROWS: usize = 2;

/// `row(j)` for every row of `rows`, the finishing's own schedule: on this thread where
/// [`on_one_core`], else a rayon loop of at least [`FINISH_MIN_ROWS`] rows per task.
fn finish_rows(rows: std::ops::Range<usize>, row: &(dyn Fn(usize) + Sync)) {
    if on_one_core() {
        rows.for_each(row);
    } else {
        rows.into_par_iter().with_min_len(FINISH_MIN_ROWS).for_each(row);
    }
}

/// A scatter band: its particles and the cells `[a, b)` their stencils reach.
type Band = (std::ops::Range<usize>, (usize, usize));

/// The cells a scatter reached: columns `[i0, i1)` of rows `[j0, j1)` (empty: `i0 >= i1`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct CellBox {
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
}

impl CellBox {
    const EMPTY: CellBox = CellBox {
        i0: usize::MAX,
        i1: 0,
        j0: usize::MAX,
        j1: 0,
    };

    /// The box of this one's cells and those of `[i0, i1, j0, j1]` (`None`: no cells).
    fn union(self, o: Option<[usize; 4]>) -> CellBox {
        match o {
            None => self,
            Some([i0, i1, j0, j1]) => CellBox {
                i0: self.i0.min(i0),
                i1: self.i1.max(i1),
                j0: self.j0.min(j0),
                j1: self.j1.max(j1),
            },
        }
    }
}

/// Columns `[lo, hi)` of one mesh row (empty: `lo >= hi`).
type Span = (u32, u32);
const NO_SPAN: Span = (u32::MAX, 0);

/// The current flow thickness and velocity rasters ([`Fields::current`]).
#[derive(Clone, Debug)]
pub struct CurrentFields {
    /// flow thickness \[m\]
    pub ft: Vec<f64>,
    /// flow velocity vector [m/s]
    pub v: [Vec<f64>; 3],
}

/// Current and peak fields on the mesh.
#[derive(Clone, Debug)]
pub struct Fields {
    /// number of columns of the mesh
    pub ncols: usize,
    /// number of rows of the mesh
    pub nrows: usize,
    /// flow mass per cell \[kg\]
    pub fm: Vec<f64>,
    /// scatter accumulators per cell: mass and the three momentum components
    acc: Vec<[f64; 4]>,
    /// the current flow velocity and thickness per cell, `(vx, vy, vz, ft)` [m/s, m]
    /// (interleaved for the per-particle interpolation, [`Fields::velocity`];
    /// read one cell at a time with [`Fields::ft_at`] / [`Fields::v_at`], whole with
    /// [`Fields::current`])
    cur: Vec<[f64; 4]>,
    /// peak flow thickness \[m\]
    pub pft: Vec<f64>,
    /// peak flow velocity [m/s]
    pub pfv: Vec<f64>,
    /// peak pressure \[Pa\]
    pub ppr: Vec<f64>,
    /// peak travel angle \[deg\]
    pub pta: Vec<f64>,
    /// detrained mass per cell, accumulated \[kg\]
    pub dm_det: Vec<f64>,
    /// per mesh row, the columns that can hold mass after the last accumulation
    span: Vec<Span>,
    /// the same one accumulation before (cells there may hold the fields of a flow that left)
    prev_span: Vec<Span>,
    /// the rows `[a, b)` where `span` / `prev_span` are not empty
    rows: (usize, usize),
    prev_rows: (usize, usize),
    ta: Vec<f64>,
    /// the last accumulation scattered travel angles into `ta`
    ta_used: bool,
    /// the scatter's bands (reused between steps)
    band_buf: Vec<Band>,
    /// the cells each band reached (reused between steps)
    band_box: Vec<CellBox>,
}

/// Add particles `range` (bilinear weights) into `acc` / `ta`, which hold the
/// cells from `off` on; returns the box of the cells reached. With `ROWS`
/// (`rows`: the whole grid's row spans, `off` 0: particles in any order) also
/// widens the span of every row a stencil reaches. The caller guarantees that every
/// stencil of the range lies inside the slices.
#[allow(clippy::too_many_arguments)]
fn scatter<const ROWS: bool>(
    mesh: &Mesh,
    p: ScatterCols,
    range: std::ops::Range<usize>,
    off: usize,
    acc: &mut [[f64; 4]],
    ta: &mut [f64],
    travel_angle: Option<&[f64]>,
    rows: &mut [Span],
) -> CellBox {
    let nc = mesh.ncols;
    let mut bx = CellBox::EMPTY;
    for k in range {
        let Some(s) = mesh.stencil(p.x[k], p.y[k]) else { continue };
        let c = s.cells(nc);
        let m = p.m[k];
        let (ux, uy, uz) = (p.ux[k], p.uy[k], p.uz[k]);
        bx = CellBox {
            i0: bx.i0.min(s.i0),
            i1: bx.i1.max(s.i0 + 2),
            j0: bx.j0.min(s.j0),
            j1: bx.j1.max(s.j0 + 2),
        };
        if ROWS {
            let (i0, i1) = (s.i0 as u32, s.i0 as u32 + 2);
            for sp in &mut rows[s.j0..s.j0 + 2] {
                *sp = (sp.0.min(i0), sp.1.max(i1));
            }
        }
        add_stencil(acc, c[0] - off, nc, s.w.map(|w| m * w), [ux, uy, uz]);
        if let Some(tk) = travel_angle {
            // nearest cell
            let q = (0..4).max_by(|&a, &b| s.w[a].total_cmp(&s.w[b])).unwrap_or(0);
            let t = &mut ta[c[q] - off];
            *t = t.max(tk[k]);
        }
    }
    bx
}

/// The banded scatter's whole vector blocks of particles `range` (no travel angles): by the
/// AVX-512 kernel where `wide` (true only where the CPU has AVX-512), else by the AVX2 one
/// where the build has AVX2 (`fields/scatter_block.rs`), else none; returns the first particle
/// left and the box of the cells reached, as the kernels do.
#[inline(always)]
fn vector_blocks(
    wide: bool,
    mesh: &Mesh,
    p: ScatterCols,
    range: std::ops::Range<usize>,
    off: usize,
    acc: &mut [[f64; 4]],
) -> (usize, Option<[usize; 4]>) {
    #[cfg(target_arch = "x86_64")]
    if wide {
        // SAFETY: `wide` only where the CPU has AVX-512
        return unsafe { scatter_block::scatter_range(mesh, p, range, off, acc) };
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    return scatter_block::scatter_range4(mesh, p, range, off, acc);
    #[allow(unreachable_code)]
    {
        let _ = (wide, mesh, p, off, acc);
        (range.start, None)
    }
}

/// Whether the scatter bands can run in parallel by parity ([`Fields::accumulate`]): at
/// least three, and bands two apart never share a cell (each one starts where the one two
/// before it ended or later).
fn parallel_bands(bands: &[Band]) -> bool {
    let disjoint = |par: usize| {
        let mut end = 0;
        bands.iter().skip(par).step_by(2).all(|b| {
            let ok = b.1 .0 >= end;
            end = b.1 .1;
            ok
        })
    };
    bands.len() >= 3 && disjoint(0) && disjoint(1)
}

impl Fields {
    /// Empty fields (no flow, no peaks) on the cells of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let n = mesh.ncols * mesh.nrows;
        let z = || vec![0.0; n];
        Fields {
            ncols: mesh.ncols,
            nrows: mesh.nrows,
            fm: z(),
            acc: vec![[0.0; 4]; n],
            cur: vec![[0.0; 4]; n],
            pft: z(),
            pfv: z(),
            ppr: z(),
            pta: z(),
            dm_det: z(),
            span: vec![NO_SPAN; mesh.nrows],
            prev_span: vec![NO_SPAN; mesh.nrows],
            rows: (0, 0),
            prev_rows: (0, 0),
            ta: z(),
            ta_used: false,
            band_buf: Vec::new(),
            band_box: Vec::new(),
        }
    }

    /// Heap bytes held by the per-cell and per-row arrays.
    pub fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let vecs = [&self.fm, &self.pft, &self.pfv, &self.ppr, &self.pta, &self.dm_det, &self.ta];
        vecs.iter().map(|v| v.capacity() * f).sum::<usize>()
            + (self.acc.capacity() + self.cur.capacity()) * 4 * f
            + (self.span.capacity() + self.prev_span.capacity()) * std::mem::size_of::<Span>()
    }

    /// Start an accumulation: the last one's spans become `prev_span`.
    /// (`acc` and `ta` are zero everywhere: `finish` zeroes them after use.)
    fn begin_accumulation(&mut self) {
        std::mem::swap(&mut self.span, &mut self.prev_span);
        std::mem::swap(&mut self.rows, &mut self.prev_rows);
        let (a, b) = self.rows;
        self.span[a..b].fill(NO_SPAN);
        self.rows = (0, 0);
    }

    /// Widen the row spans to the cells of `bx`.
    fn add_box(&mut self, bx: CellBox) {
        if bx.i0 >= bx.i1 || bx.j0 >= bx.j1 {
            return;
        }
        let (i0, i1) = (bx.i0 as u32, bx.i1 as u32);
        for s in &mut self.span[bx.j0..bx.j1] {
            *s = (s.0.min(i0), s.1.max(i1));
        }
        self.add_rows(bx);
    }

    /// Widen the range of rows with a span to the rows of `bx`.
    fn add_rows(&mut self, bx: CellBox) {
        if bx.j0 >= bx.j1 {
            return;
        }
        self.rows = if self.rows.0 >= self.rows.1 {
            (bx.j0, bx.j1)
        } else {
            (self.rows.0.min(bx.j0), self.rows.1.max(bx.j1))
        };
    }

    /// Scatter particles (bilinear) and update FT, V, peaks, and the
    /// particles' thickness `h`. Every particle must have a valid stencil.
    /// Only the cells near the particles are visited (and cleared next time).
    /// Serial: for particles in any order.
    pub fn update(&mut self, mesh: &Mesh, p: &mut Particles, rho: f64, travel_angle: Option<&[f64]>) {
        self.begin_accumulation();
        self.ta_used = travel_angle.is_some();
        // particles in any order: the spans row by row (a box of all of them could be most of the grid)
        let bx = scatter::<true>(
            mesh,
            p.scatter_cols(),
            0..p.len(),
            0,
            &mut self.acc,
            &mut self.ta,
            travel_angle,
            &mut self.span,
        );
        self.add_rows(bx);
        self.finish_cells(mesh, rho, crate::isa::avx512());
        self.particle_h(mesh, p);
    }

    /// The field update for particles sorted by `grid` (its last sort), in four
    /// parts so that the caller can overlap them with other work: `begin`, then
    /// [`Fields::accumulate`] (`grid` may be re-sorted meanwhile), then
    /// [`Fields::finish_cells`] (the particles may be permuted meanwhile), then
    /// the thickness at the particles, [`Fields::particle_h`] (the solver
    /// interpolates it in its next forces pass instead, beside the velocity:
    /// [`Fields::velocity_thickness`]). This first part starts an accumulation and cuts
    /// the particles into scatter bands. (Unsorted particles: [`Fields::update`].)
    pub fn begin(&mut self, mesh: &Mesh, p: &Particles, grid: &NeighbourGrid) {
        self.begin_accumulation();
        let mut bands = std::mem::take(&mut self.band_buf);
        self.bands(mesh, p, grid, &mut bands);
        self.band_buf = bands;
    }

    /// Second part: the scatter of the particles (in the order [`Fields::begin`]
    /// saw) by bands, in parallel where they are disjoint; any order of the
    /// particles gives a correct sum (bands that could share a cell fall back to
    /// one serial scatter), and the order alone fixes the sums.
    /// `avx512`: the bands' scatter by the AVX-512 kernel (`fields/scatter_block.rs`) where
    /// the processor has it (the same sums).
    pub fn accumulate(&mut self, mesh: &Mesh, p: ScatterCols, travel_angle: Option<&[f64]>, avx512: bool) {
        let bands = std::mem::take(&mut self.band_buf);
        self.ta_used = travel_angle.is_some();
        if !parallel_bands(&bands) {
            // one serial scatter: the spans row by row, as in `update`
            let bx = scatter::<true>(mesh, p, 0..p.len(), 0, &mut self.acc, &mut self.ta, travel_angle, &mut self.span);
            self.add_rows(bx);
        } else {
            let pr = p;
            let serial = p.len() < SCATTER_PAR_MIN || on_one_core();
            let mut boxes = std::mem::take(&mut self.band_box);
            boxes.clear();
            boxes.resize(bands.len(), CellBox::EMPTY);
            let acc = SharedSlice::new(&mut self.acc);
            let ta = SharedSlice::new(&mut self.ta);
            let with_ta = travel_angle.is_some();
            #[cfg(target_arch = "x86_64")]
            let wide = avx512 && !with_ta && crate::isa::avx512_available();
            #[cfg(not(target_arch = "x86_64"))]
            let wide = avx512 && false;
            for par in 0..2 {
                let job = |(b, bx): (&Band, &mut CellBox)| {
                    let (parts, (off, end)) = (b.0.clone(), b.1);
                    // SAFETY: the bands of one parity own disjoint cell ranges (checked above),
                    // and nothing else touches `acc` / `ta` while they scatter
                    let (a, tv) = unsafe { (acc.slice(off..end), if with_ta { ta.slice(off..end) } else { &mut [][..] }) };
                    *bx = if with_ta {
                        scatter::<false>(mesh, pr, parts, off, a, tv, travel_angle, &mut [])
                    } else {
                        // the whole vector blocks (none without a vector kernel), then the band's
                        // last particles one by one
                        let (done, vb) = vector_blocks(wide, mesh, pr, parts.clone(), off, a);
                        scatter::<false>(mesh, pr, done..parts.end, off, a, tv, None, &mut []).union(vb)
                    };
                };
                if serial {
                    // the same bands in the same order, on this thread: the same sums
                    bands.iter().zip(boxes.iter_mut()).skip(par).step_by(2).for_each(job);
                } else {
                    // slices, not `skip`: rayon's `skip` spawns a heap-allocated job
                    bands[par..].par_iter().zip(boxes[par..].par_iter_mut()).step_by(2).for_each(job);
                }
            }
            for &bx in &boxes {
                self.add_box(bx);
            }
            self.band_box = boxes;
        }
        self.band_buf = bands;
    }

    /// Bands of `BAND_ROWS` grid rows: their particle ranges and the cell
    /// ranges `[a, b)` (whole mesh rows) their stencils can reach.
    fn bands(&self, mesh: &Mesh, p: &Particles, grid: &NeighbourGrid, out: &mut Vec<Band>) {
        out.clear();
        let (ni, nj) = (grid.ni, grid.nj);
        if p.is_empty() || grid.start.len() != ni * nj + 1 || grid.start[ni * nj] as usize != p.len() || mesh.nrows < 2 {
            return;
        }
        let nb = nj.div_ceil(BAND_ROWS);
        let y = &p.y;
        let nc = mesh.ncols;
        // serial: a min/max per band, cheaper than waking another thread
        out.extend((0..nb).filter_map(|b| {
            let a = grid.start[b * BAND_ROWS * ni] as usize;
            let e = grid.start[((b + 1) * BAND_ROWS).min(nj) * ni] as usize;
            if e <= a {
                return None;
            }
            let (lo, hi) = y[a..e]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
            // stencil rows j0 = floor(y * (1 / csz)) (monotone in y), clamped to the valid
            // stencils [0, nrows - 2]; the stencil also writes row j0 + 1
            let row = |v: f64| {
                let r = v * mesh.inv_csz;
                if r >= 0.0 {
                    (r as usize).min(mesh.nrows - 2)
                } else {
                    0
                }
            };
            Some((a..e, (row(lo) * nc, (row(hi) + 2) * nc)))
        }));
    }

    /// Third part: thickness, velocity and peaks in the cells that received
    /// mass, and the current fields cleared in those the flow left (each cell
    /// on its own, in parallel by rows of the spans); touches no particle.
    pub fn finish_cells(&mut self, mesh: &Mesh, rho: f64, avx512: bool) {
        self.finish_cells_by(mesh, rho, avx512, finish_rows);
    }

    /// `first()` (work on other data: the field update's permutation) beside
    /// [`Fields::finish_cells`]; returns `first`'s value and the finishing thread's time \[s\].
    /// On a pool of two threads that share a cache the rows are one run of chunks taken from
    /// both ends, the thread done with `first` finishing from the last row down
    /// ([`crate::balance::first_then_help`]); elsewhere `first` beside the finishing's own
    /// schedule. The same bits either way (each row is finished on its own).
    pub(crate) fn finish_cells_beside<R: Send>(
        &mut self,
        mesh: &Mesh,
        rho: f64,
        avx512: bool,
        first: impl FnOnce() -> R + Send,
    ) -> (R, f64) {
        let two = rayon::current_num_threads() == 2 && rayon::current_thread_index().is_some();
        self.finish_cells_by(mesh, rho, avx512, |rows, row| {
            if two && !on_one_core() {
                let (a, b) = (rows.start, rows.end);
                crate::balance::first_then_help(first, (b - a).div_ceil(FINISH_CHUNK_ROWS), |c| {
                    (a + c * FINISH_CHUNK_ROWS..(a + (c + 1) * FINISH_CHUNK_ROWS).min(b)).for_each(row)
                })
            } else {
                join_awake(first, || {
                    let t = std::time::Instant::now();
                    finish_rows(rows, row);
                    t.elapsed().as_secs_f64()
                })
            }
        })
    }

    /// [`Fields::finish_cells`] with the rows' schedule left to `schedule(rows, row)`, which must
    /// call `row(j)` once for every row `j` of `rows`, in any order and on any threads (each
    /// row is finished on its own: the same bits whatever the schedule). Returns what
    /// `schedule` returns.
    fn finish_cells_by<R>(
        &mut self,
        mesh: &Mesh,
        rho: f64,
        avx512: bool,
        schedule: impl FnOnce(std::ops::Range<usize>, &(dyn Fn(usize) + Sync)) -> R,
    ) -> R {
        let nc = self.ncols;
        let area = &mesh.area;
        let acc = SharedSlice::new(&mut self.acc);
        let ta = SharedSlice::new(&mut self.ta);
        let fm = SharedSlice::new(&mut self.fm);
        let cur = SharedSlice::new(&mut self.cur);
        let pft = SharedSlice::new(&mut self.pft);
        let pfv = SharedSlice::new(&mut self.pfv);
        let ppr = SharedSlice::new(&mut self.ppr);
        let pta = SharedSlice::new(&mut self.pta);
        let ctx = FinishCtx {
            avx512,
            rho,
            ta_used: self.ta_used,
        };
        let (span, prev) = (&self.span, &self.prev_span);
        // the rows of both spans (a row's columns: the hull of its two spans)
        let rows = match (self.rows, self.prev_rows) {
            ((a, b), (c, d)) if a < b && c < d => a.min(c)..b.max(d),
            ((a, b), _) if a < b => a..b,
            (_, (c, d)) => c..d,
        };
        let row = move |j: usize| {
            let (lo, hi) = (span[j].0.min(prev[j].0) as usize, span[j].1.max(prev[j].1) as usize);
            if hi <= lo {
                return;
            }
            let cells = j * nc + lo..j * nc + hi;
            // SAFETY: every cell lies in one row and one column span: the rows' runs are
            // disjoint, and nothing else touches these arrays meanwhile
            let mut run = unsafe {
                CellRun {
                    area: &area[cells.clone()],
                    acc: acc.slice(cells.clone()),
                    ta: ta.slice(cells.clone()),
                    fm: fm.slice(cells.clone()),
                    cur: cur.slice(cells.clone()),
                    pft: pft.slice(cells.clone()),
                    pfv: pfv.slice(cells.clone()),
                    ppr: ppr.slice(cells.clone()),
                    pta: pta.slice(cells),
                }
            };
            finish_run(&ctx, &mut run);
        };
        schedule(rows, &row)
    }

    /// The cells that hold mass now (after [`Fields::finish_cells`]), row by row.
    pub fn covered_cells(&self) -> impl Iterator<Item = usize> + '_ {
        let nc = self.ncols;
        let (a, b) = self.rows;
        (a..b.max(a)).flat_map(move |j| {
            let (lo, hi) = (self.span[j].0 as usize, self.span[j].1 as usize);
            (j * nc + lo..j * nc + hi.max(lo)).filter(|&c| self.fm[c] > 0.0)
        })
    }

    /// Last part: the flow thickness `h` at the particles (0 off the grid).
    pub fn particle_h(&self, mesh: &Mesh, p: &mut Particles) {
        let (x, y) = (&p.x, &p.y);
        p.h.par_iter_mut().with_min_len(8192).enumerate().for_each(|(k, h)| {
            *h = match mesh.stencil(x[k], y[k]) {
                Some(s) => self.ft_interp(&s),
                None => 0.0,
            };
        });
    }

    /// Flow thickness of cell `c` \[m\].
    #[inline]
    pub fn ft_at(&self, c: usize) -> f64 {
        self.cur[c][3]
    }

    /// Flow velocity of cell `c` [m/s].
    #[inline]
    pub fn v_at(&self, c: usize) -> [f64; 3] {
        let [vx, vy, vz, _] = self.cur[c];
        [vx, vy, vz]
    }

    /// The flow thickness at the four cells of a stencil (in the order of `Stencil::cells`).
    #[inline]
    pub fn ft_corners(&self, s: &lawine_terrain::Stencil) -> [f64; 4] {
        s.cells(self.ncols).map(|c| self.cur[c][3])
    }

    /// Flow thickness interpolated at a stencil (the bits of `Stencil::scalar` of the
    /// thickness raster).
    #[inline]
    pub fn ft_interp(&self, s: &lawine_terrain::Stencil) -> f64 {
        s.interp4(self.ncols, &self.cur)[3]
    }

    /// The cell was ever covered by flow (it received mass: its peak thickness is positive).
    #[inline]
    pub fn reached_at(&self, c: usize) -> bool {
        self.pft[c] > 0.0
    }

    /// [`Fields::reached_at`] of every cell.
    pub fn reached(&self) -> Vec<bool> {
        self.pft.iter().map(|&p| p > 0.0).collect()
    }

    /// The current flow thickness and velocity as whole rasters (a copy, for
    /// outputs and analyses).
    pub fn current(&self) -> CurrentFields {
        let comp = |l: usize| self.cur.iter().map(|c| c[l]).collect::<Vec<f64>>();
        CurrentFields {
            ft: comp(3),
            v: [comp(0), comp(1), comp(2)],
        }
    }

    /// Velocity field interpolated at a stencil.
    #[inline]
    pub fn velocity(&self, s: &lawine_terrain::Stencil) -> [f64; 3] {
        let [vx, vy, vz, _] = s.interp4(self.ncols, &self.cur);
        [vx, vy, vz]
    }

    /// Velocity and thickness interpolated at a stencil, `(vx, vy, vz, ft)`
    /// (the same bits as [`Fields::velocity`] and `Stencil::scalar` of `ft`).
    #[inline]
    pub fn velocity_thickness(&self, s: &lawine_terrain::Stencil) -> [f64; 4] {
        s.interp4(self.ncols, &self.cur)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lawine_terrain::topo;

    /// The current fields read per cell, as whole rasters and as the thickness
    /// interpolated at a stencil agree with the scattered mass and momentum;
    /// a cell counts as reached once it held mass, also after the flow left it.
    #[test]
    fn current_fields_and_reached_follow_the_scattered_mass() {
        let mesh = Mesh::new(&topo::flat(60.0, 40.0, 5.0));
        let rho = 200.0;
        let mut p = Particles::default();
        for (k, &(x, y, m)) in [(12.3, 7.1, 500.0), (13.0, 8.2, 300.0), (31.7, 22.4, 800.0)].iter().enumerate() {
            p.push(x, y, 0.0, m, 1.0, k as u32);
        }
        p.ux.copy_from_slice(&[2.0, -1.0, 4.0]);
        p.uy.copy_from_slice(&[0.5, 1.5, -3.0]);
        let mut f = Fields::new(&mesh);
        f.update(&mesh, &mut p, rho, None);
        let cur = f.current();
        let n = mesh.ncols * mesh.nrows;
        let mut covered = 0;
        for c in 0..n {
            assert_eq!(cur.ft[c].to_bits(), f.ft_at(c).to_bits());
            assert_eq!(f.reached_at(c), f.fm[c] > 0.0, "cell {c}");
            if f.fm[c] > 0.0 {
                covered += 1;
                assert_eq!(f.ft_at(c).to_bits(), (f.fm[c] / (mesh.area[c] * rho)).to_bits());
                let v = f.v_at(c);
                assert!(
                    (-1.0..=4.0).contains(&v[0]) && (-3.0..=1.5).contains(&v[1]) && v[2] == 0.0,
                    "a mass-weighted mean of the velocities: {v:?}"
                );
                assert_eq!([cur.v[0][c], cur.v[1][c], cur.v[2][c]], v);
            } else {
                assert_eq!((f.ft_at(c), f.v_at(c)), (0.0, [0.0; 3]));
            }
        }
        assert!(covered >= 8, "two separate stencils at least");
        // the thickness interpolated at a particle is the bilinear mean of its four cells
        let s = mesh.stencil(p.x[0], p.y[0]).unwrap();
        let h4 = f.ft_corners(&s);
        let hb = (0..4).map(|q| s.w[q] * h4[q]).sum::<f64>();
        assert!((f.ft_interp(&s) - hb).abs() <= 1e-12 * hb && hb > 0.0);
        // the flow moves on: the old cells are empty but stay reached
        let before = f.reached();
        for k in 0..3 {
            p.x[k] += 15.0;
        }
        f.update(&mesh, &mut p, rho, None);
        let mut left = 0;
        for c in 0..n {
            if before[c] && f.fm[c] == 0.0 {
                left += 1;
                assert!(f.reached_at(c) && f.ft_at(c) == 0.0 && f.v_at(c) == [0.0; 3]);
            }
        }
        assert!(left > 0, "some cells were left by the flow");
    }
}

#[cfg(test)]
mod scatter_tests;

mod finish;
#[cfg(target_arch = "x86_64")]
mod scatter_block;
mod stencil_sums;
