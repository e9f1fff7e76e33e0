//! Particle -> mesh fields and peak fields (model.md §4.10). Work is
//! limited to the cells that hold mass (no whole-DEM work per step).
//!
//! The bilinear scatter runs in parallel without atomics and without
//! depending on the thread count: the particles (sorted by neighbour-grid
//! cell, row by row) are cut into bands of [`BAND_ROWS`] neighbour-grid rows;
//! the mesh rows a band writes to are known from its lowest and highest `y`,
//! and bands two apart never share a mesh row. So all even bands scatter at
//! once into disjoint slices of the grid, then all odd bands: each cell sums
//! its contributions in an order fixed by the particle order alone.

use crate::neighbours::{NeighbourGrid, SharedSlice};
use crate::particles::{Particles, ScatterCols};
use lawine_terrain::Mesh;
use rayon::prelude::*;

/// Neighbour-grid rows per scatter band (with `r_k = csz` a band of 2 rows
/// touches 4 mesh rows, so bands two apart are disjoint).
const BAND_ROWS: usize = 2;

/// Fewest particles for the parallel scatter (below, one thread scatters
/// them faster than two can be started).
const SCATTER_PAR_MIN: usize = 8192;

/// Fewest touched cells per task when finishing (the finishing runs beside the
/// permutation of the particles, and rayon balances the two).
const FINISH_MIN_LEN: usize = 2048;

/// A scatter band: its particles and the cells `[a, b)` their stencils reach.
type Band = (std::ops::Range<usize>, (usize, usize));

/// The current flow thickness and velocity rasters ([`Fields::current`]).
#[derive(Clone, Debug)]
pub struct CurrentFields {
    /// flow thickness [m]
    pub ft: Vec<f64>,
    /// flow velocity vector [m/s]
    pub v: [Vec<f64>; 3],
}

/// Current and peak fields on the mesh.
#[derive(Clone, Debug)]
pub struct Fields {
    pub ncols: usize,
    pub nrows: usize,
    /// flow mass per cell [kg]
    pub fm: Vec<f64>,
    /// scatter accumulators per cell: mass and the three momentum components
    acc: Vec<[f64; 4]>,
    /// the current flow velocity and thickness per cell, `(vx, vy, vz, ft)` [m/s, m]
    /// (interleaved for the per-particle interpolation, [`Fields::velocity`];
    /// read one cell at a time with [`Fields::ft_at`] / [`Fields::v_at`], whole with
    /// [`Fields::current`])
    cur: Vec<[f64; 4]>,
    /// peak flow thickness [m]
    pub pft: Vec<f64>,
    /// peak flow velocity [m/s]
    pub pfv: Vec<f64>,
    /// peak pressure [Pa]
    pub ppr: Vec<f64>,
    /// peak travel angle [deg]
    pub pta: Vec<f64>,
    /// detrained mass per cell, accumulated [kg]
    pub dm_det: Vec<f64>,
    /// cells that received mass in the last accumulation
    pub touched: Vec<usize>,
    /// the accumulation's before (reused buffer)
    prev_touched: Vec<usize>,
    ta: Vec<f64>,
    /// the last accumulation scattered travel angles into `ta`
    ta_used: bool,
    /// the scatter's bands (reused between steps)
    band_buf: Vec<Band>,
    /// cells each band touched first (reused between steps)
    band_touched: Vec<Vec<usize>>,
}

/// Add particles `range` (bilinear weights) into `acc` / `ta`, which hold the
/// cells from `off` on; new cells are appended to `touched`. The caller
/// guarantees that every stencil of the range lies inside the slices.
fn scatter(
    mesh: &Mesh,
    p: ScatterCols,
    range: std::ops::Range<usize>,
    off: usize,
    acc: &mut [[f64; 4]],
    ta: &mut [f64],
    travel_angle: Option<&[f64]>,
    touched: &mut Vec<usize>,
) {
    let nc = mesh.ncols;
    for k in range {
        let Some(s) = mesh.stencil(p.x[k], p.y[k]) else { continue };
        let c = s.cells(nc);
        let m = p.m[k];
        let (ux, uy, uz) = (p.ux[k], p.uy[k], p.uz[k]);
        // the two rows of the stencil as slices of two cells (three bounds checks, not four)
        let b = c[0] - off;
        let (lo, hi) = acc.split_at_mut(b + nc);
        let (lo, hi) = (&mut lo[b..b + 2], &mut hi[..2]);
        let [a0, a1] = lo else { unreachable!() };
        let [a2, a3] = hi else { unreachable!() };
        // the corners that held no mass and receive some, appended without a branch per
        // corner (each is written, the length moves on for the new ones only)
        touched.reserve(4);
        let spare = touched.spare_capacity_mut();
        let mut fresh = 0;
        for (q, a) in [a0, a1, a2, a3].into_iter().enumerate() {
            let mw = m * s.w[q];
            spare[fresh].write(c[q]);
            fresh += usize::from(a[0] == 0.0 && mw > 0.0);
            a[0] += mw;
            a[1] += mw * ux;
            a[2] += mw * uy;
            a[3] += mw * uz;
        }
        // SAFETY: the first `fresh` (at most 4) spare slots were written above
        unsafe { touched.set_len(touched.len() + fresh) };
        if let Some(tk) = travel_angle {
            // nearest cell
            let q = (0..4).max_by(|&a, &b| s.w[a].total_cmp(&s.w[b])).unwrap_or(0);
            let t = &mut ta[c[q] - off];
            *t = t.max(tk[k]);
        }
    }
}

