//! The workflows of a problem with a `[calibration]`: the analysis with the uncalibrated and
//! calibrated figures side by side, the allocation against the error left after calibration
//! with the uncalibrated allocation for comparison and the simulated check that closes the
//! loop, and the choice of calibration poses. The command line and the Python package are thin
//! shells over these, as over [`crate::workflow`].
//!
//! # The simulated check and its rounds
//! The linear calibrated model is first order: where calibration relaxes tolerances far, the
//! second-order terms it drops may carry the nonlinear error past the target. When a simulation
//! is asked for, [`allocate`] runs the Monte Carlo of calibrated robots
//! ([`crate::verify::calibrated`]) on each allocation and compares it with the target in the
//! measure's own terms: the largest simulated error for the paper and worst-case measures (which
//! promise a bound), the RMS error for rss. If it misses, the upper bounds of the tolerances the
//! calibration relaxed (against the uncalibrated allocation) are lowered below their allocated
//! values by `√(target / simulated)` (at most 0.9: the second-order error grows with the square
//! of the tolerances) and the allocation is redone, up to [`MAX_ROUNDS`] allocations; a design whose simulation still misses is
//! [`Status::Unverified`] (exit 1). Every round is reported.

use crate::allocate::{Allocation, Status};
use crate::analysis::{Analysis, PerCase, analyze as analyze_problem};
use crate::calibration::poses::{Candidates, Criterion, Observability, Selection};
use crate::calibration::{NoiseFigure, NoiseRange, combine};
use crate::error::Error;
use crate::error_model::JacobianWorkspace;
use crate::measures::{ErrorValue, Measure, Settings, linear_error};
use crate::problem::Problem;
use crate::verify::calibrated::{CalibratedReport, calibrated_monte_carlo, options_for};
use crate::workflow::{self, Outcome, Request};
use nalgebra::{DMatrix, Matrix6xX};
use rayon::prelude::*;

/// Allocations at most in the loop of the simulated check.
pub const MAX_ROUNDS: usize = 5;

/// The analysis of a calibrated problem.
#[derive(Clone, Debug)]
pub struct CalibratedAnalysis {
    /// The robot without calibration.
    pub uncalibrated: Analysis,
    /// The residual after calibration (noise not included).
    pub calibrated: Analysis,
    /// The noise figures over the poses: the largest and the smallest.
    pub noise: NoiseRange,
    /// The largest over the poses of the residual and the pose's own noise combined (every
    /// toleranced source).
    pub combined: ErrorValue,
}

fn require(problem: &Problem) -> Result<(), Error> {
    if problem.calibration().is_none() {
        let message = format!("problem {:?} has no [calibration] section", problem.name());
        return Err(problem.input_error("calibration", message));
    }
    Ok(())
}

/// Analyse `problem` with and without its calibration.
pub fn analyze(
    problem: &Problem,
    settings: &Settings,
    per_case: PerCase,
) -> Result<CalibratedAnalysis, Error> {
    require(problem)?;
    let uncalibrated = analyze_problem(&problem.uncalibrated(), settings, per_case);
    let calibrated = analyze_problem(problem, settings, per_case);
    let (noise, combined) = combined_figures(problem, settings);
    Ok(CalibratedAnalysis {
        uncalibrated,
        calibrated,
        noise,
        combined,
    })
}

