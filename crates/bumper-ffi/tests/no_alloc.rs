//! The C interface's per-tick calls allocate nothing (counting global allocator), on the
//! arm-motion demo log with its collisions and the mode rule deciding, and never write a
//! non-finite output; they run on the smallest thread stack (`bumper_alloc_counter::TICK_STACK`,
//! 16 KiB).

use bumper_dynamics::{Model, RootJoint};
use bumper_ffi::*;
use bumper_io::demo::DEMO_LOGS;
use std::ffi::CString;

#[global_allocator]
static GLOBAL: bumper_alloc_counter::Counting = bumper_alloc_counter::Counting;

struct Row {
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    vdes: Vec<f64>,
    contact: Vec<u8>,
}

#[test]
fn the_c_interface_steps_without_allocating() {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    let model = Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model");
    let log = DEMO_LOGS.iter().find(|l| l.name.contains("arm")).unwrap_or(&DEMO_LOGS[0]);
    let mut r = log.reader(&model).expect("reader");
    let mut s = r.new_sample(&model);
    let mut rows = Vec::new();
    while r.next_into(&mut s).expect("row") {
        rows.push(Row {
            t: s.t,
            q: s.q.clone(),
            v: s.v.clone(),
            tau: s.tau.clone(),
            vdes: if s.has_vdes { s.vdes.clone() } else { Vec::new() },
            contact: s.contact.iter().map(|&c| u8::from(c)).collect(),
        });
    }
    let robot = CString::new("builtin:anymal-kinova").expect("no NUL");
    let mut err = [0 as std::ffi::c_char; 256];
    // SAFETY: NUL-terminated strings and a buffer of the given length.
    let p = unsafe { bumper_pipeline_new(robot.as_ptr(), 1, std::ptr::null(), err.as_mut_ptr(), err.len()) };
    assert!(!p.is_null());
    // The ticks run on the smallest thread stack (16 KiB), as a C control loop's real-time
    // thread may be created: they fit it too. The handle crosses to that thread and back.
    struct Handle(*mut BumperPipeline);
    // SAFETY: the pipeline is used by one thread at a time (this one waits for the other).
    unsafe impl Send for Handle {}
    let (handle, rows) = (Handle(p), &rows);
    let (allocs, events) = bumper_alloc_counter::on_tick_stack(move || {
        let whole = handle; // the whole handle moves in, not its field alone
        let p = whole.0;
        let mut out = [BumperHypothesisOutput::default(); 4];
        let mut ev = BumperEvent::default();
        let (mut events, mut before) = (0, 0);
        for (k, row) in rows.iter().enumerate() {
            if k == 100 {
                before = bumper_alloc_counter::allocations();
            }
            let tick = BumperTickInput {
                t: row.t,
                q: row.q.as_ptr(),
                nq: row.q.len(),
                v: row.v.as_ptr(),
                nv: row.v.len(),
                tau: row.tau.as_ptr(),
                ntau: row.tau.len(),
                vdes: row.vdes.as_ptr(),
                nvdes: row.vdes.len(),
                contact: row.contact.as_ptr(),
                ncontact: row.contact.len(),
                ft: std::ptr::null(),
                mode: BUMPER_MODE_RULE,
                gap: 0,
            };
            // SAFETY: `p` is live; every array is valid for its length; `out` has 4 entries.
            let n = unsafe { bumper_pipeline_step(p, &tick, out.as_mut_ptr(), out.len()) };
            assert_eq!(n, 2, "tick {k}");
            assert!(out.iter().take(2).all(|o| o.epsilon.is_finite() && o.f_c_magnitude.is_finite()));
            // SAFETY: `p` live, `ev` writable.
            unsafe {
                let _ = bumper_pipeline_take_start(p, &mut ev);
                events += bumper_pipeline_take_event(p, &mut ev);
                let _ = bumper_pipeline_ongoing(p, &mut ev);
                let _ = bumper_pipeline_mode(p);
            }
            // A rejected call (wrong length) allocates nothing either.
            let short = BumperTickInput { nq: row.q.len() - 1, ..tick };
            // SAFETY: as above.
            assert_eq!(unsafe { bumper_pipeline_step(p, &short, out.as_mut_ptr(), out.len()) }, BUMPER_ERR_LENGTH);
        }
        (bumper_alloc_counter::allocations() - before, events)
    });
    let mut st = BumperStats::default();
    // SAFETY: `p` live, `st` writable; `p` freed once.
    unsafe {
        assert_eq!(bumper_pipeline_stats(p, &mut st), BUMPER_OK);
        bumper_pipeline_free(p);
    }
    assert_eq!(allocs, 0, "{allocs} allocations in {} ticks", rows.len() - 100);
    assert_eq!(st.ticks as usize, rows.len());
    assert!(events >= 1, "the log's collisions are detected through the interface");
}
