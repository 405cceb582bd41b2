//! One measure's nonlinear values for a chain of either model: the DH lane kernel
//! ([`super::nonlinear`]) or the frame chain's ([`super::frame_nonlinear`]).

use super::Settings;
use super::frame_nonlinear::FrameNonlinear;
use super::nonlinear::{Nonlinear, OnePose, PoseInput, PoseStream};
use crate::error_model::Robot;

/// One measure's nonlinear values for several tolerance sets of a chain of either model, each
/// in the lanes of its own kernel.
pub(crate) enum Plan<'a> {
    /// A DH chain.
    Dh(Nonlinear<'a>),
    /// A frame chain.
    Frames(FrameNonlinear<'a>),
}

impl<'a> Plan<'a> {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI).
    pub fn new(settings: &Settings, robot: &'a Robot, sets: &[&[f64]]) -> Self {
        match robot {
            Robot::Dh(chain) => Plan::Dh(Nonlinear::new(settings, chain, sets)),
            Robot::Frames(chain) => Plan::Frames(FrameNonlinear::new(settings, chain, sets)),
        }
    }

    /// Evaluates every pose of `poses`.
    pub fn run(&self, poses: &mut dyn PoseStream) {
        match self {
            Plan::Dh(plan) => plan.run(poses),
            Plan::Frames(plan) => plan.run(poses),
        }
    }

    /// The values at one pose: per set, (position m, orientation rad).
    pub fn at(&self, input: PoseInput<'_>) -> Vec<(f64, f64)> {
        let mut one = OnePose::new(input);
        self.run(&mut one);
        one.values
    }
}
