//! Serial chains described joint by joint, the way URDF describes them.
//!
//! Joint `j` carries its child link relative to its parent link by
//!
//! ```text
//! T_j = Trans(xyz_j) · R(rpy_j) · Motion(axis_j, q_j),    R(rpy) = Rz(yaw) · Ry(pitch) · Rx(roll)
//! ```
//!
//! where `Trans(xyz) · R(rpy)` is the joint's fixed *origin* (the pose of the joint frame in the
//! parent link's frame) and the motion is a rotation about the unit `axis` (revolute and
//! continuous joints), a translation along it (prismatic joints), or nothing (fixed joints, which
//! have no joint variable). The axis is expressed in the joint frame. As for the DH
//! [`Chain`](super::Chain), the tool frame is `T = base · T_1 · … · T_n · tool`, and only the
//! moving joints take a joint value, in chain order. Everything is SI: metres and radians.
//!
//! The origin is kept as a [`Frame`] rather than as `xyz` and `rpy`: the as-built chain of the
//! error model ([`crate::error_model::frames::perturb`]) is exact that way, and roll–pitch–yaw
//! angles are ill-conditioned at pitch ±90°, where URDF files often put them.
//! [`FrameJoint::xyz`] and [`FrameJoint::rpy`] read them back.

use super::Frame;
use nalgebra::{Matrix3, Matrix6xX, Rotation3, Unit, Vector3};

/// How a joint moves its child link, with its axis in the joint frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Rotation by `q` (rad) about the axis through the joint frame's origin (URDF `revolute`
    /// and `continuous`).
    Revolute(Unit<Vector3<f64>>),
    /// Translation by `q` (m) along the axis (URDF `prismatic`).
    Prismatic(Unit<Vector3<f64>>),
    /// No motion and no joint variable (URDF `fixed`).
    Fixed,
}

impl Motion {
    /// True for revolute and prismatic joints: those that take a joint value.
    pub fn is_moving(&self) -> bool {
        !matches!(self, Motion::Fixed)
    }

    /// The unit axis in the joint frame, if the joint moves.
    pub fn axis(&self) -> Option<Unit<Vector3<f64>>> {
        match *self {
            Motion::Revolute(a) | Motion::Prismatic(a) => Some(a),
            Motion::Fixed => None,
        }
    }

    /// `Motion(axis, q)`: the transform from the joint frame to the child link's frame.
    pub fn transform(&self, q: f64) -> Frame {
        match *self {
            Motion::Revolute(axis) => Frame::from_rotation(axis_rotation(&axis, q)),
            Motion::Prismatic(axis) => Frame::from_translation(axis.into_inner() * q),
            Motion::Fixed => Frame::identity(),
        }
    }
}

/// One joint of a [`FrameChain`] and the link it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameJoint {
    /// The joint's name (URDF `joint/@name`); error sources are named after it.
    pub name: String,
    /// The name of the link it carries (URDF `child/@link`).
    pub child: String,
    /// `Trans(xyz) · R(rpy)`: the joint frame in the parent link's frame.
    pub origin: Frame,
    /// How it moves.
    pub motion: Motion,
    /// Limits `(lower, upper)` of the joint value (rad or m), finite, if any.
    pub limits: Option<(f64, f64)>,
}

impl FrameJoint {
    /// A joint from URDF's `xyz` (m), `rpy` (rad) and motion, with no limits.
    ///
    /// ```
    /// use nalgebra::{Vector3, Unit};
    /// use tolalloc::kinematics::frames::{FrameJoint, Motion};
    /// let j = FrameJoint::new("elbow", "forearm", Vector3::new(0.0, 0.0, 0.4), Vector3::zeros(),
    ///     Motion::Revolute(Unit::new_normalize(Vector3::new(0.0, 1.0, 0.0))));
    /// assert_eq!(j.xyz(), Vector3::new(0.0, 0.0, 0.4));
    /// ```
    pub fn new(
        name: impl Into<String>,
        child: impl Into<String>,
        xyz: Vector3<f64>,
        rpy: Vector3<f64>,
        motion: Motion,
    ) -> Self {
        FrameJoint {
            name: name.into(),
            child: child.into(),
            origin: Frame {
                r: rotation_from_rpy(&rpy),
                p: xyz,
            },
            motion,
            limits: None,
        }
    }

