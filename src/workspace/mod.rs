//! The accuracy target over a whole workspace region, not only at sampled poses.
//!
//! For given tolerances the measure of a target at pose `q` is `m(q) = linear_error(settings,
//! R(q), t)` ([`crate::measures::linear_error`]), with `R` the target's rows of the parameter
//! Jacobian `J(q)`. This module finds where in a region `m` is largest, and proves how large it
//! can be:
//!
//! | file | what it holds |
//! |---|---|
//! | `region.rs` | joint-space boxes, task-space regions (box, cylinder, ball; orientation fixed, free or in a cone), configuration choices |
//! | `model.rs` | what a chain model provides ([`ChainModel`]); `∂J/∂q` for any model of elementary motions |
//! | `dh.rs` | the Denavit–Hartenberg chain as a model: the only DH-specific file |
//! | `frames.rs` | the URDF-style frame chain as a model, and the robot of either model |
//! | `measure.rs` | targets, tolerances, the measure's value, gradient and interval bounds |
//! | `interval.rs` | interval arithmetic with outward rounding |
//! | `sequence.rs` | space-filling (Sobol) points |
//! | `ik.rs` | numerical inverse kinematics: damped least squares from many starts |
//! | `image.rs` | task regions mapped to joint space, and the worst-pose search over that image |
//! | `search.rs`, `ascent.rs` | the worst-pose search: starts, local ascent, distinct maxima |
//! | `bound.rs` | the certified bound: branch and bound over joint boxes with interval enclosures |
//! | `coverage.rs` | the statistical statement: N uniform poses, the rule of three |
//!
//! Everything is SI inside: metres and radians.
//!
//! # Using it
//!
//! Validate once: a [`JointBox`] or a [`TaskRegion`] with a [`Configuration`], [`Tolerances`];
//! then one [`Objective`] per measure and [`Target`]. Then, for a joint box,
//! [`worst_pose`] (or [`worst_poses`] for every measure and target), [`certify`] for a proven
//! bound, [`sample_coverage`] for the statistical statement; for a task region, [`task_image`]
//! (its joint-space poses and the unreachable samples) and [`worst_pose_in_task_region`].
//! [`solve_ik`] is the inverse kinematics on its own.
//!
//! # Another chain model
//!
//! Every algorithm takes any [`ChainModel`]. `dh.rs` implements it for the Denavit–Hartenberg
//! [`crate::kinematics::Chain`]; a model of URDF-like frames `Tⱼ = Trans(xyz) · R(rpy) ·
//! Motion(axis, q)` implements the same methods: its forward kinematics and joint Jacobian, its
//! parameter Jacobian, the stage and kind of each source's elementary motion
//! ([`MotionTable`]; `∂J/∂q` then follows without new code), and the interval enclosure of its
//! Jacobian over a joint box (the product of interval frames, as `dh.rs` does for DH links).

mod ascent;
mod bound;
pub(crate) mod coverage;
mod dh;
mod error;
mod frames;
mod ik;
mod image;
pub mod interval;
mod measure;
mod model;
mod region;
mod search;
mod sequence;

pub use ascent::LocalMaximum;
pub use bound::{BoundOptions, BoundStop, BoxBound, Certificate, box_bound, certify};
pub use coverage::{
    CoverageBound, TaskCoverageBound, TaskSample, sample_coverage, sample_task_coverage,
};
pub use dh::DhBuffers;
pub use error::WorkspaceError;
pub use frames::{FrameBuffers, RobotBuffers};
pub use ik::{IkOptions, IkResult, IkSolution, solve_ik, solve_ik_from};
pub use image::{
    ImageOptions, ImagePose, TaskImage, TaskSearch, Unreachable, UnreachablePose, task_image,
    worst_pose_in_task_region, worst_pose_in_task_region_seeded,
};
pub use measure::{Objective, Scratch, Target, Tolerances};
pub use model::{
    ChainModel, IntervalJacobian, JointMotion, MotionKind, MotionTable, SourceMotion,
    jacobian_derivative, jacobian_derivative_enclosure, jacobian_derivative_enclosure_part,
};
pub use region::{
    Configuration, Cylinder, JointBox, JointRange, JointSign, OrientationRegion, OrientationTarget,
    PointRegion, PoseTarget, TaskRegion,
};
pub use search::{
    SearchCoverage, SearchOptions, WorstPose, worst_pose, worst_pose_seeded, worst_poses,
};
pub use sequence::Sobol;

#[cfg(test)]
mod tests;
