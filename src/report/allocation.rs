//! Reports of an [`Allocation`] and of a Pareto sweep: a table, JSON and CSV.
//!
//! Every value is in the problem's display units ([`DisplayUnits`]); every JSON number that has
//! a unit names it in a sibling field.
//!
//! # JSON of an allocation (stable)
//!
//! ```text
//! {
//!   "problem": "puma560",
//!   "status": "solved" | "unverified" | "infeasible" | "solver-failure",
//!   "status_detail": null | "MaxIterations" | "...",        // the solver's word on a failure
//!   "measure": "worst-case" | "rss" | "paper",
//!   "units": { "length": "mm", "angle": "deg" },
//!   "targets": { "position": 0.5, "orientation": null | 0.01, "repeatability": null | 0.05 },
//!   "total_cost": 123.4 | null,                            // null without a solution
//!   "tolerances": [                  // every source, in source order; value null = exact
//!     { "name": "a2", "group": "a", "value": 0.0213 | null, "unit": "mm", "free": true,
//!       "cost": 5.2 | null, "at_bound": false, "at_lower": false, "at_upper": false,
//!       "no_influence": false, "bounds": [0.001, 1.0] | null }
//!   ],
//!   "achieved": null | { "position": 0.5, "position_pose": "random 92",
//!                        "orientation": null | 0.01, "orientation_pose": null | "...",
//!                        "repeatability": null | 0.05, "repeatability_pose": null | "..." },
//!   "binding": [ { "pose": "random 92", "case": 91, "kind": "position", "value": 0.5,
//!                  "noise": null | 0.03,                   // the pose's calibration noise
//!                  "dual": 65.6 } ],                       // dual: cost per display unit
//!   "marginal_cost": -65.6 | null,                         // d cost*/d target, per length unit
//!   "marginal_cost_orientation": null | -1.0,              // per angle unit
//!   "marginal_cost_repeatability": null | -1.0,            // per length unit
//!   "no_influence": ["theta6", "q6"],
//!   "infeasibility": null | { "kind": "position", "pose": "random 3", "case": 2,
//!                             "best": 0.0019, "target": 0.001, "noise": null | 0.0012,
//!                             "best_position": 0.0019,
//!                             "best_orientation": null, "best_repeatability": null,
//!                             "from_solver": false },
//!   "solver": { "iterations": 14, "solve_time_s": 0.003, "elapsed_s": 0.02, "rounds": 1,
//!               "poses_used": 30, "pose_count": 1000 },
//!   "check": null | { "passed": true, "failures": [],     // failures: sentences, display units
//!                     "optimality": null | { "passed": true, "cost": 62.48, "lower_bound": 62.48,
//!                                            "gap": 1e-7, "relative_gap": 2e-9, "tolerance": 1e-6,
//!                                            "stationarity": 1e-9, "complementarity": 1e-10,
//!                                            "dual_infeasibility": 0, "primal_infeasibility": 0 },
//!                     "linear_max": { "position": 0.5, "orientation": 0.01 | null },
//!                     "linear_repeatability_max": null | 0.05,
//!                     "nonlinear_max": null | { "position": 0.5, "orientation": 0.01 },
//!                     "nonlinear_scope": "all 200 poses", "worst_pose": "random 92",
//!                     "degree_of_influence": [ { "parameters": ["d"], "accuracy": 0.1,
//!                                                "accuracy_nonlinear": 0.1 | null,
//!                                                "degree": 0.2 } ] }
//! }
//! ```
//!
//! Lengths (positions, repeatability, length tolerances) are in `units.length`, angles in
//! `units.angle`; `degree` is a ratio. For a calibrated problem `targets` are as stated and bound
//! the residual and each pose's own noise combined; `achieved`, `binding[].value`,
//! `infeasibility.best` and `check.linear_max` are those combined figures, and `noise` the
//! pose's noise figure (`null` without calibration noise).
//!
//! # JSON of a Pareto sweep
//!
//! `{ "problem", "measure", "units": { "length", "angle" }, "unit", "points": [ { "target",
//! "total_cost" | null, "marginal_cost" | null, "status", "tolerances" | null } ] }` with
//! `target` in `units.length` and `marginal_cost` per `units.length`, as in the other documents;
//! `tolerances` is the allocation's list at that target (as in an allocation document; `null`
//! without a solution); `unit` repeats `units.length` for readers of earlier versions.

