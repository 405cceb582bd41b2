//! Monte Carlo of calibrated robots on the nonlinear model.
//!
//! Each simulated robot has its static sources drawn as in [`super::monte_carlo`] (uniform on
//! `±t`, or normal with `t = kσ`). It is measured at the calibration poses by its own forward
//! kinematics, with each joint off by a fresh joint-resolution draw at every pose and the
//! measurement noise added (uniform on `±bound`, or normal with σ); its calibrated sources are
//! identified by Gauss–Newton on the nonlinear model ([`crate::calibration::simulate`]); then at
//! every work pose the controller commands `q` through the identified model while the robot
//! moves by its true geometry (joint resolution drawn again), and the error is the difference of
//! the two tool frames: position `‖p − p̂‖` (m) and orientation, the angle of `R R̂ᵀ` (rad).
//!
//! Beside it, the linear prediction for the same robots and draws: `e = J(q) δ − J_c(q) δ̂_lin`
//! with `δ̂_lin = A_c⁺ (A δ + ν)` the linear identification
//! ([`crate::calibration::LinearCalibration`]); where the two differ, the tolerances are large
//! enough for second-order effects to matter.
//!
//! Both chain models are simulated: a DH chain's robots as many at a time as the processor has
//! lanes, in the DH lane kernel (`lanes.rs`); a frame chain's robots (the frame error model's
//! as-built joint origins) one at a time through its
//! [`PerturbedModel`](crate::calibration::simulate::PerturbedModel) (`robots.rs`, which also
//! holds the draws, the linear prediction and the chunks both share). The plain Monte Carlo
//! runs both models in lanes; the calibrated one of a frame chain would need its kernel to move
//! each joint by a fresh error at every pose.
//!
//! # The report pose by pose
//! Beside the percentiles over every (robot, pose) pair, [`CalibratedReport::monte_carlo`] holds
//! the same errors in the form of the plain Monte Carlo's [`MonteCarloReport`], which `tolalloc
//! verify` writes with the plain report's writers: statistics per pose and over all poses from
//! fixed histograms (their ranges those of the plain report, widened to hold the largest error,
//! which is known before binning, so that none overflows), the histogram of the position error,
//! and as the linear columns the calibrated model's figures at each pose: the worst-case bound and
//! the RSS prediction of the residual Jacobian, each combined with the noise term as the
//! worst-case and rss measures combine it.
//!
//! # Reproducibility
//! Robots are simulated in chunks of [`CHUNK`]; chunk `c` draws from its own Xoshiro256++
//! generator seeded with `seed ⊕ c · 0x9E3779B97F4A7C15` (expanded by SplitMix64), chunks run in
//! parallel and their errors are concatenated in chunk order, so a report is bit-identical for a
//! seed whatever the number of threads.

mod lanes;
mod robots;
#[cfg(test)]
mod tests;

use super::stream::{Binning, Moments};
use super::{
    Draws, LinearPrediction, MonteCarloReport, OVERALL_BINS, POSE_BINS, PoseReport, Thresholds,
    linear_prediction, max_prediction, plot_histogram, range, range_factor, stream,
};
use crate::calibration::{LinearCalibration, combine};
use crate::error::Error;
use crate::error_model::{JacobianWorkspace, Robot};
use crate::kinematics::Chain;
use crate::kinematics::lanes::Isa;
use crate::measures::{Distribution, Measure};
use crate::problem::{PoseSet, Problem};
use nalgebra::Matrix6xX;
use rayon::prelude::*;
use robots::{Errors, Setup};
use std::time::Instant;

/// Robots per chunk: the unit of parallel work and of random streams (part of a seed's results).
pub const CHUNK: u64 = 256;

/// Gauss–Newton steps of the identification unless asked otherwise.
pub const DEFAULT_ITERATIONS: usize = 3;

/// (robot, work pose) pairs at most: every error is kept for exact percentiles.
pub const MAX_EVALUATIONS: u64 = 50_000_000;

/// Work poses at most (their Jacobians are precomputed for the linear prediction).
pub const MAX_WORK_POSES: usize = 20_000;

/// Percentiles of one error over every (robot, work pose) pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// The largest.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

