//! The check of an allocation: the allocated tolerances re-evaluated by the analysis code, at
//! every case with the linear model and at a documented set of poses with the nonlinear one, its
//! optimality certificate, and the degree of influence at the worst pose.
//!
//! A calibrated problem's linear figure at a pose is the residual's measure combined with that
//! pose's noise figure ([`crate::calibration::combine`]), the noise recomputed here from the
//! pose's parameter Jacobian, so that every pose is held to the stated targets independently of
//! how the allocation split them.

use crate::allocate::{Allocation, Certificate, TargetKind};
use crate::analysis::{InfluenceRow, PerCase, analyze};
use crate::calibration::{LinearCalibration, NoiseFigure, combine};
use crate::error_model::Robot;
use crate::measures::nonlinear::{PoseInput, PoseStream};
use crate::measures::plan::Plan;
use crate::measures::{ErrorValue, RowBuffer, Settings, linear_error};
use crate::problem::{Model, PoseSet, Problem};
use rayon::prelude::*;

/// How far the check goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckOptions {
    /// The nonlinear re-evaluation covers every case up to this many; beyond it, the
    /// `nonlinear_limit / 2` worst cases of the linear measure and `nonlinear_limit / 2` evenly
    /// spaced ones (see [`NonlinearScope`]).
    pub nonlinear_limit: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            nonlinear_limit: 4000,
        }
    }
}

/// Relative margin by which a re-evaluated measure may exceed its target: the solver's
/// feasibility tolerance, with room.
pub const CHECK_TOLERANCE: f64 = 1e-6;

/// Cases per parallel chunk of the re-evaluation.
const CHUNK: usize = 1024;

/// The linear re-evaluation of an allocation, over every case.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearCheck {
    /// Largest values (position m, orientation rad), each combined with the case's calibration
    /// noise when calibrated.
    pub max: ErrorValue,
    /// Largest repeatability (joint resolutions only), if targeted.
    pub repeatability_max: Option<f64>,
    /// The case with the largest position error.
    pub worst_case: usize,
    /// Its name.
    pub worst_pose: String,
}

/// The nonlinear re-evaluation of a chain's allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct NonlinearCheck {
    /// Largest values over the cases of `scope` (position m, orientation rad).
    pub max: ErrorValue,
    /// Which cases it covered.
    pub scope: NonlinearScope,
}

/// Which cases the nonlinear re-evaluation covered.
#[derive(Clone, Debug, PartialEq)]
pub enum NonlinearScope {
    /// Every pose.
    All {
        /// Number of poses.
        cases: usize,
    },
    /// The poses with the largest linear position error, and evenly spaced poses of the rest.
    Subset {
        /// How many of the worst by the linear measure.
        worst: usize,
        /// How many evenly spaced (every `stride`-th pose), beyond those.
        spread: usize,
        /// The spacing of the spread poses.
        stride: usize,
        /// Poses in the problem.
        of: usize,
    },
}

impl NonlinearScope {
    /// A sentence for reports.
    pub fn describe(&self) -> String {
        match self {
            NonlinearScope::All { cases } => format!("all {cases} poses"),
            NonlinearScope::Subset {
                worst,
                spread,
                stride,
                of,
            } => {
                format!(
                    "{worst} worst poses by the linear measure and {spread} more, every {stride}th, of {of}"
                )
            }
        }
    }
}

/// One way an allocation can fail its check. Values are SI; reports show them in display units.
#[derive(Clone, Debug, PartialEq)]
pub enum CheckFailure {
    /// A re-evaluated measure exceeds its target.
    Exceeds {
        /// Which target.
        kind: TargetKind,
        /// The largest re-evaluated value (m or rad).
        value: f64,
        /// The target (m or rad).
        target: f64,
    },
    /// The optimality certificate leaves a duality gap above [`crate::allocate::GAP_TOLERANCE`].
    NotOptimal(Certificate),
}

/// The re-evaluation of an allocation by [`crate::measures`].
#[derive(Clone, Debug)]
pub struct Check {
    /// The linear re-evaluation, at every case.
    pub linear: LinearCheck,
    /// The nonlinear re-evaluation (chains without calibration only).
    pub nonlinear: Option<NonlinearCheck>,
    /// What failed, if anything.
    pub failures: Vec<CheckFailure>,
    /// Degree of influence at the worst pose with the allocated tolerances ([`analyze`]).
    pub degree_of_influence: Vec<InfluenceRow>,
}

impl Check {
    /// Every targeted linear measure within its target · (1 + [`CHECK_TOLERANCE`]), and the
    /// optimality certificate passed: nothing failed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }

    /// Which cases the nonlinear re-evaluation covered, as a sentence for reports.
    pub fn nonlinear_scope(&self) -> String {
        self.nonlinear.as_ref().map_or_else(
            || "no nonlinear model (linear sensitivities)".into(),
            |n| n.scope.describe(),
        )
    }
}

