//! Tests of the pair sums (`pressure/pairs.rs`): the definition by brute force, thread counts and paths.

use super::*;
use crate::balance::Split;

/// Pseudo-random points on a `w` x `h` m patch with clusters (several per cell),
/// elevations 0-3 m, masses 50-150 kg; with `blob`, every other point in a disc of a sixth
/// of the patch at its centre (dense rows beside sparse ones, above and below).
fn points(n: usize, w: f64, h: f64, blob: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut s = 11u64;
    let mut r = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut v = (vec![], vec![], vec![], vec![]);
    for q in 0..n {
        let (x, y) = if q % 5 == 4 && q > 0 {
            // a coincident or nearly coincident particle
            (v.0[q - 1] + 1e-3 * r(), v.1[q - 1])
        } else if blob && q % 2 == 1 {
            let (a, d) = (std::f64::consts::TAU * r(), w.min(h) / 6.0 * r().sqrt());
            (0.5 * w + d * a.cos() + 2503.0, 0.5 * h + d * a.sin() - 1201.0)
        } else {
            (w * r() + 2503.0, h * r() - 1201.0)
        };
        v.0.push(x);
        v.1.push(y);
        v.2.push(1500.0 + 3.0 * r());
        v.3.push(50.0 + 100.0 * r());
    }
    v
}

/// Sorted copies of the points and the grid.
fn sorted(n: usize, w: f64, h: f64, blob: bool, rk: f64) -> (NeighbourGrid, [Vec<f64>; 4]) {
    let (x, y, z, m) = points(n, w, h, blob);
    let mut g = NeighbourGrid::new(rk);
    let mut perm = vec![];
    g.sort(&x, &y, &mut perm);
    let by = |v: &[f64]| perm.iter().map(|&p| v[p as usize]).collect::<Vec<_>>();
    (g, [by(&x), by(&y), by(&z), by(&m)])
}

fn sums(g: &NeighbourGrid, v: &[Vec<f64>; 4], kn: &Kernel, three_d: bool) -> (Vec<[f32; 4]>, [Vec<f32>; 3]) {
    sums_with::<false>(g, v, kn, three_d, true, &mut Default::default())
}

/// The copies `[x, y, z, md]` and the sums of the sorted points `v`.
/// (`wide`: the AVX-512 pairs where the CPU has them.)
fn sums_with<const PORTABLE: bool>(
    g: &NeighbourGrid,
    v: &[Vec<f64>; 4],
    kn: &Kernel,
    three_d: bool,
    wide: bool,
    split: &mut PhaseSplits,
) -> (Vec<[f32; 4]>, [Vec<f32>; 3]) {
    let n = v[0].len();
    let mut b = vec![vec![0.0f32; n]; 4];
    let [b0, b1, b2, b3] = &mut b[..] else { unreachable!() };
    let org = SphPoints32::origin(g, &v[2]);
    let p = SphPoints32::fill(&v[0], &v[1], &v[2], &v[3], kn, org, [b0, b1, b2, b3]);
    let copies = (0..n).map(|l| [p.x[l], p.y[l], p.z[l], p.md[l]]).collect();
    let mut out = [vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]];
    let [o0, o1, o2] = &mut out;
    sums_by::<PORTABLE>(&p, g, kn, three_d, wide, [o0, o1, o2], split);
    (copies, out)
}

