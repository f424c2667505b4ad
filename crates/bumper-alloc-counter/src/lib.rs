//! A counting global allocator for bumper's no-allocation tests. A test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;
//! ```
//!
//! and compares [`allocations`] before and after the per-tick calls.
//!
//! This crate holds the project's only `unsafe` code: `GlobalAlloc` is an unsafe trait. Every
//! call is delegated unchanged to the system allocator; the wrapper only counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Per thread, so that tests running in parallel do not count each other's allocations.
    // A const-initialised Cell has no destructor and needs no allocation itself.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

/// The counting allocator (install it as `#[global_allocator]`).
pub struct Counting;

// SAFETY: every method forwards the caller's pointer and layout to the system allocator, which
// upholds GlobalAlloc's contract; the counter has no effect on memory.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(p, l, n) }
    }
}

/// Allocations (and reallocations) made so far by the calling thread.
pub fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

/// The thread stack (bytes) that the per-tick tests run their counted ticks on: 16 KiB, glibc's
/// `PTHREAD_STACK_MIN`, the smallest stack a POSIX thread can be given. A control loop's
/// real-time thread may be created with little more (and prefaults what it has), so every
/// per-tick call must fit it.
pub const TICK_STACK: usize = 16 * 1024;

/// Runs `f` on a new thread whose stack is [`TICK_STACK`] bytes (std adds the thread-local
/// storage it needs and rounds up to a page) and returns its value; a panic in `f` is resumed
/// here. Overflowing the stack aborts the test process (the guard page), which fails the test.
/// [`allocations`] counts per thread: read it inside `f`.
pub fn on_tick_stack<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    std::thread::scope(|s| {
        let h = std::thread::Builder::new().stack_size(TICK_STACK).spawn_scoped(s, f).expect("spawn a thread");
        h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))
    })
}
