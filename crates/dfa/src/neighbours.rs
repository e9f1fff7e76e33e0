//! Cell-linked neighbour grid (model.md §4.7): cells of size `r_k / REACH`, a particle
//! belongs to the cell of index `round(x / cell)`, and its neighbours within `r_k` lie in
//! the `(2 REACH + 1)^2` cells around its own. Particles are counting-sorted by cell every
//! step over the active window only, so the arrays stream in cell order, and within each
//! cell by x, so that every row of cells is sorted by x (the SPH pair sum trims its rows
//! to the candidates within `r_k` in x).

use rayon::prelude::*;

/// Cells per kernel radius: the grid's cells are `r_k / REACH`, and a particle's
/// neighbours lie at most `REACH` cells away in each direction. 1: cells of `r_k`, 3 x 3
/// cells (9 `r_k^2`) per neighbourhood. 2 would cover 6.25 `r_k^2` (30 % fewer SPH
/// candidates) but, measured in round 10 (docs/performance.md), gains 8 % only on a dense
/// release and loses 3-7 % on avaAlr and avaHelixChannel: four times the cells in the
/// sort's window, and shorter bands (more partial groups of candidates).
pub const REACH: usize = 1;

/// Fewest particles per cell, on average over a row's cells from its first to its last
/// occupied one, for the row to be sorted by x: the SPH pair sum trims only bands longer than
/// `(2 REACH + 1)` times this (`pressure/pairs.rs`), and the sort by x costs more than it
/// saves in sparser rows (round 11, docs/performance.md).
pub(crate) const X_SORT_PER_CELL: usize = 8;

/// Groups of rows per thread for the sort by x after the serial counting sort.
const X_SORT_GROUPS: usize = 4;

/// Fewest particles per chunk of the parallel sort.
const SORT_MIN_CHUNK: usize = 8192;

/// A slice written from several threads at distinct indices.
#[derive(Clone, Copy)]
pub(crate) struct SharedSlice<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: only `write` / `get` touch the data, and their callers guarantee
// that no index is written by two threads or read while another writes it.
unsafe impl<T: Send> Send for SharedSlice<T> {}
unsafe impl<T: Send> Sync for SharedSlice<T> {}

