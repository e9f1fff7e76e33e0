//! The finishing of the cells (model.md §4.10): from each cell's scattered mass and
//! momentum, its flow thickness, velocity and pressure, and the peaks; the accumulators
//! zeroed for the next scatter, and the current fields cleared where the flow left.
//!
//! One run of consecutive cells (a mesh row's span) at a time. Where the processor has
//! AVX-512, eight cells per vector (four divisions and a square root per cell were the cost of
//! the cell-by-cell loop: the finishing on `lawine topo inclined` 0.060 -> 0.040 s on two
//! threads, performance.md round 22); then, in AVX2 builds, the arithmetic of four cells per
//! vector and their stores cell by cell (performance.md round 27); the rest one by one. All
//! do the same IEEE operations in the same order and write the same cells: the same bits (test
//! `finishing_a_run_matches_the_cell_by_cell_rules`). An auto-vectorised block in portable
//! Rust was tried first: LLVM kept its lanes on the stack (stores of 256 bits read back as 512:
//! the finishing 0.06 -> 0.12 s).

/// What the finishing of a run reads besides the cells: the density, whether travel angles
/// were scattered, and whether to use AVX-512 (where the processor has it).
pub(super) struct FinishCtx {
    pub(super) avx512: bool,
    pub(super) rho: f64,
    pub(super) ta_used: bool,
}

/// A run of consecutive cells, all slices of the same length (`ta` and `pta` too, read only
/// with [`FinishCtx::ta_used`]).
pub(super) struct CellRun<'a> {
    pub(super) area: &'a [f64],
    pub(super) acc: &'a mut [[f64; 4]],
    pub(super) ta: &'a mut [f64],
    pub(super) fm: &'a mut [f64],
    pub(super) cur: &'a mut [[f64; 4]],
    pub(super) pft: &'a mut [f64],
    pub(super) pfv: &'a mut [f64],
    pub(super) ppr: &'a mut [f64],
    pub(super) pta: &'a mut [f64],
}

/// Finish the cells of `r`: where mass arrived (`m != 0`), `fm = m`, the current fields
/// `(vx, vy, vz, ft)` with `v = momentum / m`, `ft = m / (area rho)`, the peaks of `ft`, `|v|`,
/// `rho |v|^2` (and of the travel angle) raised, the accumulators zeroed; where none arrived,
/// the mass and the current fields cleared where a flow was (`fm != 0`), all else kept.
pub(super) fn finish_run(ctx: &FinishCtx, r: &mut CellRun<'_>) {
    let n = r.acc.len();
    let (rho, ta_used) = (ctx.rho, ctx.ta_used);
    let mut c0 = 0;
    #[cfg(target_arch = "x86_64")]
    if ctx.avx512 && crate::isa::avx512_available() {
        // SAFETY: the CPU runs AVX-512 F, DQ, VL, BW and CD (checked above)
        c0 = unsafe { avx512::blocks(r, rho) };
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        c0 = avx2::blocks(r, c0, rho);
    }
    for c in c0..n {
        finish_cell(r, c, rho);
    }
    if ta_used {
        for c in 0..n {
            // mass arrived where `fm` is not 0 now (it is `m` there, 0 or kept at 0 elsewhere)
            if r.fm[c] != 0.0 {
                let t = r.ta[c];
                r.ta[c] = 0.0;
                if t > r.pta[c] {
                    r.pta[c] = t;
                }
            }
        }
    }
}

/// One cell of [`finish_run`] (all but the travel angle).
#[inline(always)]
fn finish_cell(r: &mut CellRun<'_>, c: usize, rho: f64) {
    let [m, mx, my, mz] = r.acc[c];
    if m == 0.0 {
        clear_left(r, c);
        return;
    }
    let ft = m / (r.area[c] * rho);
    let (vx, vy, vz) = (mx / m, my / m, mz / m);
    let vm = (vx * vx + vy * vy + vz * vz).sqrt();
    let pr = rho * vm * vm;
    store_cell(r, c, m, [vx, vy, vz, ft], vm, pr);
}

/// A cell without mass now: the fields of a flow that left cleared (mass came with weights
/// > 0, so the momentum sums are zero too).
#[inline(always)]
fn clear_left(r: &mut CellRun<'_>, c: usize) {
    if r.fm[c] != 0.0 {
        r.fm[c] = 0.0;
        r.cur[c] = [0.0; 4];
    }
}