    /// The same joint with limits.
    pub fn with_limits(self, lower: f64, upper: f64) -> Self {
        FrameJoint {
            limits: Some((lower, upper)),
            ..self
        }
    }

    /// URDF's `origin/@xyz` (m).
    pub fn xyz(&self) -> Vector3<f64> {
        self.origin.p
    }

    /// URDF's `origin/@rpy` (rad), by [`rpy_from_rotation`].
    pub fn rpy(&self) -> Vector3<f64> {
        rpy_from_rotation(&self.origin.r)
    }

    /// `T_j` at joint value `q` (ignored for a fixed joint).
    pub fn transform(&self, q: f64) -> Frame {
        match self.motion {
            Motion::Fixed => self.origin,
            _ => self.origin * self.motion.transform(q),
        }
    }
}

/// A serial chain of URDF-style joints between two links, with base and tool transforms.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameChain {
    /// The name of the link the chain starts from.
    pub base_link: String,
    /// Joints from base to tip, fixed joints included.
    pub joints: Vec<FrameJoint>,
    /// World-to-`base_link` transform.
    pub base: Frame,
    /// Tip-link-to-tool transform. Its translation is the tool offset (x, y, z) in the tip link's
    /// axes, the error sources `tool_x`, `tool_y`, `tool_z`.
    pub tool: Frame,
}

impl FrameChain {
    /// A chain with identity base and tool.
    pub fn new(base_link: impl Into<String>, joints: Vec<FrameJoint>) -> Self {
        FrameChain {
            base_link: base_link.into(),
            joints,
            base: Frame::identity(),
            tool: Frame::identity(),
        }
    }

    /// Number of moving joints: the length of a joint-value vector.
    pub fn dof(&self) -> usize {
        self.joints.iter().filter(|j| j.motion.is_moving()).count()
    }

    /// The link at the end of the chain.
    pub fn tip_link(&self) -> &str {
        self.joints.last().map_or(&self.base_link, |j| &j.child)
    }

    /// Indices (into `joints`) of the moving joints, in joint-value order.
    pub fn moving_joints(&self) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].motion.is_moving())
            .collect()
    }

    /// The limits of each moving joint, in joint-value order.
    pub fn limits(&self) -> Vec<Option<(f64, f64)>> {
        self.joints
            .iter()
            .filter(|j| j.motion.is_moving())
            .map(|j| j.limits)
            .collect()
    }

    /// The index (into `joints`) of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// An upper bound on the distance from the base link's origin to the tool at any pose within
    /// the limits: the sum of every origin offset, every prismatic stroke (the larger limit in
    /// magnitude, or 1 m if unlimited) and the tool offset. Used to make position tolerances
    /// relative.
    pub fn reach(&self) -> f64 {
        let strokes: f64 = self
            .joints
            .iter()
            .filter(|j| matches!(j.motion, Motion::Prismatic(_)))
            .map(|j| j.limits.map_or(1.0, |(lo, hi)| lo.abs().max(hi.abs())))
            .sum();
        self.joints.iter().map(|j| j.origin.p.norm()).sum::<f64>() + strokes + self.tool.p.norm()
    }
}

/// `Rz(yaw) · Ry(pitch) · Rx(roll)` from `rpy = (roll, pitch, yaw)` (rad): URDF's convention, the
/// rotations about the fixed x, y and z axes in that order.
pub fn rotation_from_rpy(rpy: &Vector3<f64>) -> Matrix3<f64> {
    // nalgebra's from_euler_angles(roll, pitch, yaw) is exactly Rz(yaw) Ry(pitch) Rx(roll); a test
    // checks it against the elementary product.
    *Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z).matrix()
}

