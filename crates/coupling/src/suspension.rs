//! The dense flow's hand-over to the cloud (docs/model.md §7.4, steps 2-3 of the coupled step):
//! the particles binned by cloud cell give each cell's dense mass, mean velocity and mean
//! slope-normal thickness; a covered cell (thickness above `psa_h_min_dense`) moves the cloud's
//! bed, and suspends `Q dt = psa_susp_coeff ρ_d max(0, |u_d| − psa_susp_u_crit) dt` \[kg/m²\] of
//! snow (plus `psa_entrained_fraction` of what the dense flow entrained there in this step),
//! at most `psa_max_take` of the cell's dense mass. That snow is taken from the cell's particles
//! in proportion to their mass: what the particles lose is exactly what the cloud gains.

use lawine_psa::{CloudGrid, Forcing, PsaParams};

/// Per-cloud-cell sums of the dense particles, reused between steps.
#[derive(Default)]
pub struct Binning {
    /// mass \[kg\] and momentum (x, y, z) \[kg m/s\] per touched cell
    sums: Vec<[f64; 4]>,
    /// extra snow to hand over per cell \[kg\] (from entrainment)
    extra: Vec<f64>,
    /// cloud cell of each particle (usize::MAX: outside the grid)
    cell_of: Vec<usize>,
    touched: Vec<usize>,
    /// share of its mass each touched cell gives away
    share: Vec<f64>,
    /// cells with entrained snow to hand over
    extra_touched: Vec<usize>,
}

/// The dense particles as the hand-over reads them (local coordinates, as in the dense mesh).
pub struct DenseView<'a> {
    /// x \[m\]
    pub x: &'a [f64],
    /// y \[m\]
    pub y: &'a [f64],
    /// mass \[kg\]
    pub m: &'a [f64],
    /// velocity \[m/s\]
    pub ux: &'a [f64],
    /// velocity \[m/s\]
    pub uy: &'a [f64],
    /// velocity \[m/s\]
    pub uz: &'a [f64],
    /// dense-flow density \[kg/m³\]
    pub rho: f64,
}

impl Binning {
    /// An empty binning for `grid`.
    pub fn new(grid: &CloudGrid) -> Self {
        Binning {
            sums: vec![[0.0; 4]; grid.len()],
            extra: vec![0.0; grid.len()],
            share: vec![0.0; grid.len()],
            cell_of: vec![],
            touched: vec![],
            extra_touched: vec![],
        }
    }

    /// Bytes held: per cloud cell (sums, extra, share) and per particle (its cell).
    pub fn heap_bytes(&self) -> usize {
        self.sums.capacity() * 32 + (self.extra.capacity() + self.share.capacity() + self.cell_of.capacity() + self.touched.capacity()) * 8
    }

    /// Add `kg` of snow the dense flow entrained at local (x, y) to the hand-over of that cell
    /// (the caller scales it by `psa_entrained_fraction`).
    pub fn add_entrained(&mut self, grid: &CloudGrid, x: f64, y: f64, kg: f64) {
        if let Some(k) = grid.cell_at_local(x, y) {
            if self.extra[k] == 0.0 {
                self.extra_touched.push(k);
            }
            self.extra[k] += kg;
        }
    }

    /// Fill `forcing` for a dense step `dt` and the share of its mass every particle gives
    /// away (`take\[p\]`, in particle order). Returns the snow handed over \[kg\], summed in cell
    /// order of first touch (the same every run).
    pub fn hand_over(
        &mut self,
        grid: &CloudGrid,
        p: &PsaParams,
        d: &DenseView,
        dt: f64,
        forcing: &mut Forcing,
        take: &mut Vec<f64>,
    ) -> f64 {
        forcing.clear();
        let n = d.x.len();
        self.cell_of.clear();
        self.cell_of.reserve(n);
        for q in 0..n {
            let k = grid.cell_at_local(d.x[q], d.y[q]).unwrap_or(usize::MAX);
            self.cell_of.push(k);
            if k == usize::MAX || grid.absorbing[k] {
                continue;
            }
            let s = &mut self.sums[k];
            if s[0] == 0.0 {
                self.touched.push(k);
            }
            s[0] += d.m[q];
            s[1] += d.m[q] * d.ux[q];
            s[2] += d.m[q] * d.uy[q];
            s[3] += d.m[q] * d.uz[q];
        }
        let a = grid.area();
        let mut total = 0.0;
        for &k in &self.touched {
            let [m, mx, my, mz] = self.sums[k];
            if m <= 0.0 {
                continue;
            }
            let (u, v, w) = (mx / m, my / m, mz / m);
            // mean slope-normal thickness over the cell: mass over density and true area
            let h = m * grid.cos_t[k] / (d.rho * a);
            if h <= p.psa_h_min_dense {
                self.share[k] = 0.0;
                continue;
            }
            let speed = (u * u + v * v + w * w).sqrt();
            let q = p.psa_susp_coeff * d.rho * (speed - p.psa_susp_u_crit).max(0.0);
            let kg = (q * dt * a + self.extra[k]).min(p.psa_max_take * m);
            self.share[k] = kg / m;
            total += kg;
            forcing.set(k, [u, v], kg / a);
        }
        take.clear();
        take.extend(
            self.cell_of
                .iter()
                .map(|&k| if k == usize::MAX || grid.absorbing[k] { 0.0 } else { self.share[k] }),
        );
        for &k in &self.touched {
            self.sums[k] = [0.0; 4];
            self.share[k] = 0.0;
            self.extra[k] = 0.0;
        }
        self.touched.clear();
        // entrained snow of cells without particles now stays with the dense flow
        for &k in &self.extra_touched {
            self.extra[k] = 0.0;
        }
        self.extra_touched.clear();
        total
    }
}