/// Every particle's sum equals the definition, the sum over all particles within r_k
/// (brute force, f64 from the same single-precision copies), to single precision; the
/// z component is zero for option 1; and the sums are the same bits on 1 and 3 threads
/// (the parallel rows) and by the portable path, the AVX2 path and the AVX-512 path (where
/// the CPU has it); in rows sorted by x (trimmed to r_k in x) and out of order.
#[test]
fn pair_sums_are_the_sums_over_all_neighbours_on_every_thread_count_and_path() {
    #[cfg(target_arch = "x86_64")]
    if !avx512::available() {
        eprintln!("pair sums: this CPU has no AVX-512F: its path is skipped (the AVX2 and portable paths are checked)");
    }
    let rk = 5.0;
    let kn = Kernel::new(rk, 0.001);
    // `rev`: each cell reversed, so its rows are out of x order: the pair sum takes the
    // whole bands of those rows (its fallback), with the same sums
    for (n, w, h, rev, blob) in [
        (3000, 90.0, 60.0, false, false),
        (3000, 90.0, 60.0, true, false),
        (200, 300.0, 4.0, false, false),
        (1, 1.0, 1.0, false, false),
        (37, 7.0, 9.0, false, false),
        // dense: long bands, trimmed in x, many full vectors of sixteen
        (4000, 30.0, 20.0, false, false),
        // tall: 120 rows, several per task of the parallel phases
        (3000, 20.0, 600.0, false, false),
        // a dense blob in a sparse patch: sorted rows beside rows out of x order
        (4000, 120.0, 120.0, false, true),
    ] {
        let (g, mut v) = sorted(n, w, h, blob, rk);
        if rev {
            for c in 0..g.ni * g.nj {
                for a in v.iter_mut() {
                    a[g.start[c] as usize..g.start[c + 1] as usize].reverse();
                }
            }
            assert!(v[0].windows(2).any(|w| w[0] > w[1]));
        }
        for three_d in [false, true] {
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
            let (cp, s1) = one.install(|| sums(&g, &v, &kn, three_d));
            let (_, s3) = three.install(|| sums(&g, &v, &kn, three_d));
            for c in 0..3 {
                assert!(s1[c].iter().zip(&s3[c]).all(|(a, b)| a.to_bits() == b.to_bits()), "n {n} comp {c}");
            }
            // two threads: each phase's tasks split at a boundary of its own (`balance.rs`),
            // wherever it lies
            let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
            for share in [0.1, 0.5, 0.9] {
                let mut split = [Split::with_share(share); REACH + 1];
                let (_, s2) = two.install(|| sums_with::<false>(&g, &v, &kn, three_d, true, &mut split));
                for c in 0..3 {
                    assert!(
                        s1[c].iter().zip(&s2[c]).all(|(a, b)| a.to_bits() == b.to_bits()),
                        "n {n} comp {c} share {share}"
                    );
                }
            }
            for k in 0..n {
                let mut exact = [0.0f64; 3];
                let mut scale = 0.0f64;
                for l in 0..n {
                    let d3 = [
                        (cp[l][0] - cp[k][0]) as f64,
                        (cp[l][1] - cp[k][1]) as f64,
                        if three_d { (cp[l][2] - cp[k][2]) as f64 } else { 0.0 },
                    ];
                    let d2 = d3[0] * d3[0] + d3[1] * d3[1] + d3[2] * d3[2];
                    if d2 < rk * rk {
                        let d = d2.sqrt().max(0.001 * rk);
                        let c = cp[l][3] as f64 * (rk - d) * (rk - d) / d;
                        for q in 0..3 {
                            exact[q] += c * d3[q];
                        }
                        scale += (c * d).abs();
                    }
                }
                for q in 0..3 {
                    let got = s1[q][k] as f64;
                    assert!(
                        (got - exact[q]).abs() <= 2e-6 * scale.max(1e-30),
                        "n {n} 3-D {three_d} particle {k} comp {q}: {got} vs {}",
                        exact[q]
                    );
                }
                if !three_d {
                    assert_eq!(s1[2][k], 0.0);
                }
            }
            // the portable path and the AVX2 path (no AVX-512): the same bits
            let (_, pa) = three.install(|| sums_with::<true>(&g, &v, &kn, three_d, false, &mut Default::default()));
            let (_, na) = three.install(|| sums_with::<false>(&g, &v, &kn, three_d, false, &mut Default::default()));
            for c in 0..3 {
                assert!(
                    s1[c].iter().zip(&pa[c]).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "portable n {n} comp {c}"
                );
                assert!(
                    s1[c].iter().zip(&na[c]).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "AVX2 n {n} comp {c}"
                );
            }
        }
    }
}
