//! Calibration on the nonlinear model: a perturbed robot's forward kinematics, its measurement at
//! the calibration poses, and the identification of its calibrated sources by Gauss–Newton.
//!
//! # The identification
//! The measurements are the robot's own tool frames at the calibration poses (its exact forward
//! kinematics) plus noise. The identified model `δ̂` (zero but at the calibrated sources) is found
//! by Gauss–Newton on the nonlinear model with the Jacobian frozen at the nominal robot (the
//! chord, or simplified, Gauss–Newton method):
//!
//! ```text
//! δ̂₀ = 0,   δ̂ₖ₊₁ = δ̂ₖ + A_c⁺ r(δ̂ₖ),   r(δ̂) = measured − model(δ̂)   (m values)
//! ```
//!
//! with the residual `r` of a pose the position difference and the rotation vector of
//! `R_measured R_modelᵀ`. The first step needs no forward kinematics of the model (it is the
//! nominal robot), and reuses the precomputed pseudoinverse like every other step. The iteration
//! converges linearly at a rate of the order of the change of the Jacobian over the error
//! (relative errors of 10⁻³ give a contraction near 10⁻³ per step), so a few steps reach the
//! nonlinear least-squares solution to far below the tolerances; the tests compare the result
//! with the linear prediction.

use super::{LinearCalibration, Measured};
use crate::error_model::frames::perturb_into;
use crate::kinematics::frames::FrameChain;
use crate::kinematics::trig::sin_cos_small;
use crate::kinematics::{Chain, Convention, Frame, JointKind, link_transform_sc, rotation_vector};
use crate::workspace::ChainModel;
use nalgebra::Vector3;

/// A chain model whose forward kinematics can be evaluated with its sources perturbed: the
/// as-built robot of the nonlinear simulation.
///
/// `delta` is a vector of source errors in source order (SI), as the columns of the parameter
/// Jacobian. A [`Self::Robot`] is the perturbed static geometry, prepared once and evaluated at
/// many poses; joint-resolution entries are not part of it (they move from pose to pose) and
/// are added to the joint values by [`Self::fk_perturbed`].
pub trait PerturbedModel: ChainModel {
    /// The perturbed static geometry.
    type Robot: Clone + Send;

    /// The nominal robot.
    fn nominal_robot(&self) -> Self::Robot;

    /// The robot with its static sources shifted by `delta` (joint-resolution entries ignored).
    fn robot_into(&self, delta: &[f64], out: &mut Self::Robot);

    /// The tool frame of `robot` at joint values `q`.
    fn fk_robot(&self, robot: &Self::Robot, q: &[f64]) -> Frame;

    /// What a pose's forward kinematics share whatever the robot, computed once per pose.
    type Pose: Clone + Send + Sync;

    /// Joint values `q` prepared for [`Self::fk_at`].
    fn prepare(&self, q: &[f64]) -> Self::Pose;

    /// The tool frame of `robot` at the pose `pose` was prepared from, each joint further off by
    /// `dq` (joint order; empty for none); `q` is that pose's joint values plus `dq`. The same
    /// frame as [`Self::fk_robot`] at `q`, to rounding.
    fn fk_at(&self, robot: &Self::Robot, pose: &Self::Pose, q: &[f64], dq: &[f64]) -> Frame;

    /// The tool frame with every source shifted by `delta`, joint resolutions included.
    fn fk_perturbed(&self, q: &[f64], delta: &[f64], _buffers: &mut Self::Buffers) -> Frame {
        let mut robot = self.nominal_robot();
        self.robot_into(delta, &mut robot);
        let mut q = q.to_vec();
        for (qj, joint) in q.iter_mut().zip(self.motions().joints) {
            *qj += delta[joint.column];
        }
        self.fk_robot(&robot, &q)
    }
}

/// A DH link prepared for forward kinematics: its twist's sine and cosine, length, offset and
/// angle, perturbed, and the errors of its angle (with their sine and cosine) and offset.
#[derive(Clone, Copy, Debug, Default)]
pub struct DhLink {
    sa: f64,
    ca: f64,
    a: f64,
    d: f64,
    theta: f64,
    dtheta: f64,
    sdt: f64,
    cdt: f64,
    dd: f64,
    prismatic: bool,
}

/// The nominal part of one DH link at one pose: sin and cos of its angle `θ + q` (or `θ` for a
/// prismatic joint) and its offset `d` (or `d + q`).
#[derive(Clone, Copy, Debug)]
pub struct DhPoseLink {
    st: f64,
    ct: f64,
    d: f64,
}

/// A perturbed DH chain (see [`PerturbedModel`]).
#[derive(Clone, Debug)]
pub struct DhRobot {
    links: Vec<DhLink>,
    tool: Frame,
}

impl PerturbedModel for Chain {
    type Robot = DhRobot;

    fn nominal_robot(&self) -> DhRobot {
        let mut r = DhRobot {
            links: vec![DhLink::default(); self.dof()],
            tool: self.tool,
        };
        self.robot_into(&vec![0.0; ChainModel::source_count(self)], &mut r);
        r
    }

