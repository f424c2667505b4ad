//! Test support: a log in bumper's format rewritten the way another recorder might write it,
//! and the `[log]` section that reads it back (docs/log-format.md, *Other logs*). Shared by the
//! reader's tests (crates/bumper-io/tests/other_logs.rs) and the CLI's (tests/cli_model.rs).
//!
//! The rewrite: time as integer nanoseconds in `stamp_ns`; joints under lower-case names as
//! `{joint}/position`, `/velocity`, `/effort`, `/velocity_cmd`; contacts as `{frame}_contact`;
//! the quaternion as `orientation.*`; both base velocities in the **world** frame, rotated with
//! nalgebra's `UnitQuaternion` (not the reader's code); the F/T wrench as `wrench.*`; the mode
//! as `controller_mode`; an extra `dummy/position` column the joint template must not claim;
//! and every column in reverse order.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The `[log]` section that reads what [`rewrite`] writes.
pub const LOG_SECTION: &str = r#"
[log]
time = "stamp_ns"
time_scale = 1e-9
joint_position = "{joint}/position"
joint_velocity = "{joint}/velocity"
joint_torque = "{joint}/effort"
joint_velocity_desired = "{joint}/velocity_cmd"
contact = "{frame}_contact"
mode = "controller_mode"
base_position = ["position.x", "position.y", "position.z"]
base_orientation = ["orientation.x", "orientation.y", "orientation.z", "orientation.w"]
base_linear_velocity = ["twist.linear.x", "twist.linear.y", "twist.linear.z"]
base_angular_velocity = ["twist.angular.x", "twist.angular.y", "twist.angular.z"]
base_velocity_frame = "world"
ft_force = ["wrench.force.x", "wrench.force.y", "wrench.force.z"]
ft_moment = ["wrench.torque.x", "wrench.torque.y", "wrench.torque.z"]
"#;

/// `[log.joint_names]` for `joints` (URDF names): each one's lower-case name.
pub fn joint_names_section(joints: &[&str]) -> String {
    let mut s = String::from("\n[log.joint_names]\n");
    for j in joints {
        s += &format!("{j} = \"{}\"\n", j.to_lowercase());
    }
    s
}

fn rename(c: &str) -> String {
    for (from, to) in [("q.", "/position"), ("v.", "/velocity"), ("tau.", "/effort"), ("vdes.", "/velocity_cmd")] {
        if let Some(j) = c.strip_prefix(from) {
            return format!("{}{to}", j.to_lowercase());
        }
    }
    if let Some(f) = c.strip_prefix("contact.") {
        return format!("{f}_contact");
    }
    match c {
        "t" => "stamp_ns".into(),
        "mode" => "controller_mode".into(),
        _ => {
            let map = [
                ("base.p", "position."),
                ("base.q", "orientation."),
                ("base.v", "twist.linear."),
                ("base.w", "twist.angular."),
                ("ft.f", "wrench.force."),
                ("ft.m", "wrench.torque."),
            ];
            for (from, to) in map {
                if let Some(a) = c.strip_prefix(from) {
                    return format!("{to}{a}");
                }
            }
            c.into()
        }
    }
}

/// `text` (a plain CSV log in bumper's format, no quoted fields) in the foreign shape.
pub fn rewrite(text: &str) -> String {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n);
    let quat = ["base.qx", "base.qy", "base.qz", "base.qw"].map(|n| col(n).expect("quaternion"));
    let vel = [["base.vx", "base.vy", "base.vz"], ["base.wx", "base.wy", "base.wz"]]
        .map(|g| g.map(|n| col(n).expect("base velocity")));
    let t = col("t").expect("t");
    let mut names: Vec<String> = header.iter().map(|c| rename(c)).collect();
    names.push("dummy/position".into());
    names.reverse();
    let mut out = names.join(",") + "\n";
    for line in lines {
        let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
        let num = |f: &[String], i: usize| f[i].parse::<f64>().expect("number");
        let q = quat.map(|i| num(&f, i));
        let r = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
        for g in vel {
            let w = r * Vector3::new(num(&f, g[0]), num(&f, g[1]), num(&f, g[2]));
            for (k, &i) in g.iter().enumerate() {
                f[i] = format!("{:e}", w[k]);
            }
        }
        f[t] = format!("{}", (num(&f, t) * 1e9).round() as i64);
        f.push("7".into());
        f.reverse();
        out += &(f.join(",") + "\n");
    }
    out
}
