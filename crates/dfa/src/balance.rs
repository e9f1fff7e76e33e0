//! Two threads over the chunks of one pass, each a run of consecutive chunks that stays with
//! its thread from step to step: [`two_sided`]. Each thread works through its own run from
//! the outer end towards the boundary, and the one done first takes the other's chunks from
//! the boundary on, so that neither waits for the other (round 21's boundary, moved after each
//! pass from the two sides' times, still left 4-7 % of each pass waiting on avaHelixChannel,
//! performance.md round 27); the boundary then moves to where the two met. On a small flow (a
//! few thousand particles, ten or twenty chunks) rayon's splitting left one thread waiting for
//! the other's last chunk in every step. Scheduling only: each chunk is computed and summed the
//! same way whoever runs it, so the results do not depend on the boundary.

use crate::awake::join_awake;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The share of a pass's chunks that the calling thread runs, the rest going to the other
/// thread ([`two_sided`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Split {
    share: f64,
    /// the thread-time the two threads of this pass's runs spent not running a chunk (twice
    /// the pass's wall time less the two sides' busy times: the join's start and end, and the
    /// wait of the thread done first), summed over the passes \[s\]
    pub(crate) idle: f64,
}

impl Default for Split {
    fn default() -> Self {
        Split { share: 0.5, idle: 0.0 }
    }
}

impl Split {
    /// A split with the calling thread's share `share` (tests).
    #[cfg(test)]
    pub(crate) fn with_share(share: f64) -> Self {
        Split { share, idle: 0.0 }
    }

    /// The first chunk of the second side, of `n >= 2` chunks (each side at least one).
    pub(crate) fn at(&self, n: usize) -> usize {
        ((self.share * n as f64).round() as usize).clamp(1, n - 1)
    }

    /// After a pass whose first side ran chunks `..m` and the second side chunks `m..n` (where
    /// the two met): the share halfway from the last one to `m / n`, so that one pass disturbed
    /// by the host moves it only half way; kept within 0.1-0.9.
    pub(crate) fn met(&mut self, m: usize, n: usize) {
        if n == 0 || m > n {
            return;
        }
        self.share = (0.5 * self.share + 0.5 * (m as f64 / n as f64)).clamp(0.1, 0.9);
    }
}

/// A run of chunks `lo..hi` that two threads take chunk by chunk, one from each end (both
/// ends in one atomic word, so that no chunk is taken twice; without contention a take is
/// one uncontended compare-and-swap). On a cache line pair of its own: the two sides' runs
/// lie side by side, and each is taken from by its owner alone until one side is done.
#[repr(align(128))]
struct Run(AtomicU64);

impl Run {
    fn new(lo: usize, hi: usize) -> Self {
        Run(AtomicU64::new(Self::pack(lo as u32, hi as u32)))
    }

    fn pack(lo: u32, hi: u32) -> u64 {
        u64::from(lo) | (u64::from(hi) << 32)
    }