    /// The shifts of [`crate::error_model::perturb`]: link `j`'s α, a, d, θ by entries
    /// `4j..4j+4`, the tool offset (flange axes) by `4n..4n+3`.
    fn robot_into(&self, delta: &[f64], out: &mut DhRobot) {
        let n = self.dof();
        debug_assert_eq!(delta.len(), ChainModel::source_count(self));
        out.links.resize(n, DhLink::default());
        for (j, (link, o)) in self.links.iter().zip(out.links.iter_mut()).enumerate() {
            let (sa, ca) = (link.alpha + delta[4 * j]).sin_cos();
            let dtheta = delta[4 * j + 3];
            let (sdt, cdt) = sin_cos_small(dtheta);
            *o = DhLink {
                sa,
                ca,
                a: link.a + delta[4 * j + 1],
                d: link.d + delta[4 * j + 2],
                theta: link.theta + dtheta,
                dtheta,
                sdt,
                cdt,
                dd: delta[4 * j + 2],
                prismatic: link.joint == JointKind::Prismatic,
            };
        }
        out.tool = self.tool;
        for axis in 0..3 {
            out.tool.p[axis] += delta[4 * n + axis];
        }
    }

    fn fk_robot(&self, robot: &DhRobot, q: &[f64]) -> Frame {
        fk_dh(self.convention, self.base, robot, q)
    }

    type Pose = Vec<DhPoseLink>;

    fn prepare(&self, q: &[f64]) -> Vec<DhPoseLink> {
        self.links
            .iter()
            .zip(q)
            .map(|(link, &qj)| {
                let (theta, d) = link.joint_values(qj);
                let (st, ct) = theta.sin_cos();
                DhPoseLink { st, ct, d }
            })
            .collect()
    }

    /// The angle `θ + q + δθ + dq` by angle addition from the pose's `θ + q` and the error
    /// `δθ + dq`, whose sine and cosine ([`sin_cos_small`]) are the robot's own without `dq`: no
    /// library sine or cosine per link and pose.
    fn fk_at(&self, robot: &DhRobot, pose: &Vec<DhPoseLink>, _q: &[f64], dq: &[f64]) -> Frame {
        let mut t = self.base;
        for (j, (l, n)) in robot.links.iter().zip(pose).enumerate() {
            let e = dq.get(j).copied().unwrap_or(0.0);
            let (sdt, cdt, dd) = if l.prismatic {
                (l.sdt, l.cdt, l.dd + e)
            } else if e == 0.0 {
                (l.sdt, l.cdt, l.dd)
            } else {
                let (s, c) = sin_cos_small(l.dtheta + e);
                (s, c, l.dd)
            };
            let st = n.st * cdt + n.ct * sdt;
            let ct = n.ct * cdt - n.st * sdt;
            t = t * link_transform_sc(self.convention, l.sa, l.ca, l.a, st, ct, n.d + dd);
        }
        t * robot.tool
    }
}

fn fk_dh(convention: Convention, base: Frame, robot: &DhRobot, q: &[f64]) -> Frame {
    let mut t = base;
    for (l, &qj) in robot.links.iter().zip(q) {
        let (theta, d) = if l.prismatic {
            (l.theta, l.d + qj)
        } else {
            (l.theta + qj, l.d)
        };
        let (st, ct) = theta.sin_cos();
        t = t * link_transform_sc(convention, l.sa, l.ca, l.a, st, ct, d);
    }
    t * robot.tool
}

/// A frame chain perturbed is the as-built chain of the frame error model
/// ([`crate::error_model::frames::perturb`]): six errors on every joint origin, the zero offsets
/// of the moving joints folded into their origins, and the tool offset. The frame-chain Monte
/// Carlo builds its robots the same way.
impl PerturbedModel for FrameChain {
    type Robot = FrameChain;

    fn nominal_robot(&self) -> FrameChain {
        self.clone()
    }

    fn robot_into(&self, delta: &[f64], out: &mut FrameChain) {
        perturb_into(self, delta, out);
    }

    fn fk_robot(&self, robot: &FrameChain, q: &[f64]) -> Frame {
        crate::kinematics::frames::fk(robot, q)
    }

    type Pose = ();

    fn prepare(&self, _q: &[f64]) {}

    fn fk_at(&self, robot: &FrameChain, _pose: &(), q: &[f64], _dq: &[f64]) -> Frame {
        crate::kinematics::frames::fk(robot, q)
    }
}

/// The difference `[p − p₀; rotvec(R R₀ᵀ)]` of two frames, in the base frame: what a row of the
/// parameter Jacobian predicts to first order.
pub fn frame_difference(f: &Frame, f0: &Frame) -> [f64; 6] {
    let dp = f.p - f0.p;
    let w: Vector3<f64> = rotation_vector(&(f.r * f0.r.transpose()));
    [dp[0], dp[1], dp[2], w[0], w[1], w[2]]
}

