//! The SPH gradient sums of options 1 and 2 for every particle at once, each pair of
//! neighbours evaluated once (model.md §4.7):
//! `s_k = sum_l m_l dW/dr(r_kl) (x_l - x_k) / r_kl` and `s_l` gets the same kernel
//! factor `w_kl = dW/dr(r_kl) / r_kl` with `m_k` and the opposite sign. The kernel (a square
//! root and a division per pair, the cost of the sum) is evaluated half as often as by a
//! sum per particle over its neighbour cells.
//!
//! Particles are sorted by the neighbour grid ([`NeighbourGrid`], cells of `r_k / R` with
//! `R = REACH` (2), row by row). A particle `k` of cell `(i, j)` takes the pairs with the
//! particles after it in its row's band (the rest of its cell and cells `i + 1 ..= i + R`)
//! and with the whole bands of rows `j + 1 ..= j + R` (cells `i - R ..= i + R`): every pair
//! of the `(2 R + 1)^2` neighbourhoods once. The pairs of row `j` write the sums of rows
//! `j ..= j + R` only, so the rows `j = 0 mod (R + 1)` run in parallel, then the rows
//! `j = 1 mod (R + 1)`, and so on: every particle's sum receives its terms in one order fixed
//! by the particle order alone (row by row in that order of phases, each row's pairs in
//! particle order), never by the thread count.
//!
//! Per particle the pairs run over contiguous slices of the single-precision copies
//! ([`SphPoints32`]) in groups of `LANES` (8) candidates: one AVX2 vector per group, or two
//! groups per AVX-512 vector where the CPU has AVX-512 (F, DQ, VL, BW, CD; detected at run
//! time), with the particle's own partial sums in sixteen lanes (candidate `q` of a band into
//! lane `q mod 16`, added in f64 in a fixed order at the end) and the candidates' sums updated
//! in place (load, fused multiply-add, store). The portable path does the same operations lane by lane: the
//! same bits on every path.

use super::sph::{Kernel, SphPoints32};
use crate::balance::{two_sided, PhaseSplits};
use crate::neighbours::{NeighbourGrid, SharedSlice, REACH, X_SORT_PER_CELL};

/// Candidates per group: one AVX2 vector of eight f32.
pub(crate) const LANES: usize = 8;

/// Lanes of a particle's own partial sums: candidate `q` of a band adds into lane `q mod 16`
/// (two groups of eight, one AVX-512 vector), so that consecutive groups do not wait for each
/// other's sums.
const OWN: usize = 2 * LANES;

/// The candidate bands of one particle: the rest of its row's band, then one band per row above.
type Bands = [std::ops::Range<usize>; REACH + 1];

/// The x, y, z sums of the rows one job writes.
type Sums<'a> = [&'a mut [f32]; 3];

/// Longest band of candidates taken whole, not trimmed to `r_k` in x (the three ends found
/// cost about as much as the group of eight or so they save in a band this long).
const TRIM_MIN: usize = (2 * REACH + 1) * X_SORT_PER_CELL;

/// Fewest particles for the parallel rows (fewer: one thread, the same sums). 512, not 2 048,
/// since the pool's threads wait awake through a step (`awake.rs`): a flow that thins out
/// (`lawine topo inclined` ends with 504 particles) ran its pair sums on one thread while the
/// other waited (performance.md round 21).
const PAR_MIN: usize = 512;

/// The gradient sums `s_k = sum_l m_l dW/dr(r_kl) (x_l - x_k) / r_kl` (= -rho grad h) of
/// options 1 and 2 for every particle of one order (x, y, z components;
/// `gradient_sums` computes them).
#[derive(Clone, Copy)]
pub struct GradSums<'a> {
    /// x components
    pub x: &'a [f32],
    /// y components
    pub y: &'a [f32],
    /// z components (zero for option 1)
    pub z: &'a [f32],
}

impl GradSums<'_> {
    /// No sums (the pressure of this run reads none).
    pub const NONE: GradSums<'static> = GradSums { x: &[], y: &[], z: &[] };
}

/// Kernel constants in single precision.
#[derive(Clone, Copy)]
pub(crate) struct Kernel32 {
    rk: f32,
    rk2: f32,
    rmin: f32,
}

impl Kernel32 {
    pub(crate) fn of(kn: &Kernel) -> Self {
        Kernel32 {
            rk: kn.rk as f32,
            rk2: (kn.rk * kn.rk) as f32,
            rmin: kn.rmin() as f32,
        }
    }
}

