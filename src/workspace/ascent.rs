//! Local maximisation of a measure over a domain of joint values: projected gradient ascent with
//! Barzilai–Borwein steps and Armijo backtracking.
//!
//! Coordinates are scaled by the domain's width on each joint (`z = q / width`), so radians and
//! metres, wide and narrow ranges, weigh alike. Each step moves along the analytic gradient in
//! `z`, is projected back onto the domain (clamped into a box; for a task region's image,
//! brought back by the inverse kinematics) and accepted when it gains at least `10⁻⁴` of the
//! first-order prediction (Armijo); otherwise the step is halved. The next trial step is the
//! Barzilai–Borwein length `sᵀs / −sᵀy` of the last accepted move, which on a smooth maximum
//! converges far faster than a fixed step.
//!
//! Constants: first step 5 % of the domain's width along the largest gradient component; a
//! search ends when an accepted move is below `10⁻¹⁰` of the widths, when no step down to
//! `10⁻¹²` of the widths gains, or after `max_iterations` steps.

use super::measure::{Objective, Scratch};
use super::model::ChainModel;
use super::region::JointBox;

/// Where a local search may go: a box, or the joint-space image of a task region.
pub(crate) trait Domain<M: ChainModel>: Sync {
    /// The domain's width on each joint (0 holds the joint where it is).
    fn scale(&self) -> &[f64];

    /// Moves `q` onto the domain; `false` if that fails (the step is then refused).
    fn project(&self, model: &M, q: &mut [f64], buffers: &mut M::Buffers) -> bool;

    /// Removes from an ascent direction at `q` (scaled coordinates) what the domain's active
    /// constraints forbid, so that what [`Domain::project`] leaves of the step still ascends. A
    /// box needs nothing: clamping handles its faces exactly.
    fn feasible_direction(
        &self,
        _model: &M,
        _q: &[f64],
        _direction: &mut [f64],
        _buffers: &mut M::Buffers,
    ) {
    }
}

/// A box's scale, kept with it.
pub(crate) struct BoxDomain<'a> {
    pub(crate) region: &'a JointBox,
    pub(crate) widths: Vec<f64>,
}

impl<'a> BoxDomain<'a> {
    pub(crate) fn new(region: &'a JointBox) -> Self {
        BoxDomain {
            region,
            widths: region.widths(),
        }
    }
}

impl<M: ChainModel> Domain<M> for BoxDomain<'_> {
    fn scale(&self) -> &[f64] {
        &self.widths
    }

    fn project(&self, _model: &M, q: &mut [f64], _buffers: &mut M::Buffers) -> bool {
        self.region.clamp(q);
        true
    }
}

/// The end of one local search.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalMaximum {
    /// Joint values (rad or m).
    pub q: Vec<f64>,
    /// The measure there (m or rad).
    pub value: f64,
    /// Ascent steps taken.
    pub iterations: usize,
    /// Whether the search stopped by its convergence test rather than its step limit.
    pub converged: bool,
}

const ARMIJO: f64 = 1e-4;
const FIRST_STEP: f64 = 0.05;
const CONVERGED_MOVE: f64 = 1e-10;
const SMALLEST_STEP: f64 = 1e-12;

/// How an iteration ended.
enum Checkpoint {
    Continue,
    Converged,
    IterationLimit,
}

/// One local search in progress.
pub(crate) struct Ascent<'a, M: ChainModel, D: Domain<M>> {
    model: &'a M,
    objective: &'a Objective,
    domain: &'a D,
    scratch: &'a mut Scratch<M>,
    q: Vec<f64>,
    value: f64,
    /// Gradient in scaled coordinates: `∂m/∂zₖ = widthₖ · ∂m/∂qₖ`.
    gradient: Vec<f64>,
    /// The next trial step length (scaled coordinates, per unit gradient).
    step: f64,
    iterations: usize,
    max_iterations: usize,
}

impl<'a, M: ChainModel, D: Domain<M>> Ascent<'a, M, D> {
    /// A search from `start`, which must lie in the domain.
    pub(crate) fn new(
        model: &'a M,
        objective: &'a Objective,
        domain: &'a D,
        scratch: &'a mut Scratch<M>,
        start: Vec<f64>,
        max_iterations: usize,
    ) -> Self {
        let mut ascent = Ascent {
            model,
            objective,
            domain,
            scratch,
            gradient: vec![0.0; start.len()],
            q: start,
            value: 0.0,
            step: 0.0,
            iterations: 0,
            max_iterations,
        };
        ascent.value = ascent.evaluate_gradient();
        let largest = ascent.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        ascent.step = if largest > 0.0 {
            FIRST_STEP / largest
        } else {
            0.0
        };
        ascent
    }