/// A cell with mass `m` now: its accumulators zeroed, its mass and current fields `cur` set,
/// its peaks raised to the thickness `cur[3]`, speed `vm` and pressure `pr` where larger.
#[inline(always)]
fn store_cell(r: &mut CellRun<'_>, c: usize, m: f64, cur: [f64; 4], vm: f64, pr: f64) {
    r.acc[c] = [0.0; 4];
    let ft = cur[3];
    r.fm[c] = m;
    r.cur[c] = cur;
    if ft > r.pft[c] {
        r.pft[c] = ft;
    }
    if vm > r.pfv[c] {
        r.pfv[c] = vm;
    }
    if pr > r.ppr[c] {
        r.ppr[c] = pr;
    }
}

/// Four cells per vector, the arithmetic only: where any of the four has mass, the records
/// transposed into lanes and the divisions and square root of all four at once (the cost of
/// the cell-by-cell loop on a CPU without AVX-512); the stores then cell by cell with
/// [`finish_cell`]'s branches (plain stores of the cells it writes: a whole-vector or masked
/// store of every cell was slower, performance.md round 26). The same IEEE operations in the
/// same order, lane by lane (no fused multiply-add): the same bits.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{clear_left, store_cell, CellRun};
    use lawine_terrain::stencil_block::avx2::transpose4;
    use std::arch::x86_64::*;

    /// The blocks of four whole cells from cell `from` on; returns the first cell left.
    pub(super) fn blocks(r: &mut CellRun<'_>, from: usize, rho: f64) -> usize {
        let n = r.acc.len();
        assert!([r.area.len(), r.fm.len(), r.cur.len(), r.pft.len(), r.pfv.len(), r.ppr.len()]
            .iter()
            .all(|&l| l == n));
        let mut c0 = from;
        // SAFETY: AVX2 is enabled for this build; every load reads cells `c0..c0 + 4 <= n` of
        // a slice of length `n` (asserted above; `acc` holds four f64 per cell)
        unsafe {
            let zero = _mm256_setzero_pd();
            let rhov = _mm256_set1_pd(rho);
            while c0 + 4 <= n {
                let acc = r.acc.as_ptr().add(c0) as *const f64;
                let [m, mx, my, mz] = transpose4([0, 1, 2, 3].map(|i| _mm256_loadu_pd(acc.add(4 * i))));
                // (`m == 0.0` false: NaN counts as mass, as in `finish_cell`)
                let has = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(m, zero));
                if has == 0 {
                    for c in c0..c0 + 4 {
                        clear_left(r, c);
                    }
                    c0 += 4;
                    continue;
                }
                let area = _mm256_loadu_pd(r.area.as_ptr().add(c0));
                let ft = _mm256_div_pd(m, _mm256_mul_pd(area, rhov));
                let (vx, vy, vz) = (_mm256_div_pd(mx, m), _mm256_div_pd(my, m), _mm256_div_pd(mz, m));
                let vm = _mm256_sqrt_pd(_mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(vx, vx), _mm256_mul_pd(vy, vy)),
                    _mm256_mul_pd(vz, vz),
                ));
                let pr = _mm256_mul_pd(_mm256_mul_pd(rhov, vm), vm);
                let mut v = [[0.0; 4]; 7];
                for (d, x) in v.iter_mut().zip([m, vx, vy, vz, ft, vm, pr]) {
                    _mm256_storeu_pd(d.as_mut_ptr(), x);
                }
                for l in 0..4 {
                    let c = c0 + l;
                    if has & (1 << l) != 0 {
                        store_cell(r, c, v[0][l], [v[1][l], v[2][l], v[3][l], v[4][l]], v[5][l], v[6][l]);
                    } else {
                        clear_left(r, c);
                    }
                }
                c0 += 4;
            }
        }
        c0
    }
}

