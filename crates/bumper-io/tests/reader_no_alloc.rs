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
        // Streamed (zlib-rs through the reader's buffer) and in memory (the rows in place, as
        // `LogReader::open` reads a gzip file decoded whole).
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(log.bytes), &mut bytes).expect("gunzip");
        let in_memory = bumper_io::LogReader::from_bytes(bytes, log.name, &model, Default::default()).expect("reader");
        for (how, mut r) in [("streamed", log.reader(&model).expect("reader")), ("in memory", in_memory)] {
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
            assert!(n > 4000, "{} {how}: {n} rows", log.name);
            assert_eq!(allocs, 0, "{} {how}: {allocs} allocations over {n} rows", log.name);
        }
    }
}