impl<T: Copy> SharedSlice<T> {
    pub(crate) fn new(v: &mut [T]) -> Self {
        SharedSlice {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }
    /// # Safety
    /// No other thread accesses index `i` at the same time, and the slice
    /// outlives the writes.
    #[inline]
    pub(crate) unsafe fn write(&self, i: usize, v: T) {
        assert!(i < self.len);
        unsafe { *self.ptr.add(i) = v };
    }
    /// The elements `r` as a slice of their own.
    ///
    /// # Safety
    /// No other live slice or access overlaps `r`, and the data outlives it.
    #[allow(clippy::mut_from_ref)]
    #[inline]
    pub(crate) unsafe fn slice(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }
}

/// `v[c] = v[0] + ... + v[c]` in place (the counting sort's cell ends). With AVX-512 sixteen
/// counts per vector, else with AVX2 (the x86-64-v3 build) eight (a window of tens of
/// thousands of cells, mostly empty, was a chain of one addition per cell); integers: the
/// same sums either way.
fn inclusive_scan(v: &mut [u32]) {
    #[cfg(target_arch = "x86_64")]
    let (c0, mut run) = if crate::isa::avx512_available() {
        // SAFETY: the CPU runs AVX-512 (checked above)
        unsafe { sort_avx512::blocks(v) }
    } else {
        sort_avx2::blocks(v)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let (c0, mut run) = (0, 0u32);
    for s in &mut v[c0..] {
        run = run.wrapping_add(*s);
        *s = run;
    }
}

#[cfg(target_arch = "x86_64")]
mod sort_avx512 {
    use std::arch::x86_64::*;

    /// [`super::inclusive_scan`] of the whole blocks of sixteen; returns the first count left
    /// and the sum so far.
    ///
    /// # Safety
    /// The CPU runs AVX-512 F, DQ, VL, BW and CD.
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    pub(super) unsafe fn blocks(v: &mut [u32]) -> (usize, u32) {
        let zero = _mm512_setzero_si512();
        let last = _mm512_set1_epi32(15);
        let mut carry = zero;
        let mut c0 = 0;
        while c0 + 16 <= v.len() {
            // SAFETY: c0 + 16 <= v.len()
            let p = unsafe { v.as_mut_ptr().add(c0) } as *mut __m512i;
            let mut x = unsafe { _mm512_loadu_si512(p) };
            // lanes shifted up by 1, 2, 4, 8 (zeros in from below) and added: the block's prefix
            x = _mm512_add_epi32(x, _mm512_alignr_epi32::<15>(x, zero));
            x = _mm512_add_epi32(x, _mm512_alignr_epi32::<14>(x, zero));
            x = _mm512_add_epi32(x, _mm512_alignr_epi32::<12>(x, zero));
            x = _mm512_add_epi32(x, _mm512_alignr_epi32::<8>(x, zero));
            x = _mm512_add_epi32(x, carry);
            unsafe { _mm512_storeu_si512(p, x) };
            carry = _mm512_permutexvar_epi32(last, x);
            c0 += 16;
        }
        (c0, _mm_cvtsi128_si32(_mm512_castsi512_si128(carry)) as u32)
    }

    /// The window pass of the serial sort for the whole blocks of eight particles: each one's
    /// cell coordinates [`super::cell_of`] (the same product and sum, floor, and the saturating
    /// conversion: NaN to 0, beyond `i64` to its bounds) as `u32` bits into `ki` and `kj`, and
    /// their bounds `[imin, imax, jmin, jmax]`; returns the first particle left and the bounds.
    ///
    /// # Safety
    /// The CPU runs AVX-512 F, DQ, VL, BW and CD.
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    pub(super) unsafe fn cells(ic: f64, x: &[f64], y: &[f64], ki: &mut [u32], kj: &mut [u32]) -> (usize, [i64; 4]) {
        let n = x.len().min(y.len()).min(ki.len()).min(kj.len());
        let (icv, half) = (_mm512_set1_pd(ic), _mm512_set1_pd(0.5));
        let big = _mm512_set1_pd(9_223_372_036_854_775_808.0); // 2^63
        let max = _mm512_set1_epi64(i64::MAX);
        let cell = |v: __m512d| {
            let f = _mm512_roundscale_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(_mm512_add_pd(_mm512_mul_pd(v, icv), half));
            // truncation of an integral value; 2^63 and above saturate to i64::MAX, NaN to 0
            // (below -2^63 the conversion's own result, i64::MIN, is the saturated one)
            let t = _mm512_cvttpd_epi64(f);
            let t = _mm512_mask_mov_epi64(t, _mm512_cmp_pd_mask::<_CMP_GE_OQ>(f, big), max);
            _mm512_maskz_mov_epi64(_mm512_cmp_pd_mask::<_CMP_ORD_Q>(f, f), t)
        };
        let (mut imin, mut imax) = (_mm512_set1_epi64(i64::MAX), _mm512_set1_epi64(i64::MIN));
        let (mut jmin, mut jmax) = (imin, imax);
        let mut k = 0;
        while k + 8 <= n {
            // SAFETY: k + 8 <= n, within every slice
            let (i, j) = unsafe { (cell(_mm512_loadu_pd(x.as_ptr().add(k))), cell(_mm512_loadu_pd(y.as_ptr().add(k)))) };
            (imin, imax) = (_mm512_min_epi64(imin, i), _mm512_max_epi64(imax, i));
            (jmin, jmax) = (_mm512_min_epi64(jmin, j), _mm512_max_epi64(jmax, j));
            // SAFETY: as above (eight u32 each)
            unsafe {
                _mm256_storeu_si256(ki.as_mut_ptr().add(k) as *mut __m256i, _mm512_cvtepi64_epi32(i));
                _mm256_storeu_si256(kj.as_mut_ptr().add(k) as *mut __m256i, _mm512_cvtepi64_epi32(j));
            }
            k += 8;
        }
        let b = [
            _mm512_reduce_min_epi64(imin),
            _mm512_reduce_max_epi64(imax),
            _mm512_reduce_min_epi64(jmin),
            _mm512_reduce_max_epi64(jmax),
        ];
        (k, b)
    }
}

/// Round half up: `floor(x / cell + 0.5)` (as `x * (1 / cell)`); `floor` is one instruction
/// on the x86-64-v3 build (no libm call), the saturating cast gives 0 for NaN.
#[inline]
fn cell_of(inv_cell: f64, x: f64) -> i64 {
    (x * inv_cell + 0.5).floor() as i64
}

/// Neighbour cells of the current particle order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourGrid {
    /// the kernel radius \[m\] (the cells are `rk / REACH`)
    pub rk: f64,
    /// cell size `rk / REACH` \[m\]
    pub cell: f64,
    /// `1 / cell`
    inv_cell: f64,
    /// window origin (cell indices) and size
    pub i0: i64,
    /// (see `i0`)
    pub j0: i64,
    /// window columns
    pub ni: usize,
    /// window rows
    pub nj: usize,
    /// `start[c]..start[c+1]` are the particles of window cell `c`
    pub start: Vec<u32>,
    keys: Vec<u32>,
    /// one histogram per chunk (reused between sorts)
    hist: Vec<Vec<u32>>,
}

impl NeighbourGrid {
    /// An empty grid for the kernel radius `rk` \[m\] (cells of `rk / REACH`).
    pub fn new(rk: f64) -> Self {
        let cell = rk / REACH as f64;
        NeighbourGrid {
            rk,
            cell,
            inv_cell: 1.0 / cell,
            ..Default::default()
        }
    }

