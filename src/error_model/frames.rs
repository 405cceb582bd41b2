//! The error model of a [`FrameChain`]: error sources per joint, the parameter Jacobian and the
//! as-built chain.
//!
//! Every joint, fixed joints included, has six static error sources on its origin: translation
//! errors `x, y, z` (added to `xyz`, so along the parent link's axes) and rotation errors
//! `rx, ry, rz` (small rotations about the joint frame's own axes, after `R(rpy)` and before the
//! motion). A moving joint also has a zero `offset` (an angle or a length added to its joint
//! value) and a `resolution`, which enters exactly like the offset but varies from move to move,
//! so it is the one dynamic source, as the DH model's joint resolution is. The tool offset adds
//! `tool_x, tool_y, tool_z` along the tip link's axes. The as-built joint is
//!
//! ```text
//! T_j = Trans(xyz + (x, y, z)) · R(rpy) · Rx(rx) · Ry(ry) · Rz(rz) · Motion(axis, q_j + offset + resolution)
//! ```
//!
//! Names are `{joint}.{component}`: `elbow_joint.x`, `elbow_joint.rz`, `elbow_joint.offset`,
//! `elbow_joint.resolution`; the tool's are `tool_x`, `tool_y`, `tool_z`, as in the DH model,
//! and cannot collide with a joint's (those always have a dot and a component after it).
//!
//! Source order, used by every vector and Jacobian column of this model: for each joint in chain
//! order `x, y, z, rx, ry, rz`, then `offset` if it moves; then `tool_x, tool_y, tool_z`; then one
//! `resolution` per moving joint in chain order (static sources first, the dynamic ones last, as
//! in [`crate::error_model`]).
//!
//! The model is deliberately redundant: a revolute joint's rotation error about its own axis is
//! its zero offset, a fixed joint's origin errors duplicate the next joint's translation errors,
//! and so on. [`crate::error_model::identifiability`] finds these dependencies for a pose set.

use super::Dimension;
use crate::kinematics::Frame;
use crate::kinematics::frames::{FrameChain, Motion, axis_rotation, link_frames};
use nalgebra::{Matrix6xX, Vector3};
use serde::Deserialize;

/// Which quantity of a joint a source perturbs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Component {
    /// Translation of the origin along the parent link's x axis (m).
    X,
    /// Translation along the parent link's y axis (m).
    Y,
    /// Translation along the parent link's z axis (m).
    Z,
    /// Rotation about the joint frame's x axis (rad).
    Rx,
    /// Rotation about the joint frame's y axis (rad).
    Ry,
    /// Rotation about the joint frame's z axis (rad).
    Rz,
    /// The zero offset of a moving joint's value (rad or m).
    Offset,
    /// The resolution of a moving joint (rad or m): the dynamic source.
    Resolution,
}

impl Component {
    /// The six origin components, in source order.
    pub const ORIGIN: [Component; 6] = [
        Component::X,
        Component::Y,
        Component::Z,
        Component::Rx,
        Component::Ry,
        Component::Rz,
    ];

    /// The name after the dot: `x`, `y`, `z`, `rx`, `ry`, `rz`, `offset`, `resolution`.
    pub fn name(self) -> &'static str {
        match self {
            Component::X => "x",
            Component::Y => "y",
            Component::Z => "z",
            Component::Rx => "rx",
            Component::Ry => "ry",
            Component::Rz => "rz",
            Component::Offset => "offset",
            Component::Resolution => "resolution",
        }
    }

    /// The component called `name`, for tolerance tables keyed by component.
    pub fn from_name(name: &str) -> Option<Component> {
        Component::ORIGIN
            .into_iter()
            .chain([Component::Offset, Component::Resolution])
            .find(|c| c.name() == name)
    }
}

/// What a source of the frame model perturbs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameSourceKind {
    /// A component of joint `joint` (index into [`FrameChain::joints`]).
    Joint {
        /// Index into the chain's joints (fixed joints included).
        joint: usize,
        /// Which component.
        component: Component,
    },
    /// The tool offset along tip-link axis `axis` (0 = x, 1 = y, 2 = z).
    Tool {
        /// 0 = x, 1 = y, 2 = z.
        axis: usize,
    },
}

/// The group of a source in degree-of-influence tables. Per-joint groups come from
/// [`FrameSource::joint`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameGroup {
    /// Origin translations `x, y, z` of every joint.
    Translation,
    /// Origin rotations `rx, ry, rz` of every joint.
    Rotation,
    /// Zero offsets of the moving joints.
    Offset,
    /// Tool offset.
    Tool,
    /// Joint resolutions (the dynamic sources).
    Resolution,
}

