//! Tolerance allocation: the cheapest tolerances that meet the accuracy targets at every case.
//!
//! With `F` the free sources, `t_f ∈ [t_min,f, t_max,f]` their tolerances and `c_f` their cost
//! models ([`crate::cost::CostModel`]), the allocation solves
//!
//! ```text
//! minimise   Σ_f c_f(t_f)
//! subject to m(R_p, t) ≤ T_position            at every case p (position rows R_p)
//!            m(O_p, t) ≤ T_orientation         at every pose, if targeted (orientation rows)
//!            m(R_p, t_joint) ≤ T_repeatability at every pose, if targeted (joint resolutions only)
//!            t_min ≤ t ≤ t_max
//! ```
//!
//! where `m` is the linear measure of [`crate::measures::linear_error`] (worst-case, paper or
//! RSS), fixed sources enter `t` as constants, and every constraint is a second-order cone and
//! every cost an exponential, power or second-order cone ([`crate::cost`]). A calibrated
//! problem's rows are the residual Jacobian's and its error at pose `p` is the residual combined
//! with the pose's noise figure `n_p` ([`crate::calibration::combine`]); its accuracy targets are
//! then per pose, `T − n_p` (paper, worst-case) or `√(T² − n_p²)` (rss)
//! ([`crate::calibration::allowance`]), which is the combined bound exactly. The program is built
//! as plain data ([`crate::conic::ConicProgram`]) in scaled variables, so that tolerances from
//! 10⁻⁶ rad to 10⁻³ m and costs over many decades are all O(1) at the optimum.
//!
//! [`solve`] reads top to bottom:
//!
//! 1. **presolve** ([`presolve`](self)): measure and targets, the variables and their scales,
//!    sources without influence, and infeasibility at the lower bounds;
//! 2. **constraint generation** (`rounds`): the program starts with the poses worst at the
//!    midpoint tolerances; each round solves it, re-evaluates every pose (in parallel, Jacobians
//!    recomputed on the fly), adds the worst violated ones, and, once none is, certifies the
//!    solution ([`Certificate`]), polishing or re-solving it until the certificate holds. Each
//!    program is a relaxation of the full one, so its optimum is a lower bound on the full
//!    optimum; a solution feasible at every pose is optimal for the full program;
//! 3. **finish** (`finish`): tolerances, achieved measures, binding constraints and marginal
//!    costs from the final round.
//!
//! **Outcomes are data.** An unreachable target is [`Status::Infeasible`] with the best accuracy
//! the bounds allow; a solver that gives up is [`Status::SolverFailure`]; a solution whose
//! optimality is not certified is [`Status::Unverified`]. Only a problem without an
//! `[allocation]`, or arguments that cannot be used, are an [`Error`].

mod build;
mod certificate;
mod finish;
mod lagrangian;
mod pareto;
mod polish;
mod presolve;
mod rounds;
mod rows;
mod scale;

#[cfg(test)]
mod optimality_tests;
#[cfg(test)]
mod tests;

pub use build::TargetKind;
pub use certificate::{Certificate, GAP_TOLERANCE};
pub use lagrangian::Multiplier;
pub use pareto::{Pareto, TargetSweep, pareto, pareto_with};

use crate::conic::{Effort, SolverSettings};
use crate::error::Error;
use crate::error_model::Group;
use crate::measures::{Distribution, Measure, Settings};
use crate::problem::Problem;
use crate::units::Dimension;
use std::time::Instant;

/// How to allocate. `Default` takes the measure from the problem's `[allocation]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct AllocateOptions {
    /// The measure the targets are stated in; `None` takes the problem's.
    pub measure: Option<Measure>,
    /// The distribution of the RSS measure; `None` takes the problem's analysis default.
    pub distribution: Option<Distribution>,
    /// The position target (m); `None` takes the problem's. (Pareto sweeps set it.)
    pub target_position: Option<f64>,
    /// Which cases the programs hold, round by round.
    pub generation: ConstraintGeneration,
    /// The solver's settings for each solve: its gap and feasibility tolerance and iteration
    /// limit, and the step and regularisation a retry makes more careful
    /// ([`SolverSettings::careful`]).
    pub solver: SolverSettings,
}

