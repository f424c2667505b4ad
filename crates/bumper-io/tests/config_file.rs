//! The TOML configuration file: round trip, and bad files named with line/key/value.

use bumper_dynamics::{Model, RootJoint};
use bumper_io::config::ConfigFile;

fn anymal() -> Model {
    let urdf = include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf");
    Model::from_urdf_str(urdf, "anymal-kinova.urdf", RootJoint::Floating).expect("model")
}

#[test]
fn default_round_trips_and_builds_the_thesis_pipeline() {
    let d = ConfigFile::anymal_kinova();
    let text = d.to_commented_toml();
    assert!(text.contains("# Constant thresholds per mode"));
    let back = ConfigFile::from_toml(&text, "bumper.toml").expect("parses");
    assert_eq!(back, d);
    let model = anymal();
    let cfg = back.to_pipeline(&model, "bumper.toml").expect("valid");
    // The role mapping reproduces Table D-6: base [15, 15, 3, 15, 3, 15], legs 40, arm 10.
    assert_eq!(&cfg.mbo.gains[..6], &[15.0, 15.0, 3.0, 15.0, 3.0, 15.0]);
    assert!(cfg.mbo.gains[6..18].iter().all(|&g| g == 40.0));
    assert!(cfg.mbo.gains[18..].iter().all(|&g| g == 10.0));
    assert_eq!(cfg.thresholds.trot, [12.7, 10.0, 7.5]);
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
    let e = err(&good.replace("default_group = \"base\"", "default_group = \"tail\""));
    assert!(e.contains("tail"), "{e}");
    let e = err(&good.replace("ts = 0.0025", "ts = -1.0"));
    assert!(e.contains("T_s"), "{e}");
    let e = err("this is = not toml [");
    assert!(e.contains("bad.toml") && e.contains("line"), "{e}");
    let e = err(&good.replace("\"LF_FOOT\"", "\"LF_FOOTX\""));
    assert!(e.contains("LF_FOOTX"), "{e}");
}