impl FrameGroup {
    /// The static groups, in report order.
    pub const STATIC: [FrameGroup; 4] = [
        FrameGroup::Translation,
        FrameGroup::Rotation,
        FrameGroup::Offset,
        FrameGroup::Tool,
    ];

    /// The name used in files and reports.
    pub fn name(self) -> &'static str {
        crate::keyword::Keyword::word(self)
    }
}

crate::keyword::keywords!(display FrameGroup "group": Translation "translation",
    Rotation "rotation", Offset "offset", Tool "tool", Resolution "resolution");

/// One error source of a frame chain.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSource {
    /// What it perturbs.
    pub kind: FrameSourceKind,
    /// `{joint}.{component}` or `tool_x`, `tool_y`, `tool_z`.
    pub name: String,
    /// Its group.
    pub group: FrameGroup,
    /// Length or angle.
    pub dimension: Dimension,
}

impl FrameSource {
    /// True for the joint resolutions, the only sources of repeatability.
    pub fn is_resolution(&self) -> bool {
        self.group == FrameGroup::Resolution
    }

    /// The joint (index into [`FrameChain::joints`]) the source belongs to; `None` for the tool.
    pub fn joint(&self) -> Option<usize> {
        match self.kind {
            FrameSourceKind::Joint { joint, .. } => Some(joint),
            FrameSourceKind::Tool { .. } => None,
        }
    }
}

/// Number of sources of a chain: 6 per joint, 2 per moving joint, 3 for the tool.
pub fn source_count(chain: &FrameChain) -> usize {
    6 * chain.joints.len() + 2 * chain.dof() + 3
}

/// The error sources of a chain, in source order (see the module documentation).
///
/// ```
/// use nalgebra::{Unit, Vector3};
/// use tolalloc::error_model::frames::sources;
/// use tolalloc::kinematics::frames::{FrameChain, FrameJoint, Motion};
/// let z = Unit::new_normalize(Vector3::z());
/// let chain = FrameChain::new("base", vec![
///     FrameJoint::new("mount", "plate", Vector3::zeros(), Vector3::zeros(), Motion::Fixed),
///     FrameJoint::new("turn", "arm", Vector3::zeros(), Vector3::zeros(), Motion::Revolute(z)),
/// ]);
/// let names: Vec<_> = sources(&chain).into_iter().map(|s| s.name).collect();
/// assert_eq!(names[..6], ["mount.x", "mount.y", "mount.z", "mount.rx", "mount.ry", "mount.rz"]);
/// assert_eq!(names[12..], ["turn.offset", "tool_x", "tool_y", "tool_z", "turn.resolution"]);
/// ```
pub fn sources(chain: &FrameChain) -> Vec<FrameSource> {
    let mut out = Vec::with_capacity(source_count(chain));
    let joint_source = |joint: usize, component: Component, group, dimension| FrameSource {
        kind: FrameSourceKind::Joint { joint, component },
        name: format!("{}.{}", chain.joints[joint].name, component.name()),
        group,
        dimension,
    };
    let tool_source = |axis: usize| FrameSource {
        kind: FrameSourceKind::Tool { axis },
        name: super::TOOL_SOURCES[axis].to_string(),
        group: FrameGroup::Tool,
        dimension: Dimension::Length,
    };
    let motion_dimension = |motion: &Motion| match motion {
        Motion::Prismatic(_) => Dimension::Length,
        _ => Dimension::Angle,
    };
    for (j, joint) in chain.joints.iter().enumerate() {
        for component in Component::ORIGIN {
            let (group, dimension) = match component {
                Component::X | Component::Y | Component::Z => {
                    (FrameGroup::Translation, Dimension::Length)
                }
                _ => (FrameGroup::Rotation, Dimension::Angle),
            };
            out.push(joint_source(j, component, group, dimension));
        }
        if joint.motion.is_moving() {
            out.push(joint_source(
                j,
                Component::Offset,
                FrameGroup::Offset,
                motion_dimension(&joint.motion),
            ));
        }
    }
    out.extend((0..3).map(tool_source));
    for (j, joint) in chain.joints.iter().enumerate() {
        if joint.motion.is_moving() {
            out.push(joint_source(
                j,
                Component::Resolution,
                FrameGroup::Resolution,
                motion_dimension(&joint.motion),
            ));
        }
    }
    out
}

/// Buffers reused across calls of [`parameter_jacobian_into`].
#[derive(Clone, Debug, Default)]
pub struct FrameJacobianWorkspace {
    frames: Vec<Frame>,
    offset_columns: Vec<usize>,
}