    /// Heap bytes of the per-window-cell arrays (cell starts and the sort's histograms).
    pub fn cell_bytes(&self) -> usize {
        (self.start.capacity() + self.hist.iter().map(|h| h.capacity()).sum::<usize>()) * std::mem::size_of::<u32>()
    }

    /// Grid cell index of the coordinate `x` (either axis, local coordinates) \[cells\].
    #[inline]
    pub fn cell_index(&self, x: f64) -> i64 {
        cell_of(self.inv_cell, x)
    }

    /// Counting-sort particles by cell, then each cell by x. Returns the permutation
    /// (new `k` = old `perm[k]`); particles of a cell at the same x keep their order.
    ///
    /// Parallel in three passes over as many contiguous chunks of particles as
    /// there are threads: cell indices and the window (min / max), keys and one
    /// histogram per chunk, then the scatter of each chunk from its own offsets
    /// (the chunk histograms combined in chunk order), and the cells by x. A stable
    /// counting sort has one result, and so has the stable sort of each cell: the
    /// permutation does not depend on the number of chunks.
    pub fn sort(&mut self, x: &[f64], y: &[f64], perm: &mut Vec<u32>) {
        self.sort_chunks(x, y, perm, rayon::current_num_threads());
    }

    /// [`NeighbourGrid::sort`] in at most `max_chunks` chunks (1: the serial sort).
    fn sort_chunks(&mut self, x: &[f64], y: &[f64], perm: &mut Vec<u32>, max_chunks: usize) {
        let n = x.len();
        // `keys` and `perm` are resized, not cleared: every entry is written below before it
        // is read (zeroing them was ~0.5 % of a step, on the field update's longer side)
        if n == 0 {
            perm.clear();
            self.ni = 0;
            self.nj = 0;
            self.start.clear();
            self.start.push(0);
            return;
        }
        let nch = if n < 2 * SORT_MIN_CHUNK {
            1
        } else {
            max_chunks.clamp(1, n / SORT_MIN_CHUNK)
        };
        let ch = n.div_ceil(nch);
        let ic = self.inv_cell;
        if nch == 1 {
            self.sort_serial(x, y, perm);
            return;
        }
        let lim = |(a, b, c, d): (i64, i64, i64, i64), (e, f, g, h): (i64, i64, i64, i64)| (a.min(e), b.max(f), c.min(g), d.max(h));
        let none = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        // the window (the chunked sort recomputes the cell indices for the keys; `sort_serial` keeps them)
        let (imin, imax, jmin, jmax) = x
            .par_chunks(ch)
            .zip(y.par_chunks(ch))
            .map(|(x, y)| {
                let mut w = none;
                for (&xk, &yk) in x.iter().zip(y) {
                    let (i, j) = (cell_of(ic, xk), cell_of(ic, yk));
                    w = lim(w, (i, i, j, j));
                }
                w
            })
            .reduce(|| none, lim);
        self.i0 = imin;
        self.j0 = jmin;
        self.ni = (imax - imin + 1) as usize;
        self.nj = (jmax - jmin + 1) as usize;
        let (ni, nc) = (self.ni, self.ni * self.nj);
        crate::grow::resize(&mut self.keys, n, 0);
        // keys and per-chunk histograms
        let mut hist = std::mem::take(&mut self.hist);
        hist.resize_with(n.div_ceil(ch), Vec::new);
        for h in hist.iter_mut() {
            h.clear();
            h.resize(nc, 0);
        }
        self.keys
            .par_chunks_mut(ch)
            .zip(x.par_chunks(ch).zip(y.par_chunks(ch)))
            .zip(hist.par_iter_mut())
            .for_each(|((keys, (x, y)), h)| {
                for (key, (&xk, &yk)) in keys.iter_mut().zip(x.iter().zip(y)) {
                    let (i, j) = (cell_of(ic, xk), cell_of(ic, yk));
                    let c = ((j - jmin) as usize) * ni + (i - imin) as usize;
                    *key = c as u32;
                    h[c] += 1;
                }
            });
        // cell starts, and each chunk's first slot per cell (chunks in order)
        // (every entry set below: resized, not cleared)
        self.start.resize(nc + 1, 0);
        let mut run = 0u32;
        for c in 0..nc {
            self.start[c] = run;
            for h in hist.iter_mut() {
                let cnt = h[c];
                h[c] = run;
                run += cnt;
            }
        }
        self.start[nc] = run;
        crate::grow::resize(perm, n, 0);
        let out = SharedSlice::new(perm);
        hist.par_iter_mut()
            .zip(self.keys.par_chunks(ch))
            .enumerate()
            .for_each(|(ci, (fill, keys))| {
                for (q, &c) in keys.iter().enumerate() {
                    let slot = &mut fill[c as usize];
                    // SAFETY: a counting sort gives every particle its own slot in 0..n
                    unsafe { out.write(*slot as usize, (ci * ch + q) as u32) };
                    *slot += 1;
                }
            });
        self.hist = hist;
        self.sort_cells_by_x(x, perm, nch);
    }

