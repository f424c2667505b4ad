//! The log reader: parsing, conventions against MuJoCo, and every kind of bad input.

use bumper_dynamics::{Data, Matrix6xX, Model, ReferenceFrame, RootJoint, compute_joint_jacobians, frame_jacobian};
use bumper_io::{GtIntervals, LogReader, Mode, ReadOptions, Wanted};
mod common;

use common::{anymal, read_all, root, tmp};
use std::io::Write;
use std::path::Path;

fn panda() -> Model {
    Model::from_urdf_file(root().join("robots/panda/panda.urdf"), RootJoint::Fixed).expect("panda")
}

/// A small fixed-base log for the Panda: header + rows built from closures.
fn panda_log(rows: &[(f64, f64)], extra_header: &str, extra: &[&str]) -> String {
    let m = panda();
    let joints: Vec<&str> = m.actuated_joint_names().collect();
    let mut h = vec!["t".to_string()];
    for j in &joints {
        h.extend([format!("q.{j}"), format!("v.{j}"), format!("tau.{j}")]);
    }
    let mut s = h.join(",") + extra_header + "\n";
    for (k, (t, x)) in rows.iter().enumerate() {
        let mut r = vec![format!("{t}")];
        for (i, _) in joints.iter().enumerate() {
            r.extend([format!("{}", x + i as f64 * 0.01), "0.5".into(), format!("{}", 1.0 + i as f64)]);
        }
        s += &(r.join(",") + extra.get(k).copied().unwrap_or("") + "\n");
    }
    s
}

#[test]
fn tiny_log_parses_by_name() {
    let text = panda_log(
        &[(0.0, 0.1), (0.0025, 0.2), (0.005, 0.3)],
        ",gt.fx,gt.fy,gt.fz,gt.link,mode,extra",
        &[",0,0,0,,stance,9", ",0,3,4,panda_link5,stance,9", ",0,0,0,,arm_motion,9"],
    );
    let m = panda();
    let p = tmp("tiny.csv", text.as_bytes());
    let rows = read_all(&p, &m, ReadOptions::default()).expect("reads");
    assert_eq!(rows.len(), 3);
    let j1 = &m.joints[m.joint_id("panda_joint1").expect("j1")];
    let j3 = &m.joints[m.joint_id("panda_joint3").expect("j3")];
    assert_eq!(rows[1].q[j1.idx_q], 0.2);
    assert!((rows[1].q[j3.idx_q] - 0.22).abs() < 1e-15);
    assert_eq!(rows[1].tau[j3.idx_v], 3.0);
    assert_eq!(rows[1].line, 3);
    assert_eq!(rows[2].mode, Mode::ArmMotion);
    let gt = rows[1].gt.as_ref().expect("gt");
    assert_eq!(gt.force, [0.0, 3.0, 4.0]);
    assert_eq!(gt.link, "panda_link5");
    assert!(!rows[0].has_vdes);
    // Column order is free: the same log with the joint columns reversed reads the same.
    let mut lines: Vec<Vec<String>> = text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect();
    for l in &mut lines {
        l[1..28].reverse();
    }
    let rev: String = lines.iter().map(|l| l.join(",") + "\n").collect();
    let p2 = tmp("tiny_rev.csv", rev.as_bytes());
    let rows2 = read_all(&p2, &m, ReadOptions::default()).expect("reads");
    assert_eq!(rows2[1].q, rows[1].q);
    assert_eq!(rows2[1].tau, rows[1].tau);
}

