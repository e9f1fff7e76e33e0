//! The cloud (docs/model.md §7): its state on the grid, one dense-flow step advanced in CFL
//! sub-steps (SSP-RK2 transport, then the sources), the active window, the mass budget and
//! the peak fields.
//!
//! Budget (kg, cumulative since the start, every line exact up to rounding):
//! snow in the cloud = injected − settled − dissipated − lost at the border (+ held cells), and
//! mixture in the cloud = injected snow and air + entrained air − settled − dissipated − lost.

use crate::grid::CloudGrid;
use crate::hyperbolic::{primitive, stage, Cell, Scratch, Window, SPAN_MARGIN};
use crate::params::PsaParams;
use crate::riemann::Mixture;
use crate::sources::{self, Coeffs, SourceSums};
use rayon::prelude::*;

/// Cells of margin of the window around the wet cells: the row spans' margin (the two stages
/// of a sub-step move a front by at most two cells, CFL <= 1, the reconstruction reads one
/// more, one to spare).
const MARGIN: usize = SPAN_MARGIN;

/// No wet cell in a row.
const NO_SPAN: (usize, usize) = (usize::MAX, 0);

/// What the dense flow does to the cloud over one dense step, per cloud cell: where it covers
/// the ground (its horizontal velocity is the bed's), and how much snow it hands over.
#[derive(Clone, Debug)]
pub struct Forcing {
    /// horizontal dense velocity of covered cells \[m/s\]
    bed: Vec<[f64; 2]>,
    /// snow handed over this step \[kg/m²\] (NaN marks a cell that is not covered)
    snow: Vec<f64>,
    touched: Vec<usize>,
    window: Window,
    nx: usize,
}

impl Forcing {
    /// No forcing on a grid of `nx` x `ny` cells.
    pub fn new(nx: usize, ny: usize) -> Self {
        Forcing {
            bed: vec![[0.0; 2]; nx * ny],
            snow: vec![f64::NAN; nx * ny],
            touched: vec![],
            window: Window::default(),
            nx,
        }
    }
    /// Forget the last step's forcing.
    pub fn clear(&mut self) {
        for &k in &self.touched {
            self.snow[k] = f64::NAN;
            self.bed[k] = [0.0; 2];
        }
        self.touched.clear();
        self.window = Window::default();
    }
    /// The dense flow covers cell `k` with horizontal velocity `bed` and hands over `snow`
    /// \[kg/m²\] (0 for none); several calls for one cell add the snow, the last velocity counts.
    pub fn set(&mut self, k: usize, bed: [f64; 2], snow: f64) {
        if self.snow[k].is_nan() {
            self.snow[k] = 0.0;
            self.touched.push(k);
            let (i, j) = (k % self.nx, k / self.nx);
            self.window = self.window.union(&Window {
                i0: i,
                i1: i + 1,
                j0: j,
                j1: j + 1,
            });
        }
        self.snow[k] += snow;
        self.bed[k] = bed;
    }
    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.bed.capacity() * 16 + (self.snow.capacity() + self.touched.capacity()) * 8
    }

    /// The covered cells, in the order they were set.
    pub fn cells(&self) -> &[usize] {
        &self.touched
    }
    /// The bed velocity of a covered cell, None where the dense flow is not.
    #[inline]
    pub fn bed(&self, k: usize) -> Option<[f64; 2]> {
        (!self.snow[k].is_nan()).then(|| self.bed[k])
    }
    /// Snow handed over to cell `k` this step \[kg/m²\].
    #[inline]
    pub fn snow(&self, k: usize) -> f64 {
        let s = self.snow[k];
        if s.is_nan() {
            0.0
        } else {
            s
        }
    }
}