/// Eight cells per vector: the records transposed into lanes, every lane computed, and only
/// the values [`finish_cell`] would write stored (masked stores: a cell left alone is not
/// written, its cache line stays clean). The same IEEE operations in the same order, lane by
/// lane (no fused multiply-add): the same bits.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::CellRun;
    use std::arch::x86_64::*;

    /// The blocks of eight whole cells from the run's start; returns the first cell left.
    ///
    /// # Safety
    /// The CPU runs AVX-512 F, DQ, VL, BW and CD.
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
    pub(super) unsafe fn blocks(r: &mut CellRun<'_>, rho: f64) -> usize {
        let n = r.acc.len();
        assert!([r.area.len(), r.fm.len(), r.cur.len(), r.pft.len(), r.pfv.len(), r.ppr.len()]
            .iter()
            .all(|&l| l == n));
        let zero = _mm512_setzero_pd();
        let rhov = _mm512_set1_pd(rho);
        // lanes of two records (cells 2i, 2i + 1) -> four cells' components, and back
        let lo = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13);
        let hi = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
        let low4 = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11);
        let high4 = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
        let back_a = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13);
        let back_b = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
        let mut c0 = 0;
        while c0 + 8 <= n {
            let acc = r.acc.as_mut_ptr().add(c0) as *mut f64;
            let fmp = r.fm.as_mut_ptr().add(c0);
            let z = [0, 1, 2, 3].map(|i| _mm512_loadu_pd(acc.add(8 * i)));
            let m = _mm512_permutex2var_pd(_mm512_permutex2var_pd(z[0], lo, z[1]), low4, _mm512_permutex2var_pd(z[2], lo, z[3]));
            let f0 = _mm512_loadu_pd(fmp);
            let has = _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(m, zero);
            let left = !has & _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(f0, zero);
            if has | left == 0 {
                c0 += 8;
                continue;
            }
            let (a01, a23) = (_mm512_permutex2var_pd(z[0], lo, z[1]), _mm512_permutex2var_pd(z[2], lo, z[3]));
            let (b01, b23) = (_mm512_permutex2var_pd(z[0], hi, z[1]), _mm512_permutex2var_pd(z[2], hi, z[3]));
            let mx = _mm512_permutex2var_pd(a01, high4, a23);
            let my = _mm512_permutex2var_pd(b01, low4, b23);
            let mz = _mm512_permutex2var_pd(b01, high4, b23);
            let area = _mm512_loadu_pd(r.area.as_ptr().add(c0));
            let ft = _mm512_div_pd(m, _mm512_mul_pd(area, rhov));
            let (vx, vy, vz) = (_mm512_div_pd(mx, m), _mm512_div_pd(my, m), _mm512_div_pd(mz, m));
            let vm = _mm512_sqrt_pd(_mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(vx, vx), _mm512_mul_pd(vy, vy)),
                _mm512_mul_pd(vz, vz),
            ));
            let pr = _mm512_mul_pd(_mm512_mul_pd(rhov, vm), vm);
            // the cells' masks of the records, two cells (eight lanes) per vector
            let rec = |k: __mmask8, i: usize| -> __mmask8 {
                let (a, b) = ((k >> (2 * i)) & 1, (k >> (2 * i + 1)) & 1);
                (a * 0x0f) | (b * 0xf0)
            };
            // the accumulators zeroed where mass arrived
            for (i, _) in z.iter().enumerate() {
                _mm512_mask_storeu_pd(acc.add(8 * i), rec(has, i), zero);
            }
            // mass and current fields: the new values where mass arrived, 0 where the flow left
            let wr = has | left;
            _mm512_mask_storeu_pd(fmp, wr, _mm512_maskz_mov_pd(has, m));
            let (cx, cy, cz, cf) = (
                _mm512_maskz_mov_pd(has, vx),
                _mm512_maskz_mov_pd(has, vy),
                _mm512_maskz_mov_pd(has, vz),
                _mm512_maskz_mov_pd(has, ft),
            );
            // back to records: (vx, vy) and (vz, ft) of four cells each, then interleaved
            let xy03 = _mm512_permutex2var_pd(cx, low4, cy);
            let zf03 = _mm512_permutex2var_pd(cz, low4, cf);
            let xy47 = _mm512_permutex2var_pd(cx, high4, cy);
            let zf47 = _mm512_permutex2var_pd(cz, high4, cf);
            let cur = r.cur.as_mut_ptr().add(c0) as *mut f64;
            let recs = [
                _mm512_permutex2var_pd(xy03, back_a, zf03),
                _mm512_permutex2var_pd(xy03, back_b, zf03),
                _mm512_permutex2var_pd(xy47, back_a, zf47),
                _mm512_permutex2var_pd(xy47, back_b, zf47),
            ];
            for (i, v) in recs.into_iter().enumerate() {
                _mm512_mask_storeu_pd(cur.add(8 * i), rec(wr, i), v);
            }
            // the peaks raised where mass arrived and the value is larger (not where it is NaN)
            for (p, v) in [(r.pft.as_mut_ptr(), ft), (r.pfv.as_mut_ptr(), vm), (r.ppr.as_mut_ptr(), pr)] {
                let p = p.add(c0);
                let up = has & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(v, _mm512_loadu_pd(p));
                _mm512_mask_storeu_pd(p, up, v);
            }
            c0 += 8;
        }
        c0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rules of [`finish_run`] written out for one cell, from the model (§4.10).
    #[allow(clippy::type_complexity)]
    fn expected(rho: f64, area: f64, a: [f64; 4], fm: f64, cur: [f64; 4], peaks: [f64; 3]) -> ([f64; 4], f64, [f64; 4], [f64; 3]) {
        let m = a[0];
        if m == 0.0 {
            return if fm != 0.0 {
                (a, 0.0, [0.0; 4], peaks)
            } else {
                (a, fm, cur, peaks)
            };
        }
        let v = [a[1] / m, a[2] / m, a[3] / m];
        let ft = m / (area * rho);
        let vm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let new = [ft, vm, rho * vm * vm];
        let mut p = peaks;
        for i in 0..3 {
            if new[i] > p[i] {
                p[i] = new[i];
            }
        }
        ([0.0; 4], m, [v[0], v[1], v[2], ft], p)
    }

    #[test]
    fn finishing_a_run_matches_the_cell_by_cell_rules() {
        let rho = 200.0;
        // a deterministic mix: cells with mass, cells the flow left, cells never reached, peaks
        // above and below the new values, a NaN velocity sum; runs of 0 to 27 cells (the
        // vector blocks of eight (AVX-512) or four (AVX2) and their tails)
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let ways = if crate::isa::avx512_available() {
            vec![false, true]
        } else {
            vec![false]
        };
        for n in [0usize, 1, 7, 8, 9, 16, 23, 27] {
            let mut area = vec![0.0; n];
            let mut acc = vec![[0.0; 4]; n];
            let mut fm = vec![0.0; n];
            let mut cur = vec![[0.0; 4]; n];
            let mut peaks = vec![[0.0; 3]; n];
            let mut ta = vec![0.0; n];
            let mut pta = vec![0.0; n];
            for c in 0..n {
                area[c] = 20.0 + 10.0 * rnd();
                let kind = (rnd() * 4.0) as usize;
                if kind >= 1 {
                    fm[c] = 1e3 * rnd() + 1.0;
                    cur[c] = [rnd() - 0.5, rnd() - 0.5, rnd() - 0.5, rnd()];
                }
                if kind != 1 && rnd() < 0.7 {
                    let m = 5e3 * rnd() + 1e-3;
                    acc[c] = [m, m * (rnd() - 0.5) * 40.0, m * (rnd() - 0.5) * 40.0, -m * rnd()];
                    ta[c] = 40.0 * rnd();
                }
                if c == 5 {
                    acc[c][2] = f64::NAN;
                }
                peaks[c] = [rnd() * 2.0, rnd() * 30.0, rnd() * 1e5];
                pta[c] = 30.0 * rnd();
            }
            for &avx512 in &ways {
                for ta_used in [false, true] {
                    let (mut a2, mut f2, mut c2) = (acc.clone(), fm.clone(), cur.clone());
                    let mut p2: [Vec<f64>; 3] = [0, 1, 2].map(|i| peaks.iter().map(|p| p[i]).collect());
                    let (mut t2, mut pt2) = (ta.clone(), pta.clone());
                    let [pft, pfv, ppr] = &mut p2;
                    let mut run = CellRun {
                        area: &area,
                        acc: &mut a2,
                        ta: &mut t2,
                        fm: &mut f2,
                        cur: &mut c2,
                        pft,
                        pfv,
                        ppr,
                        pta: &mut pt2,
                    };
                    finish_run(&FinishCtx { avx512, rho, ta_used }, &mut run);
                    for c in 0..n {
                        let (ea, ef, ec, ep) = expected(rho, area[c], acc[c], fm[c], cur[c], peaks[c]);
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        let got_p = [p2[0][c], p2[1][c], p2[2][c]];
                        let what = format!("n {n}, cell {c}, avx512 {avx512}, ta {ta_used}");
                        assert_eq!(bits(&a2[c]), bits(&ea), "{what}: accumulators");
                        assert_eq!(f2[c].to_bits(), ef.to_bits(), "{what}: mass");
                        assert_eq!(bits(&c2[c]), bits(&ec), "{what}: current fields");
                        assert_eq!(bits(&got_p), bits(&ep), "{what}: peaks");
                        // the travel angle: taken (and zeroed) where mass arrived, when used
                        let took = ta_used && acc[c][0] != 0.0;
                        let et = if took { 0.0 } else { ta[c] };
                        let ept = if took && ta[c] > pta[c] { ta[c] } else { pta[c] };
                        assert_eq!((t2[c], pt2[c]), (et, ept), "{what}: travel angle");
                    }
                }
            }
        }
    }
}