impl Default for AllocateOptions {
    fn default() -> Self {
        AllocateOptions {
            measure: None,
            distribution: None,
            target_position: None,
            generation: ConstraintGeneration::default(),
            solver: SolverSettings {
                tolerance: 1e-10,
                max_iterations: 200,
                ..SolverSettings::default()
            },
        }
    }
}

/// Constraint generation: the first program holds a few cases, and each round adds the cases
/// the last solution violates, until none is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintGeneration {
    /// Cases in the first program: the worst at the midpoint tolerances. `usize::MAX` puts every
    /// case in one program (no constraint generation).
    pub initial_poses: usize,
    /// Violated cases added per round, worst first.
    pub poses_per_round: usize,
    /// Rounds before giving up (a [`Status::SolverFailure`]).
    pub max_rounds: usize,
    /// A case is violated when its measure exceeds the target by this relative margin (the
    /// solver's own feasibility tolerance is below it).
    pub violation_tolerance: f64,
}

impl Default for ConstraintGeneration {
    fn default() -> Self {
        ConstraintGeneration {
            initial_poses: 30,
            poses_per_round: 50,
            max_rounds: 100,
            violation_tolerance: 1e-7,
        }
    }
}

/// One figure per target ([`TargetKind`]): position accuracy (m), orientation accuracy (rad)
/// and repeatability (m), the last two when targeted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerTarget<T> {
    /// Position accuracy.
    pub position: T,
    /// Orientation accuracy, if targeted.
    pub orientation: Option<T>,
    /// Repeatability, if targeted.
    pub repeatability: Option<T>,
}

/// The targets of an allocation (SI), as stated: for a calibrated problem they bound the residual
/// and the noise combined at every pose.
pub type Targets = PerTarget<f64>;

/// How an allocation ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Optimal: every case meets the targets and the [`Certificate`] bounds the cost within
    /// [`GAP_TOLERANCE`] of the optimum (and, after [`crate::workflow::allocate`], the [`crate::check::Check`] passed).
    Solved,
    /// The solver returned tolerances, but their optimality certificate or their check failed:
    /// not to be trusted as the optimum (the check's failures say why).
    Unverified,
    /// No tolerances within the bounds meet the targets; see [`Allocation::infeasibility`].
    Infeasible,
    /// The solver gave up, or constraint generation did not converge.
    SolverFailure(SolverFailure),
}

/// Why the solver did not reach an answer.
#[derive(Clone, Debug, PartialEq)]
pub enum SolverFailure {
    /// The solver stopped on its own (its status: `MaxIterations`, `InsufficientProgress`, ...).
    Stopped(String),
    /// The solver found the program unbounded, which a bounded allocation cannot be.
    Unbounded,
    /// Constraint generation reached its round limit with cases still violated.
    RoundLimit {
        /// Programs solved.
        rounds: usize,
        /// Cases violated after the last one (at least this many).
        violated: usize,
    },
}

impl std::fmt::Display for SolverFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverFailure::Stopped(status) => f.write_str(status),
            SolverFailure::Unbounded => f.write_str("DualInfeasible"),
            SolverFailure::RoundLimit { rounds, violated } => write!(
                f,
                "constraint generation stopped after {rounds} rounds with {violated} or more cases still violated"
            ),
        }
    }
}

impl Status {
    /// The name used in reports: `solved`, `unverified`, `infeasible`, `solver-failure`.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Unverified => "unverified",
            Status::Infeasible => "infeasible",
            Status::SolverFailure(_) => "solver-failure",
        }
    }

    /// True when the allocation holds tolerances (solved, or unverified).
    pub fn has_solution(&self) -> bool {
        matches!(self, Status::Solved | Status::Unverified)
    }
}