    /// Runs to the end.
    pub(crate) fn run(mut self) -> LocalMaximum {
        let converged = loop {
            match self.iterate() {
                Checkpoint::Continue => {}
                Checkpoint::Converged => break true,
                Checkpoint::IterationLimit => break false,
            }
        };
        LocalMaximum {
            q: self.q,
            value: self.value,
            iterations: self.iterations,
            converged,
        }
    }

    /// The measure and the scaled gradient at `self.q`.
    fn evaluate_gradient(&mut self) -> f64 {
        let m = self.objective.value_and_gradient(
            self.model,
            &self.q,
            self.scratch,
            &mut self.gradient,
        );
        for (g, w) in self.gradient.iter_mut().zip(self.domain.scale()) {
            *g *= w;
        }
        m
    }

    /// One step: a line search along the gradient, then the next trial length.
    fn iterate(&mut self) -> Checkpoint {
        if self.iterations >= self.max_iterations {
            return Checkpoint::IterationLimit;
        }
        self.iterations += 1;
        if self.step <= 0.0 {
            return Checkpoint::Converged;
        }
        let Some((q, value, moved)) = self.line_search() else {
            return Checkpoint::Converged;
        };
        let old_gradient = self.gradient.clone();
        let scale = self.domain.scale().to_vec();
        // Scaled move s and gradient change y, for the Barzilai–Borwein length.
        let s: Vec<f64> = q
            .iter()
            .zip(&self.q)
            .zip(&scale)
            .map(|((a, b), w)| if *w > 0.0 { (a - b) / w } else { 0.0 })
            .collect();
        self.q = q;
        self.value = value;
        // Its value is `value` again; only the gradient is new.
        let _ = self.evaluate_gradient();
        if moved < CONVERGED_MOVE {
            return Checkpoint::Converged;
        }
        let ss: f64 = s.iter().map(|x| x * x).sum();
        let sy: f64 = s
            .iter()
            .zip(self.gradient.iter().zip(&old_gradient))
            .map(|(s, (g, g0))| s * (g - g0))
            .sum();
        // For a maximum, curvature along s is negative: sᵀy < 0. Otherwise grow the last step.
        self.step = if sy < 0.0 { ss / -sy } else { 2.0 * self.step };
        Checkpoint::Continue
    }

    /// Halves the trial step from `self.step` until the projected move gains enough (Armijo).
    /// Returns the accepted pose, its value and the move's largest scaled component.
    fn line_search(&mut self) -> Option<(Vec<f64>, f64, f64)> {
        let scale = self.domain.scale();
        let mut direction = self.gradient.clone();
        self.domain.feasible_direction(
            self.model,
            &self.q,
            &mut direction,
            &mut self.scratch.model,
        );
        let largest = direction.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let mut step = self.step;
        let mut trial = self.q.clone();
        while step * largest >= SMALLEST_STEP {
            for k in 0..trial.len() {
                trial[k] = self.q[k] + step * direction[k] * scale[k];
            }
            if self
                .domain
                .project(self.model, &mut trial, &mut self.scratch.model)
            {
                // First-order gain of the projected move, and its size in scaled coordinates.
                let mut predicted = 0.0;
                let mut moved = 0.0f64;
                for k in 0..trial.len() {
                    if scale[k] > 0.0 {
                        let dz = (trial[k] - self.q[k]) / scale[k];
                        predicted += self.gradient[k] * dz;
                        moved = moved.max(dz.abs());
                    }
                }
                if moved == 0.0 {
                    // Pinned against the domain's edge: a constrained stationary point.
                    return None;
                }
                let value = self.objective.value(self.model, &trial, self.scratch);
                if value >= self.value + ARMIJO * predicted.max(0.0) && value > self.value {
                    self.step = step;
                    return Some((trial, value, moved));
                }
                if value >= self.value && moved < CONVERGED_MOVE {
                    return None;
                }
            }
            step *= 0.5;
        }
        None
    }
}