/// The range of the noise figures and the largest residual ⊕ noise over the poses, each pose's
/// residual combined with its own noise.
fn combined_figures(problem: &Problem, settings: &Settings) -> (NoiseRange, ErrorValue) {
    let (Some(spec), Some(robot), Some(poses)) =
        (problem.calibration(), problem.robot(), problem.poses())
    else {
        return (
            NoiseRange::default(),
            ErrorValue {
                position: 0.0,
                orientation: None,
            },
        );
    };
    let linear = spec.linear();
    let t: Vec<f64> = problem
        .sources()
        .iter()
        .map(|s| s.tolerance().unwrap_or(0.0))
        .collect();
    let s = robot.source_count();
    let (noise, combined) = (0..poses.len())
        .into_par_iter()
        .map_init(
            || (JacobianWorkspace::new(), Matrix6xX::zeros(s), Vec::new()),
            |(ws, j, scratch), i| {
                robot.parameter_jacobian_into(poses.q(i), ws, j);
                let n = linear.noise_figure(&linear.noise_axes(j), settings.measure);
                linear.residual_into(j, scratch);
                let rows = |from: usize| DMatrix::from_fn(3, s, |r, c| j[(from + r, c)]);
                let p = linear_error(settings, &rows(0), &t);
                let o = linear_error(settings, &rows(3), &t);
                (
                    NoiseRange {
                        largest: n,
                        smallest: n,
                    },
                    (
                        combine(settings.measure, p, n.position),
                        combine(settings.measure, o, n.orientation),
                    ),
                )
            },
        )
        .reduce_with(|a, b| {
            (
                NoiseRange {
                    largest: NoiseFigure {
                        position: a.0.largest.position.max(b.0.largest.position),
                        orientation: a.0.largest.orientation.max(b.0.largest.orientation),
                    },
                    smallest: NoiseFigure {
                        position: a.0.smallest.position.min(b.0.smallest.position),
                        orientation: a.0.smallest.orientation.min(b.0.smallest.orientation),
                    },
                },
                (a.1.0.max(b.1.0), a.1.1.max(b.1.1)),
            )
        })
        .unwrap_or_default();
    (
        noise,
        ErrorValue {
            position: combined.0,
            orientation: Some(combined.1),
        },
    )
}

/// One allocation of the loop of the simulated check.
#[derive(Clone, Debug, PartialEq)]
pub struct Round {
    /// The position target (m).
    pub target_position: f64,
    /// Its total cost, when it has a solution.
    pub cost: Option<f64>,
    /// The simulation of its tolerances, when it has a solution and one was asked for.
    pub simulation: Option<Simulated>,
    /// Relaxed tolerances whose upper bounds were lowered for the next round (0 after the last).
    pub capped: usize,
}

/// What a round's simulation found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Simulated {
    /// The figure compared with the target (m): the largest error (paper, worst-case) or the
    /// RMS error (rss).
    pub figure: f64,
    /// The simulation met the targets.
    pub passed: bool,
}

/// A tolerance the calibration relaxed against the uncalibrated allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct Relaxed {
    /// Source name.
    pub name: String,
    /// Without calibration (SI).
    pub uncalibrated: f64,
    /// With calibration (SI).
    pub calibrated: f64,
}

/// The allocation of a calibrated problem.
#[derive(Clone, Debug)]
pub struct CalibratedOutcome {
    /// The calibrated allocation (the last round's), its check, and so its exit code.
    pub outcome: Outcome,
    /// The same problem allocated without calibration, for comparison.
    pub uncalibrated: Allocation,
    /// The calibration's noise figures over the poses (the largest and the smallest): each
    /// pose's target is the stated one less that pose's own noise.
    pub noise: NoiseRange,
    /// The allocations of the loop of the simulated check (one without a simulation).
    pub rounds: Vec<Round>,
    /// The last round's Monte Carlo of calibrated robots, if a simulation was asked for.
    pub monte_carlo: Option<CalibratedReport>,
}

impl CalibratedOutcome {
    /// Cost without calibration minus cost with, when both have a solution.
    pub fn saving(&self) -> Option<f64> {
        Some(self.uncalibrated.total_cost? - self.outcome.allocation.total_cost?)
    }

    /// The tolerances the calibration relaxed (larger by more than 10⁻⁶ relative).
    pub fn relaxed(&self) -> Vec<Relaxed> {
        if !(self.uncalibrated.status.has_solution()
            && self.outcome.allocation.status.has_solution())
        {
            return Vec::new();
        }
        self.outcome
            .allocation
            .tolerances
            .iter()
            .zip(&self.uncalibrated.tolerances)
            .filter(|(c, u)| c.free && c.value > u.value * (1.0 + 1e-6))
            .map(|(c, u)| Relaxed {
                name: c.name.clone(),
                uncalibrated: u.value,
                calibrated: c.value,
            })
            .collect()
    }

