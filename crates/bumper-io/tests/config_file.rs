//! The TOML configuration file: round trip, and bad files named with line/key/value.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::config::ConfigFile;
use bumper_pipeline::{EstimatorConfig, PipelineConfig};

fn anymal() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

#[test]
fn default_round_trips_and_builds_the_thesis_pipeline() {
    let d = ConfigFile::anymal_kinova();
    let text = d.to_commented_toml();
    assert!(text.contains("# Thresholds: kind = constant"));
    let back = ConfigFile::from_toml(&text, "bumper.toml").expect("parses");
    assert_eq!(back, d);
    let model = anymal();
    let cfg = back.to_pipeline(&model, "bumper.toml").expect("valid");
    // The role mapping reproduces Table D-6: base [15, 15, 3, 15, 3, 15], legs 40, arm 10.
    let EstimatorConfig::ContinuousMbo(mbo) = &cfg.estimator else { panic!("default estimator is the MBO") };
    assert_eq!(&mbo.gains[..6], &[15.0, 15.0, 3.0, 15.0, 3.0, 15.0]);
    assert!(mbo.gains[6..18].iter().all(|&g| g == 40.0));
    assert!(mbo.gains[18..].iter().all(|&g| g == 10.0));
    assert_eq!(cfg.thresholds.trot, [12.7, 10.0, 7.5]);
    // The file's defaults and the library's thesis configuration are the same pipeline.
    assert_eq!(cfg, PipelineConfig::anymal_kinova(&model, 0.0025).expect("library default"));
}

