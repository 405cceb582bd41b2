//! One robot type for both chain models: a Denavit–Hartenberg [`Chain`] or a URDF-style
//! [`FrameChain`]. Everything past the problem file (analysis, allocation, check, Monte Carlo,
//! workspace) takes a [`Robot`] and asks it for its sources, its forward kinematics, its
//! parameter Jacobian and its as-built tool pose; only the fast DH lane kernels look inside.

use super::frames::{self, FrameGroup, FrameSourceKind};
use super::{Group, JacobianWorkspace, Source, SourceKind};
use crate::kinematics::frames::{FrameChain, Motion};
use crate::kinematics::{Chain, Frame, JointKind};
use nalgebra::{Matrix6xX, Vector3};

/// A serial chain of either model.
// One per problem: the size difference between the variants costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Robot {
    /// A Denavit–Hartenberg chain (modified or standard).
    Dh(Chain),
    /// A chain of URDF joints between two links.
    Frames(FrameChain),
}

impl Robot {
    /// The DH chain, if it is one.
    pub fn dh(&self) -> Option<&Chain> {
        match self {
            Robot::Dh(c) => Some(c),
            Robot::Frames(_) => None,
        }
    }

    /// The frame chain, if it is one.
    pub fn frames(&self) -> Option<&FrameChain> {
        match self {
            Robot::Frames(c) => Some(c),
            Robot::Dh(_) => None,
        }
    }

    /// Number of moving joints: the length of a joint-value vector.
    pub fn dof(&self) -> usize {
        match self {
            Robot::Dh(c) => c.dof(),
            Robot::Frames(c) => c.dof(),
        }
    }

    /// Number of error sources.
    pub fn source_count(&self) -> usize {
        match self {
            Robot::Dh(c) => super::source_count(c.dof()),
            Robot::Frames(c) => frames::source_count(c),
        }
    }

    /// Moving joint `k`'s kind (revolute or prismatic; a continuous joint is revolute).
    pub fn joint_kind(&self, k: usize) -> JointKind {
        match self {
            Robot::Dh(c) => c.links[k].joint,
            Robot::Frames(c) => {
                let j = c.moving_joints()[k];
                match c.joints[j].motion {
                    Motion::Prismatic(_) => JointKind::Prismatic,
                    _ => JointKind::Revolute,
                }
            }
        }
    }

    /// Moving joint `k`'s limits (rad or m), if any.
    pub fn joint_limits(&self, k: usize) -> Option<(f64, f64)> {
        match self {
            Robot::Dh(c) => c.links[k].limits,
            Robot::Frames(c) => c.joints[c.moving_joints()[k]].limits,
        }
    }

    /// Moving joint `k`'s name: `q1`, `q2`, … for a DH chain, the URDF joint name for a frame
    /// chain.
    pub fn joint_name(&self, k: usize) -> String {
        match self {
            Robot::Dh(_) => format!("q{}", k + 1),
            Robot::Frames(c) => c.joints[c.moving_joints()[k]].name.clone(),
        }
    }

    /// The error sources, in source order: [`super::sources`] for DH, [`frames::sources`] (with
    /// the frame groups mapped onto [`Group`]) for a frame chain.
    pub fn sources(&self) -> Vec<Source> {
        match self {
            Robot::Dh(c) => super::sources(c),
            Robot::Frames(c) => {
                let mut resolution = 0;
                frames::sources(c)
                    .into_iter()
                    .map(|s| {
                        let (kind, group) = match (s.kind, s.group) {
                            (FrameSourceKind::Tool { axis }, _) => {
                                (SourceKind::Tool { axis }, Group::Tool)
                            }
                            (FrameSourceKind::Joint { .. }, FrameGroup::Resolution) => {
                                resolution += 1;
                                (
                                    SourceKind::JointResolution {
                                        joint: resolution - 1,
                                    },
                                    Group::Joint,
                                )
                            }
                            (FrameSourceKind::Joint { joint, component }, g) => (
                                SourceKind::Frame { joint, component },
                                match g {
                                    FrameGroup::Translation => Group::Translation,
                                    FrameGroup::Rotation => Group::Rotation,
                                    FrameGroup::Tool => Group::Tool,
                                    _ => Group::Offset,
                                },
                            ),
                        };
                        Source {
                            kind,
                            name: s.name,
                            group,
                            dimension: s.dimension,
                        }
                    })
                    .collect()
            }
        }
    }