/// The cloud's mass budget, cumulative \[kg\].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Budget {
    /// snow handed over by the dense flow
    pub snow_in: f64,
    /// air injected with it (at excess density `psa_rho_inj`)
    pub air_in: f64,
    /// air entrained at the top
    pub air_entrained: f64,
    /// snow settled to the deposit
    pub settled: f64,
    /// snow of cells emptied by the dry rule
    pub dissipated_snow: f64,
    /// mixture of cells emptied by the dry rule
    pub dissipated_mix: f64,
    /// snow that left the grid (border, nodata)
    pub lost_snow: f64,
    /// mixture that left the grid
    pub lost_mix: f64,
    /// snow put in by cells held at a fixed state (inflow of a verification set-up)
    pub held_snow: f64,
    /// mixture put in by held cells
    pub held_mix: f64,
}

/// Peak fields over the run, per cell (0 where the cloud never was).
#[derive(Clone, Debug, Default)]
pub struct Peaks {
    /// cloud height \[m\]
    pub h: Vec<f64>,
    /// speed along the terrain \[m/s\]
    pub speed: Vec<f64>,
    /// dynamic pressure ½ ρ |u|_t² \[kPa\]
    pub pressure_kpa: Vec<f64>,
    /// excess density Δρ \[kg/m³\]
    pub drho: Vec<f64>,
}

/// Figures of the cloud after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct CloudStep {
    /// mixture mass in the cloud \[kg\]
    pub mass: f64,
    /// snow in the cloud \[kg\]
    pub snow: f64,
    /// kinetic energy Σ ½ M |u|_t² A \[J\]
    pub kinetic_energy: f64,
    /// sub-steps taken in this step
    pub substeps: usize,
    /// wet cells
    pub wet_cells: usize,
    /// largest speed along the terrain \[m/s\]
    pub max_speed: f64,
    /// farthest horizontal distance of a wet cell's centre from [`Cloud::origin`] \[m\]
    pub front_distance: f64,
    /// cells of the window the last sub-step updated
    pub window_cells: usize,
}

/// The powder-snow cloud.
pub struct Cloud {
    /// the grid and its terrain
    pub grid: CloudGrid,
    /// the parameters
    pub params: PsaParams,
    co: Coeffs,
    mx: Mixture,
    /// conserved state per cell (M, S, Px, Py)
    pub state: Vec<Cell>,
    tmp: Vec<Cell>,
    /// settled snow per cell \[kg/m²\]
    pub deposit: Vec<f64>,
    /// peak fields
    pub peaks: Peaks,
    /// cumulative budget \[kg\]
    pub budget: Budget,
    /// the figures after the last step
    pub last: CloudStep,
    /// time \[s\]
    pub t: f64,
    /// cells held at a fixed state after every sub-step (an inflow boundary; empty in runs)
    pub held: Vec<(usize, Cell)>,
    /// update every cell of the window, not only the row spans around the wet cells (for the
    /// test that the spans skip only cells that stay dry; slower, same results)
    pub full_window: bool,
    /// the point the front distance is measured from, local coordinates \[m\] (the coupling
    /// sets the release's centre of mass)
    pub origin: (f64, f64),
    wet: Window,
    /// columns `[i0, i1)` of the wet cells of each grid row ([`NO_SPAN`]: none)
    wet_rows: Vec<(usize, usize)>,
    /// the sub-step's spans per window row (window-relative; see [`crate::hyperbolic::Spans`])
    spans: Vec<(usize, usize)>,
    scratch: Scratch,
    row_sums: Vec<RowSums>,
}

impl Cloud {
    /// An empty cloud on `grid`.
    pub fn new(grid: CloudGrid, params: PsaParams) -> Self {
        let n = grid.len();
        let co = Coeffs::new(&params, grid.g);
        let mx = Mixture { rho_a: co.rho_a, k: co.k };
        Cloud {
            state: vec![[0.0; 4]; n],
            tmp: vec![[0.0; 4]; n],
            deposit: vec![0.0; n],
            peaks: Peaks {
                h: vec![0.0; n],
                speed: vec![0.0; n],
                pressure_kpa: vec![0.0; n],
                drho: vec![0.0; n],
            },
            budget: Budget::default(),
            last: CloudStep::default(),
            t: 0.0,
            held: vec![],
            origin: (0.0, 0.0),
            full_window: false,
            wet: Window::default(),
            wet_rows: vec![NO_SPAN; grid.ny],
            spans: vec![],
            scratch: Scratch::default(),
            row_sums: vec![],
            grid,
            params,
            co,
            mx,
        }
    }

