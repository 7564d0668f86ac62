//! The caller's arena as the library's only memory: a bump allocator over
//! the arena after the handle, selected by each call (one call at a time).
//! What `gcz_core_open` allocates (model 3's tables, the stored-block
//! buffer) stays until `gcz_core_close`; what is allocated after it
//! ("scratch": the Z-mode layer probe's token list) is given back as a
//! whole once all of it is freed, so repeated seeks do not use the arena up.

use core::alloc::{GlobalAlloc, Layout};
use core::ptr;

/// One arena's allocation state.
#[cfg_attr(not(target_os = "none"), allow(dead_code))]
pub struct Bump {
    at: usize,
    end: usize,
    /// Start of scratch (`usize::MAX` until `open` is done).
    mark: usize,
    /// Scratch allocations not freed yet.
    live: usize,
    start: usize,
    peak: usize,
}

impl Bump {
    pub fn new(start: usize, end: usize) -> Self {
        Bump {
            at: start,
            end,
            mark: usize::MAX,
            live: 0,
            start,
            peak: 0,
        }
    }

    /// What is allocated so far stays; later allocations are scratch.
    pub fn mark(&mut self) {
        self.mark = self.at;
        self.live = 0;
    }

    /// Gives scratch back if nothing of it is in use.
    pub fn rewind_scratch(&mut self) {
        if self.live == 0 && self.mark != usize::MAX {
            self.at = self.mark;
        }
    }

    /// Most bytes used at once (from the start of the allocator's space).
    pub fn peak(&self) -> usize {
        self.peak
    }

    #[cfg_attr(not(target_os = "none"), allow(dead_code))]
    fn alloc(&mut self, l: Layout) -> *mut u8 {
        let a = (self.at + l.align() - 1) & !(l.align() - 1);
        let Some(end) = a.checked_add(l.size()) else {
            return ptr::null_mut();
        };
        if end > self.end {
            return ptr::null_mut();
        }
        self.at = end;
        self.peak = self.peak.max(end - self.start);
        if a >= self.mark {
            self.live += 1;
        }
        a as *mut u8
    }

    #[cfg_attr(not(target_os = "none"), allow(dead_code))]
    fn dealloc(&mut self, p: *mut u8) {
        let p = p as usize;
        if p >= self.mark && p < self.end && self.live > 0 {
            self.live -= 1;
            self.rewind_scratch();
        }
    }
}

/// The arena of the call in progress.
static mut ACTIVE: *mut Bump = ptr::null_mut();

/// Makes `b` the arena of the calls that follow.
pub fn select(b: &mut Bump) {
    // SAFETY: one call at a time (the library's documented rule).
    unsafe { ACTIVE = b };
}

/// No arena (after close).
pub fn deselect() {
    // SAFETY: as `select`.
    unsafe { ACTIVE = ptr::null_mut() };
}

#[cfg_attr(not(target_os = "none"), allow(dead_code))]
struct ArenaAlloc;

unsafe impl GlobalAlloc for ArenaAlloc {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // SAFETY: ACTIVE points into the live handle of the current call.
        match unsafe { ACTIVE.as_mut() } {
            Some(b) => b.alloc(l),
            None => ptr::null_mut(),
        }
    }
    unsafe fn dealloc(&self, p: *mut u8, _l: Layout) {
        // SAFETY: as `alloc`.
        if let Some(b) = unsafe { ACTIVE.as_mut() } {
            b.dealloc(p);
        }
    }
}

// On the board the arena is the only heap. (Host builds, for the header
// test, keep the system's allocator.)
#[cfg(target_os = "none")]
#[global_allocator]
static ALLOC: ArenaAlloc = ArenaAlloc;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_allocations_stay_and_scratch_comes_back_when_all_freed() {
        let mut b = Bump::new(0x1000, 0x1100);
        let l8 = Layout::from_size_align(8, 8).unwrap();
        let keep = b.alloc(Layout::from_size_align(3, 1).unwrap());
        assert_eq!(keep as usize, 0x1000);
        b.mark();
        let x = b.alloc(l8);
        assert_eq!(x as usize, 0x1008, "aligned");
        let y = b.alloc(l8);
        b.dealloc(x);
        // y still lives: nothing is given back.
        assert_eq!(b.alloc(l8) as usize, 0x1018);
        b.dealloc(y);
        b.dealloc((0x1018) as *mut u8);
        // All scratch freed: the next allocation reuses it.
        assert_eq!(b.alloc(l8) as usize, 0x1008);
        // A free of an open-time allocation changes nothing.
        b.dealloc(keep);
        assert_eq!(b.alloc(l8) as usize, 0x1010);
        // Past the end: null, not a wrap.
        assert!(b
            .alloc(Layout::from_size_align(0x100, 1).unwrap())
            .is_null());
        assert!(b
            .alloc(Layout::from_size_align(isize::MAX as usize - 8, 1).unwrap())
            .is_null());
        assert_eq!(b.peak(), 0x20);
    }
}
