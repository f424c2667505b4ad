//! `bumper model` end to end: output shape, agreement with Pinocchio through the CLI, bad input.

#[path = "support/foreign_log.rs"]
mod foreign_log;

use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bumper(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bumper"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run bumper")
}

fn ok_json(args: &[&str]) -> Value {
    let out = bumper(args);
    assert!(out.status.success(), "bumper {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn fails(args: &[&str], code: i32, needles: &[&str]) {
    let out = bumper(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "bumper {args:?}: stderr {err}");
    for n in needles {
        assert!(err.contains(n), "bumper {args:?}: stderr lacks '{n}': {err}");
    }
}

/// An empty directory `name` for a command's outputs, under the integration tests' temporary directory (target/tmp):
/// what a previous run left there is removed first, so no test reads an old run's outputs.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir
}

/// The text of a gzip file (every member).
fn gunzip(path: &Path) -> String {
    let mut text = String::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(path).expect("gzip file"))
        .read_to_string(&mut text)
        .expect("gunzip");
    text
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bumper-cli-test");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write tmp");
    p
}

#[test]
fn summary_of_bundled_and_file_robots() {
    let s = ok_json(&["model"]);
    assert_eq!(s["nq"], 25);
    assert_eq!(s["nv"], 24);
    assert_eq!(s["dof_names"][0], "base.vx");
    assert_eq!(s["joint_names"].as_array().map(Vec::len), Some(18));
    let m = s["total_mass"].as_f64().expect("mass");
    assert!((m - 35.69).abs() < 0.01, "{m}");
    let p = ok_json(&["model", "--urdf", "robots/panda/panda.urdf"]);
    assert_eq!(p["nv"], 9);
    assert_eq!(p["floating_base"], false);
    let f = ok_json(&["model", "--urdf", "robots/panda/panda.urdf", "--floating-base"]);
    assert_eq!(f["nv"], 15);
}

/// A Pinocchio fixture state written as STATE.json: the CLI's M, h, g, C and Jacobians must match.
#[test]
fn state_output_matches_pinocchio() {
    let fx: Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-dynamics/tests/fixtures/anymal_kinova.json"),
        )
        .expect("fixture"),
    )
    .expect("json");
    let names: Vec<&str> =
        fx["dof_names"].as_array().expect("names").iter().map(|v| v.as_str().expect("str")).collect();
    let st = &fx["states"][3];
    let q: Vec<f64> = st["q"].as_array().expect("q").iter().map(|x| x.as_f64().expect("f")).collect();
    let v: Vec<f64> = st["v"].as_array().expect("v").iter().map(|x| x.as_f64().expect("f")).collect();
    let mut joints = serde_json::Map::new();
    for (k, name) in names.iter().enumerate().skip(6) {
        joints.insert(name.to_string(), serde_json::json!({"q": q[k + 1], "v": v[k]}));
    }
    let state = serde_json::json!({
        "base": {"position": &q[0..3], "quaternion_xyzw": &q[3..7], "linear_velocity": &v[0..3], "angular_velocity": &v[3..6]},
        "joints": joints,
    });
    let path = tmp("state.json", &state.to_string());
    let out = ok_json(&["model", "--state", path.to_str().expect("utf8"), "--frames", "LF_FOOT,j2s6s200_end_effector"]);
    let out_names: Vec<&str> =
        out["dof_names"].as_array().expect("names").iter().map(|v| v.as_str().expect("s")).collect();
    assert_eq!(out_names, names, "CLI dof order is Pinocchio's");
    let close = |a: &Value, b: &Value, what: &str| {
        let (a, b) = (a.as_f64().expect("a"), b.as_f64().expect("b"));
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{what}: {a} vs {b}");
    };
    for i in 0..24 {
        close(&out["nonlinear_effects"][i], &st["nonlinear_effects"][i], "h");
        close(&out["gravity"][i], &st["gravity"][i], "g");
        for j in 0..24 {
            close(&out["mass_matrix"][i][j], &st["mass_matrix"][i][j], "M");
            close(&out["coriolis"][i][j], &st["coriolis"][i][j], "C");
        }
    }
    for f in ["LF_FOOT", "j2s6s200_end_effector"] {
        for r in 0..3 {
            close(&out["frames"][f]["position"][r], &st["frames"][f]["position"][r], "position");
            for c in 0..3 {
                close(&out["frames"][f]["rotation"][r][c], &st["frames"][f]["rotation"][r][c], "rotation");
            }
        }
        for r in 0..6 {
            for c in 0..24 {
                close(
                    &out["frames"][f]["jacobian_local_world_aligned"][r][c],
                    &st["frames"][f]["jacobian_local_world_aligned"][r][c],
                    "J",
                );
            }
        }
    }
}