    /// The exit code: the calibrated outcome's.
    pub fn exit_code(&self) -> u8 {
        self.outcome.exit_code()
    }
}

/// Allocate `problem` against the error left after its calibration, the uncalibrated
/// allocation beside it, and (when `request.simulation` is set) the loop of the simulated check
/// (see the module documentation).
pub fn allocate(problem: &Problem, request: &Request) -> Result<CalibratedOutcome, Error> {
    require(problem)?;
    let spec = problem.allocation().ok_or_else(|| {
        problem.input_error(
            "allocation",
            "there is nothing to allocate without an [allocation] section",
        )
    })?;
    let simulation = request.simulation;
    if simulation.is_some() {
        crate::verify::simulated_chain(problem)?;
    }
    let plain = Request {
        simulation: None,
        ..request.clone()
    };
    let uncalibrated =
        workflow::allocate(&problem.uncalibrated(), &plain, Default::default())?.allocation;
    let target = request
        .options
        .target_position
        .unwrap_or(spec.target_position);
    let measure = request.options.measure.unwrap_or(spec.measure);
    let mut rounds = Vec::new();
    let mut working = problem.clone();
    let mut monte_carlo = None;
    let outcome = loop {
        let mut outcome = workflow::allocate(&working, &plain, Default::default())?;
        let mut round = Round {
            target_position: target,
            cost: outcome.allocation.total_cost,
            simulation: None,
            capped: 0,
        };
        let Some(sim) = simulation.filter(|_| outcome.allocation.status.has_solution()) else {
            rounds.push(round);
            break outcome;
        };
        let allocated = working.with_tolerance_values(&outcome.allocation.tolerance_vector());
        let distribution = sim.distribution.unwrap_or(problem.analysis().distribution);
        let mut options = options_for(&allocated, sim.samples, sim.seed, distribution);
        options.thresholds.position = Some(target);
        let mc = calibrated_monte_carlo(&allocated, &options)?;
        let figure = match measure {
            Measure::Paper | Measure::WorstCase => mc.nonlinear.position.max,
            Measure::Rss => mc.nonlinear.position.rms,
        };
        let orientation_ok = match (spec.target_orientation, measure) {
            (Some(t), Measure::Paper | Measure::WorstCase) => mc.nonlinear.orientation.max <= t,
            (Some(t), Measure::Rss) => mc.nonlinear.orientation.rms <= t,
            (None, _) => true,
        };
        let passed = figure <= target && orientation_ok;
        round.simulation = Some(Simulated { figure, passed });
        monte_carlo = Some(mc);
        if passed {
            rounds.push(round);
            break outcome;
        }
        // The tolerances calibration relaxed, capped below their allocated values: the
        // second-order error grows with their square, so by √(target / simulated), at most 0.9.
        let factor = (target / figure).sqrt().min(0.9);
        let caps: Vec<(usize, f64)> = outcome
            .allocation
            .tolerances
            .iter()
            .zip(&uncalibrated.tolerances)
            .enumerate()
            .filter(|(_, (c, u))| {
                c.free && (!uncalibrated.status.has_solution() || c.value > u.value * (1.0 + 1e-6))
            })
            .map(|(s, (c, _))| (s, c.value * factor))
            .collect();
        round.capped = caps.len();
        rounds.push(round);
        if rounds.len() >= MAX_ROUNDS || !figure.is_finite() || caps.is_empty() {
            outcome.allocation.status = Status::Unverified;
            break outcome;
        }
        working = working.with_upper_bounds(&caps);
    };
    let noise = outcome.allocation.calibration_noise.unwrap_or_default();
    Ok(CalibratedOutcome {
        outcome,
        uncalibrated,
        noise,
        rounds,
        monte_carlo,
    })
}

/// The calibrated Monte Carlo of `problem` with its tolerances (`tolalloc verify` of a
/// calibrated problem).
pub fn verify(
    problem: &Problem,
    samples: u64,
    seed: u64,
    distribution: crate::measures::Distribution,
    iterations: usize,
) -> Result<CalibratedReport, Error> {
    require(problem)?;
    let mut options = options_for(problem, samples, seed, distribution);
    options.iterations = iterations;
    calibrated_monte_carlo(problem, &options)
}

