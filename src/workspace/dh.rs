//! The Denavit–Hartenberg chain ([`crate::kinematics::Chain`]) as a [`ChainModel`]: everything in
//! the workspace module that knows the DH transform products lives in this file.
//!
//! Stages of the transform product (see [`SourceMotion::stage`]), link `j` 0-based, `n` joints:
//!
//! * modified, `Rx(αⱼ) Tx(aⱼ) · Rz(θⱼ₊₁) Tz(dⱼ₊₁)`: α, a at stage `2j`; θ, d and joint `j` at
//!   `2j + 1`;
//! * standard, `Rz(θⱼ) Tz(dⱼ) · Tx(aⱼ) Rx(αⱼ)`: θ, d and joint `j` at `2j`; α, a at `2j + 1`;
//! * the tool offset at `2n`, after every joint.

use super::interval::{IFrame, IMat3, IVec3, Interval};
use super::model::{
    ChainModel, IntervalJacobian, JointMotion, MotionKind, MotionTable, SourceMotion,
    write_joint_column,
};
use crate::error_model::{JacobianWorkspace, parameter_jacobian_into, source_count};
use crate::kinematics::{Chain, Convention, Frame, JointKind, Link, fk, link_frames};
use nalgebra::{Matrix6xX, Vector3};

/// Scratch space of the DH kinematics.
#[derive(Clone, Debug, Default)]
pub struct DhBuffers {
    frames: Vec<Frame>,
    jacobian: JacobianWorkspace,
}

/// Joint `j`'s axis frame: the frame whose z axis (through its origin) the joint turns about or
/// slides along. Frames are `frames[j]` after link `j`, and `base` before link 0.
fn joint_frame(chain: &Chain, frames: &[Frame], j: usize) -> Frame {
    match chain.convention {
        Convention::Modified => frames[j],
        Convention::Standard => {
            if j == 0 {
                chain.base
            } else {
                frames[j - 1]
            }
        }
    }
}

impl ChainModel for Chain {
    type Buffers = DhBuffers;

    fn dof(&self) -> usize {
        self.links.len()
    }

    fn source_count(&self) -> usize {
        source_count(self.links.len())
    }

    fn joint_kind(&self, j: usize) -> JointKind {
        self.links[j].joint
    }

    fn joint_limits(&self, j: usize) -> Option<(f64, f64)> {
        self.links[j].limits
    }

    fn reach(&self) -> f64 {
        Chain::reach(self)
    }

    fn fk(&self, q: &[f64], _buffers: &mut DhBuffers) -> Frame {
        fk(self, q)
    }

    fn joint_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut DhBuffers,
        out: &mut Matrix6xX<f64>,
    ) -> Frame {
        let n = self.links.len();
        debug_assert_eq!(out.ncols(), n);
        link_frames(self, q, &mut buffers.frames);
        let tool = buffers.frames[n];
        for (j, link) in self.links.iter().enumerate() {
            let f = joint_frame(self, &buffers.frames, j);
            let z: Vector3<f64> = f.r.column(2).into_owned();
            write_joint_column(out, j, link.joint, z, &f.p, &tool.p);
        }
        tool
    }

    fn parameter_jacobian_into(
        &self,
        q: &[f64],
        buffers: &mut DhBuffers,
        out: &mut Matrix6xX<f64>,
    ) {
        parameter_jacobian_into(self, q, &mut buffers.jacobian, out);
    }

    fn motions(&self) -> MotionTable {
        let n = self.links.len();
        // Stage of link j's x part (α, a) and z part (θ, d, the joint), by convention.
        let modified = self.convention == Convention::Modified;
        let x_stage = |j: usize| if modified { 2 * j } else { 2 * j + 1 };
        let z_stage = |j: usize| if modified { 2 * j + 1 } else { 2 * j };
        let at = |stage, kind| SourceMotion { stage, kind };
        let mut sources = Vec::with_capacity(source_count(n));
        for j in 0..n {
            // Source order [α, a, d, θ].
            sources.push(at(x_stage(j), MotionKind::Rotation));
            sources.push(at(x_stage(j), MotionKind::Translation));
            sources.push(at(z_stage(j), MotionKind::Translation));
            sources.push(at(z_stage(j), MotionKind::Rotation));
        }
        for _ in 0..3 {
            sources.push(at(2 * n, MotionKind::Translation));
        }
        let joints: Vec<JointMotion> = self
            .links
            .iter()
            .enumerate()
            .map(|(j, link)| JointMotion {
                stage: z_stage(j),
                kind: link.joint,
                column: 4 * n + 3 + j,
            })
            .collect();
        MotionTable::with_resolutions(sources, joints)
    }

    fn jacobian_enclosure(&self, lo: &[f64], hi: &[f64]) -> IntervalJacobian {
        dh_jacobian_enclosure(self, lo, hi)
    }
}

