//! Adversarial tests of the neighbour grid's sort (`neighbours.rs`) against a naive
//! reference (a stable sort by cell, then a stable sort by x of the dense rows): empty and
//! single inputs, every particle in one cell or at one point, one long row in reverse x
//! order, particles exactly on and next to cell boundaries, coordinates far from the origin
//! (cell indices beyond 2^32, straddling 0 and 2^32, saturated), isolated clusters, rows at
//! the density threshold; the serial and chunked sorts, any number of chunks and threads,
//! one grid reused for all of them.

use super::*;

/// The next float above / below `v` (`f64::next_up` is newer than the crate's MSRV).
fn up(v: f64) -> f64 {
    if v == 0.0 {
        f64::from_bits(1)
    } else if v > 0.0 {
        f64::from_bits(v.to_bits() + 1)
    } else {
        f64::from_bits(v.to_bits() - 1)
    }
}
fn down(v: f64) -> f64 {
    -up(-v)
}

struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// What a sort gives: the window, the cell starts, the permutation.
#[derive(Debug, PartialEq)]
struct Sorted {
    window: (i64, i64, usize, usize),
    start: Vec<u32>,
    perm: Vec<u32>,
}

/// The rows sorted by x (of two particles or more), given which rows are dense: the dense ones.
const SORTED_ROW: fn(&[bool], usize) -> bool = |dense, j| dense[j];

/// The definition: cells `round half up (x / cell)` (the grid's `cell_index`), particles by
/// cell in their order (a stable sort), then by x (ties in their order) the rows of
/// `SORTED_ROW` of two particles or more (dense: at least `X_SORT_PER_CELL` particles per cell
/// from the first to the last occupied one).
fn reference(rk: f64, x: &[f64], y: &[f64]) -> Sorted {
    let g = NeighbourGrid::new(rk);
    let n = x.len();
    if n == 0 {
        return Sorted {
            window: (0, 0, 0, 0),
            start: vec![0],
            perm: vec![],
        };
    }
    let ij: Vec<(i64, i64)> = x.iter().zip(y).map(|(&x, &y)| (g.cell_index(x), g.cell_index(y))).collect();
    let i0 = ij.iter().map(|c| c.0).min().unwrap();
    let i1 = ij.iter().map(|c| c.0).max().unwrap();
    let j0 = ij.iter().map(|c| c.1).min().unwrap();
    let j1 = ij.iter().map(|c| c.1).max().unwrap();
    let (ni, nj) = ((i1 - i0 + 1) as usize, (j1 - j0 + 1) as usize);
    let key = |k: usize| (ij[k].1 - j0) as usize * ni + (ij[k].0 - i0) as usize;
    let mut perm: Vec<u32> = (0..n as u32).collect();
    perm.sort_by_key(|&k| key(k as usize));
    let mut start = vec![0u32; ni * nj + 1];
    for k in 0..n {
        start[key(k) + 1] += 1;
    }
    for c in 0..ni * nj {
        start[c + 1] += start[c];
    }
    let dense: Vec<bool> = (0..nj)
        .map(|j| {
            let row = &perm[start[j * ni] as usize..start[(j + 1) * ni] as usize];
            let span = |r: &[u32]| key(r[r.len() - 1] as usize) % ni - key(r[0] as usize) % ni + 1;
            row.len() >= 2 && row.len() >= X_SORT_PER_CELL * span(row)
        })
        .collect();
    for j in 0..nj {
        let row = &mut perm[start[j * ni] as usize..start[(j + 1) * ni] as usize];
        if row.len() >= 2 && SORTED_ROW(&dense, j) {
            row.sort_by(|&a, &b| x[a as usize].partial_cmp(&x[b as usize]).unwrap());
        }
    }
    Sorted {
        window: (i0, j0, ni, nj),
        start,
        perm,
    }
}

fn result(g: &NeighbourGrid, perm: &[u32]) -> Sorted {
    let window = if g.ni == 0 { (0, 0, 0, 0) } else { (g.i0, g.j0, g.ni, g.nj) };
    Sorted {
        window,
        start: g.start.clone(),
        perm: perm.to_vec(),
    }
}