#[test]
fn gzip_logs_and_truncated_gzip() {
    let text = panda_log(&(0..2000).map(|k| (k as f64 * 0.0025, 0.1)).collect::<Vec<_>>(), "", &[]);
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(text.as_bytes()).expect("gz");
    let gz = enc.finish().expect("gz");
    let m = panda();
    let p = tmp("log.csv.gz", &gz);
    assert_eq!(read_all(&p, &m, ReadOptions::default()).expect("gz reads").len(), 2000);
    let cut = tmp("cut.csv.gz", &gz[..gz.len() / 2]);
    let e = read_all(&cut, &m, ReadOptions::default()).expect_err("truncated gzip is an error");
    assert!(e.to_string().contains("cut.csv.gz"), "{e}");
    // Decompressed on a thread of its own: the same samples, the same error after the same line.
    let ahead = ReadOptions { read_ahead: true, ..Default::default() };
    assert_eq!(
        read_all(&p, &m, ahead.clone()).expect("gz reads"),
        read_all(&p, &m, ReadOptions::default()).expect("gz")
    );
    let e2 = read_all(&cut, &m, ahead.clone()).expect_err("truncated gzip is an error");
    assert_eq!(e2.to_string(), e.to_string());
    // A gzip file under the size limit is decompressed whole (libdeflate), read-ahead streams
    // (zlib-rs): both read several members, and a corrupt byte is the same error after the same
    // line (the whole-file decoder refuses the file, which then streams).
    let (head, tail) = text.split_at(text.find("\n0.5").expect("a row at t = 0.5") + 1);
    let mut two = Vec::new();
    for part in [head, tail] {
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        enc.write_all(part.as_bytes()).expect("gz");
        two.extend(enc.finish().expect("gz"));
    }
    let p2 = tmp("two_members.csv.gz", &two);
    let whole = read_all(&p2, &m, ReadOptions::default()).expect("two members read");
    assert_eq!(whole.len(), 2000);
    assert_eq!(whole, read_all(&p2, &m, ahead.clone()).expect("two members stream"));
    let mut bad = gz.clone();
    let k = bad.len() * 2 / 3;
    bad[k] ^= 0xA5;
    let bad = tmp("corrupt.csv.gz", &bad);
    let e3 = read_all(&bad, &m, ReadOptions::default()).expect_err("corrupt gzip is an error");
    // (Here the flipped byte garbles a row before the decoder notices: a ragged line.)
    assert!(e3.to_string().contains("corrupt.csv.gz: line "), "{e3}");
    assert_eq!(e3.to_string(), read_all(&bad, &m, ahead).expect_err("corrupt").to_string());
}

