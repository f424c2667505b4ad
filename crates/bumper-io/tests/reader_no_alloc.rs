//! The log reader allocates nothing per row after warm-up (counting global allocator).

use bumper_dynamics::{Model, RootJoint};
use bumper_io::demo::DEMO_LOGS;

#[global_allocator]
static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;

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
        let before = bumper_alloc_counter::allocations();
        let mut n = 0;
        while r.next_into(&mut s).expect("row") {
            n += 1;
        }
        let allocs = bumper_alloc_counter::allocations() - before;
        assert!(n > 4000, "{}: {n} rows", log.name);
        assert_eq!(allocs, 0, "{}: {allocs} allocations over {n} rows", log.name);
    }
}
