//! `lawine bench` reports what it measures (issue #5): time per particle-step,
//! heap per particle and allocations per step from the counting allocator of
//! the binary. No
//! timing is asserted (the machine is shared); the heap figures are
//! deterministic up to the allocator's bookkeeping, so they are.

use std::process::Command;

#[test]
fn bench_reports_heap_per_particle_within_budget() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let out = Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args([
            "bench",
            "--particles",
            "3000,12000,80000",
            "--steps",
            "20",
            "--threads",
            "1,2",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("B/particle"), "{stdout}");
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
    for r in rows {
        let (bpp, raster, peak, init) = (
            f(r, "bytes_per_particle"),
            f(r, "raster_bytes"),
            f(r, "peak_heap_bytes"),
            f(r, "init_peak_heap_bytes"),
        );
        // the heap is counted: the rasters alone are megabytes
        assert!(raster > 1e6 && peak > raster && init > raster, "{r}");
        // the particle store is 84 B (plus 12 B per id for the release elevation and parent);
        // the solver's per-particle buffers bring it to ~155 B (the one-pass step keeps no
        // forces per particle), and a second copy of the store would push it past 300 B
        assert!((120.0..300.0).contains(&bpp), "bytes per particle {bpp}: {r}");
        assert!(f(r, "us_per_particle_step") > 0.0);
        // no allocation in the time loop after the first step (which sizes the reused
        // buffers; they still grow now and then, by doubling, while the avalanche spreads
        // over more rows and cells): one allocation per step (the deterministic sum of
        // more than 16 chunks of 4 096 particles collected its chunk sums in a Vec: 80 000
        // particles) or per-band / per-chunk temporaries would be >= 1 per step
        let allocs = f(r, "allocs_per_step");
        assert!(allocs < 0.5, "{allocs} allocations per step: {r}");
    }
    // memory per particle does not depend on the number of threads
    for pair in rows.chunks(2) {
        let (a, b) = (f(&pair[0], "bytes_per_particle"), f(&pair[1], "bytes_per_particle"));
        assert!((a - b).abs() <= 0.05 * a, "1 thread {a} B, 2 threads {b} B");
    }
}