use super::{Sig, csv_field, format_sig};
use crate::allocate::{
    AllocatedTolerance, Allocation, Certificate, GAP_TOLERANCE, Pareto, Status, TargetKind,
};
use crate::check::CheckFailure;
use crate::error_model::Group;
use crate::problem::Problem;
use crate::units::{Dimension, DisplayUnits};
use crate::workflow::Outcome;
use serde::Serialize;
use std::fmt::Write;

/// The JSON document of an allocation (the schema of the module docs).
#[derive(Serialize)]
pub struct AllocationDocument<'a> {
    problem: &'a str,
    status: &'static str,
    status_detail: Option<String>,
    measure: &'static str,
    units: DisplayUnits,
    targets: JsonTargets,
    total_cost: Option<f64>,
    tolerances: Vec<JsonTolerance<'a>>,
    achieved: Option<JsonAchieved<'a>>,
    binding: Vec<JsonBinding<'a>>,
    marginal_cost: Option<f64>,
    marginal_cost_orientation: Option<f64>,
    marginal_cost_repeatability: Option<f64>,
    no_influence: &'a [String],
    infeasibility: Option<JsonInfeasibility<'a>>,
    solver: JsonSolver,
    check: Option<JsonCheck<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    monte_carlo: Option<super::monte_carlo::MonteCarloDocument>,
    #[serde(skip_serializing_if = "Option::is_none")]
    workspace: Option<super::workspace::JsonRegion>,
}

#[derive(Serialize)]
struct JsonTargets {
    position: f64,
    orientation: Option<f64>,
    repeatability: Option<f64>,
}

#[derive(Serialize)]
struct JsonTolerance<'a> {
    name: &'a str,
    group: &'static str,
    /// `null` for an exact source (no tolerance), so the document reads back as the same design.
    value: Option<f64>,
    unit: &'static str,
    free: bool,
    cost: Option<f64>,
    at_bound: bool,
    at_lower: bool,
    at_upper: bool,
    no_influence: bool,
    bounds: Option<[f64; 2]>,
}

/// One allocated tolerance in display units.
fn tolerance_json<'a>(u: &Units, t: &'a AllocatedTolerance) -> JsonTolerance<'a> {
    JsonTolerance {
        name: &t.name,
        group: t.group.name(),
        value: (!is_exact(t)).then(|| u.0.from_si(t.dimension, t.value)),
        unit: u.0.symbol(t.dimension),
        free: t.free,
        cost: t.cost,
        at_bound: t.at_bound(),
        at_lower: t.at_lower,
        at_upper: t.at_upper,
        no_influence: t.no_influence,
        bounds: t
            .bounds
            .map(|(lo, hi)| [u.0.from_si(t.dimension, lo), u.0.from_si(t.dimension, hi)]),
    }
}

#[derive(Serialize)]
struct JsonAchieved<'a> {
    position: f64,
    position_pose: &'a str,
    orientation: Option<f64>,
    orientation_pose: Option<&'a str>,
    repeatability: Option<f64>,
    repeatability_pose: Option<&'a str>,
}

#[derive(Serialize)]
struct JsonBinding<'a> {
    pose: &'a str,
    case: usize,
    kind: TargetKind,
    value: f64,
    noise: Option<f64>,
    dual: f64,
}

