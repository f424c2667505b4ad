//! Users' own logs (`[log]`, docs/log-format.md *Other logs*): a MuJoCo log rewritten as another
//! recorder would write it (tests/support/foreign_log.rs: nanosecond stamps, other names,
//! world-frame base velocities rotated by nalgebra, columns reversed) reads back as the same
//! samples; every bad `[log]` value and mapped column is refused with its name.

mod common;
#[path = "../../../tests/support/foreign_log.rs"]
mod foreign_log;

use common::{anymal, read_all, root};

use bumper_dynamics::Model;
use bumper_io::config::{ConfigFile, ConfigFileError};
use bumper_io::{LogColumns, LogReader, ReadOptions, VelocityFrame};
use std::io::Read;
use std::path::PathBuf;
use std::sync::Arc;

fn tmp(name: &str, text: &str) -> PathBuf {
    common::tmp(name, text.as_bytes())
}

/// The committed arm-motion log, with F/T columns added (values from the row number).
fn bumper_log() -> String {
    let mut gz = flate2::read::MultiGzDecoder::new(
        std::fs::File::open(root().join("crates/bumper-io/tests/data/mujoco_arm_motion.csv.gz")).expect("log"),
    );
    let mut text = String::new();
    gz.read_to_string(&mut text).expect("gunzip");
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        out += line;
        if i == 0 {
            out += ",ft.fx,ft.fy,ft.fz,ft.mx,ft.my,ft.mz";
        } else {
            let x = i as f64;
            out += &format!(",{},{},{},{},{},{}", 0.5 * x, -x, 2.0, 0.01 * x, 0.0, -0.25);
        }
        out += "\n";
    }
    out
}

fn foreign_config(m: &Model) -> ConfigFile {
    let joints: Vec<&str> = m.actuated_joint_names().collect();
    let text = ConfigFile::anymal_kinova().to_commented_toml()
        + foreign_log::LOG_SECTION
        + &foreign_log::joint_names_section(&joints);
    ConfigFile::from_toml(&text, "foreign.toml").expect("config")
}

#[test]
fn a_foreign_log_reads_as_the_same_samples() {
    let m = anymal();
    let text = bumper_log();
    let plain = tmp("plain.csv", &text);
    let other = tmp("foreign.csv", &foreign_log::rewrite(&text));
    let cfg = foreign_config(&m);
    // What `bumper tune` writes back keeps the section, joint names included.
    let again = ConfigFile::from_toml(&cfg.to_commented_toml(), "again.toml").expect("round trip");
    assert_eq!(again, cfg);
    assert_eq!(cfg.log.as_ref().map(|l| l.joint_names.len()), Some(m.actuated_joint_names().count()));
    let columns = cfg.column_map(&m, "foreign.toml").expect("map");
    assert!(columns.is_some());
    let want = read_all(&plain, &m, ReadOptions::default()).expect("plain");
    let got = read_all(&other, &m, ReadOptions { columns, ..Default::default() }).expect("foreign");
    assert_eq!(want.len(), got.len());
    assert!(want.len() > 200);
    let mut max_dv = 0.0f64;
    for (a, b) in want.iter().zip(&got) {
        assert!((a.t - b.t).abs() <= 1e-12, "t {} vs {}", a.t, b.t);
        assert_eq!(a.q, b.q, "line {}", a.line);
        assert_eq!(a.v[6..], b.v[6..], "joint velocities, line {}", a.line);
        for k in 0..6 {
            let d = (a.v[k] - b.v[k]).abs();
            assert!(d <= 1e-12 * (1.0 + a.v[k].abs()), "base velocity {k}, line {}: {} vs {}", a.line, a.v[k], b.v[k]);
            max_dv = max_dv.max(d);
        }
        assert_eq!(a.tau, b.tau);
        assert_eq!((a.has_vdes, &a.vdes), (b.has_vdes, &b.vdes));
        assert_eq!(a.contact, b.contact);
        assert_eq!(a.mode, b.mode);
        assert_eq!(a.ft, b.ft);
        assert!(a.ft.is_some());
        assert_eq!(a.gt, b.gt);
        assert_eq!(a.flags, b.flags);
    }
    // The rotation is not the identity: the base turns in this log.
    let turned = want.iter().any(|s| (s.q[3].abs() + s.q[4].abs() + s.q[5].abs()) > 1e-3);
    assert!(turned, "the log's base does not turn: the world-frame check proves nothing");
    // A configured velocity frame of `base` on the same file reads different velocities.
    let mut base_frame = cfg.log.clone().expect("log");
    base_frame.base_velocity_frame = VelocityFrame::Base;
    let wrong = read_all(
        &other,
        &m,
        ReadOptions { columns: Some(Arc::new(base_frame.map_for(&m).expect("map"))), ..Default::default() },
    )
    .expect("read");
    assert!(want.iter().zip(&wrong).any(|(a, b)| (a.v[0] - b.v[0]).abs() > 1e-6));
}