impl FrameJacobianWorkspace {
    /// An empty workspace; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }
}

/// The 6 × S Jacobian of the tool pose with respect to every source of the frame model, at joint
/// values `q` (one per moving joint).
///
/// Rows are `[v; ω]`: the tool point's displacement (m per unit source) and the tool frame's
/// rotation (rad per unit source), both in the world frame. Columns are in source order. Each
/// source is an elementary motion of one frame: `x, y, z` translate along the parent link's axes;
/// `rx, ry, rz` rotate about the joint frame's axes through its origin; the offset and resolution
/// rotate about (revolute) or translate along (prismatic) the joint axis; the tool offset
/// translates along the tip link's axes. A rotation about unit `u` through `o` moves the tool
/// point `p` by `u × (p − o)` and turns it by `u`; a translation along `u` moves it by `u`.
///
/// ```
/// use nalgebra::{Unit, Vector3};
/// use tolalloc::error_model::frames::parameter_jacobian;
/// use tolalloc::kinematics::frames::{FrameChain, FrameJoint, Motion};
/// // One joint turning about z, tool 1 m out along x: its offset moves the tool along +y.
/// let z = Unit::new_normalize(Vector3::z());
/// let mut chain = FrameChain::new("base", vec![
///     FrameJoint::new("turn", "arm", Vector3::zeros(), Vector3::zeros(), Motion::Revolute(z)),
/// ]);
/// chain.tool.p = Vector3::new(1.0, 0.0, 0.0);
/// let j = parameter_jacobian(&chain, &[0.0]);
/// assert_eq!(j.ncols(), 11);
/// assert!((j[(1, 6)] - 1.0).abs() < 1e-15); // column turn.offset, row v_y
/// ```
pub fn parameter_jacobian(chain: &FrameChain, q: &[f64]) -> Matrix6xX<f64> {
    let mut out = Matrix6xX::zeros(source_count(chain));
    parameter_jacobian_into(chain, q, &mut FrameJacobianWorkspace::new(), &mut out);
    out
}

/// [`parameter_jacobian`] into a preallocated 6 × S matrix.
///
/// # Panics
/// If `q` or `out` has the wrong size.
pub fn parameter_jacobian_into(
    chain: &FrameChain,
    q: &[f64],
    ws: &mut FrameJacobianWorkspace,
    out: &mut Matrix6xX<f64>,
) {
    assert_eq!(out.ncols(), source_count(chain), "one column per source");
    link_frames(chain, q, &mut ws.frames);
    let n = chain.joints.len();
    let p = ws.frames[n].p;
    let rotation = |u: Vector3<f64>, o: Vector3<f64>| {
        let v = u.cross(&(p - o));
        [v.x, v.y, v.z, u.x, u.y, u.z]
    };
    let translation = |u: Vector3<f64>| [u.x, u.y, u.z, 0.0, 0.0, 0.0];
    let cols = out.as_mut_slice();
    let mut put = |c: usize, col: [f64; 6]| cols[6 * c..6 * c + 6].copy_from_slice(&col);

    ws.offset_columns.clear();
    let mut c = 0;
    let mut parent = chain.base;
    for (j, joint) in chain.joints.iter().enumerate() {
        let frame = parent * joint.origin;
        for axis in 0..3 {
            put(c + axis, translation(parent.r.column(axis).into_owned()));
            put(
                c + 3 + axis,
                rotation(frame.r.column(axis).into_owned(), frame.p),
            );
        }
        c += 6;
        if let Some(axis) = joint.motion.axis() {
            let u = frame.r * axis.into_inner();
            put(
                c,
                match joint.motion {
                    Motion::Revolute(_) => rotation(u, frame.p),
                    _ => translation(u),
                },
            );
            ws.offset_columns.push(c);
            c += 1;
        }
        parent = ws.frames[j];
    }
    // `parent` is now the tip link's frame.
    for axis in 0..3 {
        put(c + axis, translation(parent.r.column(axis).into_owned()));
    }
    c += 3;
    // A resolution enters exactly like its joint's offset.
    for &from in &ws.offset_columns {
        cols.copy_within(6 * from..6 * from + 6, 6 * c);
        c += 1;
    }
}

