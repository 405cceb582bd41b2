//! The last step of an allocation: the result, from where constraint generation ended.

use super::build::Built;
use super::presolve::{Placement, Presolved, Settled, value_of};
use super::rounds::{Candidate, End};
use super::rows::CaseValues;
use super::{
    Achieved, AllocatedTolerance, Allocation, BindingCase, SolverFailure, SolverStats, Status,
    TargetKind, Worst,
};
use crate::conic::ConicSolution;
use std::time::Instant;

/// A tolerance is at a bound when within this relative margin of it.
const AT_BOUND: f64 = 1e-6;

/// A constraint is tight when its measure is within this relative margin of its target.
const ACTIVE_TOLERANCE: f64 = 1e-5;

/// A tight constraint is reported as binding when `λ T` exceeds this share of the variable cost.
const BINDING_SHARE: f64 = 1e-6;

/// The allocation where constraint generation ended.
pub(crate) fn allocation(
    pre: &Presolved,
    end: End,
    stats: SolverStats,
    started: Instant,
) -> Allocation {
    match end {
        End::Converged(best) => {
            let passed = best.certificate.as_ref().is_some_and(|c| c.passed);
            let status = if passed {
                Status::Solved
            } else {
                Status::Unverified
            };
            solved(pre, *best, status, stats, started)
        }
        End::RoundLimit(last, violated) => {
            let status = Status::SolverFailure(SolverFailure::RoundLimit {
                rounds: stats.rounds,
                violated,
            });
            solved(pre, *last, status, stats, started)
        }
        End::Infeasible => infeasible(pre, true, finished(stats, started)),
        End::Failed(reason) => Allocation {
            status: Status::SolverFailure(reason),
            tolerances: tolerance_rows(pre, &pre.t_lo, None),
            ..empty(pre, finished(stats, started))
        },
    }
}

/// The allocation of a problem settled without a program.
pub(crate) fn settled(pre: &Presolved, settled: Settled, stats: SolverStats) -> Allocation {
    match settled {
        Settled::Infeasible => infeasible(pre, false, stats),
        Settled::Fixed(values) => fixed(pre, &values, stats),
    }
}

/// Targets that no tolerance within the bounds meets.
pub(crate) fn infeasible(pre: &Presolved, from_solver: bool, stats: SolverStats) -> Allocation {
    Allocation {
        tolerances: tolerance_rows(pre, &pre.t_lo, None),
        infeasibility: Some(pre.infeasibility(from_solver)),
        ..empty(pre, stats)
    }
}

/// Every tolerance fixed, and they meet the targets: nothing to solve.
pub(crate) fn fixed(pre: &Presolved, values: &[CaseValues], stats: SolverStats) -> Allocation {
    let tolerances = tolerance_rows(pre, &pre.layout.t_const, None);
    Allocation {
        status: Status::Solved,
        total_cost: Some(tolerances.iter().filter_map(|r| r.cost).sum()),
        achieved: Some(achieved(pre, values)),
        tolerances,
        ..empty(pre, stats)
    }
}

fn finished(mut stats: SolverStats, started: Instant) -> SolverStats {
    stats.elapsed = started.elapsed().as_secs_f64();
    stats
}

/// An allocation without a solution (the infeasible status until set otherwise).
fn empty(pre: &Presolved, solver: SolverStats) -> Allocation {
    Allocation {
        status: Status::Infeasible,
        settings: pre.eval.settings,
        targets: pre.eval.targets,
        calibration_noise: pre
            .eval
            .noise_figures()
            .map(crate::calibration::NoiseRange::of),
        tolerances: Vec::new(),
        total_cost: None,
        achieved: None,
        binding: Vec::new(),
        marginal_cost: None,
        marginal_cost_orientation: None,
        marginal_cost_repeatability: None,
        no_influence: pre
            .problem
            .sources()
            .iter()
            .zip(&pre.placement)
            .filter(|(_, p)| **p == Placement::NoInfluence)
            .map(|(s, _)| s.name().to_string())
            .collect(),
        infeasibility: None,
        optimality: None,
        multipliers: Vec::new(),
        solver,
    }
}