#[derive(Serialize)]
struct JsonInfeasibility<'a> {
    kind: TargetKind,
    pose: &'a str,
    case: usize,
    best: f64,
    target: f64,
    noise: Option<f64>,
    best_position: f64,
    best_orientation: Option<f64>,
    best_repeatability: Option<f64>,
    from_solver: bool,
}

#[derive(Serialize)]
struct JsonSolver {
    iterations: u32,
    solve_time_s: f64,
    elapsed_s: f64,
    rounds: usize,
    poses_used: usize,
    pose_count: usize,
}

#[derive(Serialize)]
struct JsonValue {
    position: f64,
    orientation: Option<f64>,
}

#[derive(Serialize)]
struct JsonInfluence {
    parameters: Vec<&'static str>,
    accuracy: f64,
    accuracy_nonlinear: Option<f64>,
    degree: f64,
}

#[derive(Serialize)]
struct JsonCheck<'a> {
    passed: bool,
    failures: Vec<String>,
    optimality: Option<JsonOptimality>,
    linear_max: JsonValue,
    linear_repeatability_max: Option<f64>,
    nonlinear_max: Option<JsonValue>,
    nonlinear_scope: String,
    worst_pose: &'a str,
    degree_of_influence: Vec<JsonInfluence>,
}

/// The optimality certificate (cost units and ratios: no unit conversion).
#[derive(Serialize)]
struct JsonOptimality {
    passed: bool,
    cost: f64,
    lower_bound: f64,
    gap: f64,
    relative_gap: f64,
    tolerance: f64,
    stationarity: f64,
    complementarity: f64,
    dual_infeasibility: f64,
    primal_infeasibility: f64,
}

impl JsonOptimality {
    fn of(c: &Certificate) -> Self {
        JsonOptimality {
            passed: c.passed,
            cost: c.cost,
            lower_bound: c.lower_bound,
            gap: c.gap,
            relative_gap: c.relative_gap,
            tolerance: GAP_TOLERANCE,
            stationarity: c.stationarity,
            complementarity: c.complementarity,
            dual_infeasibility: c.dual_infeasibility,
            primal_infeasibility: c.primal_infeasibility,
        }
    }
}

/// Unit conversions of one problem.
struct Units(DisplayUnits);

impl Units {
    fn len(&self, v: f64) -> f64 {
        self.0.from_si(Dimension::Length, v)
    }
    fn ang(&self, v: f64) -> f64 {
        self.0.from_si(Dimension::Angle, v)
    }
    fn of(&self, kind: TargetKind, v: f64) -> f64 {
        match kind {
            TargetKind::Orientation => self.ang(v),
            _ => self.len(v),
        }
    }
    /// A rate per SI unit (cost per metre) as per display unit (cost per mm).
    fn per(&self, kind: TargetKind, rate: f64) -> f64 {
        let dim = if kind == TargetKind::Orientation {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        rate / self.0.from_si(dim, 1.0)
    }
    fn sym(&self, kind: TargetKind) -> &'static str {
        match kind {
            TargetKind::Orientation => self.0.symbol(Dimension::Angle),
            _ => self.0.symbol(Dimension::Length),
        }
    }

    /// A check failure in words, values in display units.
    fn failure(&self, f: &CheckFailure) -> String {
        match f {
            CheckFailure::Exceeds {
                kind,
                value,
                target,
            } => format!(
                "{} {} {} exceeds the target {} {} by {:.3e} (relative)",
                kind.name(),
                num(self.of(*kind, *value)),
                self.sym(*kind),
                num(self.of(*kind, *target)),
                self.sym(*kind),
                value / target - 1.0
            ),
            CheckFailure::NotOptimal(c) => format!(
                "not proven optimal: cost {} against a certified lower bound of {}, a duality gap of {} \
                 ({:.3e} of the variable cost, tolerance {GAP_TOLERANCE:e}); stationarity residual \
                 {:.3e}, complementarity {:.3e}, dual infeasibility {:.3e}, targets exceeded by \
                 {:.3e} (relative)",
                num(c.cost),
                num(c.lower_bound),
                num(c.gap),
                c.relative_gap,
                c.stationarity,
                c.complementarity,
                c.dual_infeasibility,
                c.primal_infeasibility
            ),
        }
    }
}