/// The gradient sums `s_k` ([`GradSums`]) of every particle (options 1 and 2; `three_d`: option 2, the
/// distances in 3-D) into `out` (x, y, z components, each as long as the particles; the z
/// component stays zero for option 1), from the single-precision copies `p` of the
/// particles sorted by `grid`. Public for the benchmark (`cargo bench -p lawine-dfa --bench
/// stages -- pair_sums`); the solver calls it through the pressure stage.
pub fn gradient_sums(p: &SphPoints32, grid: &NeighbourGrid, kn: &Kernel, three_d: bool, out: [&mut [f32]; 3]) {
    gradient_sums_split(p, grid, kn, three_d, out, &mut Default::default())
}

/// [`gradient_sums`] with the time step's split of each phase's tasks between two threads
/// (`balance.rs`; the same sums whatever the split).
pub(crate) fn gradient_sums_split(
    p: &SphPoints32,
    grid: &NeighbourGrid,
    kn: &Kernel,
    three_d: bool,
    out: [&mut [f32]; 3],
    split: &mut PhaseSplits,
) {
    sums_by::<false>(p, grid, kn, three_d, true, out, split)
}

/// [`gradient_sums`], with `PORTABLE` by the portable pairs on every build (tests).
/// `wide`: by the AVX-512 pairs where the CPU has them (false: the AVX2 pairs, tests).
fn sums_by<const PORTABLE: bool>(
    p: &SphPoints32,
    grid: &NeighbourGrid,
    kn: &Kernel,
    three_d: bool,
    wide: bool,
    out: [&mut [f32]; 3],
    split: &mut PhaseSplits,
) {
    let n = p.x.len();
    assert!(p.y.len() == n && p.z.len() == n && p.md.len() == n && out.iter().all(|o| o.len() == n));
    let (ni, nj) = (grid.ni, grid.nj);
    if n == 0 || ni == 0 || nj == 0 {
        return;
    }
    assert!(
        grid.start.len() == ni * nj + 1 && grid.start[ni * nj] as usize == n,
        "the grid sorted these particles"
    );
    let k32 = Kernel32::of(kn);
    #[cfg(target_arch = "x86_64")]
    let wide = wide && !PORTABLE && avx512::available();
    #[cfg(not(target_arch = "x86_64"))]
    let wide = wide && false;
    let sh = out.map(SharedSlice::new);
    let job = |j: usize, phase: usize| {
        let lo = grid.start[j * ni] as usize;
        let hi = grid.start[(j + REACH + 1).min(nj) * ni] as usize;
        // SAFETY: the sums of rows j ..= j + REACH; the jobs of one phase are the rows
        // j = phase mod (REACH + 1) (REACH + 1 apart, so their ranges do not overlap) and the
        // phases run one after the other; `lo..hi` lies in the particles (the cell starts are
        // sorted, the last is n)
        let mut acc = [0, 1, 2].map(|c| unsafe { sh[c].slice(lo..hi) });
        if phase == 0 {
            // the first writes to rows j ..= j + REACH (j = 0 mod REACH + 1): from zero
            for a in acc.iter_mut() {
                a.fill(0.0);
            }
        }
        match (three_d, wide) {
            // SAFETY: `wide` only where the CPU has AVX-512 (`avx512::available`)
            #[cfg(target_arch = "x86_64")]
            (true, true) => unsafe { avx512::row::<true>(j, p, grid, &k32, lo, &mut acc) },
            #[cfg(target_arch = "x86_64")]
            (false, true) => unsafe { avx512::row::<false>(j, p, grid, &k32, lo, &mut acc) },
            #[cfg(not(target_arch = "x86_64"))]
            (_, true) => unreachable!("AVX-512 on x86-64 only"),
            (true, false) => row::<true, PORTABLE, false>(j, p, grid, &k32, lo, &mut acc),
            (false, false) => row::<false, PORTABLE, false>(j, p, grid, &k32, lo, &mut acc),
        }
    };
    const PHASES: usize = REACH + 1;
    // the rows cut into TASKS runs of about equal particle counts (`NeighbourGrid::row_at`: a
    // flow fills a part of the grid's rows, unevenly, and a task per row left one thread idle a
    // fifth of the time); a row whose band holds no particle has nothing to do (nothing to zero
    // either)
    let run = |t: usize, phase: usize| {
        let (a, b) = (grid.row_at(t, TASKS), grid.row_at(t + 1, TASKS));
        let a = a + (PHASES + phase - a % PHASES) % PHASES;
        for j in (a..b).step_by(PHASES) {
            if grid.start[j * ni] != grid.start[(j + REACH + 1).min(nj) * ni] {
                job(j, phase);
            }
        }
    };
    for phase in 0..PHASES.min(nj) {
        if n < PAR_MIN || rayon::current_num_threads() == 1 {
            (0..TASKS).for_each(|t| run(t, phase));
        } else {
            two_sided(&mut split[phase], TASKS, |t| run(t, phase));
        }
    }
}