/// One link's transform over a box of its joint variable, in intervals.
fn link_enclosure(convention: Convention, link: &Link, q: Interval) -> IFrame {
    let alpha = Interval::point(link.alpha);
    let (sa, ca) = (alpha.sin(), alpha.cos());
    let (theta, d) = match link.joint {
        JointKind::Revolute => (q + Interval::point(link.theta), Interval::point(link.d)),
        JointKind::Prismatic => (Interval::point(link.theta), q + Interval::point(link.d)),
    };
    let (st, ct) = (theta.sin(), theta.cos());
    let a = Interval::point(link.a);
    let zero = Interval::point(0.0);
    // The closed forms of `kinematics::link_transform_sc`.
    match convention {
        Convention::Modified => IFrame {
            r: IMat3([
                [ct, -st, zero],
                [st * ca, ct * ca, -sa],
                [st * sa, ct * sa, ca],
            ]),
            p: IVec3([a, -(sa * d), ca * d]),
        },
        Convention::Standard => IFrame {
            r: IMat3([
                [ct, -(st * ca), st * sa],
                [st, ct * ca, -(ct * sa)],
                [zero, sa, ca],
            ]),
            p: IVec3([a * ct, a * st, d]),
        },
    }
}

/// The interval parameter Jacobian of a DH chain over the joint box `[lo, hi]`.
///
/// Each column is built in the frame its motion acts in, then rotated to the base frame:
/// `u × (p − o) = R_f (e × ᶠp)` with `e` the local axis and `ᶠp` the tool point in frame `f`,
/// computed from the tool end inwards. That avoids subtracting two wide enclosures of the base-
/// frame points `p` and `o`, which would add their widths.
fn dh_jacobian_enclosure(chain: &Chain, lo: &[f64], hi: &[f64]) -> IntervalJacobian {
    let n = chain.links.len();
    let links: Vec<IFrame> = chain
        .links
        .iter()
        .enumerate()
        .map(|(j, link)| link_enclosure(chain.convention, link, Interval::new(lo[j], hi[j])))
        .collect();
    // world[f]: frame f in the base frame; f = 0 before link 0, f = j + 1 after link j.
    let mut world = Vec::with_capacity(n + 1);
    world.push(IFrame::point(&chain.base));
    for link in &links {
        let next = world[world.len() - 1].compose(link);
        world.push(next);
    }
    // local[f]: the tool point in frame f.
    let mut local = vec![IVec3::point(&chain.tool.p); n + 1];
    for f in (0..n).rev() {
        local[f] = links[f].apply(&local[f + 1]);
    }
    let zero = Interval::point(0.0);
    let rotation_x = |f: usize| {
        let b = &local[f].0;
        let v = world[f].r.mul_vec(&IVec3([zero, -b[2], b[1]]));
        let w = world[f].r.column(0);
        [v.0[0], v.0[1], v.0[2], w.0[0], w.0[1], w.0[2]]
    };
    let rotation_z = |f: usize| {
        let b = &local[f].0;
        let v = world[f].r.mul_vec(&IVec3([-b[1], b[0], zero]));
        let w = world[f].r.column(2);
        [v.0[0], v.0[1], v.0[2], w.0[0], w.0[1], w.0[2]]
    };
    let translation = |f: usize, axis: usize| {
        let u = world[f].r.column(axis);
        [u.0[0], u.0[1], u.0[2], zero, zero, zero]
    };
    let mut columns = Vec::with_capacity(source_count(n));
    for j in 0..n {
        let (xf, zf) = match chain.convention {
            Convention::Modified => (j, j + 1),
            Convention::Standard => (j + 1, j),
        };
        columns.push(rotation_x(xf));
        columns.push(translation(xf, 0));
        columns.push(translation(zf, 2));
        columns.push(rotation_z(zf));
    }
    for axis in 0..3 {
        columns.push(translation(n, axis));
    }
    for (j, link) in chain.links.iter().enumerate() {
        let from = match link.joint {
            JointKind::Revolute => 4 * j + 3,
            JointKind::Prismatic => 4 * j + 2,
        };
        columns.push(columns[from]);
    }
    IntervalJacobian { columns }
}