/// The allocated tolerance of one source.
#[derive(Clone, Debug, PartialEq)]
pub struct AllocatedTolerance {
    /// Source name.
    pub name: String,
    /// Its group.
    pub group: Group,
    /// Length or angle.
    pub dimension: Dimension,
    /// The tolerance (SI): allocated for free sources, given for fixed ones (0 if exact).
    pub value: f64,
    /// True for a variable of the allocation.
    pub free: bool,
    /// `(t_min, t_max)` (SI) of a free source.
    pub bounds: Option<(f64, f64)>,
    /// Its cost at `value` (free sources only).
    pub cost: Option<f64>,
    /// At its lower bound (within 10⁻⁶ of it, relative).
    pub at_lower: bool,
    /// At its upper bound.
    pub at_upper: bool,
    /// Moves the tool at no case (placed at `t_max`).
    pub no_influence: bool,
    /// Multiplier of `t ≥ t_min`: cost saved per SI unit the bound is lowered (≥ 0).
    pub dual_lower: f64,
    /// Multiplier of `t ≤ t_max`: cost saved per SI unit the bound is raised (≥ 0).
    pub dual_upper: f64,
}

impl AllocatedTolerance {
    /// At either bound.
    pub fn at_bound(&self) -> bool {
        self.at_lower || self.at_upper
    }
}

/// The largest value of one measure over the case set, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Worst {
    /// The value (m or rad).
    pub value: f64,
    /// Index of the case.
    pub case: usize,
    /// Its name.
    pub pose: String,
}

/// The achieved measures of an allocation over every case (linear model) and their worst
/// poses, each the figure its target bounds: for a calibrated problem the residual combined with
/// the pose's noise.
pub type Achieved = PerTarget<Worst>;

/// A constraint of the final program with a nonzero multiplier.
#[derive(Clone, Debug, PartialEq)]
pub struct BindingCase {
    /// Index of the case.
    pub case: usize,
    /// Its name.
    pub pose: String,
    /// Which target.
    pub kind: TargetKind,
    /// The measure at the case (m or rad), combined with its calibration noise when calibrated:
    /// equal to the target when the multiplier is positive.
    pub value: f64,
    /// The calibration's noise figure at the case (m or rad), when calibrated with noise.
    pub noise: Option<f64>,
    /// The multiplier λ ≥ 0: the cost saved per unit (m or rad) the target is relaxed at this
    /// case.
    pub dual: f64,
}

/// Why the targets cannot be met.
#[derive(Clone, Debug, PartialEq)]
pub struct Infeasibility {
    /// The target that fails first (largest value / target).
    pub kind: TargetKind,
    /// The case where it fails.
    pub case: usize,
    /// Its name.
    pub pose: String,
    /// The best achievable value of that measure at that case (combined with its calibration
    /// noise when calibrated): with every free tolerance at its lower bound (exact for worst-case and RSS, which grow with every tolerance; an upper bound
    /// of the best for the paper's signed measure).
    pub best: f64,
    /// The target it misses.
    pub target: f64,
    /// The calibration's noise figure of that measure at that case, when calibrated with noise:
    /// the target is out of reach there when it alone reaches it.
    pub noise: Option<f64>,
    /// The best achievable value of each targeted measure over the case set (max over cases, at
    /// `t_min`).
    pub best_over_cases: PerTarget<f64>,
    /// True when the solver, not the lower-bound evaluation, found the infeasibility.
    pub from_solver: bool,
}

/// What the solver and the constraint generation did.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverStats {
    /// Interior-point iterations and solver time (s) over every round.
    pub effort: Effort,
    /// Wall time of the whole allocation (s; the check's time too, once it has run).
    pub elapsed: f64,
    /// Constraint-generation rounds (programs solved).
    pub rounds: usize,
    /// Cases in the final program.
    pub poses_used: usize,
    /// Cases in the problem.
    pub pose_count: usize,
    /// Variables of the final program.
    pub variables: usize,
    /// Rows of the final program.
    pub rows: usize,
    /// Re-solves scaled at the latest solution to tighten the optimality certificate.
    pub refinements: usize,
}