/// The properties one by one (for a readable failure), then the whole result.
fn check(rk: f64, x: &[f64], y: &[f64], got: &Sorted, want: &Sorted, what: &str) {
    let n = x.len();
    let mut seen = got.perm.clone();
    seen.sort_unstable();
    assert!(seen.iter().copied().eq(0..n as u32), "{what}: not a permutation of 0..{n}");
    assert_eq!(got.window, want.window, "{what}: window");
    let (i0, j0, ni, nj) = got.window;
    assert_eq!(got.start.len(), ni * nj + 1, "{what}: cell starts");
    assert!(
        got.start[0] == 0 && got.start[ni * nj] as usize == n && got.start.windows(2).all(|w| w[0] <= w[1]),
        "{what}: cell starts"
    );
    let g = NeighbourGrid::new(rk);
    for c in 0..ni * nj {
        for &k in &got.perm[got.start[c] as usize..got.start[c + 1] as usize] {
            let (i, j) = (g.cell_index(x[k as usize]) - i0, g.cell_index(y[k as usize]) - j0);
            assert_eq!(
                j as usize * ni + i as usize,
                c,
                "{what}: particle {k} at ({}, {}) in cell {c}",
                x[k as usize],
                y[k as usize]
            );
        }
    }
    assert_eq!(got.start, want.start, "{what}: cell starts");
    if got.perm != want.perm {
        let q = (0..n).find(|&q| got.perm[q] != want.perm[q]).unwrap();
        panic!(
            "{what}: the permutation differs first at {q}: {} (x {}) for {} (x {})",
            got.perm[q], x[got.perm[q] as usize], want.perm[q], x[want.perm[q] as usize]
        );
    }
}

/// Every particle within `rk` of each query point lies in the ranges `for_each_near` gives
/// (brute force over all particles); the ranges do not overlap.
fn check_near(g: &NeighbourGrid, perm: &[u32], x: &[f64], y: &[f64], queries: impl Iterator<Item = (f64, f64)>, what: &str) {
    let n = x.len();
    let mut pos = vec![0usize; n];
    for (q, &k) in perm.iter().enumerate() {
        pos[k as usize] = q;
    }
    let mut inside = vec![false; n];
    for (qx, qy) in queries {
        inside.fill(false);
        g.for_each_near(qx, qy, |r| {
            for q in r {
                assert!(!inside[q], "{what}: slot {q} given twice");
                inside[q] = true;
            }
        });
        for l in 0..n {
            let (dx, dy) = (x[l] - qx, y[l] - qy);
            if dx * dx + dy * dy < g.rk * g.rk {
                assert!(
                    inside[pos[l]],
                    "{what}: {l} at ({}, {}) within r_k of ({qx}, {qy}) not found",
                    x[l], y[l]
                );
            }
        }
    }
}

/// The particles `k` of `sample`, and points around them up to two radii away (outside the
/// window too).
fn queries<'a>(x: &'a [f64], y: &'a [f64], rk: f64, sample: impl Iterator<Item = usize> + 'a) -> impl Iterator<Item = (f64, f64)> + 'a {
    sample.flat_map(move |k| {
        let (a, b) = (x[k], y[k]);
        [
            (a, b),
            (a + 2.0 * rk, b),
            (a - 1.3 * rk, b + 0.9 * rk),
            (a + 0.5 * rk, b - 2.0 * rk),
        ]
    })
}