fn err_of(text: &str, name: &str, opts: ReadOptions) -> String {
    let p = tmp(name, text.as_bytes());
    match read_all(&p, &panda(), opts) {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_logs_name_file_line_and_column() {
    let e = err_of(&panda_log(&[(0.0, 0.1), (0.0, 0.2)], "", &[]), "dup_t.csv", ReadOptions::default());
    assert!(e.contains("dup_t.csv: line 3, column 't'") && e.contains("does not increase"), "{e}");
    let e = err_of(&panda_log(&[(0.1, 0.1), (0.05, 0.2)], "", &[]), "back_t.csv", ReadOptions::default());
    assert!(e.contains("line 3") && e.contains("does not increase"), "{e}");
    let e = err_of(&panda_log(&[(0.0, 0.1), (f64::NAN, 0.2)], "", &[]), "nan_t.csv", ReadOptions::default());
    assert!(e.contains("line 3") && e.contains("finite time"), "{e}");
    let e = err_of(&panda_log(&[(0.0, 0.1), (0.1, 0.2)], "", &["", ",7"]), "ragged.csv", ReadOptions::default());
    assert!(e.contains("ragged.csv: line 3: 29 fields, the header has 28"), "{e}");
    let mut t = panda_log(&[(0.0, 0.1), (0.1, 0.2)], "", &[]);
    t = t.replacen("0.5", "fast", 3);
    let e = err_of(&t, "nan_text.csv", ReadOptions::default());
    assert!(e.contains("line 2, column 'v.panda_joint1': \"fast\" is not a number"), "{e}");
    let t = panda_log(&[(0.0, 0.1)], ",q.elbow_x", &[",1"]);
    let e = err_of(&t, "unknown_joint.csv", ReadOptions::default());
    assert!(e.contains("column 'q.elbow_x'") && e.contains("no actuated joint 'elbow_x'"), "{e}");
    let t = panda_log(&[(0.0, 0.1)], "", &[]).replace("tau.panda_joint4", "torque.panda_joint4");
    let e = err_of(&t, "missing_joint.csv", ReadOptions::default());
    assert!(e.contains("missing column 'tau.panda_joint4'"), "{e}");
    let t = panda_log(&[(0.0, 0.1)], ",gt.fx,gt.fy", &[",1,2"]);
    let e = err_of(&t, "partial_gt.csv", ReadOptions::default());
    assert!(e.contains("missing column 'gt.fz'"), "{e}");
    let t = panda_log(&[(0.0, 0.1)], ",contact.NO_FOOT", &[",1"]);
    let e = err_of(&t, "contact.csv", ReadOptions::default());
    assert!(e.contains("no frame 'NO_FOOT'"), "{e}");
    let e = err_of("", "empty.csv", ReadOptions::default());
    assert!(e.contains("empty.csv"), "{e}");
    let e = err_of(&panda_log(&[], "", &[]), "header_only.csv", ReadOptions::default());
    assert!(e.contains("no data rows"), "{e}");
    let e = err_of("hello world\nthis is not a log\n", "prose.csv", ReadOptions::default());
    assert!(e.contains("missing column 't'"), "{e}");
    // Other separators (a spreadsheet's export in a locale with decimal commas).
    for (sep, name) in [(";", "';'"), ("\t", "tabs"), ("|", "'|'")] {
        let t = panda_log(&[(0.0, 0.1)], "", &[]).replace(',', sep);
        let e = err_of(&t, "semicolons.csv", ReadOptions::default());
        assert!(
            e.contains(&format!("semicolons.csv: line 1: the header's fields are separated by {name}, not commas")),
            "{e}"
        );
    }
    let e = err_of(&panda_log(&[(0.0, 0.1)], ",mode", &[",walking"]), "mode.csv", ReadOptions::default());
    assert!(e.contains("column 'mode'") && e.contains("walking"), "{e}");
    let p = Path::new("/no/such/log.csv");
    let e = read_all(p, &panda(), ReadOptions::default()).expect_err("missing file");
    assert!(e.to_string().contains("/no/such/log.csv"), "{e}");
}

#[test]
fn dropouts_and_gaps_are_flagged_or_refused_with_strict() {
    let mut text = panda_log(&[(0.0, 0.1), (0.0025, 0.2), (0.005, 0.3), (0.5, 0.4), (0.5025, 0.5)], "", &[]);
    // A NaN joint position and an Inf torque on line 3 (the second data row).
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    f[1] = "NaN".into();
    f[3] = "-inf".into();
    let mut lines = lines.clone();
    lines[2] = f.join(",");
    text = lines.join("\n") + "\n";
    let p = tmp("dropouts.csv", text.as_bytes());
    let m = panda();
    let mut r = LogReader::open(&p, &m, ReadOptions::default()).expect("open");
    let mut s = r.new_sample(&m);
    let mut flags = Vec::new();
    while r.next_into(&mut s).expect("flagged, not refused") {
        flags.push((s.flags.nonfinite, s.flags.gap));
    }
    assert_eq!(flags, vec![(false, false), (true, false), (false, false), (false, true), (false, false)]);
    let st = r.stats();
    assert_eq!((st.rows, st.nonfinite_rows, st.gaps), (5, 1, 1));
    let e = err_of(&text, "dropouts_strict.csv", ReadOptions { strict: true, ..Default::default() });
    assert!(e.contains("line 3, column 'q.panda_joint1'") && e.contains("--strict"), "{e}");
    let gap_only = panda_log(&[(0.0, 0.1), (0.0025, 0.2), (1.0, 0.3)], "", &[]);
    let e = err_of(&gap_only, "gap_strict.csv", ReadOptions { strict: true, ..Default::default() });
    assert!(e.contains("line 4, column 't'") && e.contains("gap"), "{e}");
}

#[test]
fn quaternions_far_from_unit_are_refused_close_ones_normalised() {
    let m = anymal();
    let mut s =
        LogReader::open(root().join("crates/bumper-io/tests/data/mujoco_trot.csv.gz"), &m, ReadOptions::default())
            .expect("open");
    let mut smp = s.new_sample(&m);
    assert!(s.next_into(&mut smp).expect("row"));
    // Rewrite the first data rows of the MuJoCo log with scaled quaternions.
    let text = {
        let mut d = flate2::read::GzDecoder::new(
            std::fs::File::open(root().join("crates/bumper-io/tests/data/mujoco_trot.csv.gz")).expect("file"),
        );
        let mut t = String::new();
        std::io::Read::read_to_string(&mut d, &mut t).expect("gz");
        t
    };
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let qw = header.iter().position(|h| *h == "base.qw").expect("qw");
    let scaled = |scale: f64| {
        let mut out = String::new();
        for (k, l) in text.lines().take(4).enumerate() {
            if k == 0 {
                out += l;
            } else {
                let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
                for c in &mut f[qw - 3..=qw] {
                    let x: f64 = c.parse().expect("num");
                    *c = format!("{}", x * scale);
                }
                out += &f.join(",");
            }
            out += "\n";
        }
        out
    };
    let p = tmp("q_near.csv", scaled(1.005).as_bytes());
    let rows = read_all(&p, &m, ReadOptions::default()).expect("normalised");
    let q = &rows[0].q[3..7];
    assert!(((q.iter().map(|x| x * x).sum::<f64>()).sqrt() - 1.0).abs() < 1e-12);
    assert!(rows[0].flags.quaternion_normalised);
    let p = tmp("q_far.csv", scaled(1.2).as_bytes());
    let e = read_all(&p, &m, ReadOptions::default()).expect_err("far from unit");
    assert!(e.to_string().contains("line 2, columns base.q*") && e.to_string().contains("norm 1.19"), "{e}");
}

/// The reader's base conventions match the dynamics crate's: the end-effector twist J(q) v computed
/// by bumper from a MuJoCo log equals MuJoCo's own body velocity (test-only dbg.* columns).
#[test]
fn mujoco_conventions_match_the_dynamics() {
    let m = anymal();
    let ee = m.frame_id("j2s6s200_end_effector").expect("ee");
    let mut data = Data::new(&m);
    let mut jac = Matrix6xX::zeros(m.nv);
    for file in ["mujoco_arm_motion.csv.gz", "mujoco_trot.csv.gz"] {
        let path = root().join("crates/bumper-io/tests/data").join(file);
        let mut r = LogReader::open(&path, &m, ReadOptions::default()).expect("open");
        let dbg: Vec<usize> = ["dbg.ee.vx", "dbg.ee.vy", "dbg.ee.vz", "dbg.ee.wx", "dbg.ee.wy", "dbg.ee.wz"]
            .iter()
            .map(|c| r.column_names().iter().position(|n| n == c).expect("dbg column"))
            .collect();
        // Read the dbg columns separately (the reader ignores them, as it should).
        let text = {
            let mut d = flate2::read::GzDecoder::new(std::fs::File::open(&path).expect("file"));
            let mut t = String::new();
            std::io::Read::read_to_string(&mut d, &mut t).expect("gz");
            t
        };
        let mut lines = text.lines().skip(1);
        let mut s = r.new_sample(&m);
        let mut n = 0;
        let mut max_speed: f64 = 0.0;
        while r.next_into(&mut s).expect("row") {
            let f: Vec<f64> = lines
                .next()
                .expect("line")
                .split(',')
                .enumerate()
                .filter(|(i, _)| dbg.contains(i))
                .map(|(_, x)| x.parse().expect("num"))
                .collect();
            compute_joint_jacobians(&m, &mut data, &s.q).expect("jac");
            frame_jacobian(&m, &data, ee, ReferenceFrame::LocalWorldAligned, &mut jac).expect("fj");
            let tw = &jac * nalgebra::DVector::from_column_slice(&s.v);
            for k in 0..6 {
                assert!(
                    (tw[k] - f[k]).abs() < 1e-6,
                    "{file} line {}: twist[{k}] bumper {} vs MuJoCo {}",
                    s.line,
                    tw[k],
                    f[k]
                );
            }
            max_speed = max_speed.max(tw.norm());
            n += 1;
        }
        assert!(n >= 300 && max_speed > 0.05, "{file}: {n} rows, max end-effector speed {max_speed}");
        assert_eq!(s.contact.len(), 4);
        assert_eq!(r.contact_frames().collect::<Vec<_>>(), ["LF_FOOT", "LH_FOOT", "RF_FOOT", "RH_FOOT"]);
    }
}

#[test]
fn ground_truth_intervals_merge_and_peak() {
    let mut g = GtIntervals::new(1.0, 0.1);
    let mut gt = bumper_io::GroundTruth::default();
    let series = [(0.0, 0.0), (0.1, 2.0), (0.2, 5.0), (0.25, 0.0), (0.3, 3.0), (0.6, 0.0), (0.8, 4.0), (0.9, 0.5)];
    for (t, f) in series {
        gt.force = [0.0, 0.0, f];
        gt.link = format!("l{t}");
        g.push(t, &gt);
    }
    let c = g.finish();
    assert_eq!(c.len(), 2, "{c:?}");
    assert_eq!((c[0].start, c[0].end, c[0].peak), (0.1, 0.3, 5.0));
    assert_eq!(c[0].link, "l0.2");
    assert_eq!((c[1].start, c[1].end), (0.8, 0.8));
}

#[test]
fn a_hole_in_the_log_does_not_split_a_ground_truth_collision() {
    // (t, |f|, label); f = NaN is a tick whose ground truth was not recorded.
    let intervals = |series: &[(f64, f64, &str)]| {
        let mut g = GtIntervals::new(1.0, 0.1);
        let mut gt = bumper_io::GroundTruth::default();
        for &(t, f, label) in series {
            gt.force = [0.0, f, 0.0];
            gt.label = label.into();
            g.push(t, &gt);
        }
        g.finish().iter().map(|c| (c.start, c.end, c.label.clone())).collect::<Vec<_>>()
    };
    // A push of 0.1-0.9 s with 0.5 s of ticks lost inside it: one collision.
    let holed = [(0.0, 0.0, ""), (0.1, 2.0, "a"), (0.2, 3.0, "a"), (0.7, 4.0, "a"), (0.9, 2.0, "a"), (1.0, 0.0, "")];
    assert_eq!(intervals(&holed), [(0.1, 0.9, "a".to_string())]);
    // The same with the ticks in the hole present but without a finite force.
    let unknown = [(0.0, 0.0, ""), (0.1, 2.0, "a"), (0.3, f64::NAN, "a"), (0.5, f64::NAN, "a"), (0.7, 4.0, "a")];
    assert_eq!(intervals(&unknown), [(0.1, 0.7, "a".to_string())]);
    // Unlabelled logs: the same.
    let unlabelled = [(0.1, 2.0, ""), (0.2, 3.0, ""), (0.7, 4.0, "")];
    assert_eq!(intervals(&unlabelled), [(0.1, 0.7, String::new())]);
    // A tick below the threshold in between, or another label after the hole: two collisions.
    let ended = [(0.1, 2.0, "a"), (0.2, 3.0, "a"), (0.4, 0.5, "a"), (0.7, 4.0, "a")];
    assert_eq!(intervals(&ended), [(0.1, 0.2, "a".to_string()), (0.7, 0.7, "a".to_string())]);
    let other = [(0.1, 2.0, "a"), (0.2, 3.0, "a"), (0.7, 4.0, "b")];
    assert_eq!(intervals(&other), [(0.1, 0.2, "a".to_string()), (0.7, 0.7, "b".to_string())]);
}

#[test]
fn quoted_fields_crlf_and_blank_lines_read_like_plain_ones() {
    // The same rows written plainly and in every way a CSV writer may: CRLF line ends, blank
    // lines, quoted numbers, a quoted label holding a comma, a quote and a newline.
    let plain = panda_log(
        &[(0.0, 0.1), (0.0025, 0.2), (0.005, 0.3)],
        ",gt.fx,gt.fy,gt.fz,gt.link,gt.label",
        &[",0,0,0,,stance/a", ",0,3,4,panda_link5,stance/b", ",0,0,0,,stance/c"],
    );
    let m = panda();
    let want = read_all(&tmp("plain.csv", plain.as_bytes()), &m, ReadOptions::default()).expect("plain");
    let mut messy = String::new();
    for (k, line) in plain.lines().enumerate() {
        let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
        if k == 2 {
            fields[1] = format!("\"{}\"", fields[1]);
            let last = fields.len() - 1;
            fields[last] = "\"stance/b, \"\"hit\"\"\nsecond line\"".into();
        }
        messy += &fields.join(",");
        messy += "\r\n";
        if k == 1 {
            messy += "\r\n";
        }
    }
    let got = read_all(&tmp("messy.csv", messy.as_bytes()), &m, ReadOptions::default()).expect("messy");
    assert_eq!(got.len(), 3);
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.t, &g.q, &g.v, &g.tau), (w.t, &w.q, &w.v, &w.tau));
    }
    let gt = got[1].gt.as_ref().expect("gt");
    assert_eq!(gt.label, "stance/b, \"hit\"\nsecond line");
    assert_eq!(gt.link, "panda_link5");
    // Lines are physical lines of the file: header 1, row 2, blank 3, quoted row 4..5, row 6.
    assert_eq!([got[0].line, got[1].line, got[2].line], [2, 4, 6]);
    // A UTF-8 byte order mark before the header (spreadsheet exports), plain and gzip.
    let bom = [b"\xef\xbb\xbf".as_slice(), plain.as_bytes()].concat();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&bom).expect("gzip");
    for (name, bytes) in [("bom.csv", bom.clone()), ("bom.csv.gz", gz.finish().expect("gzip"))] {
        let got = read_all(&tmp(name, &bytes), &m, ReadOptions::default()).expect(name);
        assert_eq!(got.len(), 3, "{name}");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!((g.t, &g.q, &g.v, &g.tau, g.line), (w.t, &w.q, &w.v, &w.tau, w.line), "{name}");
        }
    }
}