#[test]
fn the_default_section_is_bumpers_format_and_round_trips() {
    let m = anymal();
    let mut cfg = ConfigFile::anymal_kinova();
    cfg.log = Some(LogColumns::default());
    let text = cfg.to_commented_toml();
    assert!(text.contains("[log]"), "{text}");
    let back = ConfigFile::from_toml(&text, "x.toml").expect("parse");
    assert_eq!(back, cfg);
    let plain = tmp("plain2.csv", &bumper_log());
    let columns = back.column_map(&m, "x.toml").expect("map");
    let a = read_all(&plain, &m, ReadOptions::default()).expect("read");
    let b = read_all(&plain, &m, ReadOptions { columns, ..Default::default() }).expect("read");
    assert_eq!(a, b);
    // Without the section, `bumper config default` shows it commented out, and the commented
    // text is the section: uncommented, it parses to the defaults.
    let shown = ConfigFile::anymal_kinova().to_commented_toml();
    let at = shown.find("# [log]").expect("commented [log]");
    let uncommented: String = shown[at..]
        .lines()
        .map(|l| l.strip_prefix("# ").or(l.strip_prefix('#')).unwrap_or(l).to_string() + "\n")
        .collect();
    let body = ConfigFile::anymal_kinova().to_commented_toml();
    let with = ConfigFile::from_toml(&(body + &uncommented), "y.toml").expect("uncommented");
    assert_eq!(with.log, Some(LogColumns::default()));
}

fn refused(section: &str, needles: &[&str]) {
    let m = anymal();
    let text = ConfigFile::anymal_kinova().to_commented_toml() + section;
    let e = match ConfigFile::from_toml(&text, "bad.toml") {
        Err(e) => e,
        Ok(cfg) => match cfg.column_map(&m, "bad.toml") {
            Err(e) => e,
            Ok(_) => panic!("accepted: {section}"),
        },
    };
    let msg = e.to_string();
    for n in needles {
        assert!(msg.contains(n), "{msg:?} lacks {n:?}");
    }
    if let ConfigFileError::Log { error, .. } = &e {
        assert!(section.contains(error.key.split('.').next().unwrap_or("")), "{error:?}");
    }
}