impl Percentiles {
    fn of(mut v: Vec<f64>) -> Percentiles {
        if v.is_empty() {
            return Percentiles {
                p50: 0.0,
                p95: 0.0,
                p99: 0.0,
                max: 0.0,
                rms: 0.0,
            };
        }
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Percentiles {
            p50: at(0.5),
            p95: at(0.95),
            p99: at(0.99),
            max: v[v.len() - 1],
            rms,
        }
    }
}

/// Settings of a calibrated Monte Carlo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibratedOptions {
    /// The robots simulated.
    pub draws: Draws,
    /// Gauss–Newton steps of each identification.
    pub iterations: usize,
    /// The targets of the within-target fractions.
    pub thresholds: Thresholds,
}

/// The Monte Carlo of calibrated robots.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibratedReport {
    /// The robots simulated.
    pub draws: Draws,
    /// Gauss–Newton steps of each identification.
    pub iterations: usize,
    /// Work poses.
    pub poses: usize,
    /// Calibration poses.
    pub calibration_poses: usize,
    /// The errors after calibration, nonlinear model.
    pub nonlinear: CalibratedErrors,
    /// The errors the linear model predicts for the same robots.
    pub linear: CalibratedErrors,
    /// The targets given.
    pub thresholds: Thresholds,
    /// Wall-clock seconds.
    pub elapsed: f64,
    /// Threads of the pool it ran on.
    pub threads: usize,
    /// The same errors in the form of the plain Monte Carlo's report: statistics per pose and
    /// over all poses, the histogram of the position error, and the linear calibrated model's
    /// worst-case and RSS figures (residual and noise) at each pose.
    pub monte_carlo: MonteCarloReport,
}

/// The errors of the calibrated robots by one model, over every (robot, work pose) pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibratedErrors {
    /// Position error (m).
    pub position: Percentiles,
    /// Orientation error (rad).
    pub orientation: Percentiles,
    /// Fraction of the pairs within every target, when a target is given.
    pub within_target: Option<f64>,
}

impl CalibratedReport {
    /// Robots simulated per second of wall-clock time.
    pub fn robots_per_second(&self) -> f64 {
        self.draws.samples as f64 / self.elapsed.max(1e-9)
    }
}

/// The options of a calibrated Monte Carlo of `problem` with the targets of its `[allocation]`.
pub fn options_for(
    problem: &Problem,
    samples: u64,
    seed: u64,
    distribution: Distribution,
) -> CalibratedOptions {
    CalibratedOptions {
        draws: Draws {
            samples,
            seed,
            distribution,
        },
        iterations: DEFAULT_ITERATIONS,
        thresholds: Thresholds::of_allocation(problem),
    }
}

/// Simulates calibrated robots of `problem` (which must have a `[calibration]`) with its
/// tolerances.
pub fn calibrated_monte_carlo(
    problem: &Problem,
    options: &CalibratedOptions,
) -> Result<CalibratedReport, Error> {
    let (robot, poses) = super::simulated_chain(problem)?;
    let spec = problem.calibration().ok_or_else(|| {
        problem.input_error(
            "calibration",
            "the calibrated Monte Carlo needs a [calibration] section",
        )
    })?;
    super::check_samples(options.draws.samples)?;
    if poses.len() > MAX_WORK_POSES {
        return Err(Error::argument(
            "poses",
            format!(
                "the calibrated Monte Carlo evaluates at most {MAX_WORK_POSES} work poses, the problem has {}",
                poses.len()
            ),
        ));
    }
    if options.draws.samples.saturating_mul(poses.len() as u64) > MAX_EVALUATIONS {
        return Err(Error::argument(
            "samples",
            format!(
                "expected at most {MAX_EVALUATIONS} (robot, pose) pairs, found {} robots × {} poses",
                options.draws.samples,
                poses.len()
            ),
        ));
    }
    if !(1..=50).contains(&options.iterations) {
        return Err(Error::argument(
            "iterations",
            format!(
                "expected 1 to 50 Gauss-Newton steps, found {}",
                options.iterations
            ),
        ));
    }
    let t: Vec<f64> = problem
        .sources()
        .iter()
        .map(|s| s.tolerance().unwrap_or(0.0))
        .collect();
    let work: Vec<&[f64]> = (0..poses.len()).map(|i| poses.q(i)).collect();
    let cal: Vec<&[f64]> = (0..spec.poses().len()).map(|i| spec.poses().q(i)).collect();
    let started = Instant::now();
    let errors = match robot {
        Robot::Dh(chain) => {
            let setup = Setup::new(chain, spec.linear(), &cal, &work, &t, options);
            lanes::simulate(chain, &setup, &cal, &work, Isa::detect())
        }
        Robot::Frames(chain) => {
            let setup = Setup::new(chain, spec.linear(), &cal, &work, &t, options);
            robots::simulate(chain, &setup, &cal, &work)
        }
    };
    let elapsed = started.elapsed().as_secs_f64();
    let predictions =
        linear_predictions(robot, spec.linear(), &work, &t, options.draws.distribution);
    let monte_carlo = per_pose_report(&errors, poses, predictions, options);
    let n = errors.position.len() as f64;
    let within = |p: &[f64], o: &[f64]| {
        let ok = p
            .iter()
            .zip(o)
            .filter(|&(&p, &o)| {
                options.thresholds.position.is_none_or(|t| p <= t)
                    && options.thresholds.orientation.is_none_or(|t| o <= t)
            })
            .count();
        ok as f64 / n
    };
    let has_target = options.thresholds.any();
    let errors_of = |position: Vec<f64>, orientation: Vec<f64>| CalibratedErrors {
        within_target: has_target.then(|| within(&position, &orientation)),
        position: Percentiles::of(position),
        orientation: Percentiles::of(orientation),
    };
    Ok(CalibratedReport {
        monte_carlo,
        draws: options.draws,
        iterations: options.iterations,
        poses: work.len(),
        calibration_poses: cal.len(),
        nonlinear: errors_of(errors.position, errors.orientation),
        linear: errors_of(errors.linear_position, errors.linear_orientation),
        thresholds: options.thresholds,
        elapsed,
        threads: rayon::current_num_threads(),
    })
}

