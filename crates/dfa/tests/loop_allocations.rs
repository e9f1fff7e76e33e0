//! No allocation in the time loop with entrainment (issue #18, target 4): the two-pass step
//! (forces, mass exchange, pressure, position, field update) reuses its buffers from the
//! second step on. A counting global allocator of this test binary counts every
//! allocation and reallocation of the steps.

mod common;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::Mesh;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator and only counts
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A release entraining snow on a parabolic slope, on one thread: after the first two
/// steps, 150 steps make (almost) no allocation. The per-cell demand maps of the mass
/// exchange (two `BTreeMap`s per step, a node per entraining cell) made hundreds.
#[test]
fn entrainment_steps_do_not_allocate() {
    let (dem, rel) = common::slope_case();
    let p = Params {
        t_end: 60.0,
        ..Params::default()
    };
    let mut sc = Scenario::null(Mesh::new(&dem), rel, p);
    sc.entrainment_thickness = Some(vec![0.3; dem.geom.len()]);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(sc).expect("valid scenario");
        for _ in 0..2 {
            assert!(sim.advance().is_none());
        }
        let m0 = sim.particles.total_mass();
        let a0 = ALLOCS.load(Ordering::Relaxed);
        let steps = 150;
        for _ in 0..steps {
            assert!(sim.advance().is_none(), "the avalanche still flows");
        }
        let allocs = ALLOCS.load(Ordering::Relaxed) - a0;
        assert!(sim.particles.total_mass() > m0 * 1.01, "it entrained snow");
        // a few growths of reused buffers (the flow spreads over more cells) may remain
        assert!(allocs <= steps / 10, "{allocs} allocations in {steps} steps");
    });
}
