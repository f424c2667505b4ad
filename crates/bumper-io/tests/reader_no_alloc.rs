//! The log reader allocates nothing per row after warm-up (counting global allocator).

// The only unsafe code of the project: a global allocator must implement the unsafe trait
// GlobalAlloc. It delegates every call to the system allocator unchanged.
#![allow(unsafe_code)]

use bumper_dynamics::{Model, RootJoint};
use bumper_io::demo::DEMO_LOGS;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: delegates to the system allocator with the caller's layout; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn reading_rows_does_not_allocate_after_warm_up() {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    for log in &DEMO_LOGS {
        let mut r = log.reader(&model).expect("reader");
        let mut s = r.new_sample(&model);
        // Warm-up: the first collision sizes the ground-truth strings.
        let mut rows = 0;
        while rows < 3000 && r.next_into(&mut s).expect("row") {
            rows += 1;
        }
        let before = ALLOCS.load(Ordering::SeqCst);
        let mut n = 0;
        while r.next_into(&mut s).expect("row") {
            n += 1;
        }
        let allocs = ALLOCS.load(Ordering::SeqCst) - before;
        assert!(n > 4000, "{}: {n} rows", log.name);
        assert_eq!(allocs, 0, "{}: {allocs} allocations over {n} rows", log.name);
    }
}
