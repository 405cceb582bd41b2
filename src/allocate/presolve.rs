//! The first step of an allocation: what the program will be, before any program is built.
//!
//! The measure and targets are resolved from the options and the problem; every free source
//! becomes a variable unless it has no influence on any targeted measure (it then sits at its
//! upper bound, which is the cheapest) or its bounds leave it no room (it sits at them). One pass
//! over the cases evaluates the targeted measures at the midpoint and at the lower bounds: the
//! midpoint picks the first program's cases, the lower bounds show targets that no tolerance
//! within the bounds can meet.

use super::build::Layout;
use super::lagrangian::Variable;
use super::rows::{CaseValues, Evaluator};
use super::{AllocateOptions, Infeasibility, SolverStats, TargetKind, Targets};
use crate::conic::Effort;
use crate::error::Error;
use crate::measures::{Measure, Settings};
use crate::problem::Problem;
use std::time::Instant;

/// Where presolve places a source.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Placement {
    /// Not free: its tolerance is the problem's.
    Given,
    /// A variable of the program.
    Variable,
    /// Free but without influence on any targeted measure: at its upper bound.
    NoInfluence,
    /// Free but with bounds that leave no room: at them (a source without influence is
    /// [`Placement::NoInfluence`] even so).
    Pinned,
}

/// Everything the rounds of constraint generation start from.
pub(crate) struct Presolved<'a> {
    pub problem: &'a Problem,
    pub eval: Evaluator<'a>,
    pub options: &'a AllocateOptions,
    /// The variables of the program, scaled at the geometric mean of their bounds.
    pub layout: Layout,
    /// Every free source, variable or not: what the certificate bounds the cost of.
    pub certified: Vec<Variable>,
    /// Per source: where it is placed.
    pub placement: Vec<Placement>,
    /// The tolerances with every free one at its lower bound, and the measures there.
    pub t_lo: Vec<f64>,
    pub lo_values: Vec<CaseValues>,
    /// The measures with every free tolerance at its scale (the midpoint).
    pub mid_values: Vec<CaseValues>,
}

/// How an allocation ends without a program.
pub(crate) enum Settled {
    /// A target fails at the lower bounds of a measure that grows with every tolerance, or
    /// with every tolerance fixed.
    Infeasible,
    /// Every tolerance is fixed and they meet the targets: the case values at them.
    Fixed(Vec<CaseValues>),
}

impl<'a> Presolved<'a> {
    pub fn new(problem: &'a Problem, options: &'a AllocateOptions) -> Result<Self, Error> {
        let Some(spec) = problem.allocation() else {
            let message = format!(
                "problem {:?} has no [allocation] section, so there is nothing to allocate; add one with a target, bounds and cost models (problems/README.md)",
                problem.name()
            );
            return Err(problem.input_error("allocation", message));
        };
        let settings = Settings {
            measure: options.measure.unwrap_or(spec.measure),
            distribution: options
                .distribution
                .unwrap_or(problem.analysis().distribution),
        };
        let target = options.target_position.unwrap_or(spec.target_position);
        let (lo, hi) = crate::limits::LENGTH_TOLERANCE;
        if !(lo..=hi).contains(&target) {
            return Err(Error::argument(
                "target_position",
                format!("expected a position target from {lo:e} m to {hi:e} m, found {target:e} m"),
            ));
        }
        let targets = Targets {
            position: target,
            orientation: spec.target_orientation,
            repeatability: spec.target_repeatability,
        };
        // A calibrated problem's noise, once per pose: each pose's targets are the stated ones
        // less its own noise (rows.rs).
        let eval = Evaluator::new(problem, settings, targets)
            .with_noise(problem.calibration_noise(settings.measure));
        let sources = problem.sources();
        let s = sources.len();
        let free = |i: usize| sources[i].allocation();

        // Scales σ = √(t_min t_max): the variable u = t/σ runs over [√(t_min/t_max), √(t_max/t_min)].
        let sigma: Vec<f64> = (0..s)
            .map(|i| free(i).map_or(0.0, |a| (a.bounds.0 * a.bounds.1).sqrt()))
            .collect();
        let fixed_t: Vec<f64> = (0..s)
            .map(|i| match free(i) {
                Some(_) => 0.0,
                None => sources[i].tolerance().unwrap_or(0.0),
            })
            .collect();
        let mid: Vec<f64> = (0..s)
            .map(|i| {
                if free(i).is_some() {
                    sigma[i]
                } else {
                    fixed_t[i]
                }
            })
            .collect();
        // Every free tolerance at its lower bound: the most accurate the bounds allow (for
        // measures that grow with every tolerance). Evaluated in the same pass as the midpoint.
        let t_lo: Vec<f64> = (0..s)
            .map(|i| free(i).map_or(fixed_t[i], |a| a.bounds.0))
            .collect();
        let (mid_values, lo_values, influence) = eval.evaluate_two_with_influence(&mid, &t_lo);

        // No influence: the column moves the tool by less than 10⁻¹² of the largest effect of
        // any source at its midpoint tolerance (the rule of the analysis).
        let effect: Vec<f64> = (0..s).map(|i| influence[i] * mid[i]).collect();
        let tiny = 1e-12 * effect.iter().copied().fold(0.0, f64::max);
        // Bounds that leave no room pin the source; the program keeps only real variables.
        let placement: Vec<Placement> = (0..s)
            .map(|i| match free(i) {
                None => Placement::Given,
                Some(_) if effect[i] <= tiny => Placement::NoInfluence,
                Some(a) if a.bounds.1 <= a.bounds.0 * (1.0 + 1e-12) => Placement::Pinned,
                Some(_) => Placement::Variable,
            })
            .collect();
        let t_const: Vec<f64> = (0..s)
            .map(|i| match (free(i), placement[i]) {
                (Some(a), Placement::NoInfluence) => a.bounds.1,
                (Some(a), Placement::Pinned) => a.bounds.0,
                _ => fixed_t[i],
            })
            .collect();
        let layout = Layout {
            free: (0..s)
                .filter_map(|i| {
                    let a = free(i).filter(|_| placement[i] == Placement::Variable)?;
                    Some((i, sigma[i], a.bounds, a.cost))
                })
                .collect(),
            t_const,
        };
        let certified = (0..s)
            .filter_map(|i| {
                free(i).map(|a| Variable {
                    source: i,
                    bounds: a.bounds,
                    cost: a.cost,
                })
            })
            .collect();
        Ok(Presolved {
            problem,
            eval,
            options,
            layout,
            certified,
            placement,
            t_lo,
            lo_values,
            mid_values,
        })
    }

