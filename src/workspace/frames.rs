//! The URDF-style frame chain ([`crate::kinematics::frames::FrameChain`]) as a [`ChainModel`],
//! and the [`Robot`] of either model as one.
//!
//! Stages of the transform product (see [`SourceMotion::stage`]), joint `j` of the chain's
//! joints (fixed ones included), `J` joints in all:
//!
//! * `3j`: the origin translations `x, y, z` (along the parent link's axes, before `R(rpy)`);
//! * `3j + 1`: the origin rotations `rx, ry, rz` (about the joint frame's axes, after `R(rpy)` and
//!   before the motion): not carried by the joint's own motion;
//! * `3j + 2`: the joint's motion, its zero offset and its resolution (all along its axis);
//! * `3J`: the tool offset, after every joint.

use super::interval::{IFrame, IMat3, IVec3, Interval};
use super::model::{
    ChainModel, IntervalJacobian, JointMotion, MotionKind, MotionTable, SourceMotion,
    write_joint_column,
};
use crate::error_model::frames::{FrameJacobianWorkspace, parameter_jacobian_into, source_count};
use crate::error_model::{JacobianWorkspace, Robot};
use crate::kinematics::frames::{FrameChain, Motion, fk, link_frames};
use crate::kinematics::{Frame, JointKind};
use nalgebra::{Matrix6xX, Vector3};

/// Scratch space of the frame kinematics.
#[derive(Clone, Debug, Default)]
pub struct FrameBuffers {
    frames: Vec<Frame>,
    jacobian: FrameJacobianWorkspace,
}

fn kind(motion: &Motion) -> JointKind {
    match motion {
        Motion::Prismatic(_) => JointKind::Prismatic,
        _ => JointKind::Revolute,
    }
}

impl ChainModel for FrameChain {
    type Buffers = FrameBuffers;

    fn dof(&self) -> usize {
        FrameChain::dof(self)
    }

    fn source_count(&self) -> usize {
        source_count(self)
    }

    fn joint_kind(&self, j: usize) -> JointKind {
        kind(&self.joints[self.moving_joints()[j]].motion)
    }

    fn joint_limits(&self, j: usize) -> Option<(f64, f64)> {
        self.joints[self.moving_joints()[j]].limits
    }

    fn reach(&self) -> f64 {
        FrameChain::reach(self)
    }

    fn fk(&self, q: &[f64], _buffers: &mut FrameBuffers) -> Frame {
        fk(self, q)
    }

    fn joint_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut FrameBuffers,
        out: &mut Matrix6xX<f64>,
    ) -> Frame {
        link_frames(self, q, &mut buffers.frames);
        let n = self.joints.len();
        let tool = buffers.frames[n];
        let mut col = 0;
        for (j, joint) in self.joints.iter().enumerate() {
            let Some(axis) = joint.motion.axis() else {
                continue;
            };
            let parent = if j == 0 {
                self.base
            } else {
                buffers.frames[j - 1]
            };
            let frame = parent * joint.origin;
            let u = frame.r * axis.into_inner();
            write_joint_column(out, col, kind(&joint.motion), u, &frame.p, &tool.p);
            col += 1;
        }
        tool
    }

    fn parameter_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut FrameBuffers,
        out: &mut Matrix6xX<f64>,
    ) {
        parameter_jacobian_into(self, q, &mut buffers.jacobian, out);
    }

    fn motions(&self) -> MotionTable {
        let at = |stage, kind| SourceMotion { stage, kind };
        let mut sources = Vec::with_capacity(source_count(self));
        let mut joints = Vec::new();
        for (j, joint) in self.joints.iter().enumerate() {
            for _ in 0..3 {
                sources.push(at(3 * j, MotionKind::Translation));
            }
            for _ in 0..3 {
                sources.push(at(3 * j + 1, MotionKind::Rotation));
            }
            if joint.motion.is_moving() {
                let k = kind(&joint.motion);
                sources.push(at(3 * j + 2, MotionKind::of_joint(k)));
                joints.push(JointMotion {
                    stage: 3 * j + 2,
                    kind: k,
                    column: 0,
                });
            }
        }
        for _ in 0..3 {
            sources.push(at(3 * self.joints.len(), MotionKind::Translation));
        }
        let first_resolution = sources.len();
        for (k, joint) in joints.iter_mut().enumerate() {
            joint.column = first_resolution + k;
        }
        MotionTable::with_resolutions(sources, joints)
    }

    fn jacobian_enclosure(&self, lo: &[f64], hi: &[f64]) -> IntervalJacobian {
        frame_jacobian_enclosure(self, lo, hi)
    }
}

/// A unit axis's rotation by every angle in `q`, in intervals: Rodrigues' formula
/// `I + sin q · K + (1 − cos q) · K²` with `K` the cross-product matrix of the axis.
fn axis_rotation_enclosure(u: &Vector3<f64>, q: Interval) -> IMat3 {
    let (s, c) = (q.sin(), q.cos());
    let one_minus_c = Interval::point(1.0) - c;
    let p = Interval::point;
    let k = [
        [p(0.0), p(-u.z), p(u.y)],
        [p(u.z), p(0.0), p(-u.x)],
        [p(-u.y), p(u.x), p(0.0)],
    ];
    IMat3(std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let k2 = k[i][0] * k[0][j] + k[i][1] * k[1][j] + k[i][2] * k[2][j];
            let identity = p(if i == j { 1.0 } else { 0.0 });
            identity + s * k[i][j] + one_minus_c * k2
        })
    }))
}