    /// The lowest chunk left (`front`) or the highest (not `front`), taken; `None` when none
    /// is left.
    fn take(&self, front: bool) -> Option<usize> {
        // (relaxed: the word orders only itself; what the chunks write is published by the
        // join that ends the pass)
        let mut v = self.0.load(Ordering::Relaxed);
        loop {
            let (lo, hi) = (v as u32, (v >> 32) as u32);
            if lo >= hi {
                return None;
            }
            let (next, c) = if front {
                (Self::pack(lo + 1, hi), lo)
            } else {
                (Self::pack(lo, hi - 1), hi - 1)
            };
            match self.0.compare_exchange_weak(v, next, Ordering::Relaxed, Ordering::Relaxed) {
                Ok(_) => return Some(c as usize),
                Err(now) => v = now,
            }
        }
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

impl Splits {
    /// The passes' idle thread-time so far ([`Split::idle`], all passes) \[s\]. (The fields
    /// are taken apart without `..`: a pass added to `Splits` does not compile until it is
    /// counted here.)
    pub(crate) fn idle(&self) -> f64 {
        let Splits {
            moves,
            forces,
            position,
            pairs,
        } = self;
        moves.idle + forces.idle + position.idle + pairs.iter().map(|p| p.idle).sum::<f64>()
    }
}

/// The particles of chunk `ci` of a pass over `n` particles in chunks of `size` (the last
/// one shorter).
pub(crate) fn chunk_range(ci: usize, size: usize, n: usize) -> std::ops::Range<usize> {
    ci * size..((ci + 1) * size).min(n)
}

/// `f(c)` for every chunk `c` of `0..n`: on a pool of two threads (called from one of them)
/// the chunks `..s` on this thread (in order) and `s..` on the other (from the last one down),
/// `s` from `split`; the thread done first then takes the other's chunks from `s` on (in
/// order, or down from `s - 1`), and `split` moves towards where the two met (this thread ran
/// the chunks `..m`, the other `m..`). Otherwise by rayon's parallel loop (one thread: in order).
pub(crate) fn two_sided(split: &mut Split, n: usize, f: impl Fn(usize) + Sync + Send) {
    if n >= 2 && n < u32::MAX as usize && rayon::current_num_threads() == 2 && rayon::current_thread_index().is_some() {
        let s = split.at(n);
        let (first, second) = (Run::new(0, s), Run::new(s, n));
        // each side: its own run from its outer end, then the other's from the boundary; the
        // number of the other's chunks it ran, and its busy time
        let side = |own: &Run, other: &Run, front: bool| {
            let t = Instant::now();
            while let Some(c) = own.take(front) {
                f(c);
            }
            let mut taken = 0;
            while let Some(c) = other.take(front) {
                f(c);
                taken += 1;
            }
            (taken, t.elapsed().as_secs_f64())
        };
        let t0 = Instant::now();
        let ((ka, ta), (kb, tb)) = join_awake(|| side(&first, &second, true), || side(&second, &first, false));
        split.idle += (2.0 * t0.elapsed().as_secs_f64() - ta - tb).max(0.0);
        // one side at most found chunks left in the other's run: it ran on past `s`
        split.met(s + ka - kb.min(s + ka), n);
    } else if rayon::current_num_threads() == 1 {
        (0..n).for_each(f);
    } else {
        (0..n).into_par_iter().for_each(f);
    }
}

/// On a pool of two threads (called from one of them): `first()` on this thread while the
/// other runs `f(c)` for the chunks `c` of `0..n` from the first up; this thread, done with
/// `first`, takes chunks from the last down until none is left (one [`Run`]: each chunk runs
/// once). Returns `first`'s value and the other thread's busy time \[s\]. Scheduling only:
/// for a second job whose chunks are independent of each other and of `first`'s data (the
/// field update's finishing beside the permutation, `field_update.rs`).
pub(crate) fn first_then_help<R: Send>(first: impl FnOnce() -> R + Send, n: usize, f: impl Fn(usize) + Sync + Send) -> (R, f64) {
    assert!(n < u32::MAX as usize, "{n} chunks");
    let run = Run::new(0, n);
    join_awake(
        || {
            let r = first();
            while let Some(c) = run.take(false) {
                f(c);
            }
            r
        },
        || {
            let t = Instant::now();
            while let Some(c) = run.take(true) {
                f(c);
            }
            t.elapsed().as_secs_f64()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The boundary moves half way to where the sides met and stays within 10-90 %; every
    /// chunk runs exactly once on one, two and three threads.
    #[test]
    fn the_boundary_follows_where_the_sides_met_and_every_chunk_runs_once() {
        let mut s = Split::default();
        assert_eq!(s.at(10), 5);
        for _ in 0..20 {
            s.met(200, 300);
        }
        assert!((s.at(300) as f64 - 200.0).abs() <= 1.0, "{}", s.at(300));
        s.met(150, 300);
        assert!((s.at(300) as f64 - 175.0).abs() <= 1.0, "{}", s.at(300));
        // never all chunks on one side
        let mut t = Split::default();
        for _ in 0..50 {
            t.met(4, 4);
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
                // no idle time where the passes do not run on two threads
                assert!(
                    threads == 2 && n >= 2 || sp.idle == 0.0,
                    "threads {threads} n {n}: idle {}",
                    sp.idle
                );
            }
        }
    }

    /// `first_then_help`: `first` runs once and every chunk once, on two threads; while
    /// `first` keeps its thread busy the other one runs the chunks from the first up, and the
    /// thread done with `first` takes the last ones (from the end down).
    #[test]
    fn the_thread_done_first_helps_with_the_other_job_from_its_end() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let n = 64;
        let mut helped = 0;
        for _ in 0..200 {
            let by: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(usize::MAX)).collect();
            let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            let (first_on, busy) = pool.install(|| {
                let me = rayon::current_thread_index().unwrap();
                let (on, busy) = first_then_help(
                    || rayon::current_thread_index().unwrap(),
                    n,
                    |c| {
                        let t = std::time::Instant::now();
                        while t.elapsed() < std::time::Duration::from_micros(20) {
                            std::hint::spin_loop();
                        }
                        hits[c].fetch_add(1, Ordering::Relaxed);
                        by[c].store(rayon::current_thread_index().unwrap(), Ordering::Relaxed);
                    },
                );
                assert_eq!(on, me, "first runs on the calling thread");
                (on, busy)
            });
            assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1), "each chunk once");
            let who: Vec<usize> = by.iter().map(|b| b.load(Ordering::Relaxed)).collect();
            // the busy time returned is the other thread's: at least its chunks' 20 us each
            let others = who.iter().filter(|&&t| t != first_on).count();
            assert!(busy >= others as f64 * 20e-6, "busy {busy} s for {others} chunks");
            // the chunks the calling thread ran are the last ones, a contiguous run at the end
            let m = who.iter().rposition(|&t| t != first_on).map_or(0, |p| p + 1);
            assert!(who[..m].iter().all(|&t| t != first_on), "{who:?}");
            helped += usize::from(m < n && m > 0);
            if helped >= 3 {
                break;
            }
        }
        // (`first` returns at once: on a host that starts the other thread late, the caller may
        // run all the chunks in some passes; in most it helps with the last ones)
        assert!(helped >= 3, "the calling thread never shared the chunks");
    }

    /// Two ends of a run never give the same chunk, and give all of them: two threads taking
    /// from the two ends of one run.
    #[test]
    fn a_run_gives_each_chunk_once_from_either_end() {
        for n in [0usize, 1, 2, 5, 1000] {
            let r = Run::new(3, 3 + n);
            let (a, b) = std::thread::scope(|sc| {
                let fa = sc.spawn(|| std::iter::from_fn(|| r.take(true)).collect::<Vec<_>>());
                let fb = sc.spawn(|| std::iter::from_fn(|| r.take(false)).collect::<Vec<_>>());
                (fa.join().unwrap(), fb.join().unwrap())
            });
            assert!(a.windows(2).all(|w| w[0] + 1 == w[1]), "front in order");
            assert!(b.windows(2).all(|w| w[0] == w[1] + 1), "back in order");
            let mut all: Vec<usize> = a.iter().chain(&b).copied().collect();
            all.sort_unstable();
            assert_eq!(all, (3..3 + n).collect::<Vec<_>>(), "n {n}");
        }
    }

    /// On two threads, where the first side's chunks are slower, the other thread takes some
    /// of them (from the boundary down), each thread runs one contiguous range of chunks (the
    /// calling thread's from 0), and the boundary moves to where they met.
    #[test]
    fn the_thread_done_first_takes_the_others_chunks_next_to_the_boundary() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let n = 64;
        let mut sp = Split::default();
        let (mut took, mut passes, mut wall, mut idle) = (0, 0, 0.0, 0.0);
        // passes until five where both threads ran chunks and the boundary went below chunk 32
        // after one of them, at most 300 (3 s): on a loaded host the pool's other thread may
        // start late in a pass (the caller then runs most or all of the chunks, and the
        // boundary moves up)
        let mut lowest = n;
        for _ in 0..300 {
            if passes >= 5 && took >= 1 && lowest < 32 {
                break;
            }
            let by: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(usize::MAX)).collect();
            let before = sp.at(n);
            let (t0, idle0) = (std::time::Instant::now(), sp.idle);
            let caller = pool.install(|| {
                two_sided(&mut sp, n, |c| {
                    // chunks below 48 take ten times as long
                    let t = std::time::Instant::now();
                    let d = std::time::Duration::from_micros(if c < 48 { 200 } else { 20 });
                    while t.elapsed() < d {
                        std::hint::spin_loop();
                    }
                    by[c].store(rayon::current_thread_index().unwrap(), Ordering::Relaxed);
                });
                rayon::current_thread_index().unwrap()
            });
            let pass = t0.elapsed().as_secs_f64();
            let who: Vec<usize> = by.iter().map(|b| b.load(Ordering::Relaxed)).collect();
            // the caller's chunks `..m`, the other's `m..`
            let m = who.iter().take_while(|&&t| t == caller).count();
            assert!(who[m..].iter().all(|&t| t != caller && t != usize::MAX), "{who:?}");
            // (passes where both threads ran chunks: where the other thread did not start in
            // time, the caller ran all and the other's whole time counts as idle)
            if m < n {
                passes += 1;
                lowest = lowest.min(sp.at(n));
                took += usize::from(m < before);
                (wall, idle) = (wall + pass, idle + sp.idle - idle0);
            }
        }
        // chunks 0-47 hold 9 600 us of the 9 920: the two sides balance near chunk 25, so the
        // other thread took chunks below the boundary, and the boundary went down
        assert!(passes >= 5 && took >= 1, "passes {passes}, took {took}");
        assert!(lowest < 32, "boundary at least {lowest}");
        // the idle thread-time of those passes: at least 0, and at most the two threads' time
        // less the chunks' work (each chunk spins for at least its time: 9.92 ms a pass), which
        // holds however the host schedules the threads
        let work = passes as f64 * (48.0 * 200e-6 + 16.0 * 20e-6);
        assert!(
            idle >= 0.0 && idle <= 2.0 * wall - work,
            "idle {idle} s, passes {wall} s, work {work} s"
        );
    }
}
