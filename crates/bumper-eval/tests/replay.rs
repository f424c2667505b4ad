//! `bumper bench --log` (`bench::replay`): every tick of a log timed once and put in the kind the
//! pipeline's own status and counters give it, on a demo log edited to hold each kind.

use bumper_dynamics::{Model, RootJoint};
use bumper_eval::bench::replay;
use bumper_eval::runner::{RunOptions, run_log};
use bumper_io::{LogReader, ReadOptions};
use bumper_pipeline::PipelineConfig;

fn anymal() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

/// The demo stance log with a foot lifted for 0.25 s three times and for 0.05 s once (within the
/// pipeline's hold of 0.1 s), 80 ticks (0.2 s) lost, 3
/// ticks lost and a NaN torque, all after the warm-up (2.5 s) and apart (the reader rejects a
/// duplicated time: the pipeline's own duplicates come from its callers).
fn edited_log() -> Vec<u8> {
    let gz = include_bytes!("../../bumper-io/data/demo/stance_noload__r00.csv.gz");
    let text = String::from_utf8(bumper_io::inflate::gunzip_whole(gz, 1 << 26).expect("demo log")).expect("utf-8");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    let cols: Vec<&str> = header.split(',').collect();
    let foot = cols.iter().position(|c| *c == "contact.RH_FOOT").expect("contact column");
    let tau = cols.iter().position(|c| c.starts_with("tau.")).expect("a torque column");
    let mut out = format!("{header}\n");
    for (k, line) in lines.enumerate() {
        let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
        if [1600, 2800, 4000].iter().any(|&s| (s..s + 100).contains(&k)) || (4600..4620).contains(&k) {
            f[foot] = "0".into();
        }
        if (5200..5280).contains(&k) || (6000..6003).contains(&k) {
            continue;
        }
        if k == 7200 {
            f[tau] = "nan".into();
        }
        let row = f.join(",");
        out.push_str(&row);
        out.push('\n');
    }
    out.into_bytes()
}

#[test]
fn a_replay_times_every_tick_once_by_kind() {
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let bytes = edited_log();
    let open = || LogReader::from_bytes(bytes.clone(), "edited.csv", &model, ReadOptions::default()).expect("log");
    let rep = replay(open(), &model, &cfg, false).expect("replay");
    // The same log through `run`: its counters say how many ticks of each kind there are.
    let res = run_log(open(), &model, &cfg, &RunOptions::default(), None, &mut |_, _| {}, None).expect("run");
    let st = res.stats;
    assert_eq!(rep.ticks, res.ticks);
    assert_eq!(rep.kinds.values().map(|k| k.ticks).sum::<u64>(), rep.ticks, "{:?}", rep.kinds);
    let count = |k: &str| rep.kinds.get(k).map_or(0, |t| t.ticks);
    assert_eq!(count("warming up"), 1000, "{:?}", rep.kinds);
    assert_eq!(count("skipped"), st.duplicates + st.skipped_nonfinite, "{st:?}");
    // The tick after the 3 lost ones and the tick after the skipped one are bridged (4 ticks
    // stepped through in all), the tick after the 80 lost ones re-anchors.
    assert_eq!((count("skipped"), count("re-anchored"), count("bridged")), (1, 1, 2), "{st:?}");
    assert_eq!((st.gaps, st.bridged), (2, 4), "{st:?}");
    // Three lifts of 0.25 s: the flags change at each lift-off and touchdown, the contact set
    // (`Pipeline::contact_set`, the kind's measure) when the hold of 0.1 s runs out and at the
    // touchdown. The lift of 0.05 s changes the flags twice and the set never.
    assert_eq!(st.contact_changes, 8, "{st:?}");
    assert_eq!(count("contact change"), 6, "{:?}", rep.kinds);
    assert!(count("ordinary") > 5000);
    for (name, k) in rep.kinds.iter().chain([(&"all".to_string(), &rep.all)]) {
        let t = &k.timing;
        assert!(t.median_ns > 0.0 && t.median_ns <= t.p99_ns && t.p99_ns <= t.p999_ns, "{name}: {k:?}");
        assert!(t.p999_ns <= k.max_ns && k.max_ns <= rep.all.max_ns && k.max_ns.is_finite(), "{name}: {k:?}");
    }
    assert_eq!(rep.slowest.len(), 5);
    assert_eq!(rep.slowest[0].ns, rep.all.max_ns);
    assert!(rep.slowest.windows(2).all(|w| w[0].ns >= w[1].ns));
    for s in &rep.slowest {
        assert!(rep.kinds.contains_key(&s.kind) && (1..=rep.ticks).contains(&s.tick), "{s:?}");
        assert!((0.0..=21.0).contains(&s.t), "{s:?}");
    }
    assert!(rep.first_tick_ns > 0.0 && rep.first_tick_ns <= rep.all.max_ns && !rep.warmed_up);
    // Warmed up on the first row first (`Pipeline::warm_up`): every tick of the same kind, as
    // the warm-up leaves the pipeline as it was.
    let warm = replay(open(), &model, &cfg, true).expect("replay");
    assert!(warm.warmed_up && warm.first_tick_ns > 0.0);
    let counts =
        |r: &bumper_eval::bench::ReplayReport| r.kinds.iter().map(|(k, t)| (k.clone(), t.ticks)).collect::<Vec<_>>();
    assert_eq!(counts(&warm), counts(&rep));
    // Page faults are counted per thread on Linux; the warm-up ran the first tick's code on the
    // same row, so that tick takes none.
    #[cfg(target_os = "linux")]
    {
        let (cold, warmed) = (rep.page_faults.expect("counted"), warm.page_faults.expect("counted"));
        assert!(cold.first_tick <= cold.stepping && warmed.first_tick == 0, "{cold:?} {warmed:?}");
    }
}

#[test]
fn a_bad_row_ends_a_replay_with_the_file_and_line() {
    let model = anymal();
    let cfg = PipelineConfig::anymal_kinova(&model, 0.0025).expect("cfg");
    let mut bytes = edited_log();
    // Cut the log inside a row, then a row with a field that is not a number.
    let text = String::from_utf8(bytes.clone()).expect("utf-8");
    let line = text.lines().nth(3000).expect("row").to_string();
    let bad = line.replacen(',', ",x", 1);
    let head: Vec<&str> = text.lines().take(3000).collect();
    bytes = format!("{}\n{bad}\n", head.join("\n")).into_bytes();
    let r = LogReader::from_bytes(bytes, "cut.csv", &model, ReadOptions::default()).expect("header");
    let err = replay(r, &model, &cfg, false).expect_err("a bad row").to_string();
    assert!(err.contains("cut.csv") && err.contains("3001"), "{err}");
}
