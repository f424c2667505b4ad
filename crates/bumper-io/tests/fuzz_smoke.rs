//! CI's short smoke fuzz of the parsers (the long run: `cargo run --release -p bumper-io
//! --example fuzz -- all 1000000`): no panic, no input slower than a second.

use bumper_io::fuzz::{Target, run};

#[test]
fn parsers_survive_mutated_inputs() {
    for (t, seed) in [(Target::Urdf, 11), (Target::Log, 12), (Target::Config, 13), (Target::Gzip, 14)] {
        let r = run(t, 1500, seed);
        assert!(r.panics.is_empty(), "{t:?}: {} panics, first input:\n{}", r.panics.len(), r.panics[0]);
        assert!(r.slow.is_empty(), "{t:?}: {} inputs slower than 1 s", r.slow.len());
        // The mutations are not all fatal: some inputs still parse, so the parsers are exercised
        // past their first check.
        assert!(r.accepted > 0 && r.accepted < r.inputs, "{t:?}: {} of {} accepted", r.accepted, r.inputs);
    }
}
