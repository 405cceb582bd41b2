//! The linearised error model: error sources, influence matrices and the parameter Jacobian.
//!
//! Every geometric parameter of a chain is an error source: per link α, a, d and θ (for a revolute
//! joint θ is the zero offset of the joint variable, for a prismatic joint d is), and the tool
//! offset x, y, z. The joint resolution of each joint (Δθ of a revolute joint, Δd of a prismatic
//! one) is one more source per joint: it enters the kinematics exactly as the joint's offset does,
//! but it varies from move to move, so repeatability is computed from these sources alone
//! (section 3.4 of Shiakolas, Conrad & Yih).
//!
//! Source order, used by every vector and Jacobian column in the crate, for a chain of `n` joints:
//! link `j` (0-based) owns indices `4j..4j+4` as `[α, a, d, θ]`, the tool offset owns
//! `4n..4n+3` as `[x, y, z]`, and joint resolution `j` is `4n + 3 + j`.

pub mod frames;
pub mod identifiability;
mod influence;
mod jacobian;
pub(crate) mod lanes;
mod robot;

pub use influence::influence_matrix;
pub use jacobian::{JacobianWorkspace, parameter_jacobian, parameter_jacobian_into};
pub use robot::Robot;

use crate::kinematics::{Chain, Convention, JointKind};
use crate::units::Dimension;
use serde::Deserialize;

/// One of the four DH parameters of a link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DhParam {
    /// Twist α.
    Alpha,
    /// Length a.
    A,
    /// Offset d.
    D,
    /// Angle θ.
    Theta,
}

impl DhParam {
    /// The four in source order.
    pub const ALL: [DhParam; 4] = [DhParam::Alpha, DhParam::A, DhParam::D, DhParam::Theta];
}

/// What a source perturbs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SourceKind {
    /// A DH parameter of link `link` (0-based).
    Link {
        /// 0-based link index.
        link: usize,
        /// Which parameter.
        param: DhParam,
    },
    /// The tool offset along flange axis `axis` (0 = x, 1 = y, 2 = z).
    Tool {
        /// 0 = x, 1 = y, 2 = z.
        axis: usize,
    },
    /// The resolution of joint `joint` (0-based).
    JointResolution {
        /// 0-based joint index.
        joint: usize,
    },
    /// A component of joint `joint` (index into [`crate::kinematics::frames::FrameChain::joints`],
    /// fixed joints included) of a frame chain: an origin translation or rotation, or the zero
    /// offset of a moving joint (see [`frames`]). A frame chain's resolutions are
    /// [`SourceKind::JointResolution`], numbered by moving joint.
    Frame {
        /// Index into the chain's joints.
        joint: usize,
        /// Which component.
        component: frames::Component,
    },
    /// Parameter `index` (0-based, file order) of a linear sensitivity model.
    Parameter {
        /// 0-based parameter index.
        index: usize,
    },
}

/// The group a source belongs to, as named in reports and in degree-of-influence tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Group {
    /// Link offsets d.
    D,
    /// Link lengths a.
    A,
    /// Link twists α.
    Alpha,
    /// Joint angles θ (for revolute joints: the zero offset).
    Theta,
    /// Tool offset x, y, z.
    Tool,
    /// Joint resolution (the dynamic source).
    Joint,
    /// A named parameter of a linear sensitivity model.
    Parameter,
    /// Origin translations `x, y, z` of a frame chain's joints.
    Translation,
    /// Origin rotations `rx, ry, rz` of a frame chain's joints.
    Rotation,
    /// Zero offsets of a frame chain's moving joints.
    Offset,
}

impl Group {
    /// The static groups of the DH table, in the paper's Table 3 order.
    pub const DH_STATIC: [Group; 3] = [Group::D, Group::A, Group::Alpha];
    /// Every static group.
    pub const STATIC: [Group; 5] = [Group::D, Group::A, Group::Alpha, Group::Theta, Group::Tool];
    /// The static groups of a frame chain's origins, combined in degree-of-influence tables.
    pub const FRAME_ORIGIN: [Group; 2] = [Group::Translation, Group::Rotation];
    /// Every static group of a frame chain.
    pub const FRAME_STATIC: [Group; 4] = [
        Group::Translation,
        Group::Rotation,
        Group::Offset,
        Group::Tool,
    ];

    /// The name used in files and reports.
    pub fn name(self) -> &'static str {
        crate::keyword::Keyword::word(self)
    }
}

crate::keyword::keywords!(display Group "group": D "d", A "a", Alpha "alpha", Theta "theta",
    Tool "tool", Joint "joint", Parameter "parameter", Translation "translation",
    Rotation "rotation", Offset "offset");

