//! The C interface from C: `c/control_loop.c` (compiled against bumper.h) runs the bundled
//! robot's pipeline over the embedded demo logs, and its collisions must be exactly those of the
//! Rust `Pipeline` on the same ticks — the same starts, ends, bodies and peak forces to the bit,
//! which fails for any mismatch between the header's structs and the Rust `#[repr(C)]` ones or
//! a wrong argument mapping. The C program also checks every error path of the interface.

use bumper_dynamics::{Model, RootJoint};
use bumper_eval::runner::log_mode;
use bumper_io::config::ConfigFile;
use bumper_io::demo::DEMO_LOGS;
use bumper_pipeline::pipeline::{CollisionEvent, Mode, Pipeline, TickInput, TickStatus};

use std::ffi::CString;
use std::fmt::Write as _;

fn model() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

fn event_line(kind: &str, e: &CollisionEvent) -> String {
    // As C's "%.17g": 17 significant digits round-trip every double, so equal text is equal bits.
    let g = |x: f64| format!("{x:.16e}");
    format!(
        "{kind} {} {} {} {} {} {} {} {} {}",
        g(e.start),
        g(e.end),
        e.body,
        g(e.peak_force),
        g(e.direction[0]),
        g(e.direction[1]),
        g(e.direction[2]),
        g(e.peak_raw),
        g(e.peak_observer)
    )
}

/// C's `%.17g` text back to the same numbers, in the Rust reference's notation.
fn normalise(line: &str) -> String {
    let mut parts = line.split_whitespace();
    let kind = parts.next().unwrap_or("");
    let rest: Vec<String> = parts
        .enumerate()
        .map(|(i, p)| if i == 2 { p.to_string() } else { format!("{:.16e}", p.parse::<f64>().expect("number")) })
        .collect();
    format!("{kind} {}", rest.join(" "))
}

#[test]
fn a_c_control_loop_gets_the_rust_pipelines_collisions_bit_for_bit() {
    let model = model();
    let cfg = ConfigFile::default_for(&model).expect("bundled").to_pipeline(&model, "(default)").expect("cfg");
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("c_control_loop");
    std::fs::create_dir_all(&dir).expect("dir");
    let mut total_events = 0;
    for log in &DEMO_LOGS {
        // The ticks as text (shortest round-trip notation: C's strtod reads the same doubles).
        let mut reader = log.reader(&model).expect("demo log");
        let mut s = reader.new_sample(&model);
        let has_mode = reader.has_mode();
        let mut pipe = Pipeline::new(&cfg, &model).expect("pipeline");
        let (mut data, mut want) = (String::new(), vec![format!("bodies {}", pipe.body_names().join(" "))]);
        let (mut max_eps, mut tau_ext_sum) = (0.0_f64, 0.0_f64);
        // Per BUMPER_STATUS_* code (bumper.h), the ticks with that status.
        let mut status_counts = [0u64; 8];
        let mut k = 0usize;
        while reader.next_into(&mut s).expect("row") {
            k += 1;
            // A few faults for the status: a NaN in q (skipped), a lost tick (bridged).
            if k % 2000 == 1700 {
                continue;
            }
            if k % 2000 == 1500 {
                s.q[3] = f64::NAN;
            }
            // The log's mode, or the mode rule (BUMPER_MODE_RULE) for a log without one.
            let mode = log_mode(s.mode, has_mode);
            let code = match mode {
                None => -1,
                Some(Mode::Stance) => 0,
                Some(Mode::ArmMotion) => 1,
                Some(Mode::Trot) => 2,
            };
            let vdes: &[f64] = if s.has_vdes { &s.vdes } else { &[] };
            let _ = write!(data, "{:?} {code} {}", s.t, vdes.len());
            for x in s.q.iter().chain(&s.v).chain(&s.tau).chain(vdes) {
                let _ = write!(data, " {x:?}");
            }
            for &c in &s.contact {
                let _ = write!(data, " {}", u8::from(c));
            }
            data.push('\n');
            let tick = TickInput {
                t: s.t,
                q: &s.q,
                v: &s.v,
                tau: &s.tau,
                vdes,
                contact: &s.contact,
                mode,
                ft: None,
                gap: false,
            };
            for o in pipe.step(&tick) {
                max_eps = max_eps.max(o.detection.epsilon);
            }
            status_counts[match pipe.status() {
                TickStatus::NotStarted => 0,
                TickStatus::Armed => 1,
                TickStatus::WarmingUp => 2,
                TickStatus::Bridged => 3,
                TickStatus::Reanchored => 4,
                TickStatus::SkippedTime => 5,
                TickStatus::Duplicate => 6,
                TickStatus::SkippedInput => 7,
            }] += 1;
            // The C loop sums |τ̂_ext| in index order, as here.
            for x in pipe.tau_ext().iter() {
                tau_ext_sum += x.abs();
            }
            if let Some(e) = pipe.take_start() {
                want.push(event_line("start", &e));
            }
            if let Some(e) = pipe.take_event() {
                want.push(event_line("event", &e));
                total_events += 1;
            }
        }
        let st = pipe.stats();
        want.push(format!("stats {} {} {}", st.ticks, st.collisions, st.skipped_nonfinite));
        assert!(status_counts[1] > 0 && status_counts[2] > 0 && status_counts[3] > 0 && status_counts[7] > 0);
        let counts: Vec<String> = status_counts.iter().map(u64::to_string).collect();
        want.push(format!("status {} unused {}", counts.join(" "), pipe.unused_ticks()));
        want.push(format!("max_epsilon {max_eps:.16e}"));
        want.push(format!("tau_ext_sum {tau_ext_sum:.16e}"));
        let data_path = dir.join(format!("{}.ticks", log.name));
        let out_path = dir.join(format!("{}.c.out", log.name));
        std::fs::write(&data_path, data).expect("write ticks");
        let c = |p: &std::path::Path| CString::new(p.to_str().expect("utf-8 path")).expect("no NUL");
        let rc = bumper_ffi_ctest::run_c_control_loop(&c(&data_path), &c(&out_path));
        assert_eq!(rc, 0, "{}: the C control loop failed its check {rc} (stderr says which)", log.name);
        let got: Vec<String> = std::fs::read_to_string(&out_path)
            .expect("C output")
            .lines()
            .map(|l| {
                if l.starts_with("start") || l.starts_with("event") {
                    normalise(l)
                } else if let Some((key @ ("max_epsilon" | "tau_ext_sum"), x)) = l.split_once(' ') {
                    format!("{key} {:.16e}", x.parse::<f64>().expect("number"))
                } else {
                    l.to_string()
                }
            })
            .collect();
        assert_eq!(got, want, "{}: C and Rust disagree", log.name);
    }
    assert!(total_events >= 3, "the demo logs have collisions to compare ({total_events})");
}

