//! `bumper config init --urdf R`: a configuration proposed from a URDF's structure, for the user
//! to review.
//!
//! The rules (each decision is reported as a note at the top of the proposed file):
//! - **Base**: the URDF root link (a hypothesis "base" when the root floats).
//! - **Legs**: chains ending in foot links — link frames whose name contains `foot` or `toe`
//!   (case-insensitive), one per chain; when no link is named so on a floating robot, the link
//!   frames of terminal bodies lowest in the neutral configuration (within 3 cm).
//! - **Arm**: among frames not on a leg, the one carried by the most joints that are not leg
//!   joints, preferring end-effector names (`end_effector`, `tcp`, `ee`, `tool`, `hand`,
//!   `flange`, `gripper`; never `finger`) within two joints of the longest chain. Its supporting
//!   joints that are not leg joints form the "arm" isolation group.
//! - Gains per role are the thesis's (Table D-6); thresholds are the thesis's values and the
//!   isolation thresholds 1 N·m per joint — both robot-specific: tune them (`bumper tune`).

use crate::config::{ConfigFile, GroupSection, HypothesisSection};
use bumper_dynamics::{Data, FrameKind, Model, RootJoint, forward_kinematics, frame_placement};

/// A proposed configuration and the reasons for it.
#[derive(Clone, Debug)]
pub struct Proposal {
    /// The configuration.
    pub file: ConfigFile,
    /// One line per decision (printed as comments above the file).
    pub notes: Vec<String>,
}

impl Proposal {
    /// The proposal as commented TOML.
    pub fn to_toml(&self) -> String {
        let mut out = String::from("# Proposed by `bumper config init` from the URDF structure. REVIEW before use:\n");
        for n in &self.notes {
            out.push_str("#  - ");
            out.push_str(n);
            out.push('\n');
        }
        out.push('\n');
        out.push_str(&self.file.to_commented_toml());
        out
    }
}

/// Movable 1-DoF joints supporting joint `j` (j itself included), leaf first.
fn chain(model: &Model, mut j: usize) -> Vec<usize> {
    let mut c = Vec::new();
    while j > 0 {
        if model.joints[j].nv == 1 {
            c.push(j);
        }
        j = model.joints[j].parent;
    }
    c
}

const EE_WORDS: [&str; 8] = ["end_effector", "tcp", "_ee", "ee_", "tool", "hand", "flange", "gripper"];

/// Proposes a configuration for `model` at sampling time `ts` (s).
pub fn propose(model: &Model, ts: f64) -> Proposal {
    let mut notes = Vec::new();
    let floating = model.root == RootJoint::Floating;
    let terminal: Vec<bool> =
        (0..model.joints.len()).map(|j| j > 0 && !model.joints.iter().any(|k| k.parent == j)).collect();
    // Feet.
    let mut feet: Vec<usize> = Vec::new();
    let mut foot_joints: Vec<usize> = Vec::new();
    for (i, f) in model.frames.iter().enumerate() {
        let n = f.name.to_ascii_lowercase();
        if f.kind == FrameKind::Link
            && (n.contains("foot") || n.contains("toe"))
            && chain(model, f.parent_joint).len() >= 2
            && !foot_joints.contains(&f.parent_joint)
        {
            feet.push(i);
            foot_joints.push(f.parent_joint);
        }
    }
    if feet.is_empty() && floating {
        let mut data = Data::new(model);
        if forward_kinematics(model, &mut data, &model.neutral()).is_ok() {
            let z: Vec<(usize, f64)> = model
                .frames
                .iter()
                .enumerate()
                .filter(|(_, f)| f.kind == FrameKind::Link && terminal[f.parent_joint])
                .map(|(i, _)| (i, frame_placement(model, &data, i).trans.z))
                .collect();
            let zmin = z.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            for (i, zi) in z {
                let pj = model.frames[i].parent_joint;
                if zi <= zmin + 0.03 && chain(model, pj).len() >= 2 && !foot_joints.contains(&pj) {
                    feet.push(i);
                    foot_joints.push(pj);
                }
            }
            if !feet.is_empty() {
                notes.push(
                    "no link is named *foot*/*toe*: feet are the lowest terminal links in the neutral pose".into(),
                );
            }
        }
    }
    let leg_joints: Vec<usize> = foot_joints.iter().flat_map(|&j| chain(model, j)).collect();
    let foot_names: Vec<String> = feet.iter().map(|&i| model.frames[i].name.clone()).collect();
    if foot_names.is_empty() {
        notes.push("no feet found: no ground contacts in the wrench estimate".into());
    } else {
        notes.push(format!("feet (point contacts): {}", foot_names.join(", ")));
    }
    // Arm tip.
    let arm_len =
        |f: usize| chain(model, model.frames[f].parent_joint).iter().filter(|j| !leg_joints.contains(j)).count();
    let longest = (0..model.frames.len()).map(arm_len).max().unwrap_or(0);
    let named = (0..model.frames.len())
        .filter(|&i| {
            let n = model.frames[i].name.to_ascii_lowercase();
            EE_WORDS.iter().any(|w| n.contains(w)) && !n.contains("finger") && arm_len(i) + 2 >= longest
        })
        .max_by_key(|&i| (arm_len(i), usize::MAX - i));
    let tip = if longest == 0 {
        None
    } else {
        named.or_else(|| {
            (0..model.frames.len())
                .filter(|&i| model.frames[i].kind == FrameKind::Link)
                .max_by_key(|&i| (arm_len(i), usize::MAX - i))
        })
    };
    let arm_joints: Vec<String> = match tip {
        Some(t) => {
            let mut c: Vec<usize> = chain(model, model.frames[t].parent_joint);
            c.retain(|j| !leg_joints.contains(j));
            c.reverse();
            c.iter().map(|&j| model.joints[j].name.clone()).collect()
        }
        None => Vec::new(),
    };
    let arm_tip = tip.map(|t| model.frames[t].name.clone()).unwrap_or_default();
    match tip {
        Some(_) => notes.push(format!("arm tip: {arm_tip}; arm joints: {}", arm_joints.join(", "))),
        None => notes.push("no arm found (every joint is on a leg)".into()),
    }
    let mut file = ConfigFile::anymal_kinova();
    file.robot.ts = ts;
    file.robot.feet = foot_names;
    file.robot.arm_tip = arm_tip.clone();
    file.hypothesis.clear();
    if tip.is_some() {
        file.hypothesis.push(HypothesisSection { name: "arm".into(), frame: arm_tip, detect: true });
    }
    if floating || tip.is_none() {
        file.hypothesis.push(HypothesisSection { name: "base".into(), frame: model.root_link.clone(), detect: true });
        notes.push(format!("base: the root link '{}'", model.root_link));
    }
    file.isolation.group.clear();
    if floating && tip.is_some() {
        file.isolation.default_group = "base".into();
        file.isolation.group.push(GroupSection {
            name: "arm".into(),
            thresholds: vec![1.0; arm_joints.len()],
            joints: arm_joints,
            links: Vec::new(),
        });
        notes.push("isolation: arm joints respond -> arm, else base; thresholds 1 N m per joint (tune them)".into());
    } else {
        file.isolation.default_group = file.hypothesis[0].name.clone();
    }
    notes.push(format!("sampling time T_s = {ts} s (must match the logs)"));
    notes.push(
        "gains are the thesis's per role; detection thresholds are the thesis's (robot-specific: run `bumper tune`)"
            .into(),
    );
    Proposal { file, notes }
}