#[test]
fn frames_without_state_use_the_neutral_pose() {
    let out = ok_json(&["model", "--urdf", "builtin:panda", "--frames", "panda_hand_tcp"]);
    assert_eq!(out["frames"]["panda_hand_tcp"]["jacobian_local_world_aligned"].as_array().map(Vec::len), Some(6));
    assert!(out["coriolis"][0].as_array().expect("row").iter().all(|x| x.as_f64() == Some(0.0)), "at rest C = 0");
}

#[test]
fn bad_input_gets_a_clear_message_and_exit_code() {
    fails(&["model", "--urdf", "/no/such/robot.urdf"], 1, &["/no/such/robot.urdf"]);
    fails(&["model", "--urdf", "builtin:nothing"], 1, &["no bundled robot 'nothing'"]);
    let bad = tmp("bad.urdf", "<robot name=\"x\">\n<link name=\"a\">\n</robot>\n");
    fails(&["model", "--urdf", bad.to_str().expect("utf8")], 1, &["bad.urdf:", "malformed XML"]);
    fails(&["model", "--frames", "NOPE"], 1, &["unknown frame 'NOPE'"]);
    let cases: [(&str, &str, &[&str]); 8] = [
        ("unknown_joint.json", r#"{"joints":{"LF_XYZ":{"q":0.1}}}"#, &["joints.LF_XYZ", "no joint 'LF_XYZ'"]),
        ("zero_quat.json", r#"{"base":{"quaternion_xyzw":[0,0,0,0]}}"#, &["quaternion_xyzw", "norm 0"]),
        ("far_quat.json", r#"{"base":{"quaternion_xyzw":[0,0,0,2]}}"#, &["quaternion_xyzw", "norm 2"]),
        ("short.json", r#"{"base":{"position":[1,2]}}"#, &["base.position", "expected 3 numbers, found 2"]),
        ("typo.json", r#"{"base":{"quaternion":[0,0,0,1]}}"#, &["unknown field `quaternion`", "line 1"]),
        ("huge.json", r#"{"joints":{"LF_HAA":{"q":1e999}}}"#, &["huge.json", "line 1"]),
        ("nan.json", r#"{"joints":{"LF_HAA":{"q":NaN}}}"#, &["nan.json", "line 1"]),
        ("notjson.json", "hello", &["notjson.json"]),
    ];
    for (name, text, needles) in cases {
        let p = tmp(name, text);
        fails(&["model", "--state", p.to_str().expect("utf8")], 1, needles);
    }
    let p = tmp("base_on_fixed.json", r#"{"base":{"position":[0,0,1]}}"#);
    fails(&["model", "--urdf", "builtin:panda", "--state", p.to_str().expect("utf8")], 1, &["fixed base"]);
    fails(&["model", "--state", "/no/state.json"], 1, &["/no/state.json"]);
    fails(&["model", "--bogus"], 2, &["--bogus"]);
    fails(&["frobnicate"], 2, &["frobnicate"]);
}

#[test]
fn near_unit_quaternion_is_normalised_with_a_warning() {
    let p = tmp("near.json", r#"{"base":{"quaternion_xyzw":[0,0,0,1.001]}}"#);
    let out = bumper(&["model", "--state", p.to_str().expect("utf8")]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("normalised"));
}

#[test]
fn every_command_has_help_with_an_example() {
    for cmd in [&["--help"][..], &["model", "--help"], &["demo", "--help"]] {
        let out = bumper(cmd);
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Example"), "{cmd:?}: {text}");
    }
}

/// The main job: the composed pipeline on the embedded logs finds their collisions (MuJoCo
/// ground truth). At the time of writing: 8 of 8, 1 false positive.
#[test]
fn demo_detects_the_embedded_collisions() {
    let dir = fresh_dir("bumper-demo-test");
    let out = bumper(&["demo", "--out", dir.to_str().expect("utf8")]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("overall:")).expect("summary line");
    let nums: Vec<usize> = line.split(|c: char| !c.is_ascii_digit()).filter_map(|w| w.parse().ok()).collect();
    let (tp, n, fp) = (nums[0], nums[1], nums[3]);
    assert_eq!(n, 8, "{line}");
    assert!(tp >= 7, "{line}");
    assert!(fp <= 2, "{line}");
}

#[test]
fn log_info_reports_and_fails_per_file() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/gripper_stance__r00.csv.gz");
    let out = bumper(&["log", "info", demo.to_str().expect("utf8"), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v[0]["gt_collisions"], 3);
    assert!((v[0]["rate_hz"].as_f64().expect("rate") - 400.0).abs() < 0.1);
    assert!(v[0]["found"].as_array().expect("found").iter().any(|x| x == "ft.*"));
    // A missing file and a non-log: named, exit 1, the good file still reported.
    let bad = tmp("notalog.csv", "a,b\n1,2\n");
    let out = bumper(&["log", "info", demo.to_str().expect("utf8"), "/no/such.csv", bad.to_str().expect("utf8")]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/no/such.csv") && err.contains("notalog.csv") && err.contains("2 of 3 files failed"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("ground truth: 3 collisions"));
    let help = bumper(&["log", "info", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("Example"));
}

#[test]
fn config_default_and_check() {
    let out = bumper(&["config", "default"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(text.contains("[thresholds]") && text.contains("kind = time_span (Paper 2 Sec. III-A)"));
    let good = tmp("bumper.toml", &text);
    let out = bumper(&["config", "check", good.to_str().expect("utf8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bad = tmp("bad_bumper.toml", &text.replace("t_no2peaks", "t_no_2peaks"));
    fails(&["config", "check", bad.to_str().expect("utf8")], 1, &["bad_bumper.toml", "t_no_2peaks"]);
    fails(&["config", "check", "/no/bumper.toml"], 1, &["/no/bumper.toml"]);
    // init: a proposal for another robot, which `check` then accepts; no config for it: a clear error.
    let out = bumper(&["config", "init", "--urdf", "builtin:panda", "--ts", "0.001"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(text.contains("REVIEW") && text.contains("ts = 0.001") && text.contains("panda_joint7"), "{text}");
    let p = tmp("panda.toml", &text);
    let out = bumper(&["config", "check", p.to_str().expect("utf8"), "--urdf", "builtin:panda"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    fails(&["run", "--urdf", "builtin:panda", "--out", "/tmp/x", "a.csv"], 1, &["panda", "config init"]);
    for cmd in [&["config", "default", "--help"][..], &["config", "check", "--help"], &["config", "init", "--help"]] {
        assert!(String::from_utf8_lossy(&bumper(cmd).stdout).contains("Example"));
    }
}

#[test]
fn run_writes_events_and_timeseries_and_reports_bad_files() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let out_dir = fresh_dir("bumper-run-test");
    let out = bumper(&["run", "--quiet", "--out", out_dir.to_str().expect("utf8"), demo.to_str().expect("utf8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ev: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("events.json")).expect("events")).expect("json");
    let list = ev.as_array().expect("list");
    assert_eq!(list.len(), 3, "{ev}");
    for e in list {
        assert!(e["start"].as_f64() < e["end"].as_f64());
        assert!(["arm", "base"].contains(&e["body"].as_str().expect("body")));
        assert!(e["peak_force"].as_f64().expect("peak") > 5.0);
        assert_eq!(e["direction"].as_array().map(Vec::len), Some(3));
    }
    let ts = std::fs::read_to_string(out_dir.join("timeseries.csv")).expect("timeseries");
    assert_eq!(ts.lines().count(), 8266 + 1);
    let header = ts.lines().next().expect("header");
    assert!(header.starts_with("t,mode,collision,body,tau_ext.base.vx"), "{header}");
    for col in
        ["tau_ext.j2s6s200_joint_6", "arm.fx", "arm.filty", "arm.bz", "arm.fdisx", "arm.fcz", "base.phase", "base.fc"]
    {
        assert!(header.split(',').any(|c| c == col), "{col} in {header}");
    }
    let cols = header.split(',').count();
    assert!(ts.lines().skip(1).all(|l| l.split(',').count() == cols));
    // A bad file among good ones: named, exit 1, the good one still processed.
    let bad = tmp("bad_run.csv", "t,x\n0,1\n");
    let out = bumper(&[
        "run",
        "--quiet",
        "--out",
        out_dir.to_str().expect("utf8"),
        demo.to_str().expect("utf8"),
        bad.to_str().expect("utf8"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad_run.csv") && err.contains("1 of 2 logs failed"), "{err}");
    assert!(out_dir.join("stance_noload__r00.timeseries.csv").exists());
    assert!(String::from_utf8_lossy(&bumper(&["run", "--help"]).stdout).contains("Example"));
}

/// `bumper run` on a log with one row in 800 missing (a tick lost every 2 s): the pipeline
/// bridges the holes (the reader's gap flags do not re-anchor it), finds the collisions of the
/// complete log at the same times, and says how many ticks it bridged.
#[test]
fn run_bridges_lost_ticks_of_a_log() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let text = gunzip(&demo);
    // Rows 1601, 2401, ... (after the 2.5 s warm-up) left out.
    let holed: String =
        text.lines().enumerate().filter(|(i, _)| *i < 1601 || i % 800 != 1).map(|(_, l)| format!("{l}\n")).collect();
    let dropped = text.lines().count() - holed.lines().count();
    assert!(dropped >= 7, "{dropped}");
    let holed_path = tmp("holed_stance.csv", &holed);
    let starts = |log: &Path, name: &str| {
        let dir = fresh_dir(name);
        let out = bumper(&["run", "--out", dir.to_str().expect("utf8"), log.to_str().expect("utf8")]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let ev: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("events.json")).expect("events")).expect("json");
        let s: Vec<f64> = ev.as_array().expect("list").iter().map(|e| e["start"].as_f64().expect("start")).collect();
        (s, String::from_utf8_lossy(&out.stdout).into_owned())
    };
    let (complete, _) = starts(&demo, "bumper-run-complete");
    let (holed_starts, said) = starts(&holed_path, "bumper-run-holed");
    assert!(said.contains(&format!("{dropped} missing ticks bridged")), "{said}");
    assert_eq!(holed_starts.len(), complete.len(), "{holed_starts:?} vs {complete:?}");
    for (a, b) in holed_starts.iter().zip(&complete) {
        assert!((a - b).abs() <= 0.025, "{a} vs {b}");
    }
}

#[test]
fn eval_writes_metrics_report_and_figures_and_fails_per_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo");
    let a = dir.join("stance_noload__r00.csv.gz");
    let b = dir.join("gripper_stance__r00.csv.gz");
    let out_dir = fresh_dir("bumper-eval-test");
    let o = out_dir.to_str().expect("utf8");
    let out = bumper(&["eval", "--quiet", "--out", o, a.to_str().expect("utf8"), b.to_str().expect("utf8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("metrics.json")).expect("metrics")).expect("json");
    let all = &m["overall"];
    assert_eq!(all["collisions"].as_u64(), Some(6), "{m}");
    for key in ["detected", "false_positives", "false_negatives"] {
        assert!(all[key].is_u64(), "{key}");
    }
    for key in ["success_rate", "precision", "precision_tp", "isolation_accuracy"] {
        let x = all[key].as_f64().expect(key);
        assert!((0.0..=1.0).contains(&x), "{key} = {x}");
    }
    for key in ["delay_ms", "force_error_pct", "time_span_error_pct", "force_rise_pct"] {
        for q in ["median", "mean", "p90"] {
            assert!(all[key][q].is_f64(), "{key}.{q}");
        }
    }
    assert_eq!(all["noise_n"].as_array().map(Vec::len), Some(3));
    assert!(m["scenarios"]["stance_noload"]["collisions"].as_u64() == Some(3), "{m}");
    assert!(m["scenarios"]["gripper_stance"]["collisions"].as_u64() == Some(3), "{m}");
    let report = std::fs::read_to_string(out_dir.join("report.md")).expect("report");
    assert!(report.contains("| scenario |") && report.contains("plots/delay.svg"));
    for f in [
        "plots/delay.svg",
        "plots/delay.png",
        "plots/force_error.png",
        "plots/stance_noload__r00.force.svg",
        "plots/gripper_stance__r00.filtered.png",
        "events.json",
        "stance_noload__r00.timeseries.csv",
    ] {
        assert!(out_dir.join(f).exists(), "{f}");
    }
    // A log without ground truth and a missing file: named, exit 1, the rest still evaluated.
    let text = gunzip(&a);
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !header[i].starts_with("gt.")).collect();
    let stripped: String = text
        .lines()
        .take(1500)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect();
    let no_gt = tmp("no_gt.csv", &stripped);
    let out = bumper(&[
        "eval",
        "--quiet",
        "--out",
        o,
        a.to_str().expect("utf8"),
        no_gt.to_str().expect("utf8"),
        "/no/such.csv.gz",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/no/such.csv.gz")
            && err.contains("no_gt.csv: no ground truth")
            && err.contains("2 of 3 logs failed"),
        "{err}"
    );
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("metrics.json")).expect("metrics")).expect("json");
    assert_eq!(m["overall"]["collisions"].as_u64(), Some(3), "the good log is still evaluated");
    assert!(String::from_utf8_lossy(&bumper(&["eval", "--help"]).stdout).contains("Example"));
}

#[test]
fn bench_prints_every_stage_as_json() {
    let out = bumper(&["bench", "--json", "--ticks", "200"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["nv"].as_u64(), Some(24));
    let stages = v["stages"].as_object().expect("stages");
    for s in [
        "pipeline",
        "pipeline (one tick per T_s = 2.5 ms, spinning between)",
        "pipeline (one tick per T_s = 2.5 ms, sleeping between)",
        "pipeline (8 MiB written between ticks: caches cold)",
        "estimator.mbko",
        "dynamics.crba",
        "detector.time_span",
    ] {
        assert!(stages[s]["median_ns"].as_f64().expect(s) > 0.0 && stages[s]["p99_ns"].is_f64(), "{s}");
    }
    // The machine's stalls: a second of clock readings, the longer stalls a subset of the shorter.
    let m = &v["machine"];
    assert!(m["seconds"].as_f64().expect("seconds") >= 1.0, "{m}");
    let (r5, r15) = (m["over_5us_per_s"].as_f64().expect("5 us"), m["over_15us_per_s"].as_f64().expect("15 us"));
    assert!(r5 >= r15 && r15 >= 0.0 && m["max_us"].as_f64().expect("max") >= 0.0, "{m}");
    // The MBKO's kernels: the level its chooser kept, or the widest the CPU has.
    assert!(["Avx512", "Avx2", "Baseline"].contains(&v["mbko_kernels"].as_str().expect("mbko_kernels")), "{v}");
    assert!(String::from_utf8_lossy(&bumper(&["bench", "--help"]).stdout).contains("Example"));
}

#[test]
fn bench_replays_a_log_and_names_a_missing_one() {
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let out = bumper(&["bench", "--json", "--log", &log.to_string_lossy()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["ticks"].as_u64(), Some(8266), "{v}");
    let kinds = v["kinds"].as_object().expect("kinds");
    assert_eq!(kinds["warming up"]["ticks"].as_u64(), Some(1000), "{v}");
    assert_eq!(kinds.values().map(|k| k["ticks"].as_u64().expect("ticks")).sum::<u64>(), 8266, "{v}");
    assert!(v["all"]["timing"]["median_ns"].as_f64().expect("median") > 0.0, "{v}");
    assert_eq!(v["slowest"].as_array().expect("slowest").len(), 5, "{v}");
    let text = bumper(&["bench", "--log", &log.to_string_lossy()]);
    let t = String::from_utf8_lossy(&text.stdout);
    assert!(text.status.success() && t.contains("warming up") && t.contains("slowest ticks:"), "{t}");
    let missing = bumper(&["bench", "--log", "no/such/log.csv.gz"]);
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(!missing.status.success() && err.contains("no/such/log.csv.gz"), "{err}");
    let empty = fresh_dir("bumper-bench-empty").join("header_only.csv");
    let header = String::from_utf8(
        bumper_io::inflate::gunzip_whole(&std::fs::read(&log).expect("log"), 1 << 26).expect("gunzip"),
    )
    .expect("utf-8");
    std::fs::write(&empty, format!("{}\n", header.lines().next().expect("header"))).expect("write");
    let e = bumper(&["bench", "--log", &empty.to_string_lossy()]);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success() && err.contains("header_only.csv: no data rows"), "{err}");
    let stdin = bumper(&["bench", "--log", "-"]);
    assert!(!stdin.status.success() && String::from_utf8_lossy(&stdin.stderr).contains("standard input"));
}

#[test]
fn tune_writes_a_valid_configuration_with_its_reasons() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo");
    let logs: Vec<String> = ["stance_noload__r00", "gripper_stance__r00", "armmotion_noload__r00"]
        .iter()
        .map(|n| dir.join(format!("{n}.csv.gz")).to_string_lossy().to_string())
        .collect();
    let out = fresh_dir("bumper-tune-test").join("bumper-tuned.toml");
    let mut args = vec!["tune", "--out", out.to_str().expect("utf8")];
    args.extend(logs.iter().map(String::as_str));
    let o = bumper(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("tuned");
    assert!(text.contains("# tuned by `bumper tune` on 2 logs") && text.contains("# validation logs, after"), "{text}");
    let c = bumper(&["config", "check", out.to_str().expect("utf8")]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    fails(&["tune", "--margin", "0.5", "--out", "/tmp/x.toml", "a.csv"], 2, &["--margin"]);
    assert!(String::from_utf8_lossy(&bumper(&["tune", "--help"]).stdout).contains("Example"));
    // --auto-margin: every candidate evaluated on the tuning logs, the choice recorded; the
    // chosen margin's thresholds are the largest collision-free |F'| times that margin.
    let mut args = vec!["tune", "--auto-margin", "--out", out.to_str().expect("utf8")];
    args.extend(logs.iter().map(String::as_str));
    let o = bumper(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("tuned");
    for m in ["1.25", "1.5", "1.75", "2", "2.5", "3"] {
        assert!(text.contains(&format!("# margin {m}: ")), "margin {m} not evaluated: {text}");
    }
    let chosen = text.lines().find_map(|l| l.strip_prefix("# chosen margin ")).expect("chosen margin");
    let m: f64 = chosen.split_whitespace().next().expect("value").parse().expect("number");
    let stance = text.lines().find_map(|l| l.strip_prefix("# stance: [")).expect("stance line");
    let nums = |s: &str| -> Vec<f64> {
        s.split(']').next().expect("list").split(',').map(|x| x.trim().parse().expect("num")).collect()
    };
    let tuned = nums(stance);
    let quiet = nums(stance.split("largest collision-free |F'| [").nth(1).expect("quiet"));
    for (t, q) in tuned.iter().zip(&quiet) {
        // Both printed to two decimals.
        assert!((t - (q * m).max(0.3)).abs() <= 0.005 * (1.0 + m) + 1e-9, "stance threshold {t} != {m} x {q}");
    }
}

/// The same logs and configuration give bit-identical outputs across runs and thread counts.
#[test]
fn outputs_are_bit_identical_across_runs_and_thread_counts() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo");
    let a = dir.join("stance_noload__r00.csv.gz").to_string_lossy().to_string();
    let b = dir.join("armmotion_noload__r00.csv.gz").to_string_lossy().to_string();
    let mut outs = Vec::new();
    // The gzip logs decoded whole (libdeflate: --jobs 1 and 2), streamed (--stream) and streamed
    // on read-ahead threads (--jobs 4, twice as many threads as logs).
    let variants: [&[&str]; 5] =
        [&["--jobs", "1"], &["--jobs", "2"], &["--jobs", "2"], &["--jobs", "1", "--stream"], &["--jobs", "4"]];
    for (k, extra) in variants.iter().enumerate() {
        let d = fresh_dir(&format!("bumper-det-{k}"));
        let mut args = vec!["run", "--quiet", "--out", d.to_str().expect("utf8"), &a, &b];
        args.extend_from_slice(extra);
        let o = bumper(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let read = |f: &str| std::fs::read(d.join(f)).expect(f);
        outs.push((
            read("events.json"),
            read("stance_noload__r00.timeseries.csv"),
            read("armmotion_noload__r00.timeseries.csv"),
        ));
    }
    assert!(!outs[0].0.is_empty() && outs[0].1.len() > 100_000);
    for (k, o) in outs.iter().enumerate().skip(1) {
        assert!(*o == outs[0], "outputs differ between runs / thread counts / decoders: {:?}", variants[k]);
    }
}

/// Contact flags are matched to the configured feet by name, not by column order.
#[test]
fn contact_columns_are_matched_by_name() {
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/tests/data/mujoco_trot.csv.gz");
    let text = gunzip(&log);
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let lf = header.iter().position(|c| *c == "contact.LF_FOOT").expect("LF");
    let lh = header.iter().position(|c| *c == "contact.LH_FOOT").expect("LH");
    // Swap the two columns (names and data; LF and LH belong to different trotting pairs, so
    // their flags differ): the same log, another column order.
    let swapped: String = text
        .lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.swap(lf, lh);
            f.join(",") + "\n"
        })
        .collect();
    let a = tmp("trot_a.csv", &text);
    let b = tmp("trot_b.csv", &swapped);
    let mut events = Vec::new();
    for (k, p) in [a, b].iter().enumerate() {
        let d = fresh_dir(&format!("bumper-contact-{k}"));
        let o = bumper(&["run", "--quiet", "--out", d.to_str().expect("utf8"), p.to_str().expect("utf8")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let ts = std::fs::read_to_string(d.join("timeseries.csv")).expect("timeseries");
        events.push(ts);
    }
    assert_eq!(events[0], events[1], "swapping contact columns changed the outputs");
    // The two flags do differ in this log (otherwise the swap would prove nothing).
    let differ = text.lines().skip(1).any(|l| {
        let f: Vec<&str> = l.split(',').collect();
        f[lf] != f[lh]
    });
    assert!(differ);
    // A contact column for a frame that is not a configured foot: a warning naming the foot
    // without a column; for a frame the URDF does not have: an error naming file and column.
    let c = tmp("trot_c.csv", &text.replacen("contact.LF_FOOT", "contact.LF_SHANK", 1));
    let d = fresh_dir("bumper-contact-c");
    let o = bumper(&["run", "--quiet", "--out", d.to_str().expect("utf8"), c.to_str().expect("utf8")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && err.contains("LF_FOOT") && err.contains("warning"), "{err}");
    let e = tmp("trot_e.csv", &text.replacen("contact.LF_FOOT", "contact.LEFT_FRONT", 1));
    fails(
        &["run", "--quiet", "--out", d.to_str().expect("utf8"), e.to_str().expect("utf8")],
        1,
        &["trot_e.csv", "line 1", "contact.LEFT_FRONT"],
    );
}

/// A floating-base log read with a fixed-base model (the URDF given by path without
/// `--floating-base`): the base.* columns are not read, and `run` says so, naming the file.
#[test]
fn base_columns_of_a_fixed_base_model_are_warned_about() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let log = root.join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let urdf = root.join("robots/anymal_kinova/anymal-kinova.urdf");
    let (log, urdf) = (log.to_str().expect("utf8"), urdf.to_str().expect("utf8"));
    let d = fresh_dir("bumper-fixed");
    let d = d.to_str().expect("utf8");
    let o = bumper(&["run", "--quiet", "--urdf", urdf, "--out", d, log]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("stance_noload__r00") && err.contains("base.*") && err.contains("--floating-base"), "{err}");
    let o = bumper(&["run", "--quiet", "--urdf", urdf, "--floating-base", "--out", d, log]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("base.*"), "{err}");
    // tune (and compare) say it once for all their logs, before the work.
    let toml = format!("{d}/tuned.toml");
    let o = bumper(&["tune", "--urdf", urdf, "--out", &toml, log]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("1 of the logs (") && err.contains("stance_noload__r00") && err.contains("--floating-base"),
        "{err}"
    );
}

#[test]
fn a_foreign_log_gives_the_same_events_through_a_log_section() {
    // The demo log as another recorder would write it (tests/support/foreign_log.rs), read with
    // `[log]`: the same collisions as the original through run, and log info agrees.
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let text = gunzip(&demo);
    let plain = tmp("foreign_plain.csv", &text);
    let other = tmp("foreign_other.csv", &foreign_log::rewrite(&text));
    let joints: Vec<&str> =
        text.lines().next().expect("header").split(',').filter_map(|c| c.strip_prefix("q.")).collect();
    let default = String::from_utf8_lossy(&bumper(&["config", "default"]).stdout).to_string();
    let cfg =
        tmp("foreign.toml", &(default.clone() + foreign_log::LOG_SECTION + &foreign_log::joint_names_section(&joints)));
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let dir = |x: &str| fresh_dir(&format!("bumper-foreign-{x}"));
    let (a, b) = (dir("a"), dir("b"));
    let out = bumper(&["run", "--quiet", "--out", &s(&a), &s(&plain)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = bumper(&["run", "--quiet", "--config", &s(&cfg), "--out", &s(&b), &s(&other)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let events = |d: &Path| -> Vec<Value> {
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("events.json")).expect("events")).expect("json");
        v.as_array().expect("list").clone()
    };
    let (ea, eb) = (events(&a), events(&b));
    assert_eq!(ea.len(), 3, "{ea:?}");
    assert_eq!(ea.len(), eb.len());
    for (x, y) in ea.iter().zip(&eb) {
        assert_eq!(x["body"], y["body"]);
        for k in ["start", "end", "peak_force"] {
            let (p, q) = (x[k].as_f64().expect("num"), y[k].as_f64().expect("num"));
            assert!((p - q).abs() <= 1e-6 * (1.0 + p.abs()), "{k}: {p} vs {q}");
        }
    }
    // Every per-tick output agrees (the times and base velocities went through a scale and two
    // rotations: equal to rounding).
    let ts = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).expect("timeseries");
    let (ta, tb) = (ts(&a), ts(&b));
    assert_eq!(ta.lines().count(), tb.lines().count());
    assert_eq!(ta.lines().next(), tb.lines().next());
    for (la, lb) in ta.lines().zip(tb.lines()).skip(1) {
        for (x, y) in la.split(',').zip(lb.split(',')) {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) => assert!((p - q).abs() <= 1e-6 * (1.0 + p.abs()), "{la}\n{lb}"),
                _ => assert_eq!(x, y),
            }
        }
    }
    let info = |args: &[&str]| -> Value {
        let out = bumper(args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<Value>(&out.stdout).expect("json")[0].clone()
    };
    let (ia, ib) = (
        info(&["log", "info", "--json", &s(&plain)]),
        info(&["log", "info", "--json", "--config", &s(&cfg), &s(&other)]),
    );
    assert_eq!(ia["ticks"], ib["ticks"]);
    assert_eq!(ia["collisions"], ib["collisions"]);
    // Without the section the foreign log is refused, naming the first missing column and [log].
    fails(&["run", "--quiet", "--out", &s(&b), &s(&other)], 1, &["foreign_other.csv", "missing column 't'", "[log]"]);
    // A bad [log] value: the file and the key.
    let bad = tmp("foreign_bad.toml", &(default + "\n[log]\ntime_scale = 0.0\n"));
    fails(
        &["run", "--quiet", "--config", &s(&bad), "--out", &s(&b), &s(&other)],
        1,
        &["foreign_bad.toml", "time_scale"],
    );
    fails(&["log", "info", "--config", &s(&bad), &s(&other)], 1, &["foreign_bad.toml", "time_scale"]);
    fails(&["config", "check", &s(&bad)], 1, &["foreign_bad.toml", "time_scale"]);
}

/// Ctrl-C during `run --live` on a stream that has not ended: the run stops after the next row,
/// the collision under way is reported as ending there, and events.json is written.
#[cfg(unix)]
#[test]
fn ctrl_c_ends_a_live_run_with_its_events_written() {
    use std::io::{BufRead, Write};
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let text = gunzip(&demo);
    let rows: Vec<&str> = text.lines().collect();
    let dir = fresh_dir("bumper-live-interrupt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumper"))
        .args(["run", "--live", "--quiet", "--out", dir.to_str().expect("utf8"), "-"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run bumper");
    let (tx, rx) = std::sync::mpsc::channel();
    let stdout = child.stdout.take().expect("stdout");
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut stdin = child.stdin.take().expect("stdin");
    // Feed the log 50 rows at a time until the first collision is reported as started.
    let (mut fed, mut lines) = (0, Vec::new());
    let deadline = Instant::now() + Duration::from_secs(60);
    while lines.is_empty() {
        assert!(fed < rows.len() && Instant::now() < deadline, "no collision started");
        let end = (fed + 50).min(rows.len());
        stdin.write_all((rows[fed..end].join("\n") + "\n").as_bytes()).expect("feed");
        stdin.flush().expect("flush");
        fed = end;
        std::thread::sleep(Duration::from_millis(5));
        lines.extend(rx.try_iter());
    }
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill");
    assert!(kill.success());
    // The run notices at its next row: a few more, and the input stays open.
    std::thread::sleep(Duration::from_millis(200));
    stdin.write_all((rows[fed..fed + 5].join("\n") + "\n").as_bytes()).expect("feed");
    stdin.flush().expect("flush");
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        assert!(Instant::now() < deadline, "the run did not end at Ctrl-C");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    child.stderr.take().expect("stderr").read_to_string(&mut stderr).expect("stderr");
    assert!(status.success(), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    drop(stdin);
    std::thread::sleep(Duration::from_millis(50));
    lines.extend(rx.try_iter());
    let lines: Vec<Value> = lines.iter().map(|l| serde_json::from_str(l).expect("json line")).collect();
    let types: Vec<&str> = lines.iter().map(|l| l["type"].as_str().expect("type")).collect();
    assert_eq!(types, ["start", "event"], "{lines:?}");
    let events: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("events.json")).expect("events.json")).expect("json");
    let events = events.as_array().expect("list");
    assert_eq!(events.len(), 1, "{events:?}");
    // It ends at the last tick read: no later than the last row fed, after its start.
    let last_t: f64 = rows[fed + 4].split(',').next().and_then(|t| t.parse().ok()).expect("t");
    let (start, end) = (events[0]["start"].as_f64().expect("start"), events[0]["end"].as_f64().expect("end"));
    assert_eq!(Some(start), lines[0]["t"].as_f64());
    assert!(start < end && end <= last_t, "{start} {end} {last_t}");
    let mut live = lines[1].clone();
    live.as_object_mut().expect("object").remove("type");
    assert_eq!(&live, &events[0]);
}

#[test]
fn run_reads_standard_input_and_reports_collisions_live() {
    // The demo log piped in, gzip as it is: one JSON line per detection and per end on stdout
    // (the summary on stderr), the same events as events.json and as the file read by path.
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/bumper-io/data/demo/stance_noload__r00.csv.gz");
    let dir = |x: &str| fresh_dir(&format!("bumper-live-{x}"));
    let (a, b) = (dir("a"), dir("b"));
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_bumper"))
        .args(["run", "--live", "--out", &s(&a), "-"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(std::fs::File::open(&demo).expect("demo"))
        .output()
        .expect("run bumper");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("stdin: 8266 ticks, 3 collisions detected"), "{stderr}");
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    let types: Vec<&str> = lines.iter().map(|l| l["type"].as_str().expect("type")).collect();
    assert_eq!(types, ["start", "event", "start", "event", "start", "event"]);
    for pair in lines.chunks(2) {
        assert_eq!(pair[0]["t"], pair[1]["start"]);
        assert!(pair[1]["end"].as_f64() > pair[1]["start"].as_f64());
    }
    let events = |d: &Path| -> Vec<Value> {
        serde_json::from_str::<Value>(&std::fs::read_to_string(d.join("events.json")).expect("events"))
            .expect("json")
            .as_array()
            .expect("list")
            .clone()
    };
    let mut live: Vec<Value> = lines.into_iter().filter(|l| l["type"] == "event").collect();
    for l in &mut live {
        l.as_object_mut().expect("object").remove("type");
    }
    assert_eq!(live, events(&a));
    assert!(a.join("timeseries.csv").exists());
    let out = bumper(&["run", "--quiet", "--out", &s(&b), &s(&demo)]);
    assert!(out.status.success());
    let by_path: Vec<Value> = events(&b)
        .into_iter()
        .map(|mut e| {
            e["file"] = "stdin".into();
            e
        })
        .collect();
    assert_eq!(by_path, live);
    let info = Command::new(env!("CARGO_BIN_EXE_bumper"))
        .args(["log", "info", "--json", "-"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(std::fs::File::open(&demo).expect("demo"))
        .output()
        .expect("log info");
    let info: Value = serde_json::from_slice(&info.stdout).expect("json");
    assert_eq!((info[0]["file"].as_str(), info[0]["ticks"].as_u64()), (Some("stdin"), Some(8266)));
    // Standard input is read once.
    fails(&["run", "--out", &s(&b), "-", "-"], 1, &["more than once"]);
    for cmd in ["tune", "compare"] {
        fails(&[cmd, "--out", &s(&b), "-"], 1, &[cmd, "standard input", "save it to a file"]);
    }
}