/// The allocation as JSON (the schema of the module docs), keys in alphabetical order at every
/// level, as every JSON document of the command line.
pub fn json(problem: &Problem, outcome: &Outcome) -> String {
    super::json_text(&document(problem, outcome))
}

/// The JSON document of an allocation, its check and its Monte Carlo.
pub fn document<'a>(problem: &'a Problem, outcome: &'a Outcome) -> AllocationDocument<'a> {
    let a = &outcome.allocation;
    let u = Units(problem.units());
    let detail = match &a.status {
        Status::SolverFailure(s) => Some(s.to_string()),
        _ => None,
    };
    let value = |v: &crate::measures::ErrorValue| JsonValue {
        position: u.len(v.position),
        orientation: v.orientation.map(|o| u.ang(o)),
    };
    AllocationDocument {
        problem: problem.name(),
        status: a.status.name(),
        status_detail: detail,
        measure: a.settings.measure.name(),
        units: problem.units(),
        targets: JsonTargets {
            position: u.len(a.targets.position),
            orientation: a.targets.orientation.map(|v| u.ang(v)),
            repeatability: a.targets.repeatability.map(|v| u.len(v)),
        },
        total_cost: a.total_cost,
        tolerances: a.tolerances.iter().map(|t| tolerance_json(&u, t)).collect(),
        achieved: a.achieved.as_ref().map(|ach| JsonAchieved {
            position: u.len(ach.position.value),
            position_pose: &ach.position.pose,
            orientation: ach.orientation.as_ref().map(|w| u.ang(w.value)),
            orientation_pose: ach.orientation.as_ref().map(|w| w.pose.as_str()),
            repeatability: ach.repeatability.as_ref().map(|w| u.len(w.value)),
            repeatability_pose: ach.repeatability.as_ref().map(|w| w.pose.as_str()),
        }),
        binding: a
            .binding
            .iter()
            .map(|b| JsonBinding {
                pose: &b.pose,
                case: b.case,
                kind: b.kind,
                value: u.of(b.kind, b.value),
                noise: b.noise.map(|n| u.of(b.kind, n)),
                dual: u.per(b.kind, b.dual),
            })
            .collect(),
        marginal_cost: a.marginal_cost.map(|m| u.per(TargetKind::Position, m)),
        marginal_cost_orientation: a
            .marginal_cost_orientation
            .map(|m| u.per(TargetKind::Orientation, m)),
        marginal_cost_repeatability: a
            .marginal_cost_repeatability
            .map(|m| u.per(TargetKind::Repeatability, m)),
        no_influence: &a.no_influence,
        infeasibility: a.infeasibility.as_ref().map(|i| JsonInfeasibility {
            kind: i.kind,
            pose: &i.pose,
            case: i.case,
            best: u.of(i.kind, i.best),
            target: u.of(i.kind, i.target),
            noise: i.noise.map(|n| u.of(i.kind, n)),
            best_position: u.len(i.best_over_cases.position),
            best_orientation: i.best_over_cases.orientation.map(|v| u.ang(v)),
            best_repeatability: i.best_over_cases.repeatability.map(|v| u.len(v)),
            from_solver: i.from_solver,
        }),
        solver: JsonSolver {
            iterations: a.solver.effort.iterations,
            solve_time_s: a.solver.effort.time,
            elapsed_s: a.solver.elapsed,
            rounds: a.solver.rounds,
            poses_used: a.solver.poses_used,
            pose_count: a.solver.pose_count,
        },
        check: outcome.check.as_ref().map(|c| JsonCheck {
            passed: c.passed(),
            failures: c.failures.iter().map(|f| u.failure(f)).collect(),
            optimality: a.optimality.as_ref().map(JsonOptimality::of),
            linear_max: value(&c.linear.max),
            linear_repeatability_max: c.linear.repeatability_max.map(|v| u.len(v)),
            nonlinear_max: c.nonlinear.as_ref().map(|n| value(&n.max)),
            nonlinear_scope: c.nonlinear_scope(),
            worst_pose: &c.linear.worst_pose,
            degree_of_influence: c
                .degree_of_influence
                .iter()
                .map(|r| JsonInfluence {
                    parameters: r.groups.iter().map(|g| g.name()).collect(),
                    accuracy: u.len(r.accuracy),
                    accuracy_nonlinear: r.accuracy_nonlinear.map(|v| u.len(v)),
                    degree: r.degree,
                })
                .collect(),
        }),
        monte_carlo: outcome
            .monte_carlo
            .as_ref()
            .map(|mc| super::monte_carlo::document(mc, problem.units())),
        workspace: outcome
            .region
            .as_ref()
            .map(|r| super::workspace::region_json(problem, r, a.total_cost)),
    }
}