    /// The conserved state of a cell of height `h` \[m\], excess density `drho` \[kg/m³\] and
    /// horizontal velocity `u` \[m/s\].
    pub fn cell_state(&self, h: f64, drho: f64, u: [f64; 2]) -> Cell {
        let s = drho * h / self.co.k;
        let m = (self.co.rho_a + drho) * h;
        [m, s, m * u[0], m * u[1]]
    }

    /// Put a state into cell `k` (initial conditions of a test); the window follows.
    pub fn set_cell(&mut self, k: usize, c: Cell) {
        self.state[k] = c;
        let (i, j) = (k % self.grid.nx, k / self.grid.nx);
        self.mark_wet(i, j);
        self.wet = self.wet.union(&Window {
            i0: i,
            i1: i + 1,
            j0: j,
            j1: j + 1,
        });
    }

    /// Cell (i, j) may be wet: its row's span covers it.
    fn mark_wet(&mut self, i: usize, j: usize) {
        let r = &mut self.wet_rows[j];
        *r = (r.0.min(i), r.1.max(i + 1));
    }

    /// The spans of the window's rows: the wet columns of the rows within [`SPAN_MARGIN`] grown
    /// by as many columns, window-relative.
    fn compute_spans(&mut self, w: Window) {
        let ny = self.grid.ny;
        self.spans.clear();
        for j in w.j0..w.j1 {
            let (mut lo, mut hi) = NO_SPAN;
            for r in j.saturating_sub(SPAN_MARGIN)..(j + SPAN_MARGIN + 1).min(ny) {
                let (a, b) = self.wet_rows[r];
                if a < b {
                    lo = lo.min(a);
                    hi = hi.max(b);
                }
            }
            self.spans.push(if self.full_window {
                (0, w.width())
            } else if lo < hi {
                (lo.saturating_sub(SPAN_MARGIN).max(w.i0) - w.i0, (hi + SPAN_MARGIN).min(w.i1) - w.i0)
            } else {
                (0, 0)
            });
        }
    }

    /// Height \[m\], excess density \[kg/m³\] and horizontal velocity \[m/s\] of cell `k`.
    pub fn primitive(&self, k: usize) -> (f64, f64, [f64; 2]) {
        let p = primitive(&self.mx, self.co.rho_i, &self.state[k], 0.0);
        (p[0], p[2], [p[3], p[4]])
    }

    /// The window of cells that may hold cloud (wet cells, not grown).
    pub fn wet_window(&self) -> Window {
        self.wet
    }

    /// Bytes held by the cloud's arrays.
    pub fn heap_bytes(&self) -> usize {
        // state and its RK copy (2 x 32), deposit and four peaks (5 x 8), the grid's b, g_e,
        // cos θ (3 x 8), slope (16) and nodata mask (1), per cell; the window's scratch
        let n = self.grid.len();
        n * (2 * 32 + 5 * 8 + 3 * 8 + 16 + 1) + self.scratch.bytes() + self.row_sums.capacity() * std::mem::size_of::<RowSums>()
    }

    /// The cell with the largest speed along the terrain (or the first that is not a finite
    /// number) in the wet window, and that speed \[m/s\] (NaN for a non-finite cell).
    pub fn fastest_cell(&self) -> (usize, f64) {
        let w = self.wet;
        let nx = self.grid.nx;
        let mut best = (0, f64::NEG_INFINITY);
        for j in w.j0..w.j1 {
            for i in w.i0..w.i1 {
                let k = j * nx + i;
                let c = &self.state[k];
                if c.iter().any(|v| !v.is_finite()) {
                    return (k, f64::NAN);
                }
                if c[0] > 0.0 {
                    let v = self.grid.speed_t2(k, c[2] / c[0], c[3] / c[0]).sqrt();
                    if v > best.1 {
                        best = (k, v);
                    }
                }
            }
        }
        best
    }

