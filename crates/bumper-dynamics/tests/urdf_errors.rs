//! Bad URDF input: each defect gives an error naming the file, the line and the element/value.

#![allow(clippy::result_large_err)]

use bumper_dynamics::{Model, RootJoint, UrdfError};

fn load(body: &str) -> Result<Model, UrdfError> {
    let text = format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">\n{body}\n</robot>\n");
    Model::from_urdf_str(&text, "bad.urdf", RootJoint::Fixed)
}

const LINKS: &str = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#;

fn joint(kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(r#"<joint name="j" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#)
}

fn msg(r: Result<Model, UrdfError>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_minimal_robot_loads() {
    let m = load(&format!("{LINKS}\n{}", joint("revolute", "a", "b", r#"<axis xyz="0 0 1"/>"#))).expect("ok");
    assert_eq!(m.nv, 1);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}

#[test]
fn malformed_xml() {
    let e = msg(Model::from_urdf_str("<robot name=\"r\">\n<link name=\"a\">\n</robot>", "bad.urdf", RootJoint::Fixed));
    assert!(e.starts_with("bad.urdf:"), "{e}");
    assert!(e.contains("malformed XML"), "{e}");
}

#[test]
fn not_a_robot() {
    let e = msg(Model::from_urdf_str("<sdf/>", "bad.urdf", RootJoint::Fixed));
    assert!(e.contains("<sdf>"), "{e}");
}

#[test]
fn unknown_joint_type() {
    let e = msg(load(&format!("{LINKS}\n{}", joint("planar", "a", "b", ""))));
    assert!(e.contains("bad.urdf:5") && e.contains("\"planar\"") && e.contains("'j'"), "{e}");
}

#[test]
fn missing_parent_link() {
    let e = msg(load(&format!("{LINKS}\n{}", joint("fixed", "nowhere", "b", ""))));
    assert!(e.contains("bad.urdf:5") && e.contains("parent link 'nowhere'"), "{e}");
}

#[test]
fn kinematic_loop() {
    let body = format!(
        "{LINKS}\n<link name=\"c\"/>\n{}\n{}\n{}",
        r#"<joint name="j1" type="fixed"><parent link="b"/><child link="c"/></joint>"#,
        r#"<joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>"#,
        r#"<joint name="j3" type="fixed"><parent link="a"/><child link="a"/></joint>"#
    );
    let e = msg(load(&body));
    assert!(e.contains("loop"), "{e}");
    // A cycle detached from the root: a -> (nothing), b <-> c.
    let body = format!(
        "{LINKS}\n<link name=\"c\"/>\n{}\n{}",
        r#"<joint name="j1" type="fixed"><parent link="b"/><child link="c"/></joint>"#,
        r#"<joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>"#
    );
    let e = msg(load(&body));
    assert!(e.contains("loop") && e.contains("bad.urdf:"), "{e}");
}

#[test]
fn two_parents() {
    let body = format!(
        "{LINKS}\n<link name=\"c\"/>\n{}\n{}",
        r#"<joint name="j1" type="fixed"><parent link="a"/><child link="c"/></joint>"#,
        r#"<joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>"#
    );
    let e = msg(load(&body));
    assert!(e.contains("'c' is the child of two joints"), "{e}");
}

#[test]
fn negative_and_zero_mass() {
    let e = msg(load(
        r#"<link name="a"><inertial><mass value="-1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#,
    ));
    assert!(e.contains("bad.urdf:3") && e.contains("mass -1"), "{e}");
    let e = msg(load(
        r#"<link name="a"><inertial><mass value="0"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#,
    ));
    assert!(e.contains("mass 0"), "{e}");
    // Zero mass with zero inertia is the URDF idiom for a frame-only link (the Panda uses it).
    let ok = load(&format!(
        "{LINKS}\n<link name=\"f\"><inertial><mass value=\"0\"/><inertia ixx=\"0\" iyy=\"0\" izz=\"0\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n{}\n{}",
        joint("revolute", "a", "b", r#"<axis xyz="1 0 0"/>"#),
        r#"<joint name="jf" type="fixed"><parent link="b"/><child link="f"/></joint>"#
    ));
    assert!(ok.is_ok());
}

#[test]
fn indefinite_inertia_is_an_error_semidefinite_a_warning() {
    let e = msg(load(
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="-1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#,
    ));
    assert!(e.contains("not positive") && e.contains("iyy=-1"), "{e}");
    let m = load(&format!(
        "{}\n<link name=\"b\"><inertial><mass value=\"1e-6\"/><inertia ixx=\"1e-6\" iyy=\"1e-6\" izz=\"1e-6\" ixy=\"1e-6\" ixz=\"1e-6\" iyz=\"1e-6\"/></inertial></link>\n{}",
        r#"<link name="a"/>"#,
        joint("revolute", "a", "b", r#"<axis xyz="1 0 0"/>"#)
    ))
    .expect("dummy inertia loads");
    assert!(m.warnings.iter().any(|w| w.contains("'b'") && w.contains("not positive definite")), "{:?}", m.warnings);
}

#[test]
fn bundled_anymal_loads_with_a_warning_for_the_dummy_base_inertia() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/anymal_kinova/anymal-kinova.urdf");
    let m = Model::from_urdf_file(path, RootJoint::Floating).expect("anymal loads");
    assert!(m.warnings.iter().any(|w| w.contains("link 'base'")), "{:?}", m.warnings);
}

#[test]
fn missing_or_zero_axis() {
    let e = msg(load(&format!("{LINKS}\n{}", joint("revolute", "a", "b", ""))));
    assert!(e.contains("bad.urdf:5") && e.contains("no <axis>"), "{e}");
    let e = msg(load(&format!("{LINKS}\n{}", joint("prismatic", "a", "b", r#"<axis xyz="0 0 0"/>"#))));
    assert!(e.contains("zero axis"), "{e}");
    let m = load(&format!("{LINKS}\n{}", joint("continuous", "a", "b", r#"<axis xyz="0 0 2"/>"#))).expect("normalised");
    assert!(m.warnings.iter().any(|w| w.contains("normalised")));
}

#[test]
fn non_finite_and_malformed_numbers() {
    for bad in ["nan", "inf", "1e999", "abc", "1 2"] {
        let e = msg(load(&format!(
            r#"<link name="a"><inertial><mass value="{bad}"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )));
        assert!(e.contains(&format!("value=\"{bad}\"")) && e.contains("bad.urdf:3"), "{e}");
    }
    let e = msg(load(&format!("{LINKS}\n{}", joint("fixed", "a", "b", r#"<origin xyz="0 NaN 0"/>"#))));
    assert!(e.contains("xyz=\"0 NaN 0\"") && e.contains("3 finite numbers"), "{e}");
    let e = msg(load(&format!("{LINKS}\n{}", joint("fixed", "a", "b", r#"<origin xyz="0 0"/>"#))));
    assert!(e.contains("xyz=\"0 0\""), "{e}");
}

#[test]
fn duplicates_and_roots() {
    let e = msg(load(&format!("{LINKS}\n<link name=\"a\"/>")));
    assert!(e.contains("duplicate link name 'a'") && e.contains("bad.urdf:5"), "{e}");
    let e = msg(load(LINKS));
    assert!(e.contains("2 root links (a, b)"), "{e}");
    let e = msg(load(""));
    assert!(e.contains("no <link>"), "{e}");
    let e = msg(load(r#"<link name="a"/>"#));
    assert!(e.contains("no degree of freedom"), "{e}");
    let e = msg(load(&format!("{LINKS}\n{}\n{}", joint("fixed", "a", "b", ""), joint("fixed", "a", "b", ""))));
    assert!(e.contains("duplicate joint name 'j'"), "{e}");
}

#[test]
fn missing_attributes_and_elements() {
    let e = msg(load(r#"<link/>"#));
    assert!(e.contains("no attribute 'name'"), "{e}");
    let e = msg(load(
        r#"<link name="a"><inertial><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>"#,
    ));
    assert!(e.contains("no <mass>"), "{e}");
    let e = msg(load(
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0"/></inertial></link>"#,
    ));
    assert!(e.contains("'iyz'"), "{e}");
    let e = msg(load(&format!("{LINKS}\n<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/></joint>")));
    assert!(e.contains("no <child>"), "{e}");
    let e = msg(Model::from_urdf_file("/nonexistent/robot.urdf", RootJoint::Fixed));
    assert!(e.contains("/nonexistent/robot.urdf"), "{e}");
}