/// Check an allocation that holds tolerances: every target re-evaluated at every case by the
/// measures, the optimality certificate, and the degree of influence at the worst pose.
pub fn run(problem: &Problem, allocation: &Allocation, options: &CheckOptions) -> Check {
    let settings: Settings = allocation.settings;
    let targets = allocation.targets;
    let t: Vec<f64> = allocation.tolerances.iter().map(|r| r.value).collect();
    let t_joint: Vec<f64> = problem
        .sources()
        .iter()
        .zip(&t)
        .map(|(s, &t)| {
            if s.source().is_joint_resolution() {
                t
            } else {
                0.0
            }
        })
        .collect();
    let chain = problem.robot();
    let count = problem.case_count();
    let repeatability = targets.repeatability.is_some();
    let noisy = problem
        .calibration()
        .map(|c| c.linear())
        .filter(|l| !l.noise.is_zero());
    let measure = settings.measure;

    // Linear, every case: the measures' linear values, chunk by chunk, on rows rebuilt in buffers
    // reused from case to case.
    let parts: Vec<(Vec<f64>, ErrorValue, Option<f64>)> = (0..count.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let range = k * CHUNK..((k + 1) * CHUNK).min(count);
            let mut positions = Vec::with_capacity(range.len());
            let mut max = ErrorValue {
                position: 0.0,
                orientation: chain.map(|_| 0.0),
            };
            let mut rep = repeatability.then_some(0.0f64);
            let mut rows =
                chain.map(|r| RowBuffer::new(r).with_transform(problem.jacobian_transform()));
            for i in range {
                let (position, orientation, noise) = case_rows(problem, i, &mut rows, noisy);
                let noise = noise.map(|l| l.figure(measure));
                let with_noise = |value: f64, of: fn(&NoiseFigure) -> f64| match &noise {
                    Some(n) => combine(measure, value, of(n)),
                    None => value,
                };
                let p = with_noise(linear_error(&settings, position, &t), |n| n.position);
                positions.push(p);
                max.position = max.position.max(p);
                if let (Some(m), Some(o)) = (max.orientation.as_mut(), orientation) {
                    let o = with_noise(linear_error(&settings, o, &t), |n| n.orientation);
                    *m = m.max(o);
                }
                if let Some(r) = rep.as_mut() {
                    *r = r.max(linear_error(&settings, position, &t_joint));
                }
            }
            (positions, max, rep)
        })
        .collect();
    let mut positions = Vec::with_capacity(count);
    let mut linear_max = ErrorValue {
        position: 0.0,
        orientation: chain.map(|_| 0.0),
    };
    let mut rep_max: Option<f64> = repeatability.then_some(0.0);
    for (p, m, r) in parts {
        positions.extend(p);
        linear_max.position = linear_max.position.max(m.position);
        if let (Some(o), Some(mo)) = (linear_max.orientation.as_mut(), m.orientation) {
            *o = o.max(mo);
        }
        if let (Some(a), Some(b)) = (rep_max.as_mut(), r) {
            *a = a.max(b);
        }
    }
    let worst_case = (0..count)
        .max_by(|&a, &b| positions[a].total_cmp(&positions[b]))
        .unwrap_or(0);

    // Nonlinear: every pose up to the limit, else the worst half of the limit by the linear
    // measure (where a violation would show first) plus evenly spaced poses.
    // A calibrated robot's nonlinear error needs its identification (the Monte Carlo of
    // `crate::verify::calibrated`); the nominal chain's nonlinear values do not describe it.
    let nonlinear = match chain.filter(|_| problem.calibration().is_none()) {
        None => None,
        Some(_) => {
            let limit = options.nonlinear_limit.max(2);
            let (subset, scope) = if count <= limit {
                (
                    (0..count).collect::<Vec<_>>(),
                    NonlinearScope::All { cases: count },
                )
            } else {
                let worst = limit / 2;
                let mut order: Vec<usize> = (0..count).collect();
                order.select_nth_unstable_by(worst - 1, |&a, &b| {
                    positions[b].total_cmp(&positions[a])
                });
                let mut subset: Vec<usize> = order[..worst].to_vec();
                let stride = count.div_ceil(limit - worst);
                let mut chosen = vec![false; count];
                for &i in &subset {
                    chosen[i] = true;
                }
                let spread: Vec<usize> =
                    (0..count).step_by(stride).filter(|&i| !chosen[i]).collect();
                let scope = NonlinearScope::Subset {
                    worst,
                    spread: spread.len(),
                    stride,
                    of: count,
                };
                subset.extend(spread);
                subset.sort_unstable();
                (subset, scope)
            };
            let (
                Model::Chain {
                    robot: chain,
                    poses,
                },
                Some(_),
            ) = (problem.model(), chain)
            else {
                unreachable!("a problem with a chain is a chain model")
            };
            let plan = Plan::new(&settings, chain, &[&t]);
            let maxima: Vec<ErrorValue> = subset
                .par_chunks(CHUNK / 8)
                .map(|chunk| {
                    let mut stream = SubsetStream {
                        chain,
                        poses,
                        indices: chunk.iter(),
                        rows: RowBuffer::new(chain),
                        max: (0.0, 0.0),
                    };
                    plan.run(&mut stream);
                    ErrorValue {
                        position: stream.max.0,
                        orientation: Some(stream.max.1),
                    }
                })
                .collect();
            let max = maxima.iter().fold(
                ErrorValue {
                    position: 0.0,
                    orientation: Some(0.0),
                },
                |m, v| ErrorValue {
                    position: m.position.max(v.position),
                    orientation: Some(
                        m.orientation
                            .unwrap_or(0.0)
                            .max(v.orientation.unwrap_or(0.0)),
                    ),
                },
            );
            Some(NonlinearCheck { max, scope })
        }
    };

    let mut failures = Vec::new();
    let over = |value: f64, target: f64| value > target * (1.0 + CHECK_TOLERANCE);
    let measured = [
        (
            TargetKind::Position,
            Some(targets.position),
            Some(linear_max.position),
        ),
        (
            TargetKind::Orientation,
            targets.orientation,
            linear_max.orientation,
        ),
        (TargetKind::Repeatability, targets.repeatability, rep_max),
    ];
    for (kind, target, value) in measured {
        if let (Some(target), Some(value)) = (target, value)
            && over(value, target)
        {
            failures.push(CheckFailure::Exceeds {
                kind,
                value,
                target,
            });
        }
    }
    if let Some(c) = allocation.optimality.as_ref().filter(|c| !c.passed) {
        failures.push(CheckFailure::NotOptimal(c.clone()));
    }

    // Degree of influence at the worst pose: the analysis of a copy of the problem whose
    // tolerances are the allocated ones and whose only case is the worst.
    let copy = problem
        .single_case(worst_case)
        .with_tolerance_values(&allocation.tolerance_vector());
    let degree_of_influence = analyze(&copy, &settings, PerCase::Drop).degree_of_influence;

    Check {
        linear: LinearCheck {
            max: linear_max,
            repeatability_max: rep_max,
            worst_case,
            worst_pose: problem.case_name(worst_case),
        },
        nonlinear,
        failures,
        degree_of_influence,
    }
}