    /// Total mixture and snow mass in the cloud \[kg\], summed in row order.
    pub fn totals(&self) -> (f64, f64) {
        let a = self.grid.area();
        let w = self.wet;
        let nx = self.grid.nx;
        let (mut m, mut s) = (0.0, 0.0);
        for j in w.j0..w.j1 {
            let (mut rm, mut rs) = (0.0, 0.0);
            for i in w.i0..w.i1 {
                let c = &self.state[j * nx + i];
                rm += c[0];
                rs += c[1];
            }
            m += rm;
            s += rs;
        }
        (m * a, s * a)
    }

    /// Advance the cloud by one dense-flow step `dt` \[s\] under `forcing`: the snow handed over
    /// enters first (with its air and the dense velocity), then CFL sub-steps fill `dt`
    /// exactly.
    pub fn step(&mut self, dt: f64, forcing: &Forcing) -> CloudStep {
        let a = self.grid.area();
        // the injection: snow with air at excess density rho_inj, moving with the dense flow
        let (rho_a, rho_i, k, rho_inj) = (self.co.rho_a, self.co.rho_i, self.co.k, self.params.psa_rho_inj);
        let (mut snow_in, mut air_in) = (0.0, 0.0);
        for &c in forcing.cells() {
            let q = forcing.snow(c);
            if q > 0.0 {
                let air = rho_a * (q * k / rho_inj - q / rho_i);
                let add = q + air;
                let bed = forcing.bed(c).unwrap_or([0.0; 2]);
                self.mark_wet(c % self.grid.nx, c / self.grid.nx);
                let st = &mut self.state[c];
                st[0] += add;
                st[1] += q;
                st[2] += add * bed[0];
                st[3] += add * bed[1];
                snow_in += q;
                air_in += air;
            }
        }
        self.budget.snow_in += snow_in * a;
        self.budget.air_in += air_in * a;
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let fwin = forcing.window;
        self.wet = self.wet.union(&fwin);
        for &(k, _) in &self.held {
            let (i, j) = (k % nx, k / nx);
            self.wet = self.wet.union(&Window {
                i0: i,
                i1: i + 1,
                j0: j,
                j1: j + 1,
            });
        }
        let mut out = CloudStep::default();
        if self.wet.is_empty() && self.held.is_empty() {
            self.t += dt;
            self.last = out;
            return out;
        }
        let mut elapsed = 0.0;
        while elapsed < dt {
            let w = self.wet.grown(MARGIN, nx, ny);
            for i in 0..self.held.len() {
                let k = self.held[i].0;
                self.mark_wet(k % nx, k / nx);
            }
            self.compute_spans(w);
            let smax = self.max_wave_speed(w);
            let remaining = dt - elapsed;
            let mut h = if smax > 0.0 {
                self.params.psa_cfl * self.grid.dx / smax
            } else {
                remaining
            };
            if h >= remaining * (1.0 - 1e-12) {
                h = remaining;
            } else if remaining - h < 1e-6 * dt {
                h = 0.5 * remaining; // no sliver of a sub-step at the end
            }
            out = self.substep(w, h, forcing);
            out.window_cells = w.width() * w.height();
            elapsed = if h == remaining { dt } else { elapsed + h };
            self.last.substeps += 1;
        }
        out.substeps = self.last.substeps;
        self.last = out;
        self.last.substeps = 0;
        self.t += dt;
        out
    }