/// The inputs, named, with their kernel radius.
fn inputs() -> Vec<(&'static str, f64, Vec<f64>, Vec<f64>)> {
    let mut r = Lcg(17);
    let big = 2 * SORT_MIN_CHUNK;
    let mut v: Vec<(&'static str, f64, Vec<f64>, Vec<f64>)> = vec![];
    v.push(("empty", 5.0, vec![], vec![]));
    v.push(("one", 5.0, vec![-12.5], vec![7.5]));
    v.push(("two, one cell", 5.0, vec![3.0, 1.0], vec![0.0, 0.0]));
    // one cell, in random x order with ties, enough for the chunked sort
    let n = 3 * SORT_MIN_CHUNK + 17;
    let mut x: Vec<f64> = (0..n).map(|_| 12.6 + 4.8 * r.f()).collect();
    for k in (5..n).step_by(5) {
        x[k] = x[k - 5];
    }
    let y: Vec<f64> = (0..n).map(|_| -2.4 + 4.8 * r.f()).collect();
    v.push(("one cell", 5.0, x, y));
    v.push(("one point", 5.0, vec![1.25; big], vec![-3.75; big]));
    v.push((
        "one point, -0 and 0",
        5.0,
        (0..big).map(|k| if k % 2 == 0 { 0.0 } else { -0.0 }).collect(),
        vec![0.0; big],
    ));
    // one long row, x in reverse order (the insertion sort's worst case), just chunked
    v.push((
        "one row reversed",
        5.0,
        (0..big).map(|k| 2000.0 - k as f64 * 0.12).collect(),
        (0..big).map(|k| 1.0 + (k % 3) as f64).collect(),
    ));
    // one row just below the chunked sort, sparse cells with a dense stretch
    let n = big - 1;
    let x: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { 500.0 * r.f() } else { 3000.0 - 30.0 * r.f() })
        .collect();
    v.push(("one row, serial", 5.0, x, vec![-40.0; n]));
    // on the cell boundaries (k + 1/2) cell, and one value either side, in x and y, for
    // radii whose inverse is not exact
    for (name, rk) in [
        ("boundaries rk 5", 5.0),
        ("boundaries rk 3", 3.0),
        ("boundaries rk 0.7", 0.7),
        ("boundaries rk 6.4", 6.4),
    ] {
        let (mut x, mut y) = (vec![], vec![]);
        for k in -60..60 {
            let b = (k as f64 + 0.5) * rk;
            for bx in [down(b), b, up(b)] {
                for by in [(-k as f64 + 0.5) * rk, ((k % 7) as f64 + 0.5) * up(rk), 3.0 * rk * r.f()] {
                    x.push(bx);
                    y.push(by);
                }
            }
        }
        v.push((name, rk, x, y));
    }
    // far from the origin: cell indices of about 2e11 (beyond 2^32), and straddling 2^32 and 0
    // (the serial sort keeps cell coordinates as wrapping u32 bits), serial and chunked
    for (name, cx, cy, n) in [
        ("far away", 1e12, -7e11, 5000),
        ("far away, chunked", 1e12, -7e11, big + 5),
        ("across cell 2^32", 5.0 * 2f64.powi(32), -5.0 * 2f64.powi(32), 5000),
        ("across cell 2^32, chunked", 5.0 * 2f64.powi(32), -5.0 * 2f64.powi(32), big),
        ("across cell 0", 0.0, 0.0, 5000),
    ] {
        let x: Vec<f64> = (0..n).map(|_| cx + 80.0 * r.f() - 40.0).collect();
        let y: Vec<f64> = (0..n).map(|_| cy + 60.0 * r.f() - 30.0).collect();
        v.push((name, 5.0, x, y));
    }
    // saturated cell indices: one cell at each end of i64 (17 points: two vectors of eight in
    // the AVX-512 window pass and a rest)
    let cycle = |v: &[f64]| v.iter().copied().cycle().take(17).collect::<Vec<f64>>();
    v.push((
        "saturated high",
        5.0,
        cycle(&[1e300, 3e300, f64::MAX, f64::INFINITY, 2e300, 9.3e18 * 5.0]),
        vec![1e300; 17],
    ));
    v.push((
        "saturated low",
        5.0,
        cycle(&[-1e300, -3e300, f64::MIN, f64::NEG_INFINITY, -2e300, -9.3e18 * 5.0]),
        vec![-1e300; 17],
    ));
    // NaN coordinates (cell 0 by the saturating conversion) among points near the origin
    let mut x: Vec<f64> = (0..21).map(|k| k as f64 * 3.1 - 30.0).collect();
    let mut y: Vec<f64> = (0..21).map(|k| 20.0 - k as f64 * 1.7).collect();
    for k in [2, 9, 16] {
        x[k] = f64::NAN;
    }
    y[11] = f64::NAN;
    v.push(("NaN coordinates", 5.0, x, y));
    // isolated clusters far apart (a large, mostly empty window)
    let centres = [(-1500.0, -1000.0), (1500.0, 1000.0), (1500.0, -1000.0), (0.0, 0.0)];
    let (mut x, mut y) = (vec![], vec![]);
    for k in 0..3 * SORT_MIN_CHUNK {
        let (cx, cy) = centres[k % 4];
        x.push(cx + 20.0 * r.f());
        y.push(cy + 20.0 * r.f());
    }
    v.push(("clusters", 5.0, x, y));
    // rows at the density threshold: X_SORT_PER_CELL particles per cell over a span of 3
    // cells (sorted), one fewer (kept in cell order), each in reverse x order; on many rows
    let (mut x, mut y) = (vec![], vec![]);
    for j in 0..40 {
        let cnt = 3 * X_SORT_PER_CELL - (j % 2);
        for k in 0..cnt {
            // cells 0 and 2 occupied (the middle one empty, inside the span)
            let c = if k % 2 == 0 { 0.0 } else { 10.0 };
            x.push(c + 2.4 - 4.8 * k as f64 / cnt as f64);
            y.push(j as f64 * 5.0);
        }
    }
    v.push(("rows at the threshold", 5.0, x, y));
    // a dense blob in a sparse field, uniform points; large enough for 5 chunks
    let n = 5 * SORT_MIN_CHUNK + 3;
    let (mut x, mut y) = (vec![], vec![]);
    for k in 0..n {
        if k % 2 == 0 {
            let (a, d) = (std::f64::consts::TAU * r.f(), 25.0 * r.f().sqrt());
            x.push(200.0 + d * a.cos());
            y.push(100.0 + d * a.sin());
        } else {
            x.push(600.0 * r.f() - 100.0);
            y.push(300.0 * r.f() - 50.0);
        }
    }
    v.push(("blob in sparse field", 5.0, x, y));
    // clusters, the top one dense and left of the window's last column (its last cell is
    // not the last of its row), chunked
    let (mut x, mut y) = (vec![], vec![]);
    for k in 0..big + 9 {
        let (cx, cy, s) = if k % 3 == 0 { (500.0, -100.0, 40.0) } else { (0.0, 0.0, 12.0) };
        x.push(cx + s * r.f());
        y.push(cy + s * r.f());
    }
    v.push(("clusters, the top one left", 5.0, x, y));
    // empty again (after other inputs: the reused grids)
    v.push(("empty again", 5.0, vec![], vec![]));
    v.push(("one again", 5.0, vec![1e6], vec![-1e6]));
    v
}