/// Roll, pitch and yaw (rad) of a rotation matrix, inverse of [`rotation_from_rpy`].
///
/// Pitch is in `[-π/2, π/2]`. Near pitch ±90° roll and yaw are not determined separately; roll is
/// taken from the well-determined entries that remain and yaw is then solved from the matrix
/// with roll and pitch removed, so that `rotation_from_rpy(rpy_from_rotation(r))` reproduces `r`
/// to rounding at every pitch (tested), which a URDF writer needs.
pub fn rpy_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let pitch = (-r[(2, 0)]).atan2(r[(2, 1)].hypot(r[(2, 2)]));
    // At exact gimbal lock r21 = r22 = 0 and atan2 gives roll 0, leaving everything to yaw.
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    // Rz(yaw) = r · Rx(roll)ᵀ · Ry(pitch)ᵀ.
    let m = r
        * Rotation3::from_axis_angle(&Vector3::x_axis(), roll)
            .matrix()
            .transpose()
        * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
            .matrix()
            .transpose();
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    Vector3::new(roll, pitch, yaw)
}

/// Rotation by `angle` about a unit axis (Rodrigues' formula).
pub(crate) fn axis_rotation(axis: &Unit<Vector3<f64>>, angle: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(axis, angle).matrix()
}

/// Forward kinematics: the tool frame in the world frame at joint values `q` (one per moving
/// joint, in chain order).
///
/// # Panics
/// If `q.len() != chain.dof()`.
///
/// ```
/// use nalgebra::{Unit, Vector3};
/// use tolalloc::kinematics::frames::{fk, FrameChain, FrameJoint, Motion};
/// // A fixed 1 m riser, then a joint turning about z: the tool 0.5 m out along its x.
/// let z = Unit::new_normalize(Vector3::z());
/// let mut chain = FrameChain::new("base", vec![
///     FrameJoint::new("riser", "top", Vector3::new(0.0, 0.0, 1.0), Vector3::zeros(), Motion::Fixed),
///     FrameJoint::new("turn", "arm", Vector3::zeros(), Vector3::zeros(), Motion::Revolute(z)),
/// ]);
/// chain.tool.p = Vector3::new(0.5, 0.0, 0.0);
/// let t = fk(&chain, &[std::f64::consts::FRAC_PI_2]);
/// assert!((t.p - Vector3::new(0.0, 0.5, 1.0)).norm() < 1e-12);
/// ```
pub fn fk(chain: &FrameChain, q: &[f64]) -> Frame {
    walk(chain, q, |_| {}) * chain.tool
}

/// The frame of every joint's child link in turn, each handed to `visit`; returns the last
/// (the flange, before the tool).
fn walk(chain: &FrameChain, q: &[f64], mut visit: impl FnMut(Frame)) -> Frame {
    assert_eq!(q.len(), chain.dof(), "one joint value per moving joint");
    let mut t = chain.base;
    let mut q = q.iter();
    for joint in &chain.joints {
        t = t * match joint.motion {
            Motion::Fixed => joint.origin,
            _ => joint.transform(*q.next().expect("counted above")),
        };
        visit(t);
    }
    t
}

/// The frame of every joint's child link, in the world frame, at joint values `q`, then the
/// tool frame: `out[j]` is the link carried by joint `j`, `out[joints.len()]` the tool.
///
/// # Panics
/// If `q.len() != chain.dof()`.
pub fn link_frames(chain: &FrameChain, q: &[f64], out: &mut Vec<Frame>) {
    out.clear();
    let flange = walk(chain, q, |t| out.push(t));
    out.push(flange * chain.tool);
}