/// Tasks per phase of the pair sums ([`gradient_sums`]): runs of rows of about `n / TASKS`
/// particles each (the sums do not depend on it: the rows of a phase write disjoint sums).
const TASKS: usize = 32;

/// The pairs of the particles of row `j`; `acc` holds the sums of rows `j ..= j + REACH`
/// (particles `base..`). `WIDE`: by the AVX-512 pairs (only inside [`avx512::row`]).
#[inline(always)]
fn row<const THREE_D: bool, const PORTABLE: bool, const WIDE: bool>(
    j: usize,
    p: &SphPoints32,
    grid: &NeighbourGrid,
    kn: &Kernel32,
    base: usize,
    acc: &mut Sums,
) {
    let (ni, nj, st) = (grid.ni, grid.nj, &grid.start);
    let r0 = j * ni;
    let comps = if THREE_D { 3 } else { 2 };
    // the row's cell starts; its occupied cells found by bisection, not cell by cell (the
    // window of a long, narrow flow is mostly empty)
    let cells = &st[r0..=r0 + ni];
    let (mut a, end) = (cells[0] as usize, cells[ni] as usize);
    // rows j ..= j + REACH sorted by x (the grid's sort orders the cells of dense rows by x):
    // a band in a sorted row is trimmed to the candidates within r_k in x, along a sorted own
    // row; a row out of order (a sparse one) takes the whole bands of its cells
    let sorted: [bool; REACH + 1] = std::array::from_fn(|d| {
        j + d >= nj || {
            let r = st[(j + d) * ni] as usize..st[(j + d + 1) * ni] as usize;
            p.x[r].windows(2).all(|w| w[0] <= w[1])
        }
    });
    // the trimmed bands' ends in the sorted rows, each non-decreasing along the row: the
    // own row's end, the starts and ends in the rows above
    let (mut e, mut lo, mut hi) = (0usize, [0usize; REACH], [0usize; REACH]);
    let mut next: Option<usize> = None;
    while a < end {
        // the cell of particle `a`: the last one that starts at or before it; the cell after
        // the last one where that is occupied (a dense row), else by bisection
        let i = match next {
            Some(c) if cells[c + 1] as usize > a => c,
            _ => cells.partition_point(|&c| c as usize <= a) - 1,
        };
        next = Some(i + 1);
        let b = cells[i + 1] as usize;
        let (first, last) = (i.saturating_sub(REACH), (i + REACH).min(ni - 1));
        // the bands of the rows above: cells first ..= last
        let above: [std::ops::Range<usize>; REACH] = std::array::from_fn(|d| {
            let r = r0 + (d + 1) * ni;
            if j + d + 1 < nj {
                st[r + first] as usize..st[r + last + 1] as usize
            } else {
                0..0
            }
        });
        let own_end = st[r0 + last + 1] as usize;
        for k in a..b {
            // candidate `l` lies beyond r_k to the left / right of `k`: then its distance, which
            // the kernel computes from the same `dx` (d2 = dx dx + dy dy + dz dz with fused
            // multiply-adds, never below the rounded dx dx), is not within r_k either, and the
            // pair adds exactly zero: trimming it changes no sum
            let xk = p.x[k];
            let mut bands: Bands = Default::default();
            // a short band is taken whole: trimming it would save less than it costs (the
            // ends `e`, `lo`, `hi` are left behind, still lower bounds of the next ones)
            bands[0] = if sorted[0] && own_end - (k + 1) > TRIM_MIN {
                e = first_of::<true, PORTABLE>(p.x, e.max(k + 1), own_end, xk, kn.rk2);
                k + 1..e
            } else {
                k + 1..own_end
            };
            for d in 0..REACH {
                let r = above[d].clone();
                // the ends move forward with `xk`: only along a sorted own row (a sparse row
                // below a dense one is not sorted by x, and its particles' bands are taken whole)
                bands[d + 1] = if sorted[0] && sorted[d + 1] && r.len() > TRIM_MIN {
                    lo[d] = first_of::<false, PORTABLE>(p.x, lo[d].max(r.start), r.end, xk, kn.rk2);
                    hi[d] = first_of::<true, PORTABLE>(p.x, hi[d].max(lo[d]), r.end, xk, kn.rk2);
                    lo[d]..hi[d]
                } else {
                    r
                };
            }
            let s = pair_sums::<THREE_D, PORTABLE, WIDE>(p, k, bands, kn, base, acc);
            // the particle's own lanes added to what the pairs before it gave
            for c in 0..comps {
                let v = &mut acc[c][k - base];
                *v = (*v as f64 + s[c]) as f32;
            }
        }
        a = b;
    }
}