    /// A case is violated when its measure exceeds a target by more than the options' margin.
    pub fn violated(&self, ratio: f64) -> bool {
        ratio > 1.0 + self.options.generation.violation_tolerance
    }

    /// The allocation when no program is needed: targets that fail at the lower bounds of
    /// measures that grow with every tolerance (infeasible), or nothing to choose (every
    /// tolerance fixed: solved or infeasible as they stand).
    pub fn settled(&self) -> Option<Settled> {
        let lo_worst = self.eval.worst_ratio(&self.lo_values);
        let monotone = self.eval.settings.measure != Measure::Paper;
        let nothing_to_choose = self.layout.free.is_empty();
        // Noise that alone reaches a target at some pose: no tolerance meets it there.
        let unreachable = self.eval.unreachable().is_some();
        if unreachable || self.violated(lo_worst) && (monotone || nothing_to_choose) {
            return Some(Settled::Infeasible);
        }
        if nothing_to_choose {
            return Some(Settled::Fixed(self.eval.evaluate_all(&self.layout.t_const)));
        }
        None
    }

    /// The statistics before any round.
    pub fn stats(&self, started: Instant) -> SolverStats {
        SolverStats {
            effort: Effort::default(),
            elapsed: started.elapsed().as_secs_f64(),
            rounds: 0,
            poses_used: 0,
            pose_count: self.eval.count,
            variables: 0,
            rows: 0,
            refinements: 0,
        }
    }

    /// Why the targets cannot be met, from the measures at the lower bounds: the case and target
    /// with the largest measure / target there (first of all a pose whose calibration noise alone
    /// reaches a target), its figure compared with the stated target (combined with the pose's
    /// noise when calibrated).
    pub fn infeasibility(&self, from_solver: bool) -> Infeasibility {
        let eval = &self.eval;
        let lo = &self.lo_values;
        let worst = match eval.unreachable() {
            Some((case, _)) => case,
            None => eval.worst_cases(lo, 1, &vec![false; lo.len()])[0],
        };
        let v = lo[worst];
        let ratio = |value: f64, kind: TargetKind| eval.over(worst, kind, value);
        let mut candidates = vec![(TargetKind::Position, v.position)];
        if eval.stated(TargetKind::Orientation).is_some() {
            candidates.push((TargetKind::Orientation, v.orientation));
        }
        if eval.targets.repeatability.is_some() {
            candidates.push((TargetKind::Repeatability, v.repeatability));
        }
        let (kind, value) = candidates
            .into_iter()
            .max_by(|a, b| ratio(a.1, a.0).total_cmp(&ratio(b.1, b.0)))
            .unwrap_or((TargetKind::Position, v.position));
        let max = |kind: TargetKind| {
            lo.iter()
                .enumerate()
                .map(|(c, v)| eval.combined(c, kind, value_of(v, kind)))
                .fold(0.0, f64::max)
        };
        let noise = eval.noise_figures().map(|_| eval.noise(worst, kind));
        Infeasibility {
            kind,
            case: worst,
            pose: self.problem.case_name(worst),
            best: eval.combined(worst, kind, value),
            target: eval.stated(kind).unwrap_or(eval.targets.position),
            noise: noise.filter(|_| kind != TargetKind::Repeatability),
            best_over_cases: eval.per_target(max),
            from_solver,
        }
    }
}

/// The value of `kind` among a case's measures.
pub(crate) fn value_of(v: &CaseValues, kind: TargetKind) -> f64 {
    match kind {
        TargetKind::Position => v.position,
        TargetKind::Orientation => v.orientation,
        TargetKind::Repeatability => v.repeatability,
    }
}