/// The identification of one robot's calibrated sources from its measurements (see the module
/// documentation), with the nominal frames and the joint-resolution columns precomputed.
pub struct Identifier<'a, M: PerturbedModel> {
    model: &'a M,
    calibration: &'a LinearCalibration,
    /// Calibration poses, flat.
    poses: Vec<f64>,
    /// The calibration poses prepared for [`PerturbedModel::fk_at`].
    prepared: Vec<M::Pose>,
    /// The nominal robot's frames at the calibration poses.
    nominal: Vec<Frame>,
    dof: usize,
}

/// Scratch space of an [`Identifier`], one per thread.
#[derive(Clone, Debug)]
pub struct IdentifyBuffers<R> {
    robot: R,
    residual: Vec<f64>,
    step: Vec<f64>,
}

impl<'a, M: PerturbedModel> Identifier<'a, M> {
    /// The identifier of `calibration`, built at `poses` of `model`.
    pub fn new(model: &'a M, calibration: &'a LinearCalibration, poses: &[&[f64]]) -> Self {
        let nominal_robot = model.nominal_robot();
        let nominal = poses
            .iter()
            .map(|q| model.fk_robot(&nominal_robot, q))
            .collect();
        Identifier {
            model,
            calibration,
            prepared: poses.iter().map(|q| model.prepare(q)).collect(),
            poses: poses.iter().flat_map(|q| q.iter().copied()).collect(),
            nominal,
            dof: model.dof(),
        }
    }

    /// Number of calibration poses.
    pub fn pose_count(&self) -> usize {
        self.nominal.len()
    }

    /// Calibration pose `k` prepared for [`PerturbedModel::fk_at`].
    pub fn prepared(&self, k: usize) -> &M::Pose {
        &self.prepared[k]
    }

    /// Calibration pose `k`.
    pub fn pose(&self, k: usize) -> &[f64] {
        &self.poses[k * self.dof..(k + 1) * self.dof]
    }

    /// Fresh buffers.
    pub fn buffers(&self) -> IdentifyBuffers<M::Robot> {
        let m = self.calibration.measured.rows() * self.pose_count();
        IdentifyBuffers {
            robot: self.model.nominal_robot(),
            residual: vec![0.0; m],
            step: vec![0.0; self.calibration.calibrated.len()],
        }
    }

    /// Identifies the calibrated sources from `measured` (one frame a calibration pose) with
    /// `iterations` Gauss–Newton steps; `delta_hat` (S values) comes out zero but at the
    /// calibrated sources. `orientation_noise` (3 a pose) is added to the measured rotation
    /// vectors (measured poses only; empty otherwise).
    pub fn identify(
        &self,
        measured: &[Frame],
        orientation_noise: &[f64],
        iterations: usize,
        buffers: &mut IdentifyBuffers<M::Robot>,
        delta_hat: &mut [f64],
    ) {
        let rows = self.calibration.measured.rows();
        delta_hat.fill(0.0);
        for it in 0..iterations {
            if it > 0 {
                self.model.robot_into(delta_hat, &mut buffers.robot);
            }
            for (k, f) in measured.iter().enumerate() {
                let model_frame = if it == 0 {
                    self.nominal[k]
                } else {
                    self.model
                        .fk_at(&buffers.robot, &self.prepared[k], self.pose(k), &[])
                };
                let r = &mut buffers.residual[rows * k..rows * (k + 1)];
                if rows == 3 {
                    // Positions only: no rotation vector to compute.
                    let dp = f.p - model_frame.p;
                    r.copy_from_slice(dp.as_slice());
                } else {
                    r.copy_from_slice(&frame_difference(f, &model_frame));
                }
                if rows == 6 && !orientation_noise.is_empty() {
                    for a in 0..3 {
                        r[3 + a] += orientation_noise[3 * k + a];
                    }
                }
            }
            gauss_newton_step(
                self.calibration,
                &buffers.residual,
                &mut buffers.step,
                delta_hat,
            );
        }
    }

    /// What is measured at each pose.
    pub fn measured(&self) -> Measured {
        self.calibration.measured
    }
}

/// One step of the identification: `δ̂ += A_c⁺ r` at the calibrated sources of `calibration`,
/// for the residual `r` (m values); `step` (c values) is scratch.
pub fn gauss_newton_step(
    calibration: &LinearCalibration,
    residual: &[f64],
    step: &mut [f64],
    delta_hat: &mut [f64],
) {
    // step = A_c⁺ r (pinv column-major: c × m).
    let c = calibration.calibrated.len();
    step.fill(0.0);
    let data = calibration.pseudoinverse().as_slice();
    for (i, &r) in residual.iter().enumerate() {
        if r != 0.0 {
            let col = &data[c * i..c * (i + 1)];
            for (s, &p) in step.iter_mut().zip(col) {
                *s += p * r;
            }
        }
    }
    for (&k, &s) in calibration.calibrated.iter().zip(step.iter()) {
        delta_hat[k] += s;
    }
}