#[test]
fn bad_log_sections_are_refused_with_key_and_value() {
    refused("[log]\ntime_scale = 0.0\n", &["bad.toml", "time_scale", "0", "> 0"]);
    refused("[log]\ntime_scale = -1e-9\n", &["time_scale", "-0.000000001"]);
    refused("[log]\ntime_scale = nan\n", &["time_scale", "NaN"]);
    refused("[log]\njoint_position = \"pos_of_joint\"\n", &["joint_position", "pos_of_joint", "{joint} exactly once"]);
    refused("[log]\njoint_torque = \"{joint}{joint}\"\n", &["joint_torque", "exactly once"]);
    refused("[log]\ncontact = \"contact.{joint}\"\n", &["contact", "{frame}"]);
    refused("[log]\njoint_velocity = \"q.{joint}\"\n", &["joint_velocity", "same template"]);
    refused("[log]\ntime = \"\"\n", &["time", "column name"]);
    refused("[log]\nbase_orientation = [\"a\", \"b\", \"c\"]\n", &["bad.toml", "base_orientation"]);
    refused("[log]\nbase_position = [\"x\", \"x\", \"z\"]\n", &["base_position", "\"x\"", "base_position names too"]);
    refused("[log]\nft_force = [\"base.px\", \"fy\", \"fz\"]\n", &["ft_force", "base_position names too"]);
    refused("[log]\nbase_velocity_frame = \"body\"\n", &["bad.toml", "base_velocity_frame"]);
    refused("[log]\ntypo = 1\n", &["bad.toml", "typo"]);
    refused(
        "[log.joint_names]\nLF_HAA = \"a\"\nNOT_A_JOINT = \"b\"\n",
        &["joint_names.NOT_A_JOINT", "no actuated joint"],
    );
    refused("[log.joint_names]\nLF_HAA = \"x\"\nLF_HFE = \"x\"\n", &["joint_names.", "the same log name"]);
    refused("[log.joint_names]\nLF_HAA = \"LF_HFE\"\n", &["the same log name"]);
}

#[test]
fn mapped_columns_are_named_in_the_readers_errors() {
    let m = anymal();
    let text = foreign_log::rewrite(&bumper_log());
    let cfg = foreign_config(&m);
    let columns = cfg.column_map(&m, "foreign.toml").expect("map");
    let opts = || ReadOptions { columns: columns.clone(), ..Default::default() };
    let open = |name: &str, text: &str| match LogReader::open(tmp(name, text), &m, opts()) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{name} opened"),
    };
    // A missing mapped column is named as the log spells it.
    let e = open("no_torque.csv", &text.replacen("lf_haa/effort", "lf_haa/effrt", 1));
    assert!(e.contains("missing column 'lf_haa/effort'"), "{e}");
    let e = open("no_time.csv", &text.replacen("stamp_ns", "stamp", 1));
    assert!(e.contains("missing column 'stamp_ns'"), "{e}");
    let e = open("no_quat.csv", &text.replacen("orientation.w", "orientation.W", 1));
    assert!(e.contains("missing column 'orientation.w'"), "{e}");
    // Templates without a prefix claim no columns: `dummy/position` and `x_contact` are extra.
    let extra = text.replacen("dummy/position", "x_contact", 1);
    assert!(LogReader::open(tmp("extra.csv", &extra), &m, opts()).is_ok());
    // With a prefix, a column of the template's shape must name a joint (a typo is an error).
    let mut prefixed = cfg.log.clone().expect("log");
    prefixed.joint_position = "pos.{joint}".into();
    let text2 = text.replace("/position", "").replacen("dummy,", "pos.dummy,", 1);
    let text2 = text2
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i > 0 {
                return l.to_string();
            }
            l.split(',')
                .map(|c| {
                    let joint = m.actuated_joint_names().any(|j| j.to_lowercase() == c) || c == "dummy";
                    if joint { format!("pos.{c}") } else { c.to_string() }
                })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = ReadOptions { columns: Some(Arc::new(prefixed.map_for(&m).expect("map"))), ..Default::default() };
    match LogReader::open(tmp("typo.csv", &text2), &m, p) {
        Err(e) => assert!(e.to_string().contains("column 'pos.dummy': the URDF has no actuated joint 'dummy'"), "{e}"),
        Ok(_) => panic!("pos.dummy accepted"),
    }
    // Bad values in a mapped column name that column, with the line.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let c = header.iter().position(|h| *h == "controller_mode").expect("mode");
    let mut f: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    f[c] = "walking".into();
    lines[3] = f.join(",");
    let mut r = LogReader::open(tmp("mode.csv", &(lines.join("\n") + "\n")), &m, opts()).expect("open");
    let mut s = r.new_sample(&m);
    let e = loop {
        match r.next_into(&mut s) {
            Ok(true) => continue,
            Ok(false) => panic!("bad mode accepted"),
            Err(e) => break e.to_string(),
        }
    };
    assert!(e.contains("line 4") && e.contains("controller_mode") && e.contains("walking"), "{e}");
}