/// Where the candidates of [`select_poses`] come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CandidateSource {
    /// The problem's pose set.
    PoseSet,
    /// `count` poses uniform within the joint limits (revolute joints without limits ±180°).
    Random {
        /// How many.
        count: usize,
        /// Their seed.
        seed: u64,
    },
}

/// The chosen calibration poses and their observability against random choices.
#[derive(Clone, Debug)]
pub struct PoseChoice {
    /// The candidates' joint values.
    pub candidates: Vec<Vec<f64>>,
    /// The selection (indices into `candidates`).
    pub selection: Selection,
    /// The observability of random subsets of the same size (seeded).
    pub random: Vec<Observability>,
    /// The observability of the file's own calibration poses.
    pub current: Observability,
    /// The criterion.
    pub criterion: Criterion,
}

/// Random subsets compared in [`select_poses`].
pub const RANDOM_TRIALS: usize = 20;

/// Choose `count` calibration poses for `problem`'s calibrated sources from `candidates`.
pub fn select_poses(
    problem: &Problem,
    count: usize,
    candidates: CandidateSource,
    criterion: Criterion,
    seed: u64,
) -> Result<PoseChoice, Error> {
    require(problem)?;
    let (Some(spec), Some(robot), Some(poses)) =
        (problem.calibration(), problem.robot(), problem.poses())
    else {
        unreachable!("a calibrated problem is a chain")
    };
    let dof = robot.dof();
    let list: Vec<Vec<f64>> = match candidates {
        CandidateSource::PoseSet => (0..poses.len()).map(|i| poses.q(i).to_vec()).collect(),
        CandidateSource::Random { count, seed } => {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut out = Vec::with_capacity(count);
            let mut ranges = Vec::with_capacity(dof);
            for j in 0..dof {
                ranges.push(match (robot.joint_limits(j), robot.joint_kind(j)) {
                    (Some(r), _) => r,
                    (None, crate::kinematics::JointKind::Revolute) => {
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    }
                    (None, crate::kinematics::JointKind::Prismatic) => {
                        let joint = match robot {
                            crate::error_model::Robot::Dh(_) => format!("{}", j + 1),
                            crate::error_model::Robot::Frames(_) => robot.joint_name(j),
                        };
                        return Err(Error::argument(
                            "--candidates",
                            format!("joint {joint} is prismatic without limits to sample within"),
                        ));
                    }
                });
            }
            for _ in 0..count {
                out.push(
                    ranges
                        .iter()
                        .map(|&(lo, hi)| rng.random_range(lo..=hi))
                        .collect(),
                );
            }
            out
        }
    };
    if count == 0 || count > list.len() {
        return Err(Error::argument(
            "--count",
            format!(
                "expected 1 to {} poses (the candidates), found {count}",
                list.len()
            ),
        ));
    }
    let linear = spec.linear();
    let rows = linear.measured.rows();
    let s = robot.source_count();
    let block = |q: &[f64], ws: &mut JacobianWorkspace| {
        let mut j = Matrix6xX::zeros(s);
        robot.parameter_jacobian_into(q, ws, &mut j);
        DMatrix::from_fn(rows, linear.calibrated.len(), |r, k| {
            j[(r, linear.calibrated[k])]
        })
    };
    let mut ws = JacobianWorkspace::new();
    let blocks: Vec<DMatrix<f64>> = list.iter().map(|q| block(q, &mut ws)).collect();
    let c = Candidates::new(blocks, linear.identification.rank_tolerance);
    // The file's calibration poses, scored with the candidates' column scaling.
    let cal = spec.poses();
    let cal_blocks: Vec<DMatrix<f64>> = (0..cal.len()).map(|i| block(cal.q(i), &mut ws)).collect();
    let current = c.observability_of(&cal_blocks);
    let selection = c.select(count, criterion);
    let random = c.random_observability(count, RANDOM_TRIALS, seed);
    Ok(PoseChoice {
        candidates: list,
        selection,
        random,
        current,
        criterion,
    })
}