/// In a row sorted by x, the first candidate `l` of `from..to` (`to` if none) that lies
/// beyond `r_k` of `xk` to the right (`RIGHT`), or that does not lie beyond it to the left
/// (`!RIGHT`): `dx = x_l - xk` (f32, as the kernel computes it) with `dx dx >= r_k^2` (f32)
/// and `dx > 0` (`dx < 0`). Along a sorted row both are monotone, so the candidates from
/// the first `!RIGHT` one to the first `RIGHT` one are those within `r_k` in x.
#[inline(always)]
fn first_of<const RIGHT: bool, const PORTABLE: bool>(x: &[f32], from: usize, to: usize, xk: f32, rk2: f32) -> usize {
    assert!(to <= x.len());
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !PORTABLE {
        return avx2::first_of::<RIGHT>(x, from, to, xk, rk2);
    }
    let stop = |v: f32| {
        let dx = v - xk;
        let far = dx * dx >= rk2;
        if RIGHT {
            far && dx > 0.0
        } else {
            !(far && dx < 0.0)
        }
    };
    let mut l = from;
    while l < to && !stop(x[l]) {
        l += 1;
    }
    l
}

/// The sixteen lanes of the partial sums added in f64 in a fixed order: lane `l` and lane
/// `l + 8` first, then the eight sums by the tree ((w0 + w1) + (w2 + w3)) + ((w4 + w5) + (w6 +
/// w7)).
#[inline]
fn lane_sums(acc: &[[f32; OWN]; 3]) -> [f64; 3] {
    let lanes = |a: [f32; OWN]| {
        let w: [f64; LANES] = std::array::from_fn(|l| f64::from(a[l]) + f64::from(a[l + LANES]));
        ((w[0] + w[1]) + (w[2] + w[3])) + ((w[4] + w[5]) + (w[6] + w[7]))
    };
    [lanes(acc[0]), lanes(acc[1]), lanes(acc[2])]
}