/// One error source of a chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// What it perturbs.
    pub kind: SourceKind,
    /// Its name: `alpha0`, `a2`, `d3`, `theta1`, `tool_x`, `q1`, ...
    pub name: String,
    /// Its group.
    pub group: Group,
    /// Length or angle.
    pub dimension: Dimension,
}

impl Source {
    /// True for the joint-resolution sources (the only ones that affect repeatability).
    pub fn is_joint_resolution(&self) -> bool {
        self.group == Group::Joint
    }
}

/// The names of the tool offset's sources, by axis (x, y, z of the flange or tip link), in
/// either chain model.
pub const TOOL_SOURCES: [&str; 3] = ["tool_x", "tool_y", "tool_z"];

/// Number of sources of a chain with `dof` joints.
pub fn source_count(dof: usize) -> usize {
    5 * dof + 3
}

/// Index of a link parameter in source order.
pub fn link_index(link: usize, param: DhParam) -> usize {
    4 * link
        + match param {
            DhParam::Alpha => 0,
            DhParam::A => 1,
            DhParam::D => 2,
            DhParam::Theta => 3,
        }
}

/// The error sources of a chain, in source order, with the convention's own names.
///
/// Modified DH names link `j` (0-based) `alpha{j}`, `a{j}`, `d{j+1}`, `theta{j+1}` (so the PUMA
/// 560's upper-arm length is `a2`); standard DH names them all `{j+1}`. Tool sources are
/// `tool_x`, `tool_y`, `tool_z`; joint resolutions `q1`, `q2`, ...
///
/// ```
/// use tolalloc::error_model::sources;
/// use tolalloc::kinematics::{Chain, Convention, Link};
/// let chain = Chain::new(Convention::Modified, vec![Link::revolute(0.0, 0.0, 0.0, 0.0); 2]);
/// let names: Vec<_> = sources(&chain).into_iter().map(|s| s.name).collect();
/// assert_eq!(names[..8], ["alpha0", "a0", "d1", "theta1", "alpha1", "a1", "d2", "theta2"]);
/// assert_eq!(names[8..], ["tool_x", "tool_y", "tool_z", "q1", "q2"]);
/// ```
pub fn sources(chain: &Chain) -> Vec<Source> {
    let n = chain.dof();
    let mut out = Vec::with_capacity(source_count(n));
    for j in 0..n {
        let (twist_and_length, offset_and_angle) = match chain.convention {
            Convention::Modified => (j, j + 1),
            Convention::Standard => (j + 1, j + 1),
        };
        for param in DhParam::ALL {
            let (name, group, dimension) = match param {
                DhParam::Alpha => ("alpha", Group::Alpha, Dimension::Angle),
                DhParam::A => ("a", Group::A, Dimension::Length),
                DhParam::D => ("d", Group::D, Dimension::Length),
                DhParam::Theta => ("theta", Group::Theta, Dimension::Angle),
            };
            let index = match param {
                DhParam::Alpha | DhParam::A => twist_and_length,
                DhParam::D | DhParam::Theta => offset_and_angle,
            };
            out.push(Source {
                kind: SourceKind::Link { link: j, param },
                name: format!("{name}{index}"),
                group,
                dimension,
            });
        }
    }
    for (axis, name) in TOOL_SOURCES.into_iter().enumerate() {
        out.push(Source {
            kind: SourceKind::Tool { axis },
            name: name.to_string(),
            group: Group::Tool,
            dimension: Dimension::Length,
        });
    }
    for (j, link) in chain.links.iter().enumerate() {
        out.push(Source {
            kind: SourceKind::JointResolution { joint: j },
            name: format!("q{}", j + 1),
            group: Group::Joint,
            dimension: match link.joint {
                JointKind::Revolute => Dimension::Angle,
                JointKind::Prismatic => Dimension::Length,
            },
        });
    }
    out
}

/// The chain and joint values with every source shifted by `delta` (source order, SI).
///
/// This is the as-built robot of the nonlinear model: it is what the linear model approximates.
pub fn perturb(chain: &Chain, q: &[f64], delta: &[f64]) -> (Chain, Vec<f64>) {
    let n = chain.dof();
    assert_eq!(delta.len(), source_count(n), "one delta per source");
    let mut c = chain.clone();
    for (j, link) in c.links.iter_mut().enumerate() {
        link.alpha += delta[4 * j];
        link.a += delta[4 * j + 1];
        link.d += delta[4 * j + 2];
        link.theta += delta[4 * j + 3];
    }
    for axis in 0..3 {
        c.tool.p[axis] += delta[4 * n + axis];
    }
    let q2 = q
        .iter()
        .enumerate()
        .map(|(j, &qj)| qj + delta[4 * n + 3 + j])
        .collect();
    (c, q2)
}