/// One joint's transform `origin · Motion(axis, q)` over a box of its joint value.
fn joint_enclosure(origin: &Frame, motion: &Motion, q: Interval) -> (IFrame, IFrame) {
    let o = IFrame::point(origin);
    let m = match motion {
        Motion::Fixed => IFrame::point(&Frame::identity()),
        Motion::Revolute(u) => IFrame {
            r: axis_rotation_enclosure(&u.into_inner(), q),
            p: IVec3::ZERO,
        },
        Motion::Prismatic(u) => IFrame {
            r: IMat3::point(&nalgebra::Matrix3::identity()),
            p: IVec3([q * u.x, q * u.y, q * u.z]),
        },
    };
    (o, m)
}

/// The interval parameter Jacobian of a frame chain over the joint box `[lo, hi]`.
///
/// As for DH chains, each column is built in the frame its motion acts in and rotated to the
/// world frame: `u × (p − o) = R_f (e × ᶠp)` with `ᶠp` the tool point in frame `f`, computed
/// from the tool inwards, so no two wide enclosures of world points are subtracted.
fn frame_jacobian_enclosure(chain: &FrameChain, lo: &[f64], hi: &[f64]) -> IntervalJacobian {
    let n = chain.joints.len();
    let mut k = 0;
    let parts: Vec<(IFrame, IFrame)> = chain
        .joints
        .iter()
        .map(|joint| {
            let q = if joint.motion.is_moving() {
                k += 1;
                Interval::new(lo[k - 1], hi[k - 1])
            } else {
                Interval::point(0.0)
            };
            joint_enclosure(&joint.origin, &joint.motion, q)
        })
        .collect();
    // parent[j]: the parent link of joint j in the world; joint[j] = parent[j] · origin_j (the
    // joint frame, before the motion); parent[n] the tip link.
    let mut parent = Vec::with_capacity(n + 1);
    let mut joint_frame = Vec::with_capacity(n);
    parent.push(IFrame::point(&chain.base));
    for (o, m) in &parts {
        let f = parent[parent.len() - 1].compose(o);
        joint_frame.push(f);
        parent.push(f.compose(m));
    }
    // child[j]: the tool point in joint j's child link; local[j]: in joint j's frame.
    let mut child = vec![IVec3::point(&chain.tool.p); n + 1];
    let mut local = vec![IVec3::ZERO; n];
    for j in (0..n).rev() {
        local[j] = parts[j].1.apply(&child[j + 1]);
        child[j] = parts[j].0.apply(&local[j]);
    }
    let zero = Interval::point(0.0);
    let translation = |f: &IFrame, axis: usize| {
        let u = f.r.column(axis);
        [u.0[0], u.0[1], u.0[2], zero, zero, zero]
    };
    // A rotation about local axis `e` of frame `f`, with the tool point at `b` in `f`.
    let rotation = |f: &IFrame, e: &IVec3, b: &IVec3| {
        let v = f.r.mul_vec(&e.cross(b));
        let w = f.r.mul_vec(e);
        [v.0[0], v.0[1], v.0[2], w.0[0], w.0[1], w.0[2]]
    };
    let unit = |axis: usize| {
        let mut e = IVec3::ZERO;
        e.0[axis] = Interval::point(1.0);
        e
    };
    let mut columns = Vec::with_capacity(source_count(chain));
    let mut offsets = Vec::new();
    for (j, joint) in chain.joints.iter().enumerate() {
        for axis in 0..3 {
            columns.push(translation(&parent[j], axis));
        }
        for axis in 0..3 {
            columns.push(rotation(&joint_frame[j], &unit(axis), &local[j]));
        }
        match joint.motion {
            Motion::Fixed => {}
            Motion::Revolute(u) => {
                offsets.push(columns.len());
                columns.push(rotation(
                    &joint_frame[j],
                    &IVec3::point(&u.into_inner()),
                    &local[j],
                ));
            }
            Motion::Prismatic(u) => {
                offsets.push(columns.len());
                let w = joint_frame[j].r.mul_vec(&IVec3::point(&u.into_inner()));
                columns.push([w.0[0], w.0[1], w.0[2], zero, zero, zero]);
            }
        }
    }
    for axis in 0..3 {
        columns.push(translation(&parent[n], axis));
    }
    for from in offsets {
        columns.push(columns[from]);
    }
    IntervalJacobian { columns }
}

/// Scratch space of either model.
#[derive(Clone, Debug, Default)]
pub struct RobotBuffers {
    dh: super::DhBuffers,
    frames: FrameBuffers,
    jacobian: JacobianWorkspace,
}

