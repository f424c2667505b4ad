//! Error types of the dynamics crate.

use thiserror::Error;

/// Where in a URDF file something was found: the file (or source name) and 1-based line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// File path or source name given to the loader.
    pub file: String,
    /// 1-based line number (0 when unknown).
    pub line: u32,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file, self.line)
    }
}

/// A URDF file could not be turned into a [`crate::Model`].
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{file}: cannot read URDF: {message}")]
    Io {
        /// File path.
        file: String,
        /// OS error text.
        message: String,
    },
    /// Not well-formed XML.
    #[error("{at}: malformed XML: {message}")]
    Xml {
        /// Where.
        at: Location,
        /// Parser message.
        message: String,
    },
    /// The root element is not `<robot>`.
    #[error("{at}: root element is <{found}>, expected <robot>")]
    NotARobot {
        /// Where.
        at: Location,
        /// Element found.
        found: String,
    },
    /// A required attribute is missing.
    #[error("{at}: <{element}> '{name}' has no attribute '{attribute}'")]
    MissingAttribute {
        /// Where.
        at: Location,
        /// Element tag.
        element: String,
        /// Name of the enclosing link/joint ('' if none).
        name: String,
        /// Attribute expected.
        attribute: String,
    },
    /// A required child element is missing.
    #[error("{at}: <{element}> '{name}' has no <{child}> element")]
    MissingElement {
        /// Where.
        at: Location,
        /// Element tag.
        element: String,
        /// Name of the link/joint.
        name: String,
        /// Child element expected.
        child: String,
    },
    /// A number could not be parsed, or has the wrong count, or is not finite.
    #[error("{at}: <{element}> of '{name}': attribute {attribute}=\"{value}\" is not {expected}")]
    BadNumber {
        /// Where.
        at: Location,
        /// Element tag.
        element: String,
        /// Name of the link/joint.
        name: String,
        /// Attribute.
        attribute: String,
        /// Text found.
        value: String,
        /// What was expected ("a finite number", "3 finite numbers").
        expected: String,
    },
    /// A joint type bumper does not support.
    #[error("{at}: joint '{joint}' has type \"{found}\"; supported: revolute, continuous, prismatic, fixed")]
    UnknownJointType {
        /// Where.
        at: Location,
        /// Joint name.
        joint: String,
        /// Type found.
        found: String,
    },
    /// Two links or two joints with the same name.
    #[error("{at}: duplicate {kind} name '{name}'")]
    Duplicate {
        /// Where.
        at: Location,
        /// "link" or "joint".
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A joint names a parent or child link that does not exist.
    #[error("{at}: joint '{joint}' names {role} link '{link}', which is not defined")]
    UnknownLink {
        /// Where.
        at: Location,
        /// Joint name.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// Link name.
        link: String,
    },
    /// A link is the child of two joints.
    #[error("{at}: link '{link}' is the child of two joints ('{first}' and '{second}'): URDF must be a tree")]
    MultipleParents {
        /// Where (the second joint).
        at: Location,
        /// Link name.
        link: String,
        /// First joint.
        first: String,
        /// Second joint.
        second: String,
    },
    /// The kinematic graph has a cycle.
    #[error("{at}: kinematic loop through link '{link}': URDF must be a tree")]
    Loop {
        /// Where.
        at: Location,
        /// A link on the loop.
        link: String,
    },
    /// No root link, or several disconnected roots.
    #[error("{file}: {message}")]
    Root {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A mass that is negative, or zero while the rotational inertia is not.
    #[error("{at}: link '{link}' has mass {value} kg; {reason}")]
    InvalidMass {
        /// Where.
        at: Location,
        /// Link.
        link: String,
        /// Mass found.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A rotational inertia that is indefinite (a clearly negative eigenvalue).
    #[error(
        "{at}: link '{link}' has an inertia that is not positive (semi-)definite: smallest eigenvalue {min_eigenvalue:e} kg m^2 ({entries})"
    )]
    InertiaNotPositive {
        /// Where.
        at: Location,
        /// Link.
        link: String,
        /// Smallest eigenvalue found (kg·m²).
        min_eigenvalue: f64,
        /// The six entries as written, `ixx=.. iyy=.. izz=.. ixy=.. ixz=.. iyz=..`.
        entries: String,
    },
    /// A movable joint without a usable axis.
    #[error("{at}: joint '{joint}' ({kind}) {problem}")]
    BadAxis {
        /// Where.
        at: Location,
        /// Joint.
        joint: String,
        /// Joint type.
        kind: String,
        /// What is wrong.
        problem: String,
    },
    /// A floating base was asked for but the root link is the child of a joint... (never), or the
    /// tree has no movable joint and no floating base.
    #[error("{file}: {message}")]
    Structure {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
}

/// A dynamics call was given arguments of the wrong size, or a name that the model lacks.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A vector has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    SizeMismatch {
        /// Which argument ("q", "v", "a", "out").
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// The `Data` was made for another model.
    #[error("Data was built for a model with nv = {found}, this model has nv = {expected}")]
    DataMismatch {
        /// Model nv.
        expected: usize,
        /// Data nv.
        found: usize,
    },
    /// Unknown frame name.
    #[error("unknown frame '{0}'")]
    UnknownFrame(String),
    /// Unknown joint name.
    #[error("unknown joint '{0}'")]
    UnknownJoint(String),
}
