//! The containment check while another run writes into the same output folder: its temporary
//! files appear and are renamed between the listing and the check, and must not read as paths
//! pointing out of the avalanche directory (found by the Dask tests: two worker processes
//! writing members into one `Outputs/lawine`).

use lawine_io::avadir::escaping_paths;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[test]
fn files_renamed_by_another_run_during_the_check_are_not_paths_pointing_out() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path().join("ava");
    let out = root.join("Outputs/lawine");
    std::fs::create_dir_all(root.join("Inputs")).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let writer = {
        let (out, stop) = (out.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut k = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let tmp = out.join(format!(".sim_{}.json.tmp-1-{k}", k % 8));
                std::fs::write(&tmp, b"{}").unwrap();
                std::fs::rename(&tmp, out.join(format!("sim_{}.json", k % 8))).unwrap();
                k += 1;
            }
            k
        })
    };
    let mut reported = vec![];
    for _ in 0..3000 {
        reported.extend(escaping_paths(&root));
    }
    stop.store(true, Ordering::Relaxed);
    let renames = writer.join().unwrap();
    assert!(renames > 100, "the writer ran: {renames} renames");
    assert!(reported.is_empty(), "{} false reports, the first: {}", reported.len(), reported[0]);
    // a link out is still found
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(t.path(), out.join("peakFiles")).unwrap();
        let r = escaping_paths(&root);
        assert_eq!(r.len(), 1, "{r:?}");
        assert!(r[0].contains("peakFiles") && r[0].contains("points outside"));
    }
}