/// The result of [`solve`].
#[derive(Clone, Debug)]
pub struct Allocation {
    /// How it ended.
    pub status: Status,
    /// The measure and distribution the targets are stated in.
    pub settings: Settings,
    /// The targets, as stated.
    pub targets: Targets,
    /// The calibration's noise figures over the case set, when calibrated with noise: each
    /// case's target is the stated one less its own noise.
    pub calibration_noise: Option<crate::calibration::NoiseRange>,
    /// Every source, in source order.
    pub tolerances: Vec<AllocatedTolerance>,
    /// Total cost of the free sources; `None` without a solution.
    pub total_cost: Option<f64>,
    /// Achieved measures over every case; `None` without a solution.
    pub achieved: Option<Achieved>,
    /// Constraints with a positive multiplier, largest first.
    pub binding: Vec<BindingCase>,
    /// `d cost* / d T_position` (cost per metre; ≤ 0: a looser target is cheaper), from the
    /// multipliers of the position constraints.
    pub marginal_cost: Option<f64>,
    /// `d cost* / d T_orientation` (cost per radian), if targeted.
    pub marginal_cost_orientation: Option<f64>,
    /// `d cost* / d T_repeatability` (cost per metre), if targeted.
    pub marginal_cost_repeatability: Option<f64>,
    /// Free sources that move the tool at no case; they are placed at `t_max`.
    pub no_influence: Vec<String>,
    /// Set when the status is [`Status::Infeasible`].
    pub infeasibility: Option<Infeasibility>,
    /// The optimality certificate of the final program's solution; `None` without a program.
    pub optimality: Option<Certificate>,
    /// Every accuracy constraint of the final program with its multiplier (cost per unit of
    /// measure) and its case's own target; `binding` lists the significant ones.
    pub multipliers: Vec<Multiplier>,
    /// Solver and constraint-generation figures.
    pub solver: SolverStats,
}

impl Allocation {
    /// The allocated tolerances as a per-source vector for the analysis and the Monte Carlo
    /// (`None` where a source is exact).
    pub fn tolerance_vector(&self) -> Vec<Option<f64>> {
        self.tolerances
            .iter()
            .map(|t| (t.value > 0.0).then_some(t.value))
            .collect()
    }
}
/// Allocate the tolerances of `problem`: the cheapest free tolerances within their bounds whose
/// linear measure meets every target at every case, with its optimality certificate. The
/// nonlinear re-evaluation of the result is [`crate::check`]'s; [`crate::workflow`] runs both.
///
/// ```
/// use tolalloc::allocate::{solve, AllocateOptions, Status};
/// use tolalloc::Problem;
///
/// // A stack-up gap = x1 + x2 (both lengths), worst case within 0.1 mm; x1 costs four times as
/// // much per unit 1/t as x2, so it gets half the tolerance (t ∝ √(B/S)).
/// let problem = Problem::from_toml_str(r#"
///     [linear]
///     parameters = [ { name = "x1", dimension = "length", tolerance = "0.05 mm" },
///                    { name = "x2", dimension = "length", tolerance = "0.05 mm" } ]
///     [[linear.cases]]
///     name = "gap"
///     rows = [[1, 1]]
///     [allocation]
///     target = "0.1 mm"
///     [allocation.bounds]
///     length = ["0.001 mm", "1 mm"]
///     [allocation.cost.parameters]
///     x1 = { model = "reciprocal", b = 4, unit = "mm" }
///     x2 = { model = "reciprocal", b = 1, unit = "mm" }
/// "#, "gap.toml").unwrap();
/// let result = solve(&problem, &AllocateOptions::default()).unwrap();
/// assert_eq!(result.status, Status::Solved);
/// let (t1, t2) = (result.tolerances[0].value, result.tolerances[1].value);
/// assert!((t1 - 2.0 * t2).abs() < 1e-9 && (t1 + t2 - 1e-4).abs() < 1e-9);
/// ```
pub fn solve(problem: &Problem, options: &AllocateOptions) -> Result<Allocation, Error> {
    let started = Instant::now();
    let pre = presolve::Presolved::new(problem, options)?;
    if let Some(settled) = pre.settled() {
        return Ok(finish::settled(&pre, settled, pre.stats(started)));
    }
    let mut rounds = rounds::Rounds::new(&pre, options);
    let end = loop {
        match rounds.step()? {
            rounds::Checkpoint::Continue => continue,
            rounds::Checkpoint::End(end) => break end,
        }
    };
    Ok(finish::allocation(&pre, end, rounds.into_stats(), started))
}
