//! The cost of accuracy: allocations over a range of position targets.

use super::{AllocateOptions, Allocation, Status, solve};
use crate::error::Error;
use crate::measures::Measure;
use crate::problem::Problem;

/// A Pareto sweep: one allocation per position target.
#[derive(Clone, Debug)]
pub struct Pareto {
    /// One allocation per target, in order: its target (`targets.position`, m), status, optimal
    /// cost, marginal cost `d cost*/d T` (cost per metre) and tolerances (the lower bounds when
    /// there is no solution).
    pub points: Vec<Allocation>,
}

impl Pareto {
    /// The command line's exit code: 4 when the solver failed at any target, else 0 when at
    /// least one target was solved, else 3 (none feasible).
    pub fn exit_code(&self) -> u8 {
        let has = |f: fn(&Status) -> bool| self.points.iter().any(|p| f(&p.status));
        if has(|s| matches!(s, Status::SolverFailure(_))) {
            4
        } else if has(Status::has_solution) {
            0
        } else {
            3
        }
    }

    /// The measure the targets are stated in: every point's (the worst case for a sweep without
    /// points).
    pub fn measure(&self) -> Measure {
        self.points
            .first()
            .map_or(Measure::WorstCase, |p| p.settings.measure)
    }

    /// The cost curve: each point's target (m) and optimal total cost (`None` without a
    /// solution).
    pub fn costs(&self) -> Vec<(f64, Option<f64>)> {
        self.points
            .iter()
            .map(|p| (p.targets.position, p.total_cost))
            .collect()
    }
}

/// The position targets of a sweep: `steps` of them evenly spaced from `from` to `to` (m, both
/// included), checked by [`TargetSweep::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetSweep {
    from: f64,
    to: f64,
    steps: usize,
}

impl TargetSweep {
    /// The sweep from `from` to `to` (m) in `steps` targets: at least one step, and both ends
    /// position targets within the tolerance limits.
    pub fn new(from: f64, to: f64, steps: usize) -> Result<Self, Error> {
        if steps == 0 {
            return Err(Error::argument("steps", "at least one step is needed"));
        }
        let (lo, hi) = crate::limits::LENGTH_TOLERANCE;
        for (name, value) in [("from", from), ("to", to)] {
            if !(lo..=hi).contains(&value) {
                return Err(Error::argument(
                    name,
                    format!(
                        "expected a position target from {lo:e} m to {hi:e} m, found {value:e} m"
                    ),
                ));
            }
        }
        Ok(TargetSweep { from, to, steps })
    }

    /// The targets (m), in order.
    pub fn targets(&self) -> impl Iterator<Item = f64> + '_ {
        let (from, to, steps) = (self.from, self.to, self.steps);
        (0..steps).map(move |i| {
            if steps == 1 {
                from
            } else {
                from + (to - from) * i as f64 / (steps - 1) as f64
            }
        })
    }
}

/// Allocate at each target of `sweep`; each point is a full, certified allocation (constraint
/// generation included) without the nonlinear check.
pub fn pareto(
    problem: &Problem,
    options: &AllocateOptions,
    sweep: &TargetSweep,
) -> Result<Pareto, Error> {
    pareto_with(problem, options, sweep, solve)
}

/// [`pareto`] with another allocation at each target (such as one over a workspace region).
pub fn pareto_with(
    problem: &Problem,
    options: &AllocateOptions,
    sweep: &TargetSweep,
    allocate: impl Fn(&Problem, &AllocateOptions) -> Result<Allocation, Error>,
) -> Result<Pareto, Error> {
    let points = sweep
        .targets()
        .map(|target| {
            let options = AllocateOptions {
                target_position: Some(target),
                ..options.clone()
            };
            allocate(problem, &options)
        })
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(Pareto { points })
}