/// Every sample of `r` as its debug text (NaN there equals NaN), or the error's message.
fn drain(r: Result<LogReader, bumper_io::LogError>, m: &Model) -> Result<Vec<String>, String> {
    let mut r = r.map_err(|e| e.to_string())?;
    let mut s = r.new_sample(m);
    let mut out = Vec::new();
    while r.next_into(&mut s).map_err(|e| e.to_string())? {
        out.push(format!("{s:?}"));
    }
    Ok(out)
}

#[test]
fn a_log_in_memory_reads_like_the_same_log_streamed() {
    // `LogReader::from_bytes` splits and parses rows where they lie (the whole-file gzip path of
    // `open` uses it); `from_reader` copies each line out of a stream. The same samples, and the
    // same error after the same line, for plain, messy (CRLF, a blank line, quoted fields over
    // two lines), unterminated, dropout, bad-number and ragged logs.
    let m = panda();
    let rows: Vec<(f64, f64)> = (0..40).map(|k| (k as f64 * 0.0025, -0.3 + k as f64 * 0.01)).collect();
    let plain = panda_log(&rows, ",gt.label", &vec![",stance/a"; 40]);
    let mut messy = String::new();
    for (k, line) in plain.lines().enumerate() {
        messy += line;
        messy += if k == 7 { ",\"x\n\"\r\n\r\n" } else { "\r\n" };
    }
    let messy = messy.replacen(",stance/a,\"x\n\"", ",\"stance/a, \"\"b\"\"\nnext line\"", 1);
    let messy = messy.replace(",\"x\n\"", "");
    let unterminated = plain.trim_end().to_string();
    let dropout = plain.replacen(",0.5,", ",,", 3).replacen(",0.5,", ",nan,", 2);
    let bad_number = plain.replacen(",0.5,", ",0.5x,", 30);
    let ragged = plain.replacen("\n0.05,", "\n0.05,1,", 1);
    for (name, text) in [
        ("plain", &plain),
        ("messy", &messy),
        ("unterminated", &unterminated),
        ("dropout", &dropout),
        ("bad number", &bad_number),
        ("ragged", &ragged),
    ] {
        let streamed = drain(
            LogReader::from_reader(
                Box::new(std::io::Cursor::new(text.clone().into_bytes())),
                name,
                &m,
                Default::default(),
            ),
            &m,
        );
        let in_memory = drain(LogReader::from_bytes(text.clone().into_bytes(), name, &m, Default::default()), &m);
        assert!(in_memory == streamed, "{name}: the two readers differ");
        match name {
            "plain" | "messy" | "unterminated" | "dropout" => {
                assert_eq!(in_memory.as_ref().map(Vec::len).map_err(|e| e.len()), Ok(40), "{name}")
            }
            _ => assert!(in_memory.is_err(), "{name}"),
        }
    }
}