    /// Orders the particles of each cell by x (ties: in their order before, a stable
    /// sort), so that every row of the window is sorted by x (its cells partition it in x):
    /// the SPH pair sum (`pressure/pairs.rs`) trims each row to the candidates within
    /// `r_k` in x. An insertion sort of each row, which is the sort of each of its cells (two
    /// particles at the same x share their cell); the particles come in the last step's
    /// order, almost sorted, and the cells of a row in x order. Over `chunks` groups of whole
    /// rows in parallel: each row is sorted on its own, so the result does not depend on the
    /// groups.
    fn sort_cells_by_x(&self, x: &[f64], perm: &mut [u32], chunks: usize) {
        let (ni, nj, st) = (self.ni, self.nj, &self.start);
        let cells = |sl: &mut [u32], base: usize, rows: std::ops::Range<usize>| {
            for j in rows {
                let (a, b) = (st[j * ni] as usize, st[(j + 1) * ni] as usize);
                if b - a < 2 {
                    continue;
                }
                // the row's occupied cells, first to last: a sparse row stays in cell order
                let cs = &st[j * ni + 1..=(j + 1) * ni];
                let (first, last) = (cs.partition_point(|&c| c as usize <= a), cs.partition_point(|&c| (c as usize) < b));
                if b - a < X_SORT_PER_CELL * (last - first + 1) {
                    continue;
                }
                let row = &mut sl[a - base..b - base];
                // the largest x so far (the last of the sorted part)
                let mut top = x[row[0] as usize];
                for i in 1..row.len() {
                    let p = row[i];
                    let xp = x[p as usize];
                    if xp >= top {
                        top = xp;
                        continue;
                    }
                    let mut q = i;
                    while q > 0 && x[row[q - 1] as usize] > xp {
                        row[q] = row[q - 1];
                        q -= 1;
                    }
                    row[q] = p;
                }
            }
        };
        if chunks <= 1 || nj < 2 {
            cells(perm, 0, 0..nj);
            return;
        }
        let sh = SharedSlice::new(perm);
        (0..chunks).into_par_iter().for_each(|g| {
            let (ra, rb) = (self.row_at(g, chunks), self.row_at(g + 1, chunks));
            if ra >= rb {
                return;
            }
            let (a, b) = (st[ra * ni] as usize, st[rb * ni] as usize);
            // SAFETY: the groups' rows, and so their particles, do not overlap (row_at is
            // non-decreasing in g)
            let sl = unsafe { sh.slice(a..b) };
            cells(sl, a, ra..rb);
        });
    }

