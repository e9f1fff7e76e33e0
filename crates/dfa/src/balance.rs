//! Two threads over the chunks of one pass, each a run of consecutive chunks that stays with
//! its thread from step to step, the boundary moved after every pass so that both sides take
//! as long (the times of the last pass): [`two_sided`]. On a small flow (a few thousand
//! particles, ten or twenty chunks) rayon's splitting left one thread waiting for the other's
//! last chunk in every step. Scheduling only: each chunk is computed and summed the same way
//! whoever runs it, so the results do not depend on the boundary.

use crate::awake::join_awake;
use rayon::prelude::*;
use std::time::Instant;

/// The share of a pass's chunks that the calling thread runs, the rest going to the other
/// thread ([`two_sided`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Split {
    share: f64,
}

impl Default for Split {
    fn default() -> Self {
        Split { share: 0.5 }
    }
}

impl Split {
    /// A split with the calling thread's share `share` (tests).
    #[cfg(test)]
    pub(crate) fn with_share(share: f64) -> Self {
        Split { share }
    }

    /// The first chunk of the second side, of `n >= 2` chunks (each side at least one).
    pub(crate) fn at(&self, n: usize) -> usize {
        ((self.share * n as f64).round() as usize).clamp(1, n - 1)
    }

    /// After a pass whose first side ran chunks `..a` in `ta` seconds and the second side
    /// chunks `a..n` in `tb`: the share at which both would have taken as long (chunks per
    /// second of each side), halfway from the last share, so that one pass disturbed by the
    /// host moves it only half way; kept within 0.1-0.9.
    pub(crate) fn update(&mut self, a: usize, n: usize, ta: f64, tb: f64) {
        if !(ta > 0.0 && tb > 0.0) || a == 0 || a >= n {
            return;
        }
        let (ra, rb) = (a as f64 / ta, (n - a) as f64 / tb);
        let want = ra / (ra + rb);
        self.share = (0.5 * self.share + 0.5 * want).clamp(0.1, 0.9);
    }
}

/// The [`Split`] of the tasks of each phase of the SPH pair sums (`pressure/pairs.rs`).
pub(crate) type PhaseSplits = [Split; crate::neighbours::REACH + 1];

/// The [`Split`] of each particle pass of the time step.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Splits {
    /// the one-pass step (`one_pass.rs`)
    pub(crate) moves: Split,
    /// the forces pass of the two-pass step (`forces.rs`)
    pub(crate) forces: Split,
    /// the position pass of the two-pass step (`position.rs`)
    pub(crate) position: Split,
    /// each phase of the SPH pair sums (`pressure/pairs.rs`)
    pub(crate) pairs: PhaseSplits,
}

/// The particles of chunk `ci` of a pass over `n` particles in chunks of `size` (the last
/// one shorter).
pub(crate) fn chunk_range(ci: usize, size: usize, n: usize) -> std::ops::Range<usize> {
    ci * size..((ci + 1) * size).min(n)
}

/// `f(c)` for every chunk `c` of `0..n`: on a pool of two threads (called from one of them)
/// the chunks `..s` on this thread and `s..` on the other, `s` from `split`, which is then
/// updated from the two sides' times; otherwise by rayon's parallel loop (one thread: in
/// order).
pub(crate) fn two_sided(split: &mut Split, n: usize, f: impl Fn(usize) + Sync + Send) {
    if n >= 2 && rayon::current_num_threads() == 2 && rayon::current_thread_index().is_some() {
        let s = split.at(n);
        let side = |r: std::ops::Range<usize>| {
            let t = Instant::now();
            r.for_each(&f);
            t.elapsed().as_secs_f64()
        };
        let (ta, tb) = join_awake(|| side(0..s), || side(s..n));
        split.update(s, n, ta, tb);
    } else if rayon::current_num_threads() == 1 {
        (0..n).for_each(f);
    } else {
        (0..n).into_par_iter().for_each(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The boundary moves towards the faster side and settles where both take as long; every
    /// chunk runs exactly once on one, two and three threads.
    #[test]
    fn the_boundary_follows_the_sides_speeds_and_every_chunk_runs_once() {
        let mut s = Split::default();
        assert_eq!(s.at(10), 5);
        // the first side twice as fast per chunk: it should get two thirds
        for _ in 0..20 {
            let a = s.at(300);
            s.update(a, 300, a as f64 * 1.0, (300 - a) as f64 * 2.0);
        }
        assert!((s.at(300) as f64 - 200.0).abs() <= 2.0, "{}", s.at(300));
        // never all chunks on one side
        let mut t = Split::default();
        for _ in 0..50 {
            let a = t.at(4);
            t.update(a, 4, 1e-9, 1.0);
        }
        assert_eq!(t.at(4), 3);
        assert_eq!(t.at(2), 1);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            for n in [0, 1, 2, 7, 100] {
                let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
                let mut sp = Split::default();
                pool.install(|| {
                    for _ in 0..3 {
                        two_sided(&mut sp, n, |c| {
                            hits[c].fetch_add(1, Ordering::Relaxed);
                        })
                    }
                });
                assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 3), "threads {threads} n {n}");
            }
        }
    }
}
