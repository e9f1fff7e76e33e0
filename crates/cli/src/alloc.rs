//! Heap accounting for `lawine bench`: a global allocator that forwards to
//! the system allocator and keeps the bytes currently allocated and their
//! peak since the last [`reset_peak`]. Two relaxed atomic updates per
//! allocation; the time loop does not allocate, so runs are not slowed.
//! Blocks of 4 KiB or more start on a cache line (64 bytes): the time loop's
//! vector loads of the particles', fields' and mesh's arrays then never straddle
//! two lines (performance.md, round 29).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The counting global allocator (the `lawine` binary installs it with `#[global_allocator]`).
pub struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static COUNT: AtomicUsize = AtomicUsize::new(0);

fn grow(n: usize) {
    COUNT.fetch_add(1, Relaxed);
    let now = CURRENT.fetch_add(n, Relaxed) + n;
    PEAK.fetch_max(now, Relaxed);
}

/// Blocks of at least this many bytes start on a cache line ([`LINE`]).
const BIG: usize = 4096;
/// The alignment of the blocks of [`BIG`] bytes or more.
const LINE: usize = 64;
/// The alignment asked of the system allocator for the blocks that hold placed ones.
const SYS: usize = 16;
/// The bytes of the system block's pointer kept in front of a placed block.
const PTR: usize = std::mem::size_of::<*mut u8>();
// the pointer fits in the 16 bytes or more in front of a placed block, aligned
const _: () = assert!(PTR <= SYS && SYS.is_multiple_of(PTR));

/// Whether a block of layout `l` is placed on a cache line: [`BIG`] bytes or more, asking
/// for no more than the system's own alignment (glibc puts large blocks 16 bytes past a page
/// start, and every other 32-byte vector load of such an array crossed two lines).
fn placed(l: Layout) -> bool {
    l.size() >= BIG && l.align() <= SYS
}

/// The system block that holds a placed block of `size` bytes: [`LINE`] bytes more, in
/// front of it (`None` where that would overflow).
fn outer(size: usize) -> Option<Layout> {
    Layout::from_size_align(size.checked_add(LINE)?, SYS).ok()
}

/// How far past its system block's start a placed block lies: the first line boundary at
/// least 16 bytes in (16 to 64 bytes, `raw` being 16-aligned), room for the pointer kept
/// in front of it.
fn offset(raw: *mut u8) -> usize {
    let off = (LINE - raw as usize % LINE) % LINE;
    if off < SYS {
        off + LINE
    } else {
        off
    }
}

/// The placed block inside the system block `raw` (null stays null), with `raw` kept in the
/// [`PTR`] bytes before it.
///
/// # Safety
/// `raw` is null or a live block of an [`outer`] layout.
unsafe fn inner(raw: *mut u8) -> *mut u8 {
    if raw.is_null() {
        return raw;
    }
    let off = offset(raw);
    // SAFETY: `off <= LINE`, so the placed block lies inside the system block; the [`PTR`] bytes
    // before it lie in it too (`off >= 16`) and are aligned for a pointer
    unsafe {
        let q = raw.add(off);
        (q.sub(PTR) as *mut *mut u8).write(raw);
        q
    }
}

/// The system block of the placed block `q` (kept by [`inner`]).
///
/// # Safety
/// `q` was returned by [`inner`] and its system block is live.
unsafe fn raw_of(q: *mut u8) -> *mut u8 {
    // SAFETY: by the caller's contract, the [`PTR`] bytes before `q` hold it
    unsafe { (q.sub(PTR) as *const *mut u8).read() }
}

/// A block of layout `l` (zeroed or not), placed where [`placed`]; no counting.
///
/// # Safety
/// As `GlobalAlloc::alloc`.
unsafe fn obtain(l: Layout, zeroed: bool) -> *mut u8 {
    match (placed(l), zeroed) {
        (false, false) => unsafe { System.alloc(l) },
        (false, true) => unsafe { System.alloc_zeroed(l) },
        // (calloc's fresh pages stay untouched but for the first, where the pointer is kept)
        (true, z) => match outer(l.size()) {
            Some(o) => unsafe { inner(if z { System.alloc_zeroed(o) } else { System.alloc(o) }) },
            None => std::ptr::null_mut(),
        },
    }
}

/// Release a block [`obtain`] gave for layout `l`; no counting.
///
/// # Safety
/// As `GlobalAlloc::dealloc`.
unsafe fn release(p: *mut u8, l: Layout) {
    if placed(l) {
        // SAFETY: `p` is a placed block of this size, so `outer` gave its system block's layout
        unsafe { System.dealloc(raw_of(p), outer(l.size()).unwrap_unchecked()) };
    } else {
        unsafe { System.dealloc(p, l) };
    }
}