#[test]
fn the_headers_structs_have_the_rust_layout_and_compile_as_cpp() {
    use bumper_ffi::{BumperEvent as E, BumperHypothesisOutput as H, BumperStats as S, BumperTickInput as T};
    use std::mem::{offset_of, size_of};
    let want = vec![
        size_of::<T>(),
        offset_of!(T, t),
        offset_of!(T, q),
        offset_of!(T, nq),
        offset_of!(T, v),
        offset_of!(T, nv),
        offset_of!(T, tau),
        offset_of!(T, ntau),
        offset_of!(T, vdes),
        offset_of!(T, nvdes),
        offset_of!(T, contact),
        offset_of!(T, ncontact),
        offset_of!(T, ft),
        offset_of!(T, mode),
        offset_of!(T, gap),
        size_of::<H>(),
        offset_of!(H, force),
        offset_of!(H, filtered),
        offset_of!(H, threshold),
        offset_of!(H, epsilon),
        offset_of!(H, f_dis),
        offset_of!(H, f_c),
        offset_of!(H, f_c_magnitude),
        offset_of!(H, f_c_direction),
        offset_of!(H, collision),
        offset_of!(H, phase),
        offset_of!(H, rank_deficient),
        size_of::<E>(),
        offset_of!(E, start),
        offset_of!(E, end),
        offset_of!(E, body),
        offset_of!(E, peak_force),
        offset_of!(E, direction),
        offset_of!(E, peak_raw),
        offset_of!(E, peak_observer),
        size_of::<S>(),
        offset_of!(S, ticks),
        offset_of!(S, skipped_nonfinite),
        offset_of!(S, gaps),
        offset_of!(S, duplicates),
        offset_of!(S, time_backwards),
        offset_of!(S, ft_nonfinite),
        offset_of!(S, contact_changes),
        offset_of!(S, rank_deficient),
        offset_of!(S, collisions),
        offset_of!(S, releases),
        offset_of!(S, bridged),
    ];
    assert_eq!(bumper_ffi_ctest::c_layout(), want, "bumper.h and bumper-ffi's #[repr(C)] structs differ");
    assert!(bumper_ffi_ctest::cpp_header_check(), "bumper.h from C++");
}