/// The pairs of particle `k` with the candidates of `bands` (after `k` in the sorted
/// order, inside `base..base + acc[0].len()`): returns `k`'s own part of its sum and
/// subtracts the candidates' parts from their sums in `acc`.
#[inline(always)]
fn pair_sums<const THREE_D: bool, const PORTABLE: bool, const WIDE: bool>(
    p: &SphPoints32,
    k: usize,
    bands: Bands,
    kn: &Kernel32,
    base: usize,
    acc: &mut Sums,
) -> [f64; 3] {
    let len = acc[0].len();
    assert!(acc[1].len() == len && acc[2].len() == len && base + len <= p.x.len());
    for r in &bands {
        assert!(r.is_empty() || (r.start >= base && r.end <= base + len));
    }
    #[cfg(target_arch = "x86_64")]
    if WIDE {
        // SAFETY: `WIDE` only inside `avx512::row`, which runs where the CPU has AVX-512 (`avx512::available`)
        return unsafe { avx512::pair_sums::<THREE_D>(p, k, bands, kn, base, acc) };
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !PORTABLE {
        return avx2::pair_sums::<THREE_D>(p, k, bands, kn, base, acc);
    }
    portable::pair_sums::<THREE_D>(p, k, bands, kn, base, acc)
}

/// The pairs lane by lane (IEEE sub, mul, fused multiply-add, div, sqrt, max: the same bits
/// as the AVX2 path on every CPU).
mod portable {
    use super::{lane_sums, Bands, Kernel32, SphPoints32, Sums, OWN};

    #[inline(always)]
    pub(super) fn pair_sums<const THREE_D: bool>(
        p: &SphPoints32,
        k: usize,
        bands: Bands,
        kn: &Kernel32,
        base: usize,
        acc: &mut Sums,
    ) -> [f64; 3] {
        let (pk, mdk) = ([p.x[k], p.y[k], p.z[k]], p.md[k]);
        let mut s = [[0.0f32; OWN]; 3];
        for r in bands {
            let mut q = 0;
            for l in r {
                let dx = p.x[l] - pk[0];
                let dy = p.y[l] - pk[1];
                let dz = if THREE_D { p.z[l] - pk[2] } else { 0.0 };
                // fused multiply-adds, as the AVX2 path (`mul_add` rounds once, in hardware or not)
                let d2 = dx.mul_add(dx, dy.mul_add(dy, dz * dz));
                let d = d2.sqrt().max(kn.rmin);
                let hr = kn.rk - d;
                let w = if d2 < kn.rk2 { hr * hr / d } else { 0.0 };
                // `md` holds m * dfac
                let (t, t2) = (p.md[l] * w, mdk * w);
                s[0][q] = t.mul_add(dx, s[0][q]);
                s[1][q] = t.mul_add(dy, s[1][q]);
                let a = l - base;
                acc[0][a] = (-t2).mul_add(dx, acc[0][a]);
                acc[1][a] = (-t2).mul_add(dy, acc[1][a]);
                if THREE_D {
                    s[2][q] = t.mul_add(dz, s[2][q]);
                    acc[2][a] = (-t2).mul_add(dz, acc[2][a]);
                }
                // lane of the candidate in its sixteen from the band's start
                q = (q + 1) % OWN;
            }
        }
        lane_sums(&s)
    }
}

/// AVX2 version of [`portable`]: the same operations lane by lane (the same fused
/// multiply-adds), so it gives the same bits.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{Bands, Kernel32, SphPoints32, Sums, LANES};
    use std::arch::x86_64::*;

    /// Lane masks: row `c` has the lanes `< c` on (`c` = 0 ..= 8).
    const TAIL: [[i32; LANES]; LANES + 1] = {
        let mut t = [[0i32; LANES]; LANES + 1];
        let mut r = 0;
        while r <= LANES {
            let mut l = 0;
            while l < r {
                t[r][l] = -1;
                l += 1;
            }
            r += 1;
        }
        t
    };

    /// Eight f32 from `ptr` (the lanes of `mask` only, the others 0).
    ///
    /// # Safety
    /// Every lane read (all eight without a mask) lies inside one live allocation.
    #[inline(always)]
    unsafe fn load8(ptr: *const f32, mask: Option<__m256i>) -> __m256 {
        // SAFETY: by the caller's contract; unaligned (masked) loads
        unsafe {
            match mask {
                None => _mm256_loadu_ps(ptr),
                Some(m) => _mm256_maskload_ps(ptr, m),
            }
        }
    }

    /// Eight f32 to `ptr` (the lanes of `mask` only).
    ///
    /// # Safety
    /// As for [`load8`], and no other reference to those lanes is live.
    #[inline(always)]
    unsafe fn store8(ptr: *mut f32, mask: Option<__m256i>, v: __m256) {
        // SAFETY: by the caller's contract; unaligned (masked) stores
        unsafe {
            match mask {
                None => _mm256_storeu_ps(ptr, v),
                Some(m) => _mm256_maskstore_ps(ptr, m, v),
            }
        }
    }

    /// [`super::first_of`], eight candidates at a time (the same comparisons; the caller
    /// checked `to <= x.len()`).
    #[inline(always)]
    pub(super) fn first_of<const RIGHT: bool>(x: &[f32], from: usize, to: usize, xk: f32, rk2: f32) -> usize {
        let mut l = from;
        // SAFETY: AVX2 is enabled for this build; full loads read `l..l + 8` inside `..to`,
        // the last one only the lanes below `to` (mask)
        unsafe {
            let (vk, vr, zero) = (_mm256_set1_ps(xk), _mm256_set1_ps(rk2), _mm256_setzero_ps());
            let stops = |v: __m256| {
                let dx = _mm256_sub_ps(v, vk);
                let far = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_mul_ps(dx, dx), vr);
                let m = if RIGHT {
                    _mm256_and_ps(far, _mm256_cmp_ps::<_CMP_GT_OQ>(dx, zero))
                } else {
                    _mm256_and_ps(far, _mm256_cmp_ps::<_CMP_LT_OQ>(dx, zero))
                };
                let bits = _mm256_movemask_ps(m) as u32;
                if RIGHT {
                    bits
                } else {
                    !bits & 0xff
                }
            };
            while l + LANES <= to {
                let bits = stops(_mm256_loadu_ps(x.as_ptr().add(l)));
                if bits != 0 {
                    return l + bits.trailing_zeros() as usize;
                }
                l += LANES;
            }
            if l < to {
                let mask = _mm256_loadu_si256(TAIL[to - l].as_ptr() as *const __m256i);
                let bits = stops(_mm256_maskload_ps(x.as_ptr().add(l), mask)) & ((1u32 << (to - l)) - 1);
                if bits != 0 {
                    return l + bits.trailing_zeros() as usize;
                }
                return to;
            }
        }
        l
    }

    #[inline(always)]
    pub(super) fn pair_sums<const THREE_D: bool>(
        p: &SphPoints32,
        k: usize,
        bands: Bands,
        kn: &Kernel32,
        base: usize,
        acc: &mut Sums,
    ) -> [f64; 3] {
        let (px, py, pz, pm) = (p.x.as_ptr(), p.y.as_ptr(), p.z.as_ptr(), p.md.as_ptr());
        let (ax, ay, az) = (acc[0].as_mut_ptr(), acc[1].as_mut_ptr(), acc[2].as_mut_ptr());
        // `acc` covers particles `base..base + len`, inside the copies
        let len = acc[0].len();
        // SAFETY: AVX2 is enabled for this build (cfg above). The caller checked that every
        // band lies inside the copies and inside `base..base + len` (all three sums of that
        // length, `base + len` at most the particles); full groups read and write `o..o + 8`
        // inside a band, the last group of a band `o..o + 8` where that lies in `base..base +
        // len`, else only the lanes inside the band (mask)
        unsafe {
            let pk = [_mm256_set1_ps(p.x[k]), _mm256_set1_ps(p.y[k]), _mm256_set1_ps(p.z[k])];
            let mdk = _mm256_set1_ps(p.md[k]);
            let (rk, rk2, rmin) = (_mm256_set1_ps(kn.rk), _mm256_set1_ps(kn.rk2), _mm256_set1_ps(kn.rmin));
            // the own sums' lanes 0-7 and 8-15: a band's groups of eight in turn
            let mut s = [[_mm256_setzero_ps(); 2]; 3];
            // `mask`: the lanes of the group inside its band; `mem`: the lanes read and written
            // (`None`: all eight, which lie in the particles and in `acc`; the lanes outside
            // the band add an exact zero to their sums, which leaves them as they are); `h`: the
            // half of the own sums it adds to (its group's parity in the band)
            let mut group = |o: usize, mask: Option<__m256i>, mem: Option<__m256i>, h: usize| {
                let dx = _mm256_sub_ps(load8(px.add(o), mem), pk[0]);
                let dy = _mm256_sub_ps(load8(py.add(o), mem), pk[1]);
                let dz = if THREE_D {
                    _mm256_sub_ps(load8(pz.add(o), mem), pk[2])
                } else {
                    _mm256_setzero_ps()
                };
                let fm = load8(pm.add(o), mem);
                // fused multiply-adds (IEEE, one rounding each: the same bits as `f32::mul_add`)
                let d2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
                // max(sqrt(d2), rmin): sqrt(d2) is never NaN for finite positions
                let d = _mm256_max_ps(_mm256_sqrt_ps(d2), rmin);
                let hr = _mm256_sub_ps(rk, d);
                let w = _mm256_div_ps(_mm256_mul_ps(hr, hr), d);
                let mut inside = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, rk2);
                if let Some(m) = mask {
                    inside = _mm256_and_ps(inside, _mm256_castsi256_ps(m));
                }
                let w = _mm256_and_ps(w, inside);
                // `md` holds m * dfac
                let (t, t2) = (_mm256_mul_ps(fm, w), _mm256_mul_ps(mdk, w));
                s[0][h] = _mm256_fmadd_ps(t, dx, s[0][h]);
                s[1][h] = _mm256_fmadd_ps(t, dy, s[1][h]);
                let a = o - base;
                store8(ax.add(a), mem, _mm256_fnmadd_ps(t2, dx, load8(ax.add(a), mem)));
                store8(ay.add(a), mem, _mm256_fnmadd_ps(t2, dy, load8(ay.add(a), mem)));
                if THREE_D {
                    s[2][h] = _mm256_fmadd_ps(t, dz, s[2][h]);
                    store8(az.add(a), mem, _mm256_fnmadd_ps(t2, dz, load8(az.add(a), mem)));
                }
            };
            for r in bands {
                // the full groups two by two, into lanes 0-7 and 8-15 (`h` a constant in each
                // call: the own sums stay in registers), then the odd one
                let mut o = r.start;
                while o + 2 * LANES <= r.end {
                    group(o, None, None, 0);
                    group(o + LANES, None, None, 1);
                    o += 2 * LANES;
                }
                let mut h = 0;
                if o + LANES <= r.end {
                    group(o, None, None, 0);
                    o += LANES;
                    h = 1;
                }
                if o < r.end {
                    // the last 1-7 candidates: the other lanes add 0; they are read and written
                    // whole where all eight lie in `acc` (masked stores are slow on some CPUs),
                    // else by masked loads and stores (masked-off lanes touch nothing); a row of
                    // `TAIL` holds 8 i32
                    let mask = _mm256_loadu_si256(TAIL[r.end - o].as_ptr() as *const __m256i);
                    let mem = (o + LANES > base + len).then_some(mask);
                    if h == 0 {
                        group(o, Some(mask), mem, 0);
                    } else {
                        group(o, Some(mask), mem, 1);
                    }
                }
            }
            lane_sums8x2(s)
        }
    }

    /// [`super::lane_sums`] of the three sums' sixteen lanes (lanes 0-7 and 8-15 in two
    /// vectors) in registers: each half of each vector converted to four f64, lane `l` and lane
    /// `l + 8` added (`w0..w3`, `w4..w7`), then the same tree, ((w0 + w1) + (w2 + w3)) + ((w4 +
    /// w5) + (w6 + w7)), by a horizontal add of the pairs, the pairs of pairs and a last
    /// addition (IEEE addition commutes: the same bits as the scalar tree).
    #[inline(always)]
    fn lane_sums8x2(s: [[__m256; 2]; 3]) -> [f64; 3] {
        // SAFETY: AVX2 is enabled for this build (cfg above); register operations only
        unsafe {
            s.map(|[a, b]| {
                let lo = _mm256_add_pd(
                    _mm256_cvtps_pd(_mm256_castps256_ps128(a)),
                    _mm256_cvtps_pd(_mm256_castps256_ps128(b)),
                );
                let hi = _mm256_add_pd(
                    _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(a)),
                    _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(b)),
                );
                // (w0 + w1, w4 + w5, w2 + w3, w6 + w7)
                let x = _mm256_hadd_pd(lo, hi);
                // ((w0 + w1) + (w2 + w3), (w4 + w5) + (w6 + w7), ..)
                let y = _mm256_add_pd(x, _mm256_permute2f128_pd::<1>(x, x));
                let y = _mm256_castpd256_pd128(y);
                _mm_cvtsd_f64(_mm_add_sd(y, _mm_unpackhi_pd(y, y)))
            })
        }
    }
}

