//! Robots bundled in the binary, and resolution of a `--urdf` argument to a model.

use bumper_dynamics::{Model, RootJoint, UrdfError};
use std::path::Path;

/// A robot description shipped inside bumper (see robots/README.md for provenance and licenses).
#[derive(Clone, Copy, Debug)]
pub struct BundledRobot {
    /// Name used on the command line (`builtin:NAME`).
    pub name: &'static str,
    /// URDF text.
    pub urdf: &'static str,
    /// Path of the file in the repository.
    pub path: &'static str,
    /// How its root is attached.
    pub root: RootJoint,
    /// One line for humans.
    pub description: &'static str,
}

/// The bundled robots; the first is the default.
pub const BUNDLED: [BundledRobot; 2] = [
    BundledRobot {
        name: "anymal-kinova",
        urdf: include_str!("../../../robots/anymal_kinova/anymal-kinova.urdf"),
        path: "robots/anymal_kinova/anymal-kinova.urdf",
        root: RootJoint::Floating,
        description: "ANYmal B quadruped + Kinova Jaco2 6-DoF arm, floating base, 24 DoF (BSD-3-Clause)",
    },
    BundledRobot {
        name: "panda",
        urdf: include_str!("../../../robots/panda/panda.urdf"),
        path: "robots/panda/panda.urdf",
        root: RootJoint::Fixed,
        description: "Franka Emika Panda arm with gripper, fixed base, 9 DoF (Apache-2.0)",
    },
];

/// Where a model came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RobotSource {
    /// A bundled robot.
    Bundled(&'static str),
    /// A URDF file.
    File(String),
}

/// Loads the robot named by a `--urdf` argument: a URDF path, or `builtin:NAME` for a bundled
/// robot. `floating` asks for a floating base; a bundled robot also uses its own default
/// (anymal-kinova is floating). Loader warnings are in `model.warnings`.
pub fn load_robot(arg: &str, floating: bool) -> Result<(Model, RobotSource), UrdfError> {
    if let Some(name) = arg.strip_prefix("builtin:") {
        let Some(b) = BUNDLED.iter().find(|b| b.name == name) else {
            let names: Vec<&str> = BUNDLED.iter().map(|b| b.name).collect();
            return Err(UrdfError::Io {
                file: arg.to_string(),
                message: format!("no bundled robot '{name}' (bundled: {})", names.join(", ")),
            });
        };
        let root = if floating { RootJoint::Floating } else { b.root };
        let model = Model::from_urdf_str(b.urdf, b.path, root)?;
        return Ok((model, RobotSource::Bundled(b.name)));
    }
    let root = if floating { RootJoint::Floating } else { RootJoint::Fixed };
    let model = Model::from_urdf_file(Path::new(arg), root)?;
    Ok((model, RobotSource::File(arg.to_string())))
}