    /// Largest `|u| + sqrt(g_e Δρ h / ρ)` over the window's spans \[m/s\].
    fn max_wave_speed(&self, w: Window) -> f64 {
        let (nx, mx, rho_i) = (self.grid.nx, self.mx, self.co.rho_i);
        let (st, ge, spans) = (&self.state, &self.grid.ge, &self.spans);
        (w.j0..w.j1)
            .into_par_iter()
            .map(|j| {
                let mut s: f64 = 0.0;
                let (lo, hi) = spans[j - w.j0];
                for i in w.i0 + lo..w.i0 + hi {
                    let k = j * nx + i;
                    let p = primitive(&mx, rho_i, &st[k], 0.0);
                    if p[0] > 0.0 {
                        let c = (ge[k] * p[2] * p[0] / (mx.rho_a + p[2])).sqrt();
                        s = s.max((p[3] * p[3] + p[4] * p[4]).sqrt() + c);
                    }
                }
                s
            })
            .reduce(|| 0.0, f64::max)
    }

    /// One sub-step of length `dt` over window `w`.
    fn substep(&mut self, w: Window, dt: f64, forcing: &Forcing) -> CloudStep {
        let nx = self.grid.nx;
        let rho_i = self.co.rho_i;
        // transport: SSP-RK2 (Heun), U1 = U + dt L(U), U' = ½ U + ½ (U1 + dt L(U1))
        let l1 = stage(
            &self.grid,
            &self.mx,
            rho_i,
            w,
            &self.spans,
            &self.state,
            &mut self.tmp,
            0.0,
            dt,
            &mut self.scratch,
        );
        let l2 = stage(
            &self.grid,
            &self.mx,
            rho_i,
            w,
            &self.spans,
            &self.tmp,
            &mut self.state,
            0.5,
            dt,
            &mut self.scratch,
        );
        let a = self.grid.area();
        self.budget.lost_mix += 0.5 * (l1.0 + l2.0);
        self.budget.lost_snow += 0.5 * (l1.1 + l2.1);
        for (wj, &(lo, hi)) in self.spans.iter().enumerate() {
            let r = (w.j0 + wj) * nx + w.i0;
            if lo < hi {
                self.tmp[r + lo..r + hi].iter_mut().for_each(|c| *c = [0.0; 4]);
            }
        }
        for &(k, c) in &self.held {
            let old = self.state[k];
            self.budget.held_mix += (c[0] - old[0]) * a;
            self.budget.held_snow += (c[1] - old[1]) * a;
            self.state[k] = c;
        }
        // sources, the dry rule, what flowed into nodata, the peaks and the new wet window
        let grid = &self.grid;
        let co = self.co;
        let rows = &mut self.state[w.j0 * nx..w.j1 * nx];
        let deps = &mut self.deposit[w.j0 * nx..w.j1 * nx];
        let pk = &mut self.peaks;
        let ph = &mut pk.h[w.j0 * nx..w.j1 * nx];
        let pv = &mut pk.speed[w.j0 * nx..w.j1 * nx];
        let pp = &mut pk.pressure_kpa[w.j0 * nx..w.j1 * nx];
        let pd = &mut pk.drho[w.j0 * nx..w.j1 * nx];
        let held = &self.held;
        let spans = &self.spans;
        let (ox, oy, dx) = (self.origin.0, self.origin.1, grid.dx);
        rows.par_chunks_mut(nx)
            .zip(deps.par_chunks_mut(nx))
            .zip(ph.par_chunks_mut(nx).zip(pv.par_chunks_mut(nx)))
            .zip(pp.par_chunks_mut(nx).zip(pd.par_chunks_mut(nx)))
            .enumerate()
            .map(|(wj, (((row, dep), (ph, pv)), (pp, pd)))| {
                let j = w.j0 + wj;
                let mut rs = RowSums::default();
                let (lo, hi) = spans[wj];
                for i in w.i0 + lo..w.i0 + hi {
                    let k = j * nx + i;
                    let c = &mut row[i];
                    if grid.absorbing[k] {
                        rs.lost_mix += c[0];
                        rs.lost_snow += c[1];
                        *c = [0.0; 4];
                        continue;
                    }
                    let fed = forcing.snow(k) > 0.0 || held.iter().any(|h| h.0 == k);
                    let mut cs = SourceSums::default();
                    sources::apply(c, grid, k, forcing.bed(k), fed, dt, &co, &mut cs);
                    dep[i] += cs.settled;
                    rs.src.add(&cs);
                    let [m, s, px, py] = *c;
                    if m > 0.0 {
                        let h = (m - s) / co.rho_a + s / co.rho_i;
                        let (u, v) = (px / m, py / m);
                        let q2 = grid.speed_t2(k, u, v);
                        let rho = m / h;
                        let drho = s * co.k / h;
                        ph[i] = ph[i].max(h);
                        pv[i] = pv[i].max(q2.sqrt());
                        pp[i] = pp[i].max(0.5e-3 * rho * q2);
                        pd[i] = pd[i].max(drho);
                        rs.mass += m;
                        rs.snow += s;
                        rs.ke += 0.5 * m * q2;
                        rs.max_speed = rs.max_speed.max(q2.sqrt());
                        rs.wet += 1;
                        let (ex, ey) = (i as f64 * dx - ox, j as f64 * dx - oy);
                        rs.front2 = rs.front2.max(ex * ex + ey * ey);
                        rs.i0 = rs.i0.min(i);
                        rs.i1 = rs.i1.max(i + 1);
                    }
                }
                rs
            })
            .collect_into_vec(&mut self.row_sums);
        let per_row = &self.row_sums;
        let mut step = CloudStep::default();
        let mut src = SourceSums::default();
        let mut wet = Window::default();
        for (wj, rs) in per_row.iter().enumerate() {
            src.add(&rs.src);
            self.budget.lost_mix += rs.lost_mix * a;
            self.budget.lost_snow += rs.lost_snow * a;
            step.mass += rs.mass;
            step.snow += rs.snow;
            step.kinetic_energy += rs.ke;
            step.wet_cells += rs.wet;
            step.max_speed = step.max_speed.max(rs.max_speed);
            step.front_distance = step.front_distance.max(rs.front2);
            let j = w.j0 + wj;
            if rs.wet > 0 {
                wet = wet.union(&Window {
                    i0: rs.i0,
                    i1: rs.i1,
                    j0: j,
                    j1: j + 1,
                });
                self.wet_rows[j] = (rs.i0, rs.i1);
            } else {
                self.wet_rows[j] = NO_SPAN;
            }
        }
        let s = src.scaled(a);
        self.budget.air_entrained += s.air_entrained;
        self.budget.settled += s.settled;
        self.budget.dissipated_snow += s.dissipated_snow;
        self.budget.dissipated_mix += s.dissipated_mix;
        step.front_distance = step.front_distance.sqrt();
        step.mass *= a;
        step.snow *= a;
        step.kinetic_energy *= a;
        for &(k, _) in &self.held {
            let (i, j) = (k % nx, k / nx);
            wet = wet.union(&Window {
                i0: i,
                i1: i + 1,
                j0: j,
                j1: j + 1,
            });
        }
        self.wet = wet;
        step
    }
}

/// Sums of one row of the sources pass.
#[derive(Clone, Copy, Debug)]
struct RowSums {
    src: SourceSums,
    lost_mix: f64,
    lost_snow: f64,
    mass: f64,
    snow: f64,
    ke: f64,
    max_speed: f64,
    front2: f64,
    wet: usize,
    i0: usize,
    i1: usize,
}

impl Default for RowSums {
    fn default() -> Self {
        RowSums {
            src: SourceSums::default(),
            lost_mix: 0.0,
            lost_snow: 0.0,
            mass: 0.0,
            snow: 0.0,
            ke: 0.0,
            max_speed: 0.0,
            front2: 0.0,
            wet: 0,
            i0: usize::MAX,
            i1: 0,
        }
    }
}