fn err(text: &str) -> String {
    match ConfigFile::from_toml(text, "bad.toml").and_then(|c| c.to_pipeline(&anymal(), "bad.toml")) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_files_are_refused_with_the_place_named() {
    let good = ConfigFile::anymal_kinova().to_commented_toml();
    let e = err(&good.replace("t_rippling = 0.6", "t_ripling = 0.6"));
    assert!(e.contains("bad.toml") && e.contains("t_ripling") && e.contains("line"), "{e}");
    let e = err(&good.replace("stance = [1.8, 1.8, 1.8]", "stance = [1.8, -1.0, 1.8]"));
    assert!(e.contains("bad.toml") && e.contains("stance"), "{e}");
    let e = err(&good.replace("band_hz = [0.4, 3.0]", "band_hz = [3.0, 0.4]"));
    assert!(e.contains("ω_max"), "{e}");
    let e = err(&good.replace("\"j2s6s200_joint_6\"", "\"j2s6s200_joint_9\""));
    assert!(e.contains("j2s6s200_joint_9"), "{e}");
    let e = err(&good.replace("thresholds = [1.3, 3.5, 1.7, 0.075, 0.95, 0.16]", "thresholds = [1.3, 3.5]"));
    assert!(e.contains("thresholds") && e.contains("6"), "{e}");
    let e = err(&good.replace(
        "thresholds = [1.3, 3.5, 1.7, 0.075, 0.95, 0.16]",
        "links = [\"LF_FOOTX\"]\nthresholds = [1.3, 3.5, 1.7, 0.075, 0.95, 0.16, 1.0]",
    ));
    assert!(e.contains("LF_FOOTX") && e.contains("link"), "{e}");
    let e = err(&good.replace("default_group = \"base\"", "default_group = \"tail\""));
    assert!(e.contains("tail"), "{e}");
    let e = err(&good.replace("ts = 0.0025", "ts = -1.0"));
    assert!(e.contains("T_s"), "{e}");
    let e = err("this is = not toml [");
    assert!(e.contains("bad.toml") && e.contains("line"), "{e}");
    let e = err(&good.replace("\"LF_FOOT\"", "\"LF_FOOTX\""));
    assert!(e.contains("LF_FOOTX"), "{e}");
    // Trotting gains: the continuous MBO only, positive; look-backs in [0, 10] s.
    let e = err(&good.replace("trot_gain = 0.0", "trot_gain = 25.0").replace("kind = \"mbo\"", "kind = \"mbko\""));
    assert!(e.contains("bad.toml") && e.contains("trotting gains") && e.contains("mbko"), "{e}");
    let e = err(&good.replace("trot_gain = 0.0", "trot_gain = -5.0"));
    assert!(e.contains("bad.toml") && e.contains("trot_gain") && e.contains("-5"), "{e}");
    let e = err(&good.replace("lookback_trot_s = 0.0", "lookback_trot_s = 12.0"));
    assert!(e.contains("bad.toml") && e.contains("lookback_trot_s") && e.contains("12"), "{e}");
    let e = err(&good.replace("release_window = 0.0", "release_window = -1.0"));
    assert!(e.contains("bad.toml") && e.contains("release window") && e.contains("-1"), "{e}");
    // The force low-pass: [0, Nyquist) Hz.
    for bad in ["-1.0", "200.0", "nan"] {
        let e = err(&good.replace("force_lowpass_hz = 0.0", &format!("force_lowpass_hz = {bad}")));
        assert!(e.contains("bad.toml") && e.contains("force_lowpass_hz") && e.contains("Nyquist"), "{e}");
    }
    // Set, they reach the pipeline.
    let text = good
        .replace("trot_gain = 0.0", "trot_gain = 25.0")
        .replace("lookback_s = 0.0", "lookback_s = 0.1")
        .replace("lookback_trot_s = 0.0", "lookback_trot_s = 0.5")
        .replace("force_lowpass_hz = 0.0", "force_lowpass_hz = 10.0")
        .replace("release_window = 0.0", "release_window = 2.5");
    let cfg = ConfigFile::from_toml(&text, "ok.toml").and_then(|c| c.to_pipeline(&anymal(), "ok.toml")).expect("ok");
    assert_eq!(cfg.trot_gains, vec![25.0; 24]);
    assert_eq!(cfg.identification_lookback_s, [0.1, 0.5]);
    assert_eq!(cfg.identification_force_lowpass_hz, 10.0);
    assert_eq!(cfg.detector.release_window, 2.5);
    // The discrete MBO takes them too.
    let text = text.replace("kind = \"mbo\"", "kind = \"discrete_mbo\"");
    ConfigFile::from_toml(&text, "ok.toml").and_then(|c| c.to_pipeline(&anymal(), "ok.toml")).expect("discrete");
}

/// Every estimator x filter x threshold x detector the thesis compares builds from the file.
#[test]
fn every_combination_of_kinds_builds() {
    let model = anymal();
    let base = ConfigFile::anymal_kinova().to_commented_toml();
    let mut built = 0;
    for (label, c) in ConfigFile::anymal_kinova().kind_combinations() {
        // Through the text, as a user's file would be.
        let c = ConfigFile::from_toml(&c.to_commented_toml(), "combo.toml").expect("parses");
        let p = c.to_pipeline(&model, "combo.toml").unwrap_or_else(|e| panic!("{label}: {e}"));
        let want = match label.split('/').next() {
            Some("Mbo") => "mbo",
            Some("DiscreteMbo") => "discrete_mbo",
            Some("HigherOrder") => "mbo_r3",
            Some("Mbko") => "mbko",
            Some("Direct") => "direct",
            _ => "static",
        };
        assert_eq!(p.estimator.name(), want, "{label}");
        built += 1;
    }
    assert_eq!(built, 54);
    // The time-span detector needs the signed band-passed force.
    let e = err(&base.replace("kind = \"band_pass\"", "kind = \"spectral\""));
    assert!(e.contains("spectral") && e.contains("conventional"), "{e}");
    let e = err(&base.replace("kind = \"mbo\"", "kind = \"kalman\""));
    assert!(e.contains("kalman") && e.contains("line"), "{e}");
    let e = err(&base.replace("window_s = 1.0", "window_s = 0.001"));
    assert!(e.contains("window_s"), "{e}");
    // Found by the fuzzer: absurd windows are refused instead of allocating without bound.
    let e = err(&base.replace("window_s = 1.0", "window_s = 1.1e308"));
    assert!(e.contains("N_σ") && e.contains("4194304"), "{e}");
    let e = err(&base.replace("resolution_hz = 0.78", "resolution_hz = 1e-300"));
    assert!(e.contains("N_w"), "{e}");
    let e = err(&base.replace(
        "higher_order_gains = [5.0, 15.0, 45.0]",
        &format!("higher_order_gains = [{}]", vec!["1.0"; 40].join(", ")),
    ));
    assert!(e.contains("order r"), "{e}");
}

#[test]
fn the_bundled_default_applies_wherever_the_file_lives_and_only_to_it() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bumper-cfg");
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("renamed_robot.urdf");
    std::fs::write(&path, include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf")).expect("write");
    let m = Model::from_urdf_file(&path, RootJoint::Floating).expect("model");
    assert_eq!(ConfigFile::default_for(&m), Some(ConfigFile::anymal_kinova()));
    let panda = Model::from_urdf_str(include_str!("../../../robots/panda/panda.urdf"), "panda.urdf", RootJoint::Fixed)
        .expect("panda");
    assert_eq!(ConfigFile::default_for(&panda), None);
    // The same structure under another robot name is not assumed to be the bundled robot.
    let other = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf")
        .replace("<robot name=\"anymal\"", "<robot name=\"mine\"");
    let m = Model::from_urdf_str(&other, "mine.urdf", RootJoint::Floating).expect("model");
    assert_eq!(ConfigFile::default_for(&m), None);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Thesis Sec. VI-D: forearm vs upperarm (joints distal to the upper arm); groups by links or joints.
#[test]
fn isolation_groups_by_links_or_joints() {
    let model = anymal();
    let text = ConfigFile::anymal_kinova().to_commented_toml().replace(
        "[[isolation.group]]\nname = \"arm\"\njoints = [\"j2s6s200_joint_1\", \"j2s6s200_joint_2\", \"j2s6s200_joint_3\", \"j2s6s200_joint_4\", \"j2s6s200_joint_5\", \"j2s6s200_joint_6\"]\nthresholds = [1.3, 3.5, 1.7, 0.075, 0.95, 0.16]",
        "[[isolation.group]]\nname = \"arm\"\njoints = [\"j2s6s200_joint_1\", \"j2s6s200_joint_2\"]\nthresholds = [1.3, 3.5]\n\n\
         [[isolation.group]]\nname = \"forearm\"\njoints = []\nlinks = [\"j2s6s200_link_3\", \"j2s6s200_link_4\", \"j2s6s200_link_5\", \"j2s6s200_link_6\"]\nthresholds = [0.8, 0.12, 0.95, 0.16]",
    ).replace("[[hypothesis]]\nname = \"base\"", "[[hypothesis]]\nname = \"forearm\"\nframe = \"j2s6s200_link_4\"\n\n[[hypothesis]]\nname = \"base\"");
    assert!(text.contains("name = \"forearm\""));
    let cfg = ConfigFile::from_toml(&text, "f.toml").expect("parses").to_pipeline(&model, "f.toml").expect("valid");
    let g = &cfg.isolation.groups[1];
    assert_eq!(g.name, "forearm");
    assert_eq!(g.joints, ["j2s6s200_joint_3", "j2s6s200_joint_4", "j2s6s200_joint_5", "j2s6s200_joint_6"]);
    assert!(cfg.detect.is_empty(), "every hypothesis detects by default");
    // The chain rule, and a hypothesis that only isolates and identifies; both round-trip.
    let text = text.replace("method = \"joint_torques\"", "method = \"residual_chain\"").replace(
        "name = \"forearm\"\nframe = \"j2s6s200_link_4\"",
        "name = \"forearm\"\nframe = \"j2s6s200_link_4\"\ndetect = false",
    );
    let file = ConfigFile::from_toml(&text, "f.toml").expect("parses");
    assert_eq!(ConfigFile::from_toml(&file.to_commented_toml(), "g.toml").expect("round trip"), file);
    let cfg = file.to_pipeline(&model, "f.toml").expect("valid");
    assert_eq!(cfg.isolation.method, bumper_pipeline::isolate::IsolationMethod::ResidualChain);
    assert_eq!(cfg.detect, [true, false, true]);
    let none = text
        .replace("name = \"arm\"\nframe", "name = \"arm\"\ndetect = false\nframe")
        .replace("name = \"base\"\nframe = \"base\"", "name = \"base\"\nframe = \"base\"\ndetect = false");
    let e = ConfigFile::from_toml(&none, "n.toml").expect("parses").to_pipeline(&model, "n.toml");
    assert!(e.expect_err("no hypothesis detects").to_string().contains("detect"));
}

#[test]
fn init_proposes_the_structure_of_any_urdf() {
    use bumper_io::propose::propose;
    // The bundled robot: the same feet, arm tip and arm joints as the thesis's configuration.
    let m = anymal();
    let p = propose(&m, 0.0025);
    let d = ConfigFile::anymal_kinova();
    assert_eq!(p.file.robot.feet, d.robot.feet);
    assert_eq!(p.file.robot.arm_tip, d.robot.arm_tip);
    assert_eq!(p.file.hypothesis, d.hypothesis);
    assert_eq!(p.file.isolation.group[0].joints, d.isolation.group[0].joints);
    p.file.to_pipeline(&m, "proposal").expect("builds");
    // Its text parses back to itself.
    assert_eq!(ConfigFile::from_toml(&p.to_toml(), "p.toml").expect("parses"), p.file);
    // A fixed-base arm: no feet, one arm hypothesis, 7 arm joints, ts as asked.
    let panda = Model::from_urdf_str(include_str!("../../../robots/panda/panda.urdf"), "panda.urdf", RootJoint::Fixed)
        .expect("panda");
    let p = propose(&panda, 0.001);
    assert!(p.file.robot.feet.is_empty());
    assert_eq!(p.file.robot.ts, 0.001);
    assert_eq!(p.file.hypothesis.len(), 1);
    assert!(p.file.robot.arm_tip.starts_with("panda_hand"), "{}", p.file.robot.arm_tip);
    let cfg = p.file.to_pipeline(&panda, "proposal").expect("builds");
    assert_eq!(cfg.mode_rule.arm_dofs.len(), 7);
}