impl Fields {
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
            touched: Vec::new(),
            prev_touched: Vec::new(),
            ta: z(),
            ta_used: false,
            band_buf: Vec::new(),
            band_touched: Vec::new(),
        }
    }

    /// Heap bytes held by the per-cell arrays (the list of touched cells included).
    pub fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let vecs = [&self.fm, &self.pft, &self.pfv, &self.ppr, &self.pta, &self.dm_det, &self.ta];
        vecs.iter().map(|v| v.capacity() * f).sum::<usize>()
            + (self.acc.capacity() + self.cur.capacity()) * 4 * f
            + (self.touched.capacity() + self.prev_touched.capacity()) * std::mem::size_of::<usize>()
    }

    /// Start an accumulation: the last one's cells become `prev_touched`.
    /// (`acc` and `ta` are zero everywhere: `finish` zeroes them after use.)
    fn begin_accumulation(&mut self) {
        std::mem::swap(&mut self.touched, &mut self.prev_touched);
        self.touched.clear();
    }

    /// Zero the current fields of the cells the last accumulation covered and
    /// this one did not (after the scatter: `acc` tells which cells got mass);
    /// the cells covered now are overwritten by `finish`. Serial: after a
    /// step most of these cells are covered again, and a few writes are left.
    fn zero_stale(&mut self) {
        for &c in &self.prev_touched {
            if self.acc[c][0] == 0.0 {
                self.fm[c] = 0.0;
                self.cur[c] = [0.0; 4];
            }
        }
    }

    /// Scatter particles (bilinear) and update FT, V, peaks, and the
    /// particles' thickness `h`. Every particle must have a valid stencil.
    /// Only the cells that receive mass are visited (and cleared next time).
    /// Serial: for particles in any order.
    pub fn update(&mut self, mesh: &Mesh, p: &mut Particles, rho: f64, travel_angle: Option<&[f64]>) {
        self.begin_accumulation();
        self.ta_used = travel_angle.is_some();
        scatter(
            mesh,
            p.scatter_cols(),
            0..p.len(),
            0,
            &mut self.acc,
            &mut self.ta,
            travel_angle,
            &mut self.touched,
        );
        self.zero_stale();
        self.finish_cells(mesh, rho);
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

    /// Size the scatter bands' lists of touched cells for particles sorted by
    /// `grid` (before the time loop, so that the loop seldom has to grow them:
    /// a band touches first about one cell per two to six particles; half a cell
    /// per particle is reserved, 4 bytes per particle).
    pub fn reserve_bands(&mut self, mesh: &Mesh, p: &Particles, grid: &NeighbourGrid) {
        let mut bands = std::mem::take(&mut self.band_buf);
        self.bands(mesh, p, grid, &mut bands);
        if self.band_touched.len() < bands.len() {
            self.band_touched.resize_with(bands.len(), Vec::new);
        }
        for (b, t) in bands.iter().zip(&mut self.band_touched) {
            t.reserve(b.0.len() / 2 + 64);
        }
        bands.clear();
        self.band_buf = bands;
    }

    /// Second part: the scatter of the particles (in the order [`Fields::begin`]
    /// saw) by bands, in parallel where they are disjoint; any order of the
    /// particles gives a correct sum (bands that could share a cell fall back to
    /// one serial scatter), and the order alone fixes the sums.
    pub fn accumulate(&mut self, mesh: &Mesh, p: ScatterCols, travel_angle: Option<&[f64]>) {
        let bands = std::mem::take(&mut self.band_buf);
        self.ta_used = travel_angle.is_some();
        // bands two apart never share a cell: each one starts where the one before it ended or later
        let disjoint = |par: usize| {
            let mut end = 0;
            bands.iter().skip(par).step_by(2).all(|b| {
                let ok = b.1 .0 >= end;
                end = b.1 .1;
                ok
            })
        };
        if bands.len() < 3 || !disjoint(0) || !disjoint(1) {
            scatter(mesh, p, 0..p.len(), 0, &mut self.acc, &mut self.ta, travel_angle, &mut self.touched);
        } else {
            let pr = p;
            let serial = p.len() < SCATTER_PAR_MIN;
            if self.band_touched.len() < bands.len() {
                self.band_touched.resize_with(bands.len(), Vec::new);
            }
            let acc = SharedSlice::new(&mut self.acc);
            let ta = SharedSlice::new(&mut self.ta);
            let with_ta = travel_angle.is_some();
            for par in 0..2 {
                let job = |(b, t): (&Band, &mut Vec<usize>)| {
                    let (parts, (off, end)) = (b.0.clone(), b.1);
                    // SAFETY: the bands of one parity own disjoint cell ranges (checked above),
                    // and nothing else touches `acc` / `ta` while they scatter
                    let (a, tv) = unsafe { (acc.slice(off..end), if with_ta { ta.slice(off..end) } else { &mut [][..] }) };
                    scatter(mesh, pr, parts, off, a, tv, travel_angle, t);
                };
                if serial {
                    // the same bands in the same order, on this thread: the same sums
                    bands.iter().zip(self.band_touched.iter_mut()).skip(par).step_by(2).for_each(job);
                } else {
                    // slices, not `skip`: rayon's `skip` spawns a heap-allocated job
                    bands[par..]
                        .par_iter()
                        .zip(self.band_touched[par..bands.len()].par_iter_mut())
                        .step_by(2)
                        .for_each(job);
                }
                for t in self.band_touched[..bands.len()].iter_mut().skip(par).step_by(2) {
                    self.touched.extend_from_slice(t);
                    t.clear();
                }
            }
        }
        self.band_buf = bands;
        self.zero_stale();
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

    /// Thickness, velocity and peaks in the touched cells (each cell on its
    /// own, in parallel), and `h` at the particles.
    /// Third part: thickness, velocity and peaks in the touched cells (each
    /// cell on its own); touches no particle.
    pub fn finish_cells(&mut self, mesh: &Mesh, rho: f64) {
        debug_assert!(
            {
                let mut t = self.touched.clone();
                t.sort_unstable();
                t.windows(2).all(|w| w[0] < w[1])
            },
            "a touched cell twice"
        );
        let area = &mesh.area;
        let acc = SharedSlice::new(&mut self.acc);
        let ta = SharedSlice::new(&mut self.ta);
        let fm = SharedSlice::new(&mut self.fm);
        let cur = SharedSlice::new(&mut self.cur);
        let pft = SharedSlice::new(&mut self.pft);
        let pfv = SharedSlice::new(&mut self.pfv);
        let ppr = SharedSlice::new(&mut self.ppr);
        let pta = SharedSlice::new(&mut self.pta);
        let ta_used = self.ta_used;
        self.touched.par_iter().with_min_len(FINISH_MIN_LEN).for_each(|&c| {
            // SAFETY: `touched` holds every cell once, so each index has one reader and writer;
            // the accumulators are zeroed for the next accumulation (`ta` is zero where unused)
            let [m, mx, my, mz] = unsafe { acc.get(c) };
            unsafe { acc.write(c, [0.0; 4]) };
            let tac = if ta_used {
                // SAFETY: as for `acc`
                unsafe {
                    let t = ta.get(c);
                    ta.write(c, 0.0);
                    t
                }
            } else {
                0.0
            };
            let ft = m / (area[c] * rho);
            let vx = mx / m;
            let vy = my / m;
            let vz = mz / m;
            let vm = (vx * vx + vy * vy + vz * vz).sqrt();
            let pr = rho * vm * vm;
            // SAFETY: `touched` holds every cell once, so each index has one writer
            // and no other reader
            unsafe {
                fm.write(c, m);
                cur.write(c, [vx, vy, vz, ft]);
                if ft > pft.get(c) {
                    pft.write(c, ft);
                }
                if vm > pfv.get(c) {
                    pfv.write(c, vm);
                }
                if pr > ppr.get(c) {
                    ppr.write(c, pr);
                }
                if ta_used && tac > pta.get(c) {
                    pta.write(c, tac);
                }
            }
        });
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

    /// Flow thickness of cell `c` [m].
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