/// Every input against the reference, by `sort` on 1 to 4 threads, by `sort_chunks` in 1,
/// 2, 3, 5 and 64 chunks and by `sort_with` (a keys buffer of another length), each on a
/// fresh grid and on one grid reused over all the inputs; the neighbour ranges hold every
/// particle within `r_k`.
#[test]
fn sorts_agree_with_the_naive_reference_on_adversarial_inputs() {
    let pools: Vec<_> = (1..=4)
        .map(|k| rayon::ThreadPoolBuilder::new().num_threads(k).build().unwrap())
        .collect();
    let mut reused: Vec<NeighbourGrid> = vec![];
    let mut chunked = 0;
    for (name, rk, x, y) in inputs() {
        let want = reference(rk, &x, &y);
        // every cell index is x / cell rounded half up (checked apart from the grid's own
        // rounding where that is unambiguous)
        let g = NeighbourGrid::new(rk);
        for &v in x.iter().chain(&y) {
            let t = v / g.cell;
            if t.abs() < 1e13 && (t - t.floor() - 0.5).abs() > 1e-3 {
                assert_eq!(g.cell_index(v), (t + 0.5).floor() as i64, "{name}: cell of {v}");
            }
        }
        if reused.is_empty() {
            reused = (0..10).map(|_| NeighbourGrid::new(rk)).collect();
        }
        let mut runs: Vec<(String, Sorted)> = vec![];
        let mut perm = vec![7u32; 3];
        for (t, pool) in pools.iter().enumerate() {
            let mut g = NeighbourGrid::new(rk);
            pool.install(|| g.sort(&x, &y, &mut perm));
            runs.push((format!("sort, {} threads", t + 1), result(&g, &perm)));
            chunked += usize::from(t > 0 && g.hist.len() > 1);
            if t == 3 {
                let sample = (0..x.len()).step_by(x.len().div_ceil(100).max(1));
                check_near(&g, &perm, &x, &y, queries(&x, &y, rk, sample), name);
            }
        }
        for (q, ch) in [1, 2, 3, 5, 64].into_iter().enumerate() {
            let mut g = NeighbourGrid::new(rk);
            pools[2].install(|| g.sort_chunks(&x, &y, &mut perm, ch));
            runs.push((format!("sort_chunks({ch})"), result(&g, &perm)));
            // the reused grids (their radius is the first input's: same-radius inputs only)
            if reused[q].rk == rk {
                pools[2].install(|| reused[q].sort_chunks(&x, &y, &mut perm, ch));
                runs.push((format!("reused sort_chunks({ch})"), result(&reused[q], &perm)));
            }
        }
        let mut keys = vec![u32::MAX; 11];
        let mut g = NeighbourGrid::new(rk);
        pools[3].install(|| g.sort_with(&x, &y, &mut perm, &mut keys, 3));
        runs.push(("sort_with".into(), result(&g, &perm)));
        if reused[9].rk == rk {
            pools[1].install(|| reused[9].sort_with(&x, &y, &mut perm, &mut keys, 2));
            runs.push(("reused sort_with".into(), result(&reused[9], &perm)));
        }
        for (how, got) in &runs {
            check(rk, &x, &y, got, &want, &format!("{name}, {how}"));
        }
    }
    assert!(chunked >= 10, "the chunked sort ran ({chunked})");
}