/// The linear calibrated model's figures at each work pose, for the tolerances `t`: the
/// residual Jacobian's worst-case bound and RSS prediction ([`super::linear_prediction`]), each
/// combined with the noise term as the worst-case and rss measures combine independent parts
/// (a noise bound adds its worst case, or counts as uniform for RSS; a σ adds 3σ, or itself).
/// Joint resolution during the calibration measurements is part of the simulation only, as
/// it is of the linear model only through the noise the file gives.
fn linear_predictions(
    robot: &Robot,
    linear: &LinearCalibration,
    work: &[&[f64]],
    t: &[f64],
    distribution: Distribution,
) -> Vec<LinearPrediction> {
    let sigma: Vec<f64> = t.iter().map(|&ti| distribution.sigma(ti)).collect();
    work.par_iter()
        .map_init(
            || {
                (
                    JacobianWorkspace::new(),
                    Matrix6xX::zeros(robot.source_count()),
                    Vec::new(),
                )
            },
            |(ws, j, scratch), q| {
                robot.parameter_jacobian_into(q, ws, j);
                let axes = linear.noise_axes(j);
                linear.residual_into(j, scratch);
                let residual = linear_prediction(j, t, &sigma);
                let worst = linear.noise_figure(&axes, Measure::WorstCase);
                let rss = linear.noise_figure(&axes, Measure::Rss);
                LinearPrediction {
                    position_worst_case: combine(
                        Measure::WorstCase,
                        residual.position_worst_case,
                        worst.position,
                    ),
                    position_rss: combine(Measure::Rss, residual.position_rss, rss.position),
                    orientation_worst_case: combine(
                        Measure::WorstCase,
                        residual.orientation_worst_case,
                        worst.orientation,
                    ),
                    orientation_rss: combine(
                        Measure::Rss,
                        residual.orientation_rss,
                        rss.orientation,
                    ),
                }
            },
        )
        .collect()
}

/// A histogram range for errors whose linear bound is `bound` and whose largest is `max`: the
/// plain Monte Carlo's range, widened to hold `max` when it lies beyond (every error is known
/// here before it is binned, so none need overflow).
fn covering(bound: f64, factor: f64, max: f64) -> f64 {
    let hi = range(bound, factor);
    if max.is_finite() && max * (1.0 + 1e-9) > hi {
        max * (1.0 + 1e-9)
    } else {
        hi
    }
}