impl ChainModel for Robot {
    type Buffers = RobotBuffers;

    fn dof(&self) -> usize {
        Robot::dof(self)
    }

    fn source_count(&self) -> usize {
        Robot::source_count(self)
    }

    fn joint_kind(&self, j: usize) -> JointKind {
        Robot::joint_kind(self, j)
    }

    fn joint_limits(&self, j: usize) -> Option<(f64, f64)> {
        Robot::joint_limits(self, j)
    }

    fn reach(&self) -> f64 {
        match self {
            Robot::Dh(c) => ChainModel::reach(c),
            Robot::Frames(c) => ChainModel::reach(c),
        }
    }

    fn fk(&self, q: &[f64], _buffers: &mut RobotBuffers) -> Frame {
        Robot::fk(self, q)
    }

    fn joint_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut RobotBuffers,
        out: &mut Matrix6xX<f64>,
    ) -> Frame {
        match self {
            Robot::Dh(c) => c.joint_jacobian_into(q, &mut buffers.dh, out),
            Robot::Frames(c) => c.joint_jacobian_into(q, &mut buffers.frames, out),
        }
    }

    fn parameter_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut RobotBuffers,
        out: &mut Matrix6xX<f64>,
    ) {
        Robot::parameter_jacobian_into(self, q, &mut buffers.jacobian, out);
    }

    fn motions(&self) -> MotionTable {
        match self {
            Robot::Dh(c) => c.motions(),
            Robot::Frames(c) => c.motions(),
        }
    }

    fn jacobian_enclosure(&self, lo: &[f64], hi: &[f64]) -> IntervalJacobian {
        match self {
            Robot::Dh(c) => c.jacobian_enclosure(lo, hi),
            Robot::Frames(c) => c.jacobian_enclosure(lo, hi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::frames::testing::chain_and_pose;
    use crate::workspace::jacobian_derivative;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The enclosure over a box holds the point Jacobian at the box's corners and centre, and
        /// a point box holds the Jacobian at that pose.
        #[test]
        fn enclosure_holds_the_jacobian((chain, q) in chain_and_pose(), width in 0.0..0.3f64) {
            let lo: Vec<f64> = q.iter().map(|x| x - width).collect();
            let hi: Vec<f64> = q.iter().map(|x| x + width).collect();
            let e = chain.jacobian_enclosure(&lo, &hi);
            let mut buffers = FrameBuffers::default();
            let mut j = Matrix6xX::zeros(source_count(&chain));
            let inside = |j: &Matrix6xX<f64>, e: &IntervalJacobian| {
                (0..j.ncols()).all(|c| (0..6).all(|r| {
                    let i = e.columns[c][r];
                    let slack = 1e-12 * (1.0 + j[(r, c)].abs());
                    i.lo() - slack <= j[(r, c)] && j[(r, c)] <= i.hi() + slack
                }))
            };
            for sign in [-1.0, 0.0, 1.0] {
                let p: Vec<f64> = q.iter().map(|x| x + sign * width).collect();
                chain.parameter_jacobian_into(&p, &mut buffers, &mut j);
                prop_assert!(inside(&j, &e));
            }
            let point = chain.jacobian_enclosure(&q, &q);
            chain.parameter_jacobian_into(&q, &mut buffers, &mut j);
            prop_assert!(inside(&j, &point));
        }

        /// `∂J/∂q` from the motion table against central differences of the Jacobian.
        #[test]
        fn motion_table_gives_the_jacobian_derivative((chain, q) in chain_and_pose()) {
            let table = chain.motions();
            prop_assert_eq!(table.sources.len(), source_count(&chain));
            let mut buffers = FrameBuffers::default();
            let s = source_count(&chain);
            let mut j = Matrix6xX::zeros(s);
            chain.parameter_jacobian_into(&q, &mut buffers, &mut j);
            let mut dj = vec![Matrix6xX::zeros(s); q.len()];
            jacobian_derivative(&table, &j, &mut dj);
            let h = 1e-6;
            for k in 0..q.len() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let (mut jp, mut jm) = (Matrix6xX::zeros(s), Matrix6xX::zeros(s));
                chain.parameter_jacobian_into(&qp, &mut buffers, &mut jp);
                chain.parameter_jacobian_into(&qm, &mut buffers, &mut jm);
                let fd = (jp - jm) / (2.0 * h);
                prop_assert!((&fd - &dj[k]).abs().max() < 1e-6, "joint {}: {}", k, (&fd - &dj[k]).abs().max());
            }
        }

        /// The joint Jacobian is the geometric Jacobian of the kinematics module.
        #[test]
        fn joint_jacobian_is_the_geometric_one((chain, q) in chain_and_pose()) {
            let mut out = Matrix6xX::zeros(chain.dof());
            let tool = chain.joint_jacobian_into(&q, &mut FrameBuffers::default(), &mut out);
            let expected = crate::kinematics::frames::joint_jacobian(&chain, &q);
            prop_assert!((out - expected).abs().max() < 1e-14);
            prop_assert!((tool.p - fk(&chain, &q).p).norm() < 1e-14);
        }
    }
}