/// The pairs with AVX-512F vectors of sixteen f32 (two groups of eight at once), selected
/// at run time: the same operations as [`portable`] lane by lane (the lanes outside a band
/// masked off: they neither read nor write), so the same bits.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Bands, Kernel32, NeighbourGrid, SphPoints32, Sums, OWN};
    use std::arch::x86_64::*;

    /// Whether this CPU runs AVX-512 F, DQ, VL, BW and CD, the features these functions are
    /// compiled for (the block kernels' set, `crate::isa`: LLVM then also vectorises the rows'
    /// bookkeeping with them; F alone was 1 % slower).
    pub(super) fn available() -> bool {
        crate::isa::avx512_available()
    }

    /// [`super::row`] compiled for AVX-512, its pairs by [`pair_sums`].
    ///
    /// # Safety
    /// The CPU runs AVX-512 F, DQ, VL, BW and CD ([`available`]).
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    pub(super) unsafe fn row<const THREE_D: bool>(
        j: usize,
        p: &SphPoints32,
        grid: &NeighbourGrid,
        kn: &Kernel32,
        base: usize,
        acc: &mut Sums,
    ) {
        super::row::<THREE_D, false, true>(j, p, grid, kn, base, acc)
    }

    /// [`super::portable::pair_sums`] sixteen candidates (two groups of eight) per vector, into
    /// the particle's sixteen own lanes by one fused multiply-add (the AVX2 path adds its groups
    /// of eight into the two halves in turn: the same lanes, the same order).
    ///
    /// # Safety
    /// The CPU runs AVX-512 ([`available`]); the bands lie inside the copies and inside `base..base +
    /// acc[0].len()` (the caller, `super::pair_sums`, checked it).
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    #[inline]
    pub(super) unsafe fn pair_sums<const THREE_D: bool>(
        p: &SphPoints32,
        k: usize,
        bands: Bands,
        kn: &Kernel32,
        base: usize,
        acc: &mut Sums,
    ) -> [f64; 3] {
        let (px, py, pz, pm) = (p.x.as_ptr(), p.y.as_ptr(), p.z.as_ptr(), p.md.as_ptr());
        let (ax, ay, az) = (acc[0].as_mut_ptr(), acc[1].as_mut_ptr(), acc[2].as_mut_ptr());
        // SAFETY: AVX-512 by the caller's contract; a full vector reads and writes `o..o + 16`
        // inside a band (inside the copies and `acc`), the last one of a band only the lanes
        // inside it (masked loads and stores touch no other lane, and cannot fault there)
        unsafe {
            let pk = [_mm512_set1_ps(p.x[k]), _mm512_set1_ps(p.y[k]), _mm512_set1_ps(p.z[k])];
            let mdk = _mm512_set1_ps(p.md[k]);
            let (rk, rk2, rmin) = (_mm512_set1_ps(kn.rk), _mm512_set1_ps(kn.rk2), _mm512_set1_ps(kn.rmin));
            let mut s = [_mm512_setzero_ps(); 3];
            // `m`: the lanes inside the band (all sixteen: `FULL`)
            const FULL: __mmask16 = 0xffff;
            let mut group = |o: usize, m: __mmask16| {
                let ld = |ptr: *const f32| {
                    if m == FULL {
                        _mm512_loadu_ps(ptr)
                    } else {
                        _mm512_maskz_loadu_ps(m, ptr)
                    }
                };
                let dx = _mm512_sub_ps(ld(px.add(o)), pk[0]);
                let dy = _mm512_sub_ps(ld(py.add(o)), pk[1]);
                let dz = if THREE_D {
                    _mm512_sub_ps(ld(pz.add(o)), pk[2])
                } else {
                    _mm512_setzero_ps()
                };
                let fm = ld(pm.add(o));
                let d2 = _mm512_fmadd_ps(dx, dx, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dz, dz)));
                let d = _mm512_max_ps(_mm512_sqrt_ps(d2), rmin);
                let hr = _mm512_sub_ps(rk, d);
                // w = hr hr / d within r_k, +0 elsewhere (as the and-mask of the AVX2 path)
                let inside = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(m, d2, rk2);
                let w = _mm512_maskz_div_ps(inside, _mm512_mul_ps(hr, hr), d);
                let (t, t2) = (_mm512_mul_ps(fm, w), _mm512_mul_ps(mdk, w));
                let a = o - base;
                let upd = |s: &mut __m512, d: __m512, ac: *mut f32| {
                    // the lanes outside the band add t = +0 times d: as the AVX2 path's
                    *s = _mm512_fmadd_ps(t, d, *s);
                    if m == FULL {
                        _mm512_storeu_ps(ac, _mm512_fnmadd_ps(t2, d, _mm512_loadu_ps(ac)));
                    } else {
                        _mm512_mask_storeu_ps(ac, m, _mm512_fnmadd_ps(t2, d, _mm512_maskz_loadu_ps(m, ac)));
                    }
                };
                let [s0, s1, s2] = &mut s;
                upd(s0, dx, ax.add(a));
                upd(s1, dy, ay.add(a));
                if THREE_D {
                    upd(s2, dz, az.add(a));
                }
            };
            for r in bands {
                let mut o = r.start;
                while o + OWN <= r.end {
                    group(o, FULL);
                    o += OWN;
                }
                if o < r.end {
                    group(o, ((1u32 << (r.end - o)) - 1) as __mmask16);
                }
            }
            lane_sums16(s)
        }
    }

    /// [`super::lane_sums`] of the three sums' sixteen lanes in vector registers: each half
    /// converted to eight f64 and the halves added (lane `l` and lane `l + 8`), then the same
    /// tree of additions, ((w0 + w1) + (w2 + w3)) + ((w4 + w5) + (w6 + w7)), by adding the
    /// vector to its own lanes swapped in pairs, then in pairs of pairs, then halves (lane 0
    /// ends with the tree's sum; IEEE addition commutes, so the same bits as the scalar tree).
    ///
    /// # Safety
    /// The CPU runs AVX-512 ([`available`]).
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    #[inline]
    unsafe fn lane_sums16(s: [__m512; 3]) -> [f64; 3] {
        s.map(|v| {
            let lo = _mm512_castps512_ps256(v);
            let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)));
            let a = _mm512_add_pd(_mm512_cvtps_pd(lo), _mm512_cvtps_pd(hi));
            let b = _mm512_add_pd(a, _mm512_permute_pd::<0x55>(a));
            let c = _mm512_add_pd(b, _mm512_permutex_pd::<0x4e>(b));
            let d = _mm512_add_pd(c, _mm512_shuffle_f64x2::<0x4e>(c, c));
            _mm512_cvtsd_f64(d)
        })
    }
}

#[cfg(test)]
mod tests;