/// The geometric Jacobian of the tool, 6 × dof: column `k` is the tool's velocity per unit
/// velocity of moving joint `k`, rows `[v; ω]` in the world frame, `v` the tool point's velocity.
///
/// # Panics
/// If `q.len() != chain.dof()`.
pub fn joint_jacobian(chain: &FrameChain, q: &[f64]) -> Matrix6xX<f64> {
    let mut frames = Vec::with_capacity(chain.joints.len() + 1);
    link_frames(chain, q, &mut frames);
    let p = frames[chain.joints.len()].p;
    let mut out = Matrix6xX::zeros(chain.dof());
    let mut col = 0;
    for (j, joint) in chain.joints.iter().enumerate() {
        let Some(axis) = joint.motion.axis() else {
            continue;
        };
        let parent = if j == 0 { chain.base } else { frames[j - 1] };
        let frame = parent * joint.origin;
        let u = frame.r * axis.into_inner();
        let (v, w) = match joint.motion {
            Motion::Revolute(_) => (u.cross(&(p - frame.p)), u),
            _ => (u, Vector3::zeros()),
        };
        out.fixed_view_mut::<3, 1>(0, col).copy_from(&v);
        out.fixed_view_mut::<3, 1>(3, col).copy_from(&w);
        col += 1;
    }
    out
}

/// Random frame chains for the property tests of this and the modules built on it.
#[cfg(test)]
pub(crate) mod testing {
    use super::*;
    use proptest::prelude::*;

    /// A unit vector at least 0.1 away from every frame axis direction in each component, so
    /// that no test passes because an axis happens to line up with x, y or z.
    pub(crate) fn oblique_axis() -> impl Strategy<Value = Unit<Vector3<f64>>> {
        (
            prop::array::uniform3(0.2..1.0f64),
            prop::array::uniform3(any::<bool>()),
        )
            .prop_map(|(m, s)| {
                let v = Vector3::from_fn(|i, _| if s[i] { m[i] } else { -m[i] });
                Unit::new_normalize(v)
            })
    }

    /// A pose: translation in a 1 m cube and roll–pitch–yaw anywhere.
    pub(crate) fn frame() -> impl Strategy<Value = Frame> {
        (
            prop::array::uniform3(-0.5..0.5f64),
            prop::array::uniform3(-3.2..3.2f64),
        )
            .prop_map(|(p, rpy)| Frame::from_xyz_rpy(p.into(), rpy.into()))
    }