/// The errors of every (robot, work pose) pair as a [`MonteCarloReport`], the report of plain
/// `verify`: per pose and over all poses the moments and the percentiles of fixed histograms
/// ([`super::ErrorStats`]), within-target fractions, the plotted histogram, and `predictions`
/// as the linear columns.
fn per_pose_report(
    errors: &Errors,
    poses: &PoseSet,
    predictions: Vec<LinearPrediction>,
    options: &CalibratedOptions,
) -> MonteCarloReport {
    let count = predictions.len();
    let samples = options.draws.samples;
    let factor = range_factor(options.draws.distribution);
    let (tp, to) = (
        options.thresholds.position.unwrap_or(f64::INFINITY),
        options.thresholds.orientation.unwrap_or(f64::INFINITY),
    );
    let has_target = options.thresholds.any();
    let largest = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let worst = max_prediction(&predictions);
    let overall = (
        Binning::new(
            covering(worst.position_worst_case, factor, largest(&errors.position)),
            OVERALL_BINS,
        ),
        Binning::new(
            covering(
                worst.orientation_worst_case,
                factor,
                largest(&errors.orientation),
            ),
            OVERALL_BINS,
        ),
    );
    let mut totals = [Moments::default(); 2];
    let mut overall_counts: [Vec<u64>; 2] = [overall.0.zeros(), overall.1.zeros()];
    let mut within_all = 0u64;
    let mut reports = Vec::with_capacity(count);
    // Errors are stored robot by robot: pose k of robot r at r · count + k.
    for (k, linear) in predictions.into_iter().enumerate() {
        let at = |v: &[f64]| {
            v.iter()
                .skip(k)
                .step_by(count.max(1))
                .copied()
                .collect::<Vec<_>>()
        };
        let (position, orientation) = (at(&errors.position), at(&errors.orientation));
        let bins = (
            Binning::new(
                covering(linear.position_worst_case, factor, largest(&position)),
                POSE_BINS,
            ),
            Binning::new(
                covering(linear.orientation_worst_case, factor, largest(&orientation)),
                POSE_BINS,
            ),
        );
        let mut moments = [Moments::default(); 2];
        let mut counts: [Vec<u64>; 2] = [bins.0.zeros(), bins.1.zeros()];
        let mut within = 0u64;
        for (&p, &o) in position.iter().zip(&orientation) {
            moments[0].push(p);
            moments[1].push(o);
            bins.0.push(&mut counts[0], p);
            bins.1.push(&mut counts[1], o);
            overall.0.push(&mut overall_counts[0], p);
            overall.1.push(&mut overall_counts[1], o);
            within += u64::from(has_target && p <= tp && o <= to);
        }
        totals[0].merge(&moments[0]);
        totals[1].merge(&moments[1]);
        within_all += within;
        reports.push(PoseReport {
            name: poses.name(k).into(),
            position: stream::stats(&moments[0], &counts[0], &bins.0, samples),
            orientation: stream::stats(&moments[1], &counts[1], &bins.1, samples),
            within_target: has_target.then(|| within as f64 / samples as f64),
            linear,
        });
    }
    let evaluations = samples * count as u64;
    MonteCarloReport {
        draws: options.draws,
        evaluations,
        position: stream::stats(&totals[0], &overall_counts[0], &overall.0, evaluations),
        orientation: stream::stats(&totals[1], &overall_counts[1], &overall.1, evaluations),
        thresholds: options.thresholds,
        within_target: has_target.then(|| within_all as f64 / evaluations.max(1) as f64),
        linear: worst,
        histogram: plot_histogram(&overall_counts[0], &overall.0),
        poses: reports,
    }
}

/// The throughput figure of the benchmark: `robots` calibrated robots of `chain` (every source
/// at tolerance `t`, uniform), identified from `cal` with `iterations` steps and evaluated at
/// `work`; returns robots per second and the largest position error (m).
#[doc(hidden)]
pub fn bench_throughput(
    chain: &Chain,
    linear: &LinearCalibration,
    cal: &[&[f64]],
    work: &[&[f64]],
    t: &[f64],
    robots: u64,
    iterations: usize,
) -> (f64, f64) {
    let options = CalibratedOptions {
        draws: Draws {
            samples: robots,
            seed: 1,
            distribution: Distribution::Uniform,
        },
        iterations,
        thresholds: Thresholds::default(),
    };
    let started = Instant::now();
    let setup = Setup::new(chain, linear, cal, work, t, &options);
    let e = lanes::simulate(chain, &setup, cal, work, Isa::detect());
    let rate = robots as f64 / started.elapsed().as_secs_f64();
    (rate, e.position.iter().copied().fold(0.0, f64::max))
}