    /// Rows in `groups` runs of about equal particle counts: run `g` is the rows
    /// `row_at(g, groups)..row_at(g + 1, groups)`, starting at the first row whose first particle
    /// is at or after `g n / groups`, i.e. at the first row starting at or after the first
    /// cell that does (the cell starts are sorted); the rows after the last particle, empty,
    /// may be left out of every run.
    pub(crate) fn row_at(&self, g: usize, groups: usize) -> usize {
        let (ni, nj, st) = (self.ni, self.nj, &self.start);
        let want = g * st[ni * nj] as usize / groups;
        st.partition_point(|&c| (c as usize) < want).div_ceil(ni).min(nj)
    }

    /// [`NeighbourGrid::sort`] with the caller's buffer for the cell keys (the
    /// solver lends a permutation buffer, free at that moment: the grid then
    /// holds no per-particle array of its own), in at most `max_chunks` chunks
    /// (the solver sorts beside the scatter and leaves it the other threads; the
    /// result is the same for any number).
    pub fn sort_with(&mut self, x: &[f64], y: &[f64], perm: &mut Vec<u32>, keys: &mut Vec<u32>, max_chunks: usize) {
        std::mem::swap(&mut self.keys, keys);
        self.sort_chunks(x, y, perm, max_chunks);
        std::mem::swap(&mut self.keys, keys);
    }