/// One CSV row per source: `name,group,value,unit,free,cost,at_lower,at_upper,no_influence`
/// (`value` empty for an exact source).
pub fn csv(problem: &Problem, a: &Allocation) -> String {
    let mut out = String::from("name,group,value,unit,free,cost,at_lower,at_upper,no_influence\n");
    for t in &a.tolerances {
        let cost = t.cost.map(|c| format!("{c}")).unwrap_or_default();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{}",
            csv_field(&t.name),
            t.group.name(),
            if is_exact(t) {
                String::new()
            } else {
                problem.units().from_si(t.dimension, t.value).to_string()
            },
            problem.units().symbol(t.dimension),
            t.free,
            cost,
            t.at_lower,
            t.at_upper,
            t.no_influence
        );
    }
    out
}

/// Four significant digits, plain or scientific as suits the magnitude.
fn num(v: f64) -> String {
    format_sig(v, Sig::REPORT)
}

/// The report for people: the allocation, its check and its Monte Carlo.
pub fn table(problem: &Problem, outcome: &Outcome) -> String {
    let a = &outcome.allocation;
    let u = Units(problem.units());
    let (ls, as_) = (u.sym(TargetKind::Position), u.sym(TargetKind::Orientation));
    let mut o = String::new();
    let _ = write!(o, "allocation of {}: {}", problem.name(), a.status.name());
    if let Status::SolverFailure(s) = &a.status {
        let _ = write!(o, " ({s})");
    }
    let _ = writeln!(
        o,
        "\nmeasure {}; target position {} {ls}",
        a.settings.measure.name(),
        num(u.len(a.targets.position))
    );
    if let Some(t) = a.targets.orientation {
        let _ = writeln!(o, "target orientation {} {as_}", num(u.ang(t)));
    }
    if let Some(t) = a.targets.repeatability {
        let _ = writeln!(o, "target repeatability {} {ls}", num(u.len(t)));
    }
    if let Some(n) = &a.calibration_noise {
        let _ = writeln!(
            o,
            "calibrated: each pose's target is the stated one less its own measurement noise \
             ({} to {} {ls} position, {} to {} {as_} orientation over the poses)",
            num(u.len(n.smallest.position)),
            num(u.len(n.largest.position)),
            num(u.ang(n.smallest.orientation)),
            num(u.ang(n.largest.orientation)),
        );
    }
    if let Some(inf) = a
        .infeasibility
        .as_ref()
        .filter(|i| i.noise.is_some_and(|n| n >= i.target))
    {
        let _ = writeln!(
            o,
            "\ninfeasible: the calibration's measurement noise alone gives a {} error of {} {} at pose {} (index {} of {} poses), not below the target {} {}",
            inf.kind.name(),
            num(u.of(inf.kind, inf.noise.unwrap_or(0.0))),
            u.sym(inf.kind),
            inf.pose,
            inf.case,
            a.solver.pose_count,
            num(u.of(inf.kind, inf.target)),
            u.sym(inf.kind),
        );
    } else if let Some(inf) = &a.infeasibility {
        // Repeatability depends on the joint resolutions alone: name them, not every tolerance.
        let joint_free = a
            .tolerances
            .iter()
            .any(|t| t.free && t.group == Group::Joint);
        let with = match (inf.kind, joint_free) {
            (TargetKind::Repeatability, true) => {
                "with every free joint resolution at its lower bound (repeatability depends on the joint resolutions alone)"
            }
            (TargetKind::Repeatability, false) => {
                "with the joint resolutions as given (repeatability depends on them alone, and they are fixed: free_joint_resolution = true allocates them)"
            }
            _ => "with every free tolerance at its lower bound",
        };
        let _ = writeln!(
            o,
            "\ninfeasible: the best achievable {} is {} {} at {} (target {} {}), {with}{}",
            inf.kind.name(),
            num(u.of(inf.kind, inf.best)),
            u.sym(inf.kind),
            inf.pose,
            num(u.of(inf.kind, inf.target)),
            u.sym(inf.kind),
            if inf.from_solver {
                "; the solver proved the targets unreachable"
            } else {
                ""
            }
        );
        let _ = writeln!(
            o,
            "best achievable position accuracy over all poses: {} {ls}",
            num(u.len(inf.best_over_cases.position))
        );
    }

    // Wide enough for a URDF source's name (`shoulder_lift_joint.offset`).
    let w = a
        .tolerances
        .iter()
        .map(|t| t.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(12);
    let _ = writeln!(
        o,
        "\n{:<w$} {:>12} {:<6} {:>12} {:<10}",
        "source", "tolerance", "unit", "cost", "note"
    );
    for t in &a.tolerances {
        let note = if is_exact(t) {
            "exact"
        } else if t.no_influence {
            "no influence"
        } else if !t.free {
            "fixed"
        } else if t.at_lower && t.at_upper {
            "pinned"
        } else if t.at_lower {
            "at lower"
        } else if t.at_upper {
            "at upper"
        } else {
            ""
        };
        let cost = t.cost.map(num).unwrap_or_else(|| "-".into());
        let _ = writeln!(
            o,
            "{:<w$} {:>12} {:<6} {:>12} {:<10}",
            t.name,
            if is_exact(t) {
                "-".to_string()
            } else {
                num(problem.units().from_si(t.dimension, t.value))
            },
            problem.units().symbol(t.dimension),
            cost,
            note
        );
    }
    if let Some(c) = a.total_cost {
        let _ = writeln!(o, "{:<w$} {:>12} {:<6} {:>12}", "total", "", "", num(c));
    }
    if let Some(ach) = &a.achieved {
        let _ = writeln!(
            o,
            "\nachieved position {} {ls} at {}",
            num(u.len(ach.position.value)),
            ach.position.pose
        );
        if let Some(w) = &ach.orientation {
            let _ = writeln!(
                o,
                "achieved orientation {} {as_} at {}",
                num(u.ang(w.value)),
                w.pose
            );
        }
        if let Some(w) = &ach.repeatability {
            let _ = writeln!(
                o,
                "achieved repeatability {} {ls} at {}",
                num(u.len(w.value)),
                w.pose
            );
        }
    }
    if let Some(m) = a.marginal_cost {
        let _ = writeln!(
            o,
            "marginal cost {} per {ls} of position target",
            num(u.per(TargetKind::Position, m))
        );
    }
    if let Some(m) = a.marginal_cost_orientation {
        let _ = writeln!(
            o,
            "marginal cost {} per {as_} of orientation target",
            num(u.per(TargetKind::Orientation, m))
        );
    }
    if let Some(m) = a.marginal_cost_repeatability {
        let _ = writeln!(
            o,
            "marginal cost {} per {ls} of repeatability target",
            num(u.per(TargetKind::Repeatability, m))
        );
    }
    if !a.binding.is_empty() {
        let _ = writeln!(o, "\nbinding poses ({}):", a.binding.len());
        let _ = writeln!(
            o,
            "  {:<20} {:<14} {:>12} {:>14}",
            "pose", "target", "value", "dual (/unit)"
        );
        for b in a.binding.iter().take(20) {
            let _ = writeln!(
                o,
                "  {:<20} {:<14} {:>12} {:>14}",
                b.pose,
                format!("{:?}", b.kind).to_lowercase(),
                format!("{} {}", num(u.of(b.kind, b.value)), u.sym(b.kind)),
                num(u.per(b.kind, b.dual))
            );
        }
        if a.binding.len() > 20 {
            let _ = writeln!(o, "  ... {} more", a.binding.len() - 20);
        }
    }
    let s = &a.solver;
    let _ = writeln!(
        o,
        "\nsolver: {} iterations, {:.1} ms solving, {:.1} ms in all; {} round(s), {} of {} poses in the program",
        s.effort.iterations,
        s.effort.time * 1e3,
        s.elapsed * 1e3,
        s.rounds,
        s.poses_used,
        s.pose_count
    );
    if let Some(c) = &outcome.check {
        let _ = writeln!(
            o,
            "\ncheck: {}",
            if c.passed() { "passed" } else { "FAILED" }
        );
        for f in &c.failures {
            let _ = writeln!(o, "  {}", u.failure(f));
        }
        if let Some(opt) = &a.optimality {
            let _ = writeln!(
                o,
                "  optimality: cost {} within {:.1e} of the certified lower bound {} (duality gap {:.1e} of the variable cost)",
                num(opt.cost),
                opt.gap,
                num(opt.lower_bound),
                opt.relative_gap
            );
        }
        let _ = write!(
            o,
            "  linear max over all poses: position {} {ls}",
            num(u.len(c.linear.max.position))
        );
        if let Some(or) = c.linear.max.orientation {
            let _ = write!(o, ", orientation {} {as_}", num(u.ang(or)));
        }
        if let Some(r) = c.linear.repeatability_max {
            let _ = write!(o, ", repeatability {} {ls}", num(u.len(r)));
        }
        let _ = writeln!(o);
        if let Some(nl) = &c.nonlinear {
            let _ = write!(
                o,
                "  nonlinear max over {}: position {} {ls}",
                nl.scope.describe(),
                num(u.len(nl.max.position))
            );
            if let Some(or) = nl.max.orientation {
                let _ = write!(o, ", orientation {} {as_}", num(u.ang(or)));
            }
            let _ = writeln!(o);
        }
        let _ = writeln!(
            o,
            "  degree of influence at the worst pose, {}:",
            c.linear.worst_pose
        );
        let _ = writeln!(
            o,
            "    {:<24} {:>12} {:>12} {:>8}",
            "groups", "linear", "nonlinear", "degree"
        );
        for r in &c.degree_of_influence {
            let groups: Vec<&str> = r.groups.iter().map(|g| g.name()).collect();
            let _ = writeln!(
                o,
                "    {:<24} {:>12} {:>12} {:>7.1}%",
                groups.join(", "),
                format!("{} {ls}", num(u.len(r.accuracy))),
                r.accuracy_nonlinear
                    .map(|v| format!("{} {ls}", num(u.len(v))))
                    .unwrap_or_else(|| "-".into()),
                100.0 * r.degree
            );
        }
    }
    if let Some(r) = &outcome.region {
        let _ = writeln!(o);
        super::workspace::region_text(problem, r, a.total_cost, &mut o);
    }
    // Padded columns leave trailing blanks; a report should not.
    let mut text: String = o.lines().map(|l| l.trim_end().to_string() + "\n").collect();
    if let Some(mc) = &outcome.monte_carlo {
        text.push_str("\nMonte Carlo of the allocated tolerances\n");
        text.push_str(&super::monte_carlo::format_table(mc, problem.units()));
    }
    text
}

#[derive(Serialize)]
struct JsonPareto<'a> {
    problem: &'a str,
    measure: &'static str,
    units: DisplayUnits,
    unit: &'static str,
    points: Vec<JsonPoint<'a>>,
}