/// `text` with the columns `scaled(name)` multiplied by 180/π (written in full precision).
fn in_degrees(text: &str, scaled: impl Fn(&str) -> bool) -> String {
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    let cols: Vec<bool> = header.split(',').map(&scaled).collect();
    assert!(cols.iter().any(|&c| c), "no column to scale");
    let mut out = String::from(header) + "\n";
    for l in lines {
        let f: Vec<String> = l
            .split(',')
            .zip(&cols)
            .map(|(x, &c)| if c { format!("{:e}", x.parse::<f64>().expect("number").to_degrees()) } else { x.into() })
            .collect();
        out += &(f.join(",") + "\n");
    }
    out
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "{what}[{k}]: {x} vs {y}");
    }
}

#[test]
fn angles_in_degrees_read_as_radians_and_prismatic_joints_stay_in_metres() {
    let deg = |m: &Model| {
        let l = LogColumns { angle_unit: bumper_io::AngleUnit::Deg, ..Default::default() };
        ReadOptions { columns: Some(Arc::new(l.map_for(m).expect("map"))), ..Default::default() }
    };
    // Floating base: the revolute joints' q, v, vdes and the base's angular velocity.
    let m = anymal();
    let text = bumper_log();
    let angular = |c: &str| ["q.", "v.", "vdes.", "base.w"].iter().any(|p| c.starts_with(p));
    let want = read_all(&tmp("rad.csv", &text), &m, ReadOptions::default()).expect("rad");
    let got = read_all(&tmp("deg.csv", &in_degrees(&text, angular)), &m, deg(&m)).expect("deg");
    assert_eq!(want.len(), got.len());
    for (a, b) in want.iter().zip(&got) {
        assert_close(&a.q, &b.q, "q");
        assert_close(&a.v, &b.v, "v");
        assert_close(&a.vdes, &b.vdes, "vdes");
        assert_eq!(a.tau, b.tau);
    }
    // Panda: seven revolute joints in degrees, the two prismatic fingers in metres as logged.
    let p = Model::from_urdf_file(root().join("robots/panda/panda.urdf"), bumper_dynamics::RootJoint::Fixed)
        .expect("panda");
    let joints: Vec<&str> = p.actuated_joint_names().collect();
    let mut text = String::from("t");
    for j in &joints {
        text += &format!(",q.{j},v.{j},tau.{j}");
    }
    text += "\n";
    for k in 0..5 {
        text += &format!("{}", 0.0025 * k as f64);
        for (i, _) in joints.iter().enumerate() {
            text += &format!(",{},{},{}", 0.01 * (i + k) as f64, 0.3 - 0.05 * i as f64, 1.5);
        }
        text += "\n";
    }
    let revolute = |c: &str| (c.starts_with("q.") || c.starts_with("v.")) && !c.contains("finger");
    let want = read_all(&tmp("panda_rad.csv", &text), &p, ReadOptions::default()).expect("rad");
    let got = read_all(&tmp("panda_deg.csv", &in_degrees(&text, revolute)), &p, deg(&p)).expect("deg");
    assert!(joints.iter().filter(|j| j.contains("finger")).count() == 2);
    for (a, b) in want.iter().zip(&got) {
        assert_close(&a.q, &b.q, "q");
        assert_close(&a.v, &b.v, "v");
    }
}