/// The block `p` of layout `l` grown or shrunk to `new` bytes (as `GlobalAlloc::realloc`); no
/// counting. A placed block stays one system block (glibc remaps large ones, without a copy), its
/// bytes moved to the new line boundary where its offset changed.
///
/// # Safety
/// As `GlobalAlloc::realloc`.
unsafe fn resize(p: *mut u8, l: Layout, new: usize) -> *mut u8 {
    // SAFETY: `l.align()` is a power of two and `new` fits it (the caller's contract)
    let nl = unsafe { Layout::from_size_align_unchecked(new, l.align()) };
    match (placed(l), placed(nl)) {
        (false, false) => unsafe { System.realloc(p, l, new) },
        (true, true) => {
            let Some(o) = outer(new) else { return std::ptr::null_mut() };
            // SAFETY: `p` is a placed block of `l` (the caller's contract); after the system's
            // realloc the bytes lie `off` past the new start, and the copy moves them (it may
            // overlap) to the new offset before `inner` writes the pointer in front of them
            unsafe {
                let raw = raw_of(p);
                let off = p as usize - raw as usize;
                let raw2 = System.realloc(raw, outer(l.size()).unwrap_unchecked(), o.size());
                if raw2.is_null() {
                    return raw2;
                }
                if offset(raw2) != off {
                    std::ptr::copy(raw2.add(off), raw2.add(offset(raw2)), l.size().min(new));
                }
                inner(raw2)
            }
        }
        // into or out of a placed block: a new block, the bytes both hold copied
        _ => unsafe {
            let q = obtain(nl, false);
            if !q.is_null() {
                std::ptr::copy_nonoverlapping(p, q, l.size().min(new));
                release(p, l);
            }
            q
        },
    }
}

// SAFETY: small blocks are forwarded unchanged to `System`; a placed block ([`placed`]) lies
// inside a system block of [`outer`] size, found again from the pointer kept in front of it
// (`obtain`, `release`, `resize`); only counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { obtain(l, false) };
        if !p.is_null() {
            grow(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { obtain(l, true) };
        if !p.is_null() {
            grow(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { release(p, l) };
        CURRENT.fetch_sub(l.size(), Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { resize(p, l, new) };
        if !q.is_null() {
            if new >= l.size() {
                grow(new - l.size());
            } else {
                CURRENT.fetch_sub(l.size() - new, Relaxed);
            }
        }
        q
    }
}

/// Heap bytes allocated now (0 when the counting allocator is not installed).
pub fn current() -> usize {
    CURRENT.load(Relaxed)
}

/// Largest heap size since the last [`reset_peak`].
pub fn peak() -> usize {
    PEAK.load(Relaxed)
}

/// Number of allocations (and growing reallocations) so far.
pub fn count() -> usize {
    COUNT.load(Relaxed)
}

/// Start a new peak measurement from the current heap size.
pub fn reset_peak() {
    PEAK.store(CURRENT.load(Relaxed), Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Large blocks start on a cache line whether allocated, zeroed, grown from a small block
    /// or shrunk from a large one; the bytes survive each reallocation, small blocks keep
    /// their own alignment, and the counters return to where they were.
    #[test]
    fn large_blocks_start_on_a_cache_line_and_keep_their_bytes() {
        let a = Counting;
        let before = current();
        let fill = |p: *mut u8, n: usize| (0..n).for_each(|i| unsafe { *p.add(i) = (i % 251) as u8 });
        let kept = |p: *const u8, n: usize| (0..n).all(|i| unsafe { *p.add(i) } == (i % 251) as u8);
        unsafe {
            for n in [BIG, 3 * BIG + 8, 1 << 20] {
                let l = Layout::from_size_align(n, 8).unwrap();
                let p = a.alloc(l);
                assert!(!p.is_null() && (p as usize).is_multiple_of(LINE), "{n} bytes at {p:?}");
                a.dealloc(p, l);
                let p = a.alloc_zeroed(l);
                assert!(
                    (p as usize).is_multiple_of(LINE) && (0..n).all(|i| *p.add(i) == 0),
                    "{n} zeroed at {p:?}"
                );
                a.dealloc(p, l);
            }
            // small -> large -> larger -> small, the bytes kept each time
            let small = Layout::from_size_align(100, 8).unwrap();
            let p = a.alloc(small);
            fill(p, 100);
            let p = a.realloc(p, small, 10_000);
            assert!((p as usize).is_multiple_of(LINE) && kept(p, 100), "grown to a large block at {p:?}");
            fill(p, 10_000);
            let large = Layout::from_size_align(10_000, 8).unwrap();
            let p = a.realloc(p, large, 50_000);
            assert!((p as usize).is_multiple_of(LINE) && kept(p, 10_000), "grown again at {p:?}");
            let larger = Layout::from_size_align(50_000, 8).unwrap();
            let p = a.realloc(p, larger, 64);
            assert!(!p.is_null() && kept(p, 64), "shrunk to a small block");
            a.dealloc(p, Layout::from_size_align(64, 8).unwrap());
            // placed blocks reallocated again and again beside other blocks, so that the system
            // moves them (to starts of every offset from a line): the bytes kept each time
            let (mut p, mut n) = (a.alloc(Layout::from_size_align(BIG, 8).unwrap()), BIG);
            fill(p, n);
            let mut others = Vec::new();
            for i in 0..200usize {
                let m = BIG + (i * 7919) % 60_000;
                p = a.realloc(p, Layout::from_size_align(n, 8).unwrap(), m);
                assert!((p as usize).is_multiple_of(LINE) && kept(p, n.min(m)), "step {i}: {n} -> {m} bytes");
                fill(p, m);
                n = m;
                let o = Layout::from_size_align(16 * (1 + i % 5), 8).unwrap();
                others.push((a.alloc(o), o));
            }
            a.dealloc(p, Layout::from_size_align(n, 8).unwrap());
            for (q, o) in others {
                a.dealloc(q, o);
            }
            // an alignment above a line is left as asked
            let wide = Layout::from_size_align(BIG, 4096).unwrap();
            let p = a.alloc(wide);
            assert!((p as usize).is_multiple_of(4096));
            a.dealloc(p, wide);
        }
        assert!(!placed(Layout::from_size_align(BIG - 1, 8).unwrap()));
        // (other tests allocate through the system allocator, not `Counting`: no race here)
        assert_eq!(current(), before);
    }
}