    /// Chains of 1 to 7 joints, each revolute, prismatic or fixed with an oblique axis and a
    /// random origin, random base and tool, and a pose with values in ±2.
    pub(crate) fn chain_and_pose() -> impl Strategy<Value = (FrameChain, Vec<f64>)> {
        let joint = (frame(), oblique_axis(), 0u8..10, -2.0..2.0f64);
        (prop::collection::vec(joint, 1..8), frame(), frame()).prop_map(|(joints, base, tool)| {
            let mut q = Vec::new();
            let joints = joints
                .into_iter()
                .enumerate()
                .map(|(i, (origin, axis, kind, qi))| {
                    let motion = match kind {
                        0..=4 => Motion::Revolute(axis),
                        5..=6 => Motion::Prismatic(axis),
                        _ => Motion::Fixed,
                    };
                    if motion.is_moving() {
                        q.push(qi);
                    }
                    FrameJoint {
                        name: format!("j{i}"),
                        child: format!("l{}", i + 1),
                        origin,
                        motion,
                        limits: None,
                    }
                })
                .collect();
            let mut chain = FrameChain::new("l0", joints);
            chain.base = base;
            chain.tool = tool;
            (chain, q)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::testing::chain_and_pose;
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn rot(axis: Unit<Vector3<f64>>, a: f64) -> Matrix3<f64> {
        axis_rotation(&axis, a)
    }

    #[test]
    fn rpy_is_rz_ry_rx() {
        let (r, p, y) = (0.3, -1.1, 2.5);
        let expected =
            rot(Vector3::z_axis(), y) * rot(Vector3::y_axis(), p) * rot(Vector3::x_axis(), r);
        assert_relative_eq!(
            rotation_from_rpy(&Vector3::new(r, p, y)),
            expected,
            epsilon = 1e-15
        );
    }

    #[test]
    fn rpy_round_trips_at_and_near_gimbal_lock() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        for pitch in [
            0.0,
            0.7,
            half_pi,
            -half_pi,
            half_pi - 1e-9,
            -half_pi + 1e-12,
            half_pi - 1e-5,
        ] {
            for (roll, yaw) in [(0.0, 0.0), (0.4, -2.0), (3.0, 3.1), (-1.5, 0.2)] {
                let r = rotation_from_rpy(&Vector3::new(roll, pitch, yaw));
                let back = rotation_from_rpy(&rpy_from_rotation(&r));
                assert_relative_eq!(back, r, epsilon = 4e-15);
            }
        }
    }

    #[test]
    fn rpy_reads_back_away_from_gimbal_lock() {
        let rpy = Vector3::new(0.3, -1.1, 2.5);
        assert_relative_eq!(
            rpy_from_rotation(&rotation_from_rpy(&rpy)),
            rpy,
            epsilon = 1e-14
        );
    }

    /// A prismatic joint translates along its axis in the joint frame; a fixed joint takes no
    /// joint value.
    #[test]
    fn prismatic_moves_along_the_rotated_axis() {
        let x = Unit::new_normalize(Vector3::x());
        let chain = FrameChain::new(
            "b",
            vec![
                FrameJoint::new(
                    "f",
                    "a",
                    Vector3::zeros(),
                    Vector3::new(0.0, 0.0, 0.5),
                    Motion::Fixed,
                ),
                FrameJoint::new(
                    "p",
                    "c",
                    Vector3::new(0.0, 0.0, 1.0),
                    Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
                    Motion::Prismatic(x),
                ),
            ],
        );
        assert_eq!(chain.dof(), 1);
        // The joint frame's x points along world (cos 0.5+π/2, sin 0.5+π/2, 0).
        let a = 0.5 + std::f64::consts::FRAC_PI_2;
        let t = fk(&chain, &[0.25]);
        assert_relative_eq!(
            t.p,
            Vector3::new(0.25 * a.cos(), 0.25 * a.sin(), 1.0),
            epsilon = 1e-15
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Each column of the geometric Jacobian against central differences of `fk`.
        #[test]
        fn joint_jacobian_matches_central_differences((chain, q) in chain_and_pose()) {
            let j = joint_jacobian(&chain, &q);
            let nominal = fk(&chain, &q);
            let h = 1e-6;
            for k in 0..q.len() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let (tp, tm) = (fk(&chain, &qp), fk(&chain, &qm));
                let v = (tp.p - tm.p) / (2.0 * h);
                let w = (tp.rotation_error(&nominal) - tm.rotation_error(&nominal)) / (2.0 * h);
                assert_relative_eq!(j.fixed_view::<3, 1>(0, k).into_owned(), v, epsilon = 1e-7);
                assert_relative_eq!(j.fixed_view::<3, 1>(3, k).into_owned(), w, epsilon = 1e-7);
            }
        }

        /// `link_frames` ends with the tool frame of `fk`, and each entry is the product so far.
        #[test]
        fn link_frames_are_the_partial_products((chain, q) in chain_and_pose()) {
            let mut frames = Vec::new();
            link_frames(&chain, &q, &mut frames);
            let t = fk(&chain, &q);
            assert_relative_eq!(frames[chain.joints.len()].p, t.p, epsilon = 1e-14);
            let mut expected = chain.base;
            let mut qi = q.iter();
            for (j, joint) in chain.joints.iter().enumerate() {
                let value = if joint.motion.is_moving() { *qi.next().unwrap() } else { 0.0 };
                expected = expected * joint.origin * joint.motion.transform(value);
                assert_relative_eq!(frames[j].r, expected.r, epsilon = 1e-14);
                assert_relative_eq!(frames[j].p, expected.p, epsilon = 1e-14);
            }
        }
    }
}
