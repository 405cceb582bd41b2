//! URDF files: reading the chain between two links into a [`FrameChain`](crate::kinematics::frames::FrameChain), and writing one back.
//!
//! Only the kinematic part of URDF matters here: `<robot>`, its `<link name>`s and its
//! `<joint>`s with `name`, `type`, `<parent link>`, `<child link>`, `<origin xyz rpy>` (or
//! `quat_xyzw` from URDF 1.1 on), `<axis xyz>`, `<limit lower upper>` and `<mimic>`. Geometry,
//! inertia, transmissions and the rest are not read, so a file is not refused for them.
//!
//! The chain is the path of joints from `base_link` down to `tip_link`. Fixed joints on it become
//! part of the geometry (and carry error sources); revolute, continuous and prismatic joints move.
//! Xacro is not expanded: a `.xacro` file, or one using the xacro namespace, is refused with the
//! command that expands it.
//!
//! Every mistake is a [`UrdfError`] naming the file, the line and column, and the element.
//! Parsing is done with `roxmltree`, which keeps text positions; `urdf-rs` was considered but
//! loses the positions, does not say which joint an error is in, reads a revolute joint without
//! `<limit>` as limited to [0, 0], and refuses files over parts (inertia, geometry) that do not
//! concern kinematics.

mod read;
mod write;

pub use read::{parse_urdf, read_urdf};
pub use write::{UrdfText, to_urdf};

use crate::error::Location;
use std::fmt;
use std::path::PathBuf;

/// A URDF file that cannot be read as a chain: where, in which element, and why.
///
/// Displays as `file:line:column: element: message`, leaving out what is unknown:
/// `robot.urdf:41:7: joint "elbow": <axis xyz="0 0 0">: the axis is zero; a moving joint needs a
/// direction`.
#[derive(Debug)]
pub struct UrdfError {
    /// The file name as given by the caller.
    pub file: String,
    /// Where in the file, if known.
    pub location: Option<Location>,
    /// The element, e.g. `joint "elbow"` or `joint "elbow": <origin xyz="1 2">`, if known.
    pub element: Option<String>,
    /// What is wrong (boxed: errors travel up many frames, and the common path should not pay
    /// for their size).
    pub kind: Box<UrdfErrorKind>,
}

/// What is wrong with a URDF file.
#[derive(Debug, thiserror::Error)]
pub enum UrdfErrorKind {
    /// The file could not be read.
    #[error("cannot read the file: {}", crate::error::io_reason(.0))]
    Io(std::io::Error),
    /// The file is not UTF-8 text (the byte at the error's position).
    #[error("{}", crate::error::invalid_utf8_message(*.0, "a URDF file"))]
    NotUtf8(u8),
    /// The file is xacro, which must be expanded first.
    #[error(
        "this is a xacro file ({reason}); tolalloc reads plain URDF: expand it first, e.g. \
         `xacro {file} > robot.urdf` (ROS's xacro package)"
    )]
    Xacro {
        /// How it was recognised.
        reason: String,
        /// The file, for the command.
        file: String,
    },
    /// Not well-formed XML.
    #[error("not well-formed XML: {0}")]
    Xml(String),
    /// The root element is not `<robot>`.
    #[error("the root element is <{0}>, not <robot>")]
    NotARobot(String),
    /// A URDF version this reader does not know.
    #[error("URDF version \"{0}\" is not supported (1.0, 1.1 and 1.2 are)")]
    Version(String),
    /// A required attribute or child element is absent.
    #[error("missing {0}")]
    Missing(String),
    /// Two links or two joints share a name.
    #[error("a second {what} named \"{name}\"")]
    Duplicate {
        /// `link` or `joint`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A link name that no `<link>` defines.
    #[error("no link named \"{name}\" in the file{}", known_links(.known))]
    UnknownLink {
        /// The name asked for.
        name: String,
        /// Some of the links the file does define (empty where the element says enough).
        known: Vec<String>,
    },
    /// A link that is the child of two joints: the links do not form a tree.
    #[error(
        "link \"{link}\" is the child of both joint \"{first}\" and joint \"{second}\": not a tree"
    )]
    NotATree {
        /// The link.
        link: String,
        /// One parent joint.
        first: String,
        /// The other.
        second: String,
    },
    /// Joints whose parent links lead round in a circle.
    #[error("the joints above link \"{0}\" form a cycle")]
    Cycle(String),
    /// The tip is not below the base.
    #[error("{0}")]
    NoPath(String),
    /// A joint type that a serial chain cannot hold, or an unknown one.
    #[error(
        "joint type \"{0}\" cannot be part of a serial chain of one-axis joints (revolute, \
         continuous, prismatic and fixed can)"
    )]
    UnsupportedJoint(String),
    /// A mimic joint on the chain.
    #[error(
        "joint mimics joint \"{0}\": its value is not independent, which the error model \
         cannot express; remove <mimic> or end the chain before it"
    )]
    Mimic(String),
    /// A number list that does not parse or has the wrong length.
    #[error("expected {expected}, found \"{found}\"{}", xacro_hint(.found))]
    BadNumber {
        /// What was expected, e.g. `three numbers`.
        expected: &'static str,
        /// The text found.
        found: String,
    },
    /// A number that is NaN or infinite.
    #[error("\"{0}\" is not a finite number")]
    NonFinite(String),
    /// A moving joint whose axis is zero.
    #[error("the axis is zero; a moving joint needs a direction")]
    ZeroAxis,
    /// Both `rpy` and `quat_xyzw`, or `quat_xyzw` before URDF 1.1.
    #[error("{0}")]
    Orientation(String),
    /// `lower > upper`.
    #[error("lower limit {lower} is above upper limit {upper}")]
    Limits {
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// `base_link` and `tip_link` are the same link.
    #[error("base_link and tip_link are both \"{0}\": the chain has no joint")]
    EmptyChain(String),
}

fn known_links(known: &[String]) -> String {
    if known.is_empty() {
        String::new()
    } else {
        format!(" (it has {})", known.join(", "))
    }
}

fn xacro_hint(found: &str) -> &'static str {
    if found.contains("${") || found.contains("$(") {
        " (an unexpanded xacro expression: expand the file with xacro first)"
    } else {
        ""
    }
}

impl UrdfError {
    /// The 1-based line, if known.
    pub fn line(&self) -> Option<usize> {
        self.location.map(|l| l.line)
    }

    /// The 1-based column (in characters), if known.
    pub fn column(&self) -> Option<usize> {
        self.location.map(|l| l.column)
    }
}

impl fmt::Display for UrdfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::error::write_location(f, &self.file, self.location, self.element.as_deref())?;
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for UrdfError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &*self.kind {
            UrdfErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// A URDF error as the crate's error: an unreadable file is [`crate::Error::Io`], anything else
/// bad input ([`crate::Error::Input`], with the element as the key), so the command line gives
/// it exit code 2 like any problem-file mistake.
impl From<UrdfError> for crate::error::Error {
    fn from(e: UrdfError) -> crate::error::Error {
        match *e.kind {
            UrdfErrorKind::Io(source) => crate::error::Error::Io {
                path: PathBuf::from(e.file),
                reason: source,
            },
            kind => crate::error::Error::Input(crate::error::InputError {
                file: e.file,
                location: e.location,
                key: e.element,
                message: kind.to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests;