    /// For each source, the joint (index into the frame chain's joints) it belongs to; `None`
    /// for the tool and for every source of a DH chain.
    pub fn source_joints(&self) -> Vec<Option<usize>> {
        match self {
            Robot::Dh(c) => vec![None; super::source_count(c.dof())],
            Robot::Frames(c) => frames::sources(c).iter().map(|s| s.joint()).collect(),
        }
    }

    /// Forward kinematics: the tool frame in the world frame.
    pub fn fk(&self, q: &[f64]) -> Frame {
        match self {
            Robot::Dh(c) => crate::kinematics::fk(c, q),
            Robot::Frames(c) => crate::kinematics::frames::fk(c, q),
        }
    }

    /// The tool frame of the as-built robot whose sources are off by `delta` (source order, SI):
    /// the nonlinear model the linear one approximates.
    pub fn as_built_fk(&self, q: &[f64], delta: &[f64]) -> Frame {
        match self {
            Robot::Dh(c) => {
                let (built, qb) = super::perturb(c, q, delta);
                crate::kinematics::fk(&built, &qb)
            }
            Robot::Frames(c) => {
                let (built, qb) = frames::perturb(c, q, delta);
                crate::kinematics::frames::fk(&built, &qb)
            }
        }
    }

    /// The 6 × S parameter Jacobian at `q` into `out` (rows `[v; ω]`, world frame).
    pub fn parameter_jacobian_into(
        &self,
        q: &[f64],
        ws: &mut JacobianWorkspace,
        out: &mut Matrix6xX<f64>,
    ) {
        match self {
            Robot::Dh(c) => super::parameter_jacobian_into(c, q, ws, out),
            Robot::Frames(c) => frames::parameter_jacobian_into(c, q, &mut ws.frame_model, out),
        }
    }

    /// The 6 × S parameter Jacobian at `q`.
    pub fn parameter_jacobian(&self, q: &[f64]) -> Matrix6xX<f64> {
        let mut out = Matrix6xX::zeros(self.source_count());
        self.parameter_jacobian_into(q, &mut JacobianWorkspace::new(), &mut out);
        out
    }

    /// A characteristic length (m): for DH the sum of link lengths, offsets, prismatic strokes
    /// and the tool offset; for a frame chain [`FrameChain::reach`].
    pub fn reach(&self) -> f64 {
        match self {
            Robot::Dh(c) => c.reach(),
            Robot::Frames(c) => c.reach(),
        }
    }

    /// The tool offset (m) in the flange or tip link's axes.
    pub fn tool_offset(&self) -> Vector3<f64> {
        match self {
            Robot::Dh(c) => c.tool.p,
            Robot::Frames(c) => c.tool.p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::assert_jacobian_is_the_derivative;
    use proptest::prelude::*;

    /// A random robot of either model with a pose: DH chains of 1 to 6 links (both conventions,
    /// revolute and prismatic joints), frame chains (oblique axes, prismatic and fixed joints),
    /// each with a random base and tool.
    fn robot_and_pose() -> impl Strategy<Value = (Robot, Vec<f64>)> {
        prop_oneof![
            crate::test_support::dh_chain_and_pose(1..7).prop_map(|(c, q)| (Robot::Dh(c), q)),
            crate::kinematics::frames::testing::chain_and_pose()
                .prop_map(|(c, q)| (Robot::Frames(c), q)),
        ]
    }

    proptest! {
        // About 256 of each model (the two tests this one replaced ran 256 DH and 64 frame
        // chains).
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Every column of either model's parameter Jacobian against central differences of the
        /// forward kinematics of the as-built robot, over random robots and poses.
        #[test]
        fn jacobian_is_the_derivative_of_the_as_built_fk((robot, q) in robot_and_pose()) {
            assert_jacobian_is_the_derivative(&robot, &q);
        }
    }
}