    /// [`NeighbourGrid::sort`] on one thread (small runs), the same result with
    /// fewer passes over the window's cells: the cell coordinates of the
    /// window pass are kept (as `u32` bits in `keys` and `perm`), the counts
    /// go into `start[c]`, an inclusive scan turns them into cell ends, and
    /// the particles are placed from the last one down (which keeps them in
    /// order within a cell), leaving each cell's start in place.
    fn sort_serial(&mut self, x: &[f64], y: &[f64], perm: &mut Vec<u32>) {
        let n = x.len();
        let ic = self.inv_cell;
        // window pass: the cell coordinates (two's complement bits) and their bounds (into
        // every entry of `keys` and `perm`)
        crate::grow::resize(&mut self.keys, n, 0);
        crate::grow::resize(perm, n, 0);
        // the whole vector blocks first (none without AVX2), then the rest one by one
        #[cfg(target_arch = "x86_64")]
        let (k0, [mut imin, mut imax, mut jmin, mut jmax]) = if crate::isa::avx512_available() {
            // SAFETY: the CPU runs AVX-512 (checked above)
            unsafe { sort_avx512::cells(ic, x, y, &mut self.keys, perm) }
        } else {
            sort_avx2::cells(ic, x, y, &mut self.keys, perm, cell_of)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (k0, [mut imin, mut imax, mut jmin, mut jmax]) = (0, [i64::MAX, i64::MIN, i64::MAX, i64::MIN]);
        let (keys, perm_rest) = (&mut self.keys[k0..], &mut perm[k0..]);
        for (((ki, kj), &xk), &yk) in keys.iter_mut().zip(perm_rest.iter_mut()).zip(&x[k0..]).zip(&y[k0..]) {
            let (i, j) = (cell_of(ic, xk), cell_of(ic, yk));
            (imin, imax, jmin, jmax) = (imin.min(i), imax.max(i), jmin.min(j), jmax.max(j));
            (*ki, *kj) = (i as u32, j as u32);
        }
        self.i0 = imin;
        self.j0 = jmin;
        self.ni = (imax - imin + 1) as usize;
        self.nj = (jmax - jmin + 1) as usize;
        let (ni, nc) = (self.ni, self.ni * self.nj);
        // keys (cells in the window) and counts in start[c]
        self.start.clear();
        self.start.resize(nc + 1, 0);
        let (i0, j0) = (imin as u32, jmin as u32);
        for (ki, &kj) in self.keys.iter_mut().zip(perm.iter()) {
            // the offsets are the coordinates' differences, also in wrapping u32 arithmetic
            let c = (kj.wrapping_sub(j0) as usize) * ni + ki.wrapping_sub(i0) as usize;
            *ki = c as u32;
            self.start[c] += 1;
        }
        // inclusive scan: start[c] = end of cell c
        inclusive_scan(&mut self.start[..nc]);
        // from the last particle down: each takes the last free slot of its cell, which
        // leaves start[c] at the start of cell c; the end of the last cell is n
        for (k, &c) in self.keys.iter().enumerate().rev() {
            let e = &mut self.start[c as usize];
            *e -= 1;
            perm[*e as usize] = k as u32;
        }
        self.start[nc] = n as u32;
        // the rows by x in groups that another thread can take over (the solver sorts beside the
        // scatter: the thread that finishes the scatter first helps with the rest)
        let t = rayon::current_num_threads();
        self.sort_cells_by_x(x, perm, if t > 1 { X_SORT_GROUPS * t } else { 1 });
    }

    /// Ranges of particle indices (in sorted order) in the `(2 REACH + 1)^2` block of
    /// cells around the cell of (x, y), which holds every particle within `rk` (horizontal
    /// distance). Calls `f(range)` for each row band.
    #[inline]
    pub fn for_each_near(&self, x: f64, y: f64, f: impl FnMut(std::ops::Range<usize>)) {
        if self.ni == 0 {
            return;
        }
        self.for_each_near_cell(self.cell_index(x), self.cell_index(y), f);
    }

    /// [`NeighbourGrid::for_each_near`] of the cell `(ci, cj)` (grid indices, not window
    /// offsets); the grid must not be empty.
    #[inline]
    fn for_each_near_cell(&self, ci: i64, cj: i64, mut f: impl FnMut(std::ops::Range<usize>)) {
        let ci = ci - self.i0;
        let cj = cj - self.j0;
        let r = REACH as i64;
        let ia = (ci - r).max(0);
        let ib = (ci + r).min(self.ni as i64 - 1);
        if ia > ib {
            return;
        }
        for dj in -r..=r {
            let j = cj + dj;
            if j < 0 || j >= self.nj as i64 {
                continue;
            }
            let row = j as usize * self.ni;
            let a = self.start[row + ia as usize] as usize;
            let b = self.start[row + ib as usize + 1] as usize;
            if b > a {
                f(a..b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serial sort (small runs) and the chunked one give the same
    /// permutation and cell starts: by cell, within a cell by x (ties in the order before)
    /// in the dense rows, in the order before in the sparse ones.
    #[test]
    fn serial_and_chunked_sorts_agree() {
        let mut s = 3u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 3 * SORT_MIN_CHUNK;
        // a corner below the origin too (negative cell indices)
        let (mut x, y): (Vec<f64>, Vec<f64>) = (0..n).map(|_| (300.0 * r() - 4.0, 120.0 * r() - 3.0)).unzip();
        // ties in x (the order before decides)
        for k in (7..n).step_by(7) {
            x[k] = x[k - 7];
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let (mut a, mut pa) = (NeighbourGrid::new(5.0), vec![]);
        pool.install(|| a.sort(&x, &y, &mut pa));
        assert!(a.hist.len() > 1, "the chunked path ran");
        let (mut b, mut pb) = (NeighbourGrid::new(5.0), vec![]);
        b.sort_serial(&x, &y, &mut pb);
        assert_eq!((a.i0, a.j0, a.ni, a.nj), (b.i0, b.j0, b.ni, b.nj));
        assert!(a.i0 < 0 && a.j0 < 0);
        assert!(pa == pb && a.start == b.start);
        // a row with X_SORT_PER_CELL particles per cell from its first to its last occupied one
        // is sorted by x, ties in the original order; a sparser one stays in the original order
        // within each cell
        let (mut dense, mut sparse) = (0, 0);
        for j in 0..b.nj {
            let cells = j * b.ni..(j + 1) * b.ni;
            let occupied: Vec<usize> = cells.clone().filter(|&c| b.start[c + 1] > b.start[c]).collect();
            let r = &pb[b.start[cells.start] as usize..b.start[cells.end] as usize];
            let span = occupied.last().map_or(0, |l| l - occupied[0] + 1);
            if r.len() >= 2 && r.len() >= X_SORT_PER_CELL * span {
                dense += 1;
                assert!(
                    r.windows(2).all(|w| {
                        let (p, q) = (x[w[0] as usize], x[w[1] as usize]);
                        p < q || (p == q && w[0] < w[1])
                    }),
                    "row {j}"
                );
            } else {
                sparse += 1;
                for c in cells {
                    let r = &pb[b.start[c] as usize..b.start[c + 1] as usize];
                    assert!(r.windows(2).all(|w| w[0] < w[1]), "row {j}");
                }
            }
        }
        assert!(dense > 10 && sparse >= 1, "{dense} dense rows, {sparse} sparse");
        for c in 0..b.ni * b.nj {
            for &k in &pb[b.start[c] as usize..b.start[c + 1] as usize] {
                let (i, j) = (b.cell_index(x[k as usize]) - b.i0, b.cell_index(y[k as usize]) - b.j0);
                assert_eq!(j as usize * b.ni + i as usize, c);
            }
        }
    }
    #[test]
    fn sort_groups_by_cell_and_finds_all_pairs_within_radius() {
        // pseudo-random points
        let mut x = vec![];
        let mut y = vec![];
        let mut s = 1u64;
        for _ in 0..500 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            x.push(((s >> 11) as f64 / (1u64 << 53) as f64) * 60.0);
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            y.push(((s >> 11) as f64 / (1u64 << 53) as f64) * 40.0 + 10.0);
        }
        let mut g = NeighbourGrid::new(5.0);
        let mut perm = vec![];
        g.sort(&x, &y, &mut perm);
        let xs: Vec<f64> = perm.iter().map(|&p| x[p as usize]).collect();
        let ys: Vec<f64> = perm.iter().map(|&p| y[p as usize]).collect();
        for k in 0..xs.len() {
            let mut found = 0;
            g.for_each_near(xs[k], ys[k], |r| {
                for l in r {
                    if ((xs[l] - xs[k]).powi(2) + (ys[l] - ys[k]).powi(2)).sqrt() < 5.0 {
                        found += 1;
                    }
                }
            });
            let brute = (0..xs.len())
                .filter(|&l| ((xs[l] - xs[k]).powi(2) + (ys[l] - ys[k]).powi(2)).sqrt() < 5.0)
                .count();
            assert_eq!(found, brute);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod sort_avx2;
#[cfg(test)]
mod sort_tests;