/// The cell of a coordinate is `x / cell` rounded half up: exactly on the boundary
/// `(k + 1/2) cell` in cell `k + 1`, an ulp below it in cell `k` (a radius of 4: the inverse
/// and the products are exact). Not the ulp below `cell / 2`: `x / cell + 0.5` is `1 - 2^-54`
/// there, which rounds to 1 (cell 1, not 0; harmless: the sort and the look-ups round alike,
/// and no two points less than `r_k` apart are two cells apart).
#[test]
fn boundaries_round_half_up() {
    let g = NeighbourGrid::new(4.0);
    for k in -1000i64..1000 {
        let b = (k as f64 + 0.5) * 4.0;
        assert_eq!(
            (g.cell_index(b), g.cell_index(up(b)), g.cell_index(b - 1e-9)),
            (k + 1, k + 1, k),
            "boundary {b}"
        );
        if k != 0 {
            assert_eq!(g.cell_index(down(b)), k, "below {b}");
        }
        assert_eq!(g.cell_index(k as f64 * 4.0), k);
    }
}

/// Pairs at just under `r_k` across cell boundaries (each particle on a boundary, its
/// neighbour `r_k` minus an ulp or so away, in x, y and diagonally) are found.
#[test]
fn pairs_just_within_the_radius_across_boundaries_are_near() {
    for rk in [5.0, 4.0, 3.0, 0.7, 6.4, 1.0 / 3.0] {
        let (mut x, mut y) = (vec![], vec![]);
        for k in -40..40 {
            let b = (k as f64 + 0.5) * rk;
            for s in [down(b), b, up(b)] {
                for d in [down(rk), down(down(rk)), 0.999999 * rk] {
                    x.extend([s, s + d, s, s - d, s + 0.7 * d]);
                    y.extend([s, s, s + d, s, s + 0.7 * d]);
                }
            }
        }
        let mut g = NeighbourGrid::new(rk);
        let mut perm = vec![];
        g.sort(&x, &y, &mut perm);
        check(rk, &x, &y, &result(&g, &perm), &reference(rk, &x, &y), &format!("rk {rk}"));
        check_near(&g, &perm, &x, &y, queries(&x, &y, rk, 0..x.len()), &format!("rk {rk}"));
    }
}

#[test]
fn the_inclusive_scan_is_the_running_sum() {
    // lengths around the vectors' eight and sixteen, counts from 0 to large (wrapping as the
    // scalar sum)
    let mut s = 0x9e37_79b9_u32;
    for n in [0usize, 1, 7, 8, 9, 15, 16, 17, 31, 32, 33, 100, 1000] {
        let v: Vec<u32> = (0..n)
            .map(|k| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                if k % 3 == 0 {
                    0
                } else if k == 7 {
                    u32::MAX - 3
                } else {
                    s % 50
                }
            })
            .collect();
        let mut run = 0u32;
        let want: Vec<u32> = v
            .iter()
            .map(|&c| {
                run = run.wrapping_add(c);
                run
            })
            .collect();
        let mut got = v.clone();
        inclusive_scan(&mut got);
        assert_eq!(got, want, "length {n}");
    }
}
