//! Waiting busily inside a time step: rayon's idle threads go to sleep after a few rounds
//! without work, and waking one (a futex wake-up, ~15 us on a VM) costs more than the short
//! waits of a step. Pure scheduling: the results do not change. The flags that end a wait are
//! set by a drop guard, so a panic on the other side ends the wait too and reaches the caller
//! (a flag set only after a normal return would leave the waiting thread spinning for ever).

use std::sync::atomic::{AtomicBool, Ordering};

/// Sets its flag when dropped: on return and on unwinding alike.
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Wait on this pool thread until `done`, running other jobs of the pool meanwhile (a job
/// still queued on this thread's deque runs here: `yield_now` takes the local jobs first).
fn wait_awake(done: &AtomicBool) {
    while !done.load(Ordering::Acquire) {
        if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
            std::hint::spin_loop();
        }
    }
}

/// Run `f` on this thread while one other thread of the pool waits for it busily (running any
/// job `f` hands to the pool, so nested parallel loops still get help): without that, a worker
/// that finds no work for a while goes to sleep, and waking it costs the next parallel stage
/// tens of microseconds. Off (`f` alone) when not `enabled`, outside a pool or with one thread.
pub(crate) fn with_pool_awake<R: Send>(enabled: bool, f: impl FnOnce() -> R + Send) -> R {
    if !enabled || rayon::current_num_threads() < 2 || rayon::current_thread_index().is_none() {
        return f();
    }
    let done = AtomicBool::new(false);
    let (r, ()) = rayon::join(
        || {
            let _set = SetOnDrop(&done);
            f()
        },
        || wait_awake(&done),
    );
    r
}

/// `rayon::join(a, b)`, but the thread that ran `a` waits for `b` awake (running other jobs of
/// the pool or spinning), never asleep: for the joins of a step whose two sides take about as
/// long (the field update's).
pub(crate) fn join_awake<RA: Send, RB: Send>(a: impl FnOnce() -> RA + Send, b: impl FnOnce() -> RB + Send) -> (RA, RB) {
    if rayon::current_num_threads() < 2 || rayon::current_thread_index().is_none() {
        return rayon::join(a, b);
    }
    let done = AtomicBool::new(false);
    rayon::join(
        || {
            let r = a();
            wait_awake(&done);
            r
        },
        || {
            let _set = SetOnDrop(&done);
            b()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// On a two-thread pool: `f` in `with_pool_awake`, each side of `join_awake`, returning and
    /// panicking; a panic reaches the caller within seconds (no thread left waiting for a flag
    /// that is never set), a return gives the values.
    #[test]
    fn results_and_panics_come_back_from_both_waits() {
        let run = |case: u8| {
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    pool.install(|| match case {
                        0 => with_pool_awake(true, || 7),
                        1 => with_pool_awake(true, || -> i32 { panic!("in f") }),
                        2 => {
                            let (a, b) = join_awake(|| 3, || 4);
                            a + b
                        }
                        3 => join_awake(|| 3, || -> i32 { panic!("in b") }).0,
                        _ => join_awake(|| -> i32 { panic!("in a") }, || 4).1,
                    })
                }));
                let _ = tx.send(r.ok());
            });
            rx.recv_timeout(Duration::from_secs(30)).expect("the wait ended")
        };
        assert_eq!(run(0), Some(7));
        assert_eq!(run(1), None);
        assert_eq!(run(2), Some(7));
        assert_eq!(run(3), None);
        assert_eq!(run(4), None);
    }
}