/// The noise term of a calibration at one pose, ready to be a figure of a measure.
struct PoseNoise<'a> {
    linear: &'a LinearCalibration,
    axes: crate::calibration::NoiseAxes,
}

impl PoseNoise<'_> {
    fn figure(&self, measure: crate::measures::Measure) -> NoiseFigure {
        self.linear.noise_figure(&self.axes, measure)
    }
}

/// The position rows of case `i` and, for a chain, its orientation rows and (with `noisy`, a
/// calibration with noise) the noise term there, from the Jacobian before the calibration's
/// residual transform; a chain's rows are rebuilt in `rows` (which a chain must have).
fn case_rows<'a>(
    problem: &'a Problem,
    i: usize,
    rows: &'a mut Option<RowBuffer>,
    noisy: Option<&'a LinearCalibration>,
) -> (
    &'a nalgebra::DMatrix<f64>,
    Option<&'a nalgebra::DMatrix<f64>>,
    Option<PoseNoise<'a>>,
) {
    match (problem.model(), rows) {
        (Model::Chain { robot, poses }, Some(rows)) => {
            let mut noise = None;
            let (p, o) = rows.rows_observing(robot, poses.q(i), |j| {
                noise = noisy.map(|linear| PoseNoise {
                    linear,
                    axes: linear.noise_axes(j),
                });
            });
            (p, Some(o), noise)
        }
        (Model::Linear { cases }, _) => (&cases[i].rows, None, None),
        (Model::Chain { .. }, None) => unreachable!("a chain's buffer has rows"),
    }
}

/// Poses of a chain by index, handed to the nonlinear evaluation with their rows; keeps the
/// largest values.
struct SubsetStream<'a, I: Iterator<Item = &'a usize>> {
    chain: &'a Robot,
    poses: &'a PoseSet,
    indices: I,
    rows: RowBuffer,
    /// (position m, orientation rad).
    max: (f64, f64),
}

impl<'a, I: Iterator<Item = &'a usize>> PoseStream for SubsetStream<'a, I> {
    fn next_pose(&mut self) -> Option<PoseInput<'_>> {
        let q = self.poses.q(*self.indices.next()?);
        let (position, orientation) = self.rows.rows(self.chain, q);
        Some(PoseInput {
            q,
            position,
            orientation,
        })
    }

    fn values(&mut self, values: &[(f64, f64)]) {
        let (p, o) = values[0];
        self.max = (self.max.0.max(p), self.max.1.max(o));
    }
}
