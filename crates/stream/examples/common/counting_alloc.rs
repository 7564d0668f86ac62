//! A counting global allocator for memory measurements: including this
//! module installs it as the process's `#[global_allocator]` (it forwards to
//! the system allocator and keeps the bytes held now and their peak).
//!
//! Shared through `#[path]` by the `embedded_core` and `embedded_probe`
//! examples and the workspace's `tests/embedded_budget.rs`, so the three
//! measure heap the same way. It is not part of gcz-stream's API (and not an
//! example: Cargo does not build `examples/common/` on its own).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let n = NOW.fetch_add(l.size(), Ordering::Relaxed) + l.size();
        PEAK.fetch_max(n, Ordering::Relaxed);
        // SAFETY: forwarding to the system allocator.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        NOW.fetch_sub(l.size(), Ordering::Relaxed);
        // SAFETY: forwarding to the system allocator.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Starts a measurement: the peak is reset to the bytes held now, which are
/// returned (the base for [`peak_above`]).
pub fn start() -> usize {
    let base = NOW.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    base
}

/// The peak heap since [`start`] returned `base`, above `base`.
pub fn peak_above(base: usize) -> usize {
    PEAK.load(Ordering::Relaxed) - base
}
