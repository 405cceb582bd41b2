//! The allocation as a user asks for it: allocate, check, and optionally simulate, with one
//! typed outcome and the exit code it maps to. The command line and the Python package are thin
//! shells over [`allocate()`]; neither repeats a rule of it.

use crate::allocate::{self, AllocateOptions, Allocation, Status, TargetSweep};
use crate::check::{self, Check, CheckOptions};
use crate::error::Error;
use crate::exchange;
pub use crate::exchange::RegionOutcome;
use crate::measures::Distribution;
use crate::problem::Problem;
use crate::verify::{self, MonteCarloOptions, MonteCarloReport, Watch, monte_carlo};
use std::time::Instant;

/// A Monte Carlo of the allocated tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Simulation {
    /// Number of simulated robots (at least 1).
    pub samples: u64,
    /// Seed of the random streams.
    pub seed: u64,
    /// The distribution of the source errors; `None` takes the problem's analysis default.
    pub distribution: Option<Distribution>,
}

/// What to do: allocate with `options`, check, and simulate if asked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Request {
    /// How to allocate.
    pub options: AllocateOptions,
    /// How far the check goes.
    pub check: CheckOptions,
    /// A Monte Carlo of the allocated tolerances, if wanted.
    pub simulation: Option<Simulation>,
    /// Allocate over the pose set alone even when the problem has a `[workspace]` region.
    pub pose_set_only: bool,
}

/// An allocation with its check and Monte Carlo.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The allocation; its status is [`Status::Unverified`] when the check failed, or when a
    /// workspace region still has poses above target ([`exchange::allocate`]).
    pub allocation: Allocation,
    /// The check of a solution; `None` without one.
    pub check: Option<Check>,
    /// The Monte Carlo of the allocated tolerances, when asked for and there is a solution.
    pub monte_carlo: Option<MonteCarloReport>,
    /// The allocation over the problem's `[workspace]` region: its rounds and its survey.
    pub region: Option<RegionOutcome>,
}

impl Outcome {
    /// The problem whose cases the allocation was judged at: `original`, or it with the poses a
    /// workspace search added.
    pub fn problem<'a>(&'a self, original: &'a Problem) -> &'a Problem {
        self.region.as_ref().map_or(original, |r| &r.problem)
    }

    /// The command line's exit code: 0 allocated and checked, 1 unverified (the certificate or
    /// the check failed, or a workspace region still has poses above target), 3 infeasible, 4
    /// solver failure.
    pub fn exit_code(&self) -> u8 {
        match &self.allocation.status {
            Status::Solved if self.check.as_ref().is_some_and(|c| c.passed()) => 0,
            Status::Solved | Status::Unverified => 1,
            Status::Infeasible => 3,
            Status::SolverFailure(_) => 4,
        }
    }
}

/// Allocate, check the result, and simulate it if asked. A simulation of a problem that has
/// no kinematics is refused before anything is solved.
///
/// `watch` follows the Monte Carlo (robots simulated so far, from worker threads) and can stop
/// it.
pub fn allocate(problem: &Problem, request: &Request, watch: Watch<'_>) -> Result<Outcome, Error> {
    let started = Instant::now();
    if request.simulation.is_some() {
        verify::simulated_chain(problem)?;
    }
    let (mut allocation, region) = match problem.workspace() {
        Some(_) if !request.pose_set_only => {
            let r = exchange::allocate(problem, &request.options)?;
            (r.allocation, Some(r.region))
        }
        _ => (allocate::solve(problem, &request.options)?, None),
    };
    let judged = region.as_ref().map_or(problem, |r| &r.problem);
    let check = allocation
        .status
        .has_solution()
        .then(|| check::run(judged, &allocation, &request.check));
    if check.as_ref().is_some_and(|c| !c.passed()) {
        allocation.status = Status::Unverified;
    }
    allocation.solver.elapsed = started.elapsed().as_secs_f64();
    let monte_carlo = match request.simulation {
        Some(sim) if allocation.status.has_solution() => {
            let allocated = judged.with_tolerance_values(&allocation.tolerance_vector());
            let distribution = sim.distribution.unwrap_or(problem.analysis().distribution);
            let options = MonteCarloOptions {
                watch,
                ..MonteCarloOptions::for_problem(judged, sim.samples, sim.seed, distribution)
            };
            Some(monte_carlo(&allocated, &options)?)
        }
        _ => None,
    };
    Ok(Outcome {
        allocation,
        check,
        monte_carlo,
        region,
    })
}

/// The cost of accuracy: an allocation at each target of `sweep`, over the problem's
/// `[workspace]` region when it has one (unless `pose_set_only`), else over its pose set
/// ([`allocate::pareto`]). A point whose region still has poses above target is
/// [`Status::Unverified`].
pub fn pareto(
    problem: &Problem,
    options: &AllocateOptions,
    sweep: &TargetSweep,
    pose_set_only: bool,
) -> Result<allocate::Pareto, Error> {
    if problem.workspace().is_none() || pose_set_only {
        return allocate::pareto(problem, options, sweep);
    }
    allocate::pareto_with(problem, options, sweep, |p, o| {
        Ok(exchange::allocate(p, o)?.allocation)
    })
}