#[derive(Serialize)]
struct JsonPoint<'a> {
    target: f64,
    total_cost: Option<f64>,
    marginal_cost: Option<f64>,
    status: &'static str,
    status_detail: Option<String>,
    /// The tolerances allocated at this target; `null` without a solution.
    tolerances: Option<Vec<JsonTolerance<'a>>>,
}

/// A Pareto sweep as JSON (schema in the module docs).
pub fn pareto_json(problem: &Problem, sweep: &Pareto) -> String {
    let (measure, points) = (sweep.measure(), &sweep.points);
    let u = Units(problem.units());
    let doc = JsonPareto {
        problem: problem.name(),
        measure: measure.name(),
        units: problem.units(),
        unit: u.sym(TargetKind::Position),
        points: points
            .iter()
            .map(|a| JsonPoint {
                target: u.len(a.targets.position),
                total_cost: a.total_cost,
                marginal_cost: a.marginal_cost.map(|m| u.per(TargetKind::Position, m)),
                status: a.status.name(),
                status_detail: match &a.status {
                    Status::SolverFailure(s) => Some(s.to_string()),
                    _ => None,
                },
                tolerances: a
                    .status
                    .has_solution()
                    .then(|| a.tolerances.iter().map(|t| tolerance_json(&u, t)).collect()),
            })
            .collect(),
    };
    serde_json::to_string_pretty(&doc).expect("plain data serialises") + "\n"
}