/// A solution's allocation: its tolerances, achieved measures, binding constraints and
/// marginal costs.
fn solved(
    pre: &Presolved,
    c: Candidate,
    status: Status,
    stats: SolverStats,
    started: Instant,
) -> Allocation {
    let eval = &pre.eval;
    let tolerances = tolerance_rows(pre, &c.t, Some((&c.built, &c.solution)));
    let total_cost = tolerances.iter().filter_map(|r| r.cost).sum();
    // The part of the cost the tolerances can change: a constraint is binding when it is tight
    // and its multiplier carries a share of it (λT is the cost saved per unit of relative
    // relaxation), so that a loose target does not list every case with λ ≈ 0.
    let variable: f64 = pre
        .problem
        .sources()
        .iter()
        .zip(&tolerances)
        .filter_map(|(s, r)| Some(r.cost? - crate::cost::constant_part(&s.allocation()?.cost)))
        .sum();
    let mut binding = Vec::new();
    let mut marginal = [0.0f64; 3];
    for m in &c.multipliers {
        // λ is per unit of the case's own target (the stated one less its noise when
        // calibrated); per unit of the stated target it is λ times d(own)/d(stated).
        let dual = m.dual * eval.target_slope(m.case, m.kind);
        marginal[m.kind as usize] -= dual;
        let value = value_of(&c.values[m.case], m.kind);
        let tight = value >= m.target * (1.0 - ACTIVE_TOLERANCE);
        if tight && m.dual * m.target > BINDING_SHARE * variable {
            binding.push(BindingCase {
                case: m.case,
                pose: pre.problem.case_name(m.case),
                kind: m.kind,
                value: eval.combined(m.case, m.kind, value),
                noise: eval
                    .noise_figures()
                    .map(|_| eval.noise(m.case, m.kind))
                    .filter(|_| m.kind != TargetKind::Repeatability),
                dual,
            });
        }
    }
    binding.sort_by(|a, b| b.dual.total_cmp(&a.dual));
    // A marginal cost that carries no share of the cost either (rounding left in the duals of
    // a loose target) is zero.
    let targets = [
        Some(eval.targets.position),
        eval.targets.orientation,
        eval.targets.repeatability,
    ];
    for (m, t) in marginal.iter_mut().zip(targets) {
        if t.is_some_and(|t| m.abs() * t <= BINDING_SHARE * variable) {
            *m = 0.0;
        }
    }
    // A marginal cost that overflows (costs near the largest float) is not reported.
    let finite = |x: f64, targeted: bool| (targeted && x.is_finite()).then_some(x);
    Allocation {
        status,
        total_cost: Some(total_cost),
        achieved: Some(achieved(pre, &c.values)),
        binding,
        marginal_cost: finite(marginal[0], true),
        marginal_cost_orientation: finite(marginal[1], eval.orientation_targeted()),
        marginal_cost_repeatability: finite(marginal[2], eval.targets.repeatability.is_some()),
        optimality: c.certificate,
        multipliers: c.multipliers,
        tolerances,
        ..empty(pre, finished(stats, started))
    }
}

/// The largest value of each targeted measure over the cases, and where (the first of equals),
/// combined with each case's calibration noise when calibrated: the figures the stated targets
/// bound.
fn achieved(pre: &Presolved, values: &[CaseValues]) -> Achieved {
    let eval = &pre.eval;
    let worst_of = |kind: TargetKind| {
        let (case, value) = values
            .iter()
            .enumerate()
            .map(|(c, v)| eval.combined(c, kind, value_of(v, kind)))
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, v)| {
                if v > best.1 { (i, v) } else { best }
            });
        Worst {
            value,
            case,
            pose: pre.problem.case_name(case),
        }
    };
    eval.per_target(worst_of)
}

/// Per-source rows of the result, with the bound multipliers of the program when there is one.
fn tolerance_rows(
    pre: &Presolved,
    t: &[f64],
    program: Option<(&Built, &ConicSolution)>,
) -> Vec<AllocatedTolerance> {
    let mut rows: Vec<AllocatedTolerance> = pre
        .problem
        .sources()
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let src = spec.source();
            let allocatable = spec.allocation();
            let free = allocatable.is_some();
            let pinned = pre.placement[i] == Placement::Pinned;
            // Within 10⁻⁶ of the bound, relative: an interior-point solution approaches an
            // active bound only to the solver tolerance, and bounds may span many decades.
            let near = |at: fn(f64, (f64, f64)) -> bool| {
                pinned || allocatable.is_some_and(|a| at(t[i], a.bounds))
            };
            AllocatedTolerance {
                name: src.name.clone(),
                group: src.group,
                dimension: src.dimension,
                value: t[i],
                free,
                bounds: allocatable.map(|a| a.bounds),
                cost: allocatable.map(|a| a.cost.cost(t[i])),
                at_lower: free && near(|t, (lo, _)| t <= lo * (1.0 + AT_BOUND)),
                at_upper: free && near(|t, (_, hi)| t >= hi * (1.0 - AT_BOUND)),
                no_influence: pre.placement[i] == Placement::NoInfluence,
                dual_lower: 0.0,
                dual_upper: 0.0,
            }
        })
        .collect();
    for (i, row) in rows.iter_mut().enumerate() {
        let no_influence = pre.placement[i] == Placement::NoInfluence;
        if let (true, Some(a)) = (no_influence, pre.problem.sources()[i].allocation()) {
            // Nothing but its bound holds it: raising t_max saves −c'(t_max).
            row.dual_upper = -crate::cost::derivative(&a.cost, a.bounds.1).min(0.0);
        }
    }
    if let Some((built, solution)) = program {
        for v in &built.vars {
            // Row `u − u_min ≥ 0` scaled by 1/σ and the objective by 1/C: λ_t = C z / σ.
            rows[v.source].dual_lower = built.norm * solution.z[v.lower_row] / v.sigma;
            rows[v.source].dual_upper = built.norm * solution.z[v.upper_row] / v.sigma;
        }
    }
    rows
}