/// The as-built chain and joint values for source errors `delta` (source order, SI): exactly
/// the transform product of the module documentation.
///
/// The static sources go into the chain (a zero offset is folded into the origin as
/// `Motion(axis, offset)`, which commutes with the motion about the same axis); the resolutions
/// are added to the joint values, as the DH model's [`crate::error_model::perturb`] does.
///
/// # Panics
/// If `delta.len() != source_count(chain)` or `q.len() != chain.dof()`.
pub fn perturb(chain: &FrameChain, q: &[f64], delta: &[f64]) -> (FrameChain, Vec<f64>) {
    assert_eq!(q.len(), chain.dof(), "one joint value per moving joint");
    let mut built = chain.clone();
    perturb_into(chain, delta, &mut built);
    let resolutions = &delta[source_count(chain) - chain.dof()..];
    let q_built = q.iter().zip(resolutions).map(|(qi, d)| qi + d).collect();
    (built, q_built)
}

/// The static part of [`perturb`] into `out`, reusing its storage: `out` becomes the as-built
/// chain of `chain` for source errors `delta`, whose resolution entries are ignored (they belong
/// to the joint values). `out` is a clone of `chain` or an earlier result of this function for
/// it; anything else is replaced by a clone first.
///
/// # Panics
/// If `delta.len() != source_count(chain)`.
pub fn perturb_into(chain: &FrameChain, delta: &[f64], out: &mut FrameChain) {
    assert_eq!(delta.len(), source_count(chain), "one delta per source");
    if out.joints.len() != chain.joints.len() {
        *out = chain.clone();
    }
    let mut c = 0;
    for (joint, built) in chain.joints.iter().zip(&mut out.joints) {
        let d = &delta[c..c + 6];
        let small = axis_rotation(&Vector3::x_axis(), d[3])
            * axis_rotation(&Vector3::y_axis(), d[4])
            * axis_rotation(&Vector3::z_axis(), d[5]);
        built.origin = Frame {
            r: joint.origin.r * small,
            p: joint.origin.p + Vector3::new(d[0], d[1], d[2]),
        };
        c += 6;
        if joint.motion.is_moving() {
            built.origin = built.origin * joint.motion.transform(delta[c]);
            c += 1;
        }
    }
    out.base = chain.base;
    out.tool = chain.tool;
    out.tool.p += Vector3::new(delta[c], delta[c + 1], delta[c + 2]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::frames::fk;
    use crate::kinematics::frames::testing::chain_and_pose;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The offset and resolution columns are the geometric Jacobian's joint columns.
        #[test]
        fn offset_columns_are_the_joint_jacobian((chain, q) in chain_and_pose()) {
            let j = parameter_jacobian(&chain, &q);
            let geometric = crate::kinematics::frames::joint_jacobian(&chain, &q);
            let srcs = sources(&chain);
            let mut k = 0;
            for (c, s) in srcs.iter().enumerate() {
                if let FrameSourceKind::Joint { component: Component::Offset, .. } = s.kind {
                    assert_relative_eq!(j.column(c).into_owned(), geometric.column(k).into_owned(), epsilon = 1e-14);
                    let res = srcs.iter().position(|r| r.is_resolution() && r.joint() == s.joint()).unwrap();
                    prop_assert_eq!(j.column(c), j.column(res));
                    k += 1;
                }
            }
            prop_assert_eq!(k, chain.dof());
        }
    }

    /// A zero delta builds the nominal chain, and each source's name, group and dimension follow
    /// its joint.
    #[test]
    fn sources_are_named_after_their_joints() {
        let (chain, q) = {
            use proptest::strategy::ValueTree;
            let mut runner = proptest::test_runner::TestRunner::deterministic();
            chain_and_pose().new_tree(&mut runner).unwrap().current()
        };
        let srcs = sources(&chain);
        assert_eq!(srcs.len(), source_count(&chain));
        let (built, q2) = perturb(&chain, &q, &vec![0.0; srcs.len()]);
        assert_eq!(q2, q);
        assert_relative_eq!(fk(&built, &q).p, fk(&chain, &q).p, epsilon = 1e-15);
        for s in &srcs {
            match s.kind {
                FrameSourceKind::Joint { joint, component } => {
                    let joint = &chain.joints[joint];
                    assert_eq!(s.name, format!("{}.{}", joint.name, component.name()));
                    assert_eq!(Component::from_name(component.name()), Some(component));
                    let prismatic = matches!(joint.motion, Motion::Prismatic(_));
                    let expected = match component {
                        Component::X | Component::Y | Component::Z => Dimension::Length,
                        Component::Offset | Component::Resolution if prismatic => Dimension::Length,
                        _ => Dimension::Angle,
                    };
                    assert_eq!(s.dimension, expected, "{}", s.name);
                }
                FrameSourceKind::Tool { .. } => assert_eq!(s.group, FrameGroup::Tool),
            }
        }
        let resolutions = srcs.iter().filter(|s| s.is_resolution()).count();
        assert_eq!(resolutions, chain.dof());
    }
}