/// A xorshift64 generator (deterministic test data).
fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// A decimal as loggers write it: 1..19 digits, a sign a third of the time, the point anywhere,
/// an exponent -30..30 a quarter of the time.
fn random_decimal(next: &mut impl FnMut() -> u64) -> String {
    let digits = 1 + next() % 19;
    let mut s = String::new();
    if next() % 3 == 0 {
        s.push('-');
    }
    let point = next() % (digits + 1);
    for i in 0..digits {
        if i == point && i > 0 {
            s.push('.');
        }
        s.push((b'0' + (next() % 10) as u8) as char);
    }
    if next() % 4 == 0 {
        s += &format!("e{}", (next() % 61) as i64 - 30);
    }
    s
}

#[test]
fn numbers_parse_exactly_like_std() {
    // Every shape a logger writes (and some it does not), against `str::parse::<f64>` bit for bit.
    let mut next = xorshift(0x2545_f491_4f6c_dd1du64);
    let mut fields: Vec<String> = [
        "0",
        "-0",
        "+1",
        "1.",
        ".5",
        "-.5",
        "1e5",
        "1E-5",
        "2.5e+300",
        "1e-320",
        "123456789012345678901234",
        "0.1000000000000000055511151231257827",
        "9007199254740993",
        "4.9e-324",
        "1e23",
        "8.98846567431158e307",
        "00012.5000",
        "-1.6833219e-05",
        "0.99999882",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for _ in 0..200_000 {
        fields.push(random_decimal(&mut next));
    }
    for f in &fields {
        let want: f64 = f.parse().expect("std parses");
        let got = bumper_io::parse_number(f.as_bytes()).expect("parses");
        assert_eq!(got.to_bits(), want.to_bits(), "{f}: {got:e} vs {want:e}");
    }
    for bad in ["1e", "--1", "1.2.3", "e5", "."] {
        assert!(bumper_io::parse_number(bad.as_bytes()).is_none(), "{bad}");
    }
    // Bytes around the eight-byte digit test: non-ASCII (a carry out of 0xFA..0xFF), ':' and '/'
    // next to the digits, runs of exactly 8 and 9 digits.
    for bad in [&b"12\xfa9"[..], b"1\xff", b"\xfa12", b"123:4", b"12/3", b"1234567\xfb8", b"0.1234567:"] {
        assert!(bumper_io::parse_number(bad).is_none(), "{bad:?}");
    }
    for (text, want) in
        [("12345678", 12345678.0), ("123456789", 123456789.0), ("0.12345678", 0.12345678), ("-9.87654321", -9.87654321)]
    {
        assert_eq!(bumper_io::parse_number(text.as_bytes()), Some(want), "{text}");
    }
}

#[test]
fn unselected_column_groups_are_extra_columns() {
    // A dropout in vdes, a word in an F/T column and in a ground-truth point column.
    let text = panda_log(
        &[(0.0, 0.1), (0.0025, 0.2)],
        ",vdes.panda_joint1,ft.fx,ft.fy,ft.fz,ft.mx,ft.my,ft.mz,gt.fx,gt.fy,gt.fz,gt.px,gt.py,gt.pz",
        &[",nan,x,0,0,0,0,0,0,0,5,y,0,0", ",0.3,1,2,3,4,5,6,0,0,0,1,2,3"],
    );
    let p = tmp("unselected.csv", text.as_bytes());
    let m = panda();
    // All groups read: the word is an error, naming its column.
    let e = read_all(&p, &m, ReadOptions::default()).expect_err("a word in ft.fx");
    assert!(e.to_string().contains("column 'ft.fx': \"x\" is not a number"), "{e}");
    let mut r = LogReader::open(&p, &m, ReadOptions::default()).expect("open");
    r.select(Wanted { vdes: false, ft: false, gt_point: false });
    assert!(!r.has_ft());
    let mut s = r.new_sample(&m);
    assert!(!s.has_vdes && s.ft.is_none());
    assert!(r.next_into(&mut s).expect("row 1"));
    // The vdes NaN no longer flags the tick; ground-truth force is still read.
    assert!(!s.flags.nonfinite);
    assert_eq!(s.gt.as_ref().map(|g| g.force), Some([0.0, 0.0, 5.0]));
    assert_eq!(s.gt.as_ref().map(|g| g.point), Some([0.0; 3]));
    assert!(r.next_into(&mut s).expect("row 2"));
    assert!(!r.next_into(&mut s).expect("end"));
    // vdes selected alone: its dropout flags the tick, the F/T word is still ignored.
    let mut r = LogReader::open(&p, &m, ReadOptions::default()).expect("open");
    r.select(Wanted { vdes: true, ft: false, gt_point: false });
    let mut s = r.new_sample(&m);
    assert!(s.has_vdes);
    assert!(r.next_into(&mut s).expect("row 1"));
    assert!(s.flags.nonfinite);
    assert!(r.next_into(&mut s).expect("row 2"));
    assert_eq!(s.vdes[0], 0.3);
}

#[test]
fn fields_parsed_while_splitting_equal_std() {
    // The reader parses plain decimals in the pass that splits the row (eight-byte digit runs
    // that read into the next field and the row's padding); every value must still be std's,
    // bit for bit, wherever the field sits in the row (first, middle, last), and the fields the
    // fast path leaves (NaN spellings, blanks, spaces, long mantissas) go to the general parser.
    let mut next = xorshift(0x9e37_79b9_7f4a_7c15u64);
    let m = panda();
    let joints: Vec<&str> = m.actuated_joint_names().collect();
    let mut header = vec!["t".to_string()];
    for j in &joints {
        header.extend([format!("q.{j}"), format!("v.{j}"), format!("tau.{j}")]);
    }
    let mut text = header.join(",") + "\n";
    let mut want: Vec<Vec<f64>> = Vec::new();
    let specials = ["nan", "", " 1.5", "2.5 ", "-inf", "123456789012345678901234", "1e-320", "00012.5000", "7."];
    for k in 0..3000 {
        let mut fields = vec![format!("{}", k as f64 * 0.0025)];
        for _ in 0..3 * joints.len() {
            let f = if next() % 10 == 0 {
                specials[(next() % specials.len() as u64) as usize].to_string()
            } else {
                random_decimal(&mut next)
            };
            fields.push(f);
        }
        want.push(
            fields
                .iter()
                .map(|f| if f.trim().is_empty() { f64::NAN } else { f.trim().parse().expect("std") })
                .collect(),
        );
        text += &(fields.join(",") + "\n");
    }
    let p = tmp("fused.csv", text.as_bytes());
    let mut r = LogReader::open(&p, &m, ReadOptions::default()).expect("open");
    let mut s = r.new_sample(&m);
    let mut row = 0;
    while r.next_into(&mut s).expect("row") {
        let w = &want[row];
        assert_eq!(s.t.to_bits(), w[0].to_bits(), "row {row}: t");
        for (ji, _) in joints.iter().enumerate() {
            let got = [s.q[ji], s.v[ji], s.tau[ji]];
            for (a, g) in got.iter().enumerate() {
                let x = w[1 + 3 * ji + a];
                assert!(
                    g.to_bits() == x.to_bits() || (g.is_nan() && x.is_nan()),
                    "row {row} joint {ji} field {a}: {g:e} vs {x:e}"
                );
            }
        }
        assert_eq!(s.flags.nonfinite, w.iter().any(|x| !x.is_finite()), "row {row}");
        row += 1;
    }
    assert_eq!(row, want.len());
    // A bad value in the last field of a row is still an error naming its column.
    let bad = panda_log(&[(0.0, 0.1)], "", &[]).trim_end().to_string() + "x\n";
    let e = err_of(&bad, "bad_last.csv", ReadOptions::default());
    assert!(e.contains("line 2, column 'tau.panda_finger_joint2': \"9x\" is not a number"), "{e}");
}