/// A Pareto sweep as CSV: `target,unit,total_cost,marginal_cost,status`.
pub fn pareto_csv(problem: &Problem, sweep: &Pareto) -> String {
    let points = &sweep.points;
    let u = Units(problem.units());
    let mut o = String::from("target,unit,total_cost,marginal_cost,status\n");
    for a in points {
        let _ = writeln!(
            o,
            "{},{},{},{},{}",
            u.len(a.targets.position),
            u.sym(TargetKind::Position),
            a.total_cost.map(|c| c.to_string()).unwrap_or_default(),
            a.marginal_cost
                .map(|m| u.per(TargetKind::Position, m).to_string())
                .unwrap_or_default(),
            a.status.name()
        );
    }
    o
}

/// A Pareto sweep for people.
pub fn pareto_table(problem: &Problem, sweep: &Pareto) -> String {
    let (measure, points) = (sweep.measure(), &sweep.points);
    let u = Units(problem.units());
    let ls = u.sym(TargetKind::Position);
    let mut o = format!(
        "cost of accuracy of {} ({} measure)\n\n",
        problem.name(),
        measure.name()
    );
    let _ = writeln!(
        o,
        "{:>12} {:>14} {:>18} {:<14}",
        format!("target {ls}"),
        "total cost",
        format!("marginal /{ls}"),
        "status"
    );
    for a in points {
        let _ = writeln!(
            o,
            "{:>12} {:>14} {:>18} {:<14}",
            num(u.len(a.targets.position)),
            a.total_cost.map(num).unwrap_or_else(|| "-".into()),
            a.marginal_cost
                .map(|m| num(u.per(TargetKind::Position, m)))
                .unwrap_or_else(|| "-".into()),
            a.status.name()
        );
    }
    o
}

/// A source without a tolerance: not free and given as exact.
fn is_exact(t: &AllocatedTolerance) -> bool {
    !t.free && t.value == 0.0
}
