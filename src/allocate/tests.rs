//! Allocation against closed forms, the KKT conditions, the full program, and finite differences.
//!
//! Every asserted number is either a closed form derived in the test's comment, an independent
//! re-computation (the measures module, bisection), or the same program solved another way.
#![allow(clippy::needless_range_loop)] // the closed forms index several arrays by k

use super::build::{Layout, build};
use super::rows::Evaluator;
use super::*;
use crate::cost::CostModel;
use crate::error_model::sources;
use crate::kinematics::{Chain, Frame};
use crate::measures::linear_error;
use crate::test_support::{Allocation, ChainSpec, LinearSpec, Run, allocate};
use crate::units::Dimension;
use approx::assert_relative_eq;
use nalgebra::{DMatrix, Vector3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

/// The allocation, with the default options, of a linear model: one case with rows `rows` over
/// parameters with the given dimensions, every parameter free. It must be solved.
fn solve_linear(rows: DMatrix<f64>, dims: &[Dimension], spec: Allocation) -> Run {
    let p = LinearSpec::one(rows, dims, spec).problem();
    let a = allocate(&p, &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Solved);
    a
}

/// [`solve_linear`] of a worst-case stack-up: one requirement `Σ |s_k| t_k ≤ target` over
/// lengths, each within `bounds`.
fn solve_worst_case_stackup(
    s: &[f64],
    target: f64,
    bounds: (f64, f64),
    costs: Vec<CostModel>,
) -> Run {
    let n = s.len();
    solve_linear(
        DMatrix::from_row_slice(1, n, s),
        &vec![Dimension::Length; n],
        Allocation::all_free(Measure::WorstCase, target, vec![bounds; n], costs),
    )
}

/// `problem` allocated as one program over all its poses (no constraint generation).
fn allocate_in_one_program(problem: &Problem) -> Run {
    let options = AllocateOptions {
        generation: ConstraintGeneration {
            initial_poses: usize::MAX,
            ..Default::default()
        },
        ..Default::default()
    };
    allocate(problem, &options).unwrap()
}

/// The PUMA 560 in modified DH (Craig; the paper's Table 2): α = 0, −90, 0, −90, 90, −90 deg,
/// a2 = 0.4318 m, a3 = 0.02032 m, d3 = 0.12446 m, d4 = 0.4318 m, with a 0.1 m tool along flange
/// z, at `n` poses uniform in (−π, π) per joint (seeded).
pub(crate) fn puma(n: usize, seed: u64) -> (Chain, Vec<Vec<f64>>) {
    let mut chain = crate::kinematics::puma560();
    chain.tool = Frame::from_translation(Vector3::new(0.0, 0.0, 0.1));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let poses = (0..n)
        .map(|_| (0..6).map(|_| rng.random_range(-PI..PI)).collect())
        .collect();
    (chain, poses)
}

/// The PUMA with every source free: lengths in `length` (m), angles in `angle` (rad), reciprocal
/// costs `B / t` with B chosen so that each source costs 1 at the geometric mean of its bounds.
pub(crate) fn puma_spec(n: usize, target: f64, length: (f64, f64), angle: (f64, f64)) -> ChainSpec {
    let (chain, poses) = puma(n, 7);
    let sources = sources(&chain);
    let bounds: Vec<(f64, f64)> = sources
        .iter()
        .map(|s| {
            if s.dimension == Dimension::Length {
                length
            } else {
                angle
            }
        })
        .collect();
    let costs = bounds
        .iter()
        .map(|&(lo, hi)| CostModel::Reciprocal {
            a: 0.5,
            b: (lo * hi).sqrt(),
        })
        .collect();
    ChainSpec {
        chain,
        poses,
        tolerances: bounds
            .iter()
            .map(|&(lo, hi)| Some((lo * hi).sqrt()))
            .collect(),
        allocation: Some(Allocation::all_free(
            Measure::WorstCase,
            target,
            bounds,
            costs,
        )),
    }
}

/// [`puma_spec`]'s problem.
pub(crate) fn puma_problem(
    n: usize,
    target: f64,
    length: (f64, f64),
    angle: (f64, f64),
) -> Problem {
    puma_spec(n, target, length, angle).problem()
}

/// Relative accuracy of an optimal tolerance. The cost is stationary at the optimum, so a cost
/// within ε of optimal leaves the tolerances within about √ε: costs are asserted to 1e-6 (and
/// come out near 1e-9), tolerances to 1e-4.
const TOL_T: f64 = 1e-4;

fn values(a: &super::Allocation) -> Vec<f64> {
    a.tolerances.iter().map(|t| t.value).collect()
}

/// (a) One requirement `Σ S_k t_k ≤ T` (worst case: |S_k|) with costs `B_k / t_k`. Lagrange:
/// `B_k / t_k² = λ |S_k|` ⇒ `t_k = √(B_k / (λ|S_k|))`; the constraint gives
/// `√λ = Σ_j √(B_j |S_j|) / T`, so `t_k = T √(B_k/|S_k|) / Σ_j √(B_j |S_j|)` and
/// `cost = (Σ_j √(B_j |S_j|))² / T`.
#[test]
fn closed_form_reciprocal_worst_case() {
    let s = [1.0, -0.5, 2.0, 0.25];
    let b = [1e-3, 4e-3, 2e-3, 5e-4];
    let target = 2e-4;
    let costs = b
        .iter()
        .map(|&b| CostModel::Reciprocal { a: 1.0, b })
        .collect();
    let a = solve_worst_case_stackup(&s, target, (1e-7, 1e-2), costs);
    let sum: f64 = (0..4).map(|j| (b[j] * s[j].abs()).sqrt()).sum();
    for k in 0..4 {
        assert_relative_eq!(
            a.tolerances[k].value,
            target * (b[k] / s[k].abs()).sqrt() / sum,
            max_relative = TOL_T
        );
    }
    assert_relative_eq!(
        a.total_cost.unwrap(),
        4.0 + sum * sum / target,
        max_relative = 1e-6
    );
    // d cost*/dT = −(Σ √(B|S|))² / T².
    assert_relative_eq!(
        a.marginal_cost.unwrap(),
        -sum * sum / (target * target),
        max_relative = 1e-5
    );
    assert!(a.check.unwrap().passed());
}

/// (b) RSS `√(Σ_s ‖R_s‖² σ_s²) ≤ T` with σ = t/√3 and costs `B_s t_s^{−k}` (one k). With
/// `c_s = ‖R_s‖/√3` the program is min `Σ B_s t_s^{−k}` s.t. `Σ c_s² t_s² ≤ T²`. Lagrange:
/// `k B_s t_s^{−k−1} = 2λ c_s² t_s` ⇒ `t_s = (k B_s / (2λ c_s²))^{1/(k+2)}`. Substituting in the
/// active constraint, with `a_s = c_s² (k B_s / (2 c_s²))^{2/(k+2)}`:
/// `Σ a_s λ^{−2/(k+2)} = T²` ⇒ `λ = (Σ a_s / T²)^{(k+2)/2}`.
#[test]
fn closed_form_rss_reciprocal_power() {
    let rows = DMatrix::from_row_slice(2, 3, &[1.0, 0.3, -0.7, 0.2, -1.1, 0.4]);
    let b = [2e-6, 1e-6, 3e-6];
    let k = 1.5;
    let target = 1e-4;
    let costs = b
        .iter()
        .map(|&b| CostModel::ReciprocalPower { a: 0.0, b, k })
        .collect();
    let a = solve_linear(
        rows.clone(),
        &[Dimension::Length; 3],
        Allocation::all_free(Measure::Rss, target, vec![(1e-7, 1e-2); 3], costs),
    );
    let c2: Vec<f64> = (0..3)
        .map(|s| rows.column(s).norm_squared() / 3.0)
        .collect();
    let a_s: Vec<f64> = (0..3)
        .map(|s| c2[s] * (k * b[s] / (2.0 * c2[s])).powf(2.0 / (k + 2.0)))
        .collect();
    let lambda = (a_s.iter().sum::<f64>() / (target * target)).powf((k + 2.0) / 2.0);
    let t: Vec<f64> = (0..3)
        .map(|s| (k * b[s] / (2.0 * lambda * c2[s])).powf(1.0 / (k + 2.0)))
        .collect();
    for s in 0..3 {
        assert_relative_eq!(a.tolerances[s].value, t[s], max_relative = TOL_T);
    }
    let cost: f64 = (0..3).map(|s| b[s] * t[s].powf(-k)).sum();
    assert_relative_eq!(a.total_cost.unwrap(), cost, max_relative = 1e-6);
}

/// (c) `Σ S_k t_k ≤ T` with costs `B_k e^{−M_k t_k}`. Stationarity `B_k M_k e^{−M_k t_k} = λ S_k`
/// ⇒ `t_k = ln(B_k M_k / (λ S_k)) / M_k`; the active constraint
/// `Σ (S_k/M_k)(ln(B_k M_k/S_k) − ln λ) = T` gives ln λ in closed form.
#[test]
fn closed_form_exponential() {
    let s = [1.0, 0.5, 2.0];
    let b = [3.0, 2.0, 5.0];
    let m = [3e4, 2e4, 4e4];
    let target = 1e-4;
    let costs = (0..3)
        .map(|k| CostModel::Exponential {
            a: 0.2,
            b: b[k],
            m: m[k],
        })
        .collect();
    let a = solve_worst_case_stackup(&s, target, (1e-7, 1e-3), costs);
    let w: f64 = (0..3).map(|k| s[k] / m[k]).sum();
    let ln_lambda = ((0..3)
        .map(|k| s[k] / m[k] * (b[k] * m[k] / s[k]).ln())
        .sum::<f64>()
        - target)
        / w;
    for k in 0..3 {
        let t = ((b[k] * m[k] / s[k]).ln() - ln_lambda) / m[k];
        assert!(t > 1e-7 && t < 1e-3, "closed form inside the bounds");
        assert_relative_eq!(a.tolerances[k].value, t, max_relative = TOL_T);
    }
    let cost: f64 = (0..3)
        .map(|k| 0.2 + b[k] * (-m[k] * a.tolerances[k].value).exp())
        .sum();
    assert_relative_eq!(a.total_cost.unwrap(), cost, max_relative = 1e-12);
    let expected: f64 = (0..3).map(|k| 0.2 + s[k] * ln_lambda.exp() / m[k]).sum();
    // At the optimum B_k e^{−M_k t_k} = λ S_k / M_k.
    assert_relative_eq!(a.total_cost.unwrap(), expected, max_relative = 1e-6);
}

/// Michael–Siddall costs on the same requirement: stationarity `(k/t + B) c(t) = λ S` per source,
/// with λ found by bisection on the active constraint (independent of the solver).
#[test]
fn michael_siddall_by_bisection() {
    let s = [1.0, 2.0];
    let (a_coef, b, k) = ([1e-3, 2e-3], [2e3, 1e3], [0.5, 0.8]);
    let target = 3e-4;
    let models: Vec<CostModel> = (0..2)
        .map(|i| CostModel::MichaelSiddall {
            a: a_coef[i],
            b: b[i],
            k: k[i],
        })
        .collect();
    let a = solve_worst_case_stackup(&s, target, (1e-7, 1e-2), models.clone());
    // t_i(λ): −c'(t) = λ S_i, −c' decreasing in t; solve each by bisection, then λ by bisection.
    let t_of = |i: usize, lambda: f64| {
        let (mut lo, mut hi) = (1e-9f64, 1e-1f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if -crate::cost::derivative(&models[i], mid) > lambda * s[i] {
                lo = mid
            } else {
                hi = mid
            }
        }
        lo
    };
    let (mut lo, mut hi) = (1e-6f64, 1e12f64);
    for _ in 0..300 {
        let mid = (lo * hi).sqrt();
        let used: f64 = (0..2).map(|i| s[i] * t_of(i, mid)).sum();
        if used > target { lo = mid } else { hi = mid }
    }
    for i in 0..2 {
        assert_relative_eq!(a.tolerances[i].value, t_of(i, lo), max_relative = TOL_T);
    }
}

/// (d) PUMA 560, 200 poses, worst-case 0.5 mm, reciprocal costs: the KKT conditions from the
/// returned primal and dual values, the nonlinear check, and the full program agreeing.
#[test]
fn puma_kkt_check_and_full_program() {
    let p = puma_problem(200, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let a = allocate(&p, &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Solved);
    assert!(a.solver.poses_used < 200, "{:?}", a.solver);
    // theta6 and q6 turn the tool about its own axis: no influence on position.
    assert_eq!(a.no_influence, ["theta6", "q6"]);
    let check = a.check.as_ref().unwrap();
    assert!(check.passed(), "{:?}", check.failures);
    let nonlinear = check.nonlinear.as_ref().unwrap();
    assert_eq!(
        nonlinear.scope,
        crate::check::NonlinearScope::All { cases: 200 }
    );
    let nonlinear = nonlinear.max.position;
    assert!(nonlinear <= 5e-4 * (1.0 + 1e-3), "nonlinear {nonlinear}");
    assert_relative_eq!(check.linear.max.position, 5e-4, max_relative = 1e-6);

    let t = values(&a);
    let total = a.total_cost.unwrap();
    let mut ws = crate::error_model::JacobianWorkspace::new();
    let settings = a.settings;
    // Gradient of g_p(t) = ‖ |R_p| t ‖: ∂g/∂t_s = Σ_a e_a |R_as| / ‖e‖.
    let mut grad = vec![0.0; t.len()];
    for bind in &a.binding {
        let c = p.case(bind.case, &mut ws);
        let e: Vec<f64> = c
            .position
            .row_iter()
            .map(|r| r.iter().zip(&t).map(|(j, t)| j.abs() * t).sum())
            .collect();
        let g = e.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert_relative_eq!(
            g,
            linear_error(&settings, &c.position, &t),
            max_relative = 1e-12
        );
        // Complementary slackness: λ (T − g) = 0, against the scale of the cost.
        assert!(bind.dual >= 0.0);
        assert!(
            (bind.dual * (5e-4 - g)).abs() <= 1e-6 * total,
            "case {} λ {} g {g}",
            bind.case,
            bind.dual
        );
        for (s, gs) in grad.iter_mut().enumerate() {
            *gs += bind.dual * (0..3).map(|r| e[r] * c.position[(r, s)].abs()).sum::<f64>() / g;
        }
    }
    for (s, row) in a.tolerances.iter().enumerate() {
        let free = p.sources()[s].allocation().unwrap();
        let (lo, hi) = free.bounds;
        let dc = crate::cost::derivative(&free.cost, t[s]);
        // Stationarity: c'(t) + Σ λ_p ∂g_p/∂t − μ_lo + μ_hi = 0.
        let residual = dc + grad[s] - row.dual_lower + row.dual_upper;
        assert!(
            residual.abs() <= 1e-5 * dc.abs(),
            "{}: c' {dc} Σλ∂g {} μ {} {}",
            row.name,
            grad[s],
            row.dual_lower,
            row.dual_upper
        );
        // Complementary slackness of the bounds, and dual feasibility.
        assert!(row.dual_lower >= -1e-9 * dc.abs() && row.dual_upper >= -1e-9 * dc.abs());
        assert!(
            (row.dual_lower * (t[s] - lo)).abs() <= 1e-6 * total,
            "{}",
            row.name
        );
        assert!(
            (row.dual_upper * (hi - t[s])).abs() <= 1e-6 * total,
            "{}",
            row.name
        );
    }

    let full = allocate_in_one_program(&p);
    assert_eq!(
        (
            full.status.clone(),
            full.solver.rounds,
            full.solver.poses_used
        ),
        (Status::Solved, 1, 200)
    );
    assert_relative_eq!(full.total_cost.unwrap(), total, max_relative = 1e-6);

    // The marginal cost against central differences of re-solved targets T (1 ± 1e-4).
    let h = 5e-4 * 1e-4;
    let at = |target: f64| {
        let o = AllocateOptions {
            target_position: Some(target),
            ..Default::default()
        };
        allocate(&p, &o).unwrap().total_cost.unwrap()
    };
    let fd = (at(5e-4 + h) - at(5e-4 - h)) / (2.0 * h);
    assert_relative_eq!(a.marginal_cost.unwrap(), fd, max_relative = 1e-3);
}

/// (e) Regression: 0.0005° (8.7e-6 rad) and 0.5 mm tolerances in one program solved only to
/// reduced accuracy before the variables were scaled. One requirement, so (a)'s closed form
/// applies: costs `B_k = S_k t_k²` make the optimum exactly the chosen `t_k` at `T = Σ S_k t_k`.
#[test]
fn mixed_units_solve_to_full_accuracy() {
    let deg = PI / 180.0;
    let desired = [0.0005 * deg, 0.0008 * deg, 5e-4, 3e-4];
    let s = [0.8, 0.45, 1.0, 1.0];
    let dims = [
        Dimension::Angle,
        Dimension::Angle,
        Dimension::Length,
        Dimension::Length,
    ];
    let target: f64 = (0..4).map(|k| s[k] * desired[k]).sum();
    let costs = (0..4)
        .map(|k| CostModel::Reciprocal {
            a: 0.0,
            b: s[k] * desired[k] * desired[k],
        })
        .collect();
    let bounds = vec![
        (1e-4 * deg, 1e-2 * deg),
        (1e-4 * deg, 1e-2 * deg),
        (1e-5, 5e-3),
        (1e-5, 5e-3),
    ];
    let a = solve_linear(
        DMatrix::from_row_slice(1, 4, &s),
        &dims,
        Allocation::all_free(Measure::WorstCase, target, bounds, costs),
    );
    for k in 0..4 {
        assert_relative_eq!(a.tolerances[k].value, desired[k], max_relative = TOL_T);
    }
    // cost = (Σ √(B S))² / T = (Σ S t)² / T = T.
    assert_relative_eq!(a.total_cost.unwrap(), target, max_relative = 1e-6);

    // The same mix on the PUMA: angles around 0.0005°, lengths around 0.5 mm.
    let p = puma_problem(100, 1.5e-3, (1e-4, 2.5e-3), (0.0001 * deg, 0.0025 * deg));
    let a = allocate(&p, &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Solved);
    assert!(a.check.unwrap().passed());
}

/// (f) A target below what the lower bounds allow is an outcome, with the best achievable
/// accuracy and the pose where it fails.
#[test]
fn infeasible_target_reports_best_achievable() {
    let p = puma_problem(50, 1e-6, (1e-6, 1e-3), (1e-6, 1e-3));
    let a = allocate(&p, &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Infeasible);
    let inf = a.infeasibility.as_ref().unwrap();
    assert!(!inf.from_solver);
    // Independently: the worst-case measure with every tolerance at 1e-6, at every pose.
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: Distribution::Uniform,
    };
    let lo = vec![1e-6; p.sources().len()];
    let mut ws = crate::error_model::JacobianWorkspace::new();
    let all: Vec<f64> = (0..p.case_count())
        .map(|i| linear_error(&settings, &p.case(i, &mut ws).position, &lo))
        .collect();
    let (worst, best) = all
        .iter()
        .enumerate()
        .fold((0, 0.0), |m, (i, &v)| if v > m.1 { (i, v) } else { m });
    assert_relative_eq!(inf.best_over_cases.position, best, max_relative = 1e-12);
    assert_eq!(
        (inf.case, inf.pose.as_str(), inf.kind),
        (
            worst,
            format!("pose {}", worst + 1).as_str(),
            TargetKind::Position
        )
    );
    assert!(inf.best > inf.target && a.check.is_none() && a.total_cost.is_none());

    // The paper's signed measure is not monotone in t, so the solver decides.
    let a = allocate(
        &p,
        &AllocateOptions {
            measure: Some(Measure::Paper),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(a.status, Status::Infeasible);
    assert!(a.infeasibility.as_ref().unwrap().from_solver);
}

/// (g) A parameter that moves nothing goes to t_max, is reported, and leaves the program bounded.
#[test]
fn no_influence_parameter_goes_to_t_max() {
    let s = [1.0, 0.0, 2.0];
    let costs = vec![CostModel::Reciprocal { a: 0.0, b: 1e-3 }; 3];
    let a = solve_worst_case_stackup(&s, 1e-4, (1e-7, 2e-3), costs);
    assert_eq!(a.no_influence, vec!["x2".to_string()]);
    assert_eq!(a.tolerances[1].value, 2e-3);
    assert!(a.tolerances[1].no_influence && a.tolerances[1].at_upper);
    // The others follow (a) with S = (1, 2).
    let sum = 1e-3f64.sqrt() * (1.0 + 2f64.sqrt());
    assert_relative_eq!(
        a.tolerances[0].value,
        1e-4 * 1e-3f64.sqrt() / sum,
        max_relative = TOL_T
    );
}

/// The program's structure without solving: cost, bound and accuracy rows add up to the cones.
#[test]
fn program_structure() {
    let p = puma_problem(5, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: Distribution::Uniform,
    };
    let targets = Targets {
        position: 5e-4,
        orientation: Some(1e-3),
        repeatability: Some(1e-4),
    };
    let eval = Evaluator::new(&p, settings, targets);
    let layout = Layout {
        free: (0..33)
            .map(|i| {
                let a = p.sources()[i].allocation().unwrap();
                (i, 1e-4, a.bounds, a.cost)
            })
            .collect(),
        t_const: vec![0.0; 33],
    };
    let built = build(&eval, &layout, &[0, 2, 4]);
    let prog = &built.program;
    prog.check().unwrap();
    // 33 u + 33 z; 3 rows per reciprocal epigraph, 2 per bound pair, 4 per worst-case cone
    // (position, orientation, repeatability) at 3 cases.
    assert_eq!(prog.variables(), 66);
    assert_eq!(prog.rows(), 33 * 3 + 33 * 2 + 3 * 3 * 4);
    assert_eq!(built.blocks.len(), 9);
    let socs = prog
        .cones
        .iter()
        .filter(|c| matches!(c, crate::conic::Cone::SecondOrder(_)))
        .count();
    assert_eq!(socs, 33 + 9);
    // Repeatability cones use the 6 joint-resolution columns only.
    let rep = built
        .blocks
        .iter()
        .find(|b| b.kind == TargetKind::Repeatability)
        .unwrap();
    let cols: std::collections::BTreeSet<usize> = prog
        .a
        .iter()
        .filter(|&&(r, _, _)| r > rep.row && r < rep.row + 4)
        .map(|&(_, c, _)| c)
        .collect();
    assert_eq!(
        cols.into_iter().collect::<Vec<_>>(),
        (27..33).collect::<Vec<_>>()
    );
    // RSS: one cone `v ≥ u²` per free source, one row per case with a term per free source.
    let eval = Evaluator::new(
        &p,
        Settings {
            measure: Measure::Rss,
            ..settings
        },
        Targets {
            orientation: None,
            repeatability: None,
            ..targets
        },
    );
    let built = build(&eval, &layout, &[1]);
    assert_eq!(built.program.variables(), 3 * 33);
    assert_eq!(
        built.program.cones.last(),
        // The bound rows and the case row, merged into one nonnegative cone.
        Some(&crate::conic::Cone::Nonnegative(33 * 2 + 1))
    );
    let row = built.blocks[0].row;
    let terms: Vec<usize> = built
        .program
        .a
        .iter()
        .filter(|&&(r, _, _)| r == row)
        .map(|&(_, c, _)| c)
        .collect();
    assert_eq!(terms.len(), 33);
    assert!(terms.iter().all(|&c| c >= 66));
}

/// Orientation and repeatability targets are met at every pose, and their marginal costs exist.
#[test]
fn orientation_and_repeatability_targets() {
    let mut spec = puma_spec(60, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let alloc = spec.allocation.as_mut().unwrap();
    alloc.targets.orientation = Some(2e-4);
    alloc.targets.repeatability = Some(5e-5);
    let p = spec.problem();
    let a = allocate(&p, &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Solved);
    let check = a.check.as_ref().unwrap();
    assert!(check.passed(), "{:?}", check.failures);
    assert!(check.linear.max.orientation.unwrap() <= 2e-4 * (1.0 + 1e-6));
    assert!(check.linear.repeatability_max.unwrap() <= 5e-5 * (1.0 + 1e-6));
    assert!(
        a.marginal_cost_orientation.unwrap() <= 0.0
            && a.marginal_cost_repeatability.unwrap() <= 0.0
    );
}

#[test]
fn pareto_cost_falls_as_target_loosens() {
    let p = puma_problem(40, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let targets = TargetSweep::new(2e-4, 1e-3, 5).unwrap();
    let sweep = pareto(&p, &AllocateOptions::default(), &targets).unwrap();
    let points = &sweep.points;
    assert_eq!(points.len(), 5);
    assert_relative_eq!(points[4].targets.position, 1e-3);
    let costs: Vec<f64> = points.iter().map(|p| p.total_cost.unwrap()).collect();
    assert!(costs.windows(2).all(|w| w[1] < w[0]), "{costs:?}");
    assert!(TargetSweep::new(0.0, 1e-3, 5).is_err());
}

/// What the file format refuses, the problem never holds: reversed bounds are an input error
/// at their key, and a problem without `[allocation]` has nothing to allocate.
#[test]
fn bad_input_is_an_error() {
    let mut spec = puma_spec(3, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    spec.allocation.as_mut().unwrap().bounds[4] = (1e-3, 1e-6);
    let Err(crate::Error::Input(e)) = Problem::from_toml_str(&spec.toml(), "p.toml") else {
        panic!("reversed bounds accepted");
    };
    assert_eq!(
        e.key.as_deref(),
        Some("allocation.bounds.parameters.alpha1")
    );
    spec.allocation = None;
    let p = spec.problem();
    match allocate(&p, &AllocateOptions::default()) {
        Err(crate::Error::Input(e)) => assert_eq!(e.key.as_deref(), Some("allocation")),
        other => panic!("{:?}", other.map(|r| r.status.clone())),
    }
    let p = puma_problem(3, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let negative = AllocateOptions {
        target_position: Some(-1.0),
        ..Default::default()
    };
    assert!(matches!(
        allocate(&p, &negative),
        Err(crate::Error::Argument { .. })
    ));
}

/// Fixed sources enter as constants: fixing one source at its allocated value and re-allocating
/// the rest gives the same optimum.
#[test]
fn fixed_sources_are_constants() {
    let spec = puma_spec(30, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let a = allocate(&spec.problem(), &AllocateOptions::default()).unwrap();
    let mut fixed = spec.clone();
    fixed.tolerances[5] = Some(a.tolerances[5].value);
    fixed.allocation.as_mut().unwrap().free[5] = false;
    let b = allocate(&fixed.problem(), &AllocateOptions::default()).unwrap();
    assert_eq!(b.status, Status::Solved);
    let cost5 = a.tolerances[5].cost.unwrap();
    assert_relative_eq!(
        b.total_cost.unwrap() + cost5,
        a.total_cost.unwrap(),
        max_relative = 1e-6
    );
}

/// Constraint generation adds the violated cases until none is left, and ends at the optimum of
/// the full program.
#[test]
fn constraint_generation_matches_full_program() {
    // Three requirements. The third is the worst at the midpoint tolerances, but alone it gives
    // x1 the lion's share (t ∝ √B): t1 = T/0.7 · 1/1.2 > T, which breaks the first.
    let rows = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.7, 0.7, 0.7]];
    let costs = [1e-3, 1e-5, 1e-5]
        .map(|b| CostModel::Reciprocal { a: 0.0, b })
        .to_vec();
    let mut linear = LinearSpec::one(
        DMatrix::zeros(1, 3),
        &[Dimension::Length; 3],
        Allocation::all_free(Measure::WorstCase, 1e-4, vec![(1e-7, 1e-2); 3], costs),
    );
    linear.cases = rows
        .iter()
        .map(|r| DMatrix::from_row_slice(1, 3, r))
        .collect();
    let p = linear.problem();
    let cg = allocate(
        &p,
        &AllocateOptions {
            generation: ConstraintGeneration {
                initial_poses: 1,
                poses_per_round: 1,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    let full = allocate_in_one_program(&p);
    assert_eq!(
        (cg.status.clone(), full.status.clone()),
        (Status::Solved, Status::Solved)
    );
    assert!(cg.solver.rounds >= 2, "{:?}", cg.solver);
    assert_relative_eq!(
        cg.total_cost.unwrap(),
        full.total_cost.unwrap(),
        max_relative = 1e-6
    );
    assert!(cg.check.unwrap().passed());
}

/// The constraint-generation kernel (one pass over the Jacobian) agrees with the analysis code's
/// `linear_error` for every measure, on position, orientation and repeatability.
#[test]
fn fast_pose_values_match_linear_error() {
    let p = puma_problem(20, 5e-4, (1e-6, 1e-3), (1e-6, 1e-3));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let t: Vec<f64> = (0..33).map(|_| rng.random_range(1e-6..1e-3)).collect();
    let targets = Targets {
        position: 1.0,
        orientation: Some(1.0),
        repeatability: Some(1.0),
    };
    for measure in [Measure::WorstCase, Measure::Paper, Measure::Rss] {
        for distribution in [Distribution::Uniform, Distribution::Normal { k: 3.0 }] {
            let settings = Settings {
                measure,
                distribution,
            };
            let eval = Evaluator::new(&p, settings, targets);
            let t_joint = eval.joint_only(&t);
            let mut buf = eval.buffer();
            let mut ws = crate::error_model::JacobianWorkspace::new();
            for i in 0..20 {
                let v = eval.values(i, &mut buf, &t, &t_joint);
                let c = p.case(i, &mut ws);
                let o = c.orientation.as_ref().unwrap();
                assert_relative_eq!(
                    v.position,
                    linear_error(&settings, &c.position, &t),
                    max_relative = 1e-12
                );
                assert_relative_eq!(
                    v.orientation,
                    linear_error(&settings, o, &t),
                    max_relative = 1e-12
                );
                assert_relative_eq!(
                    v.repeatability,
                    linear_error(&settings, &c.position, &t_joint),
                    max_relative = 1e-12
                );
            }
        }
    }
}

/// With nothing to choose there is no program: the free source moves nothing (so it sits at
/// its upper bound), and the fixed tolerances are judged as they are.
#[test]
fn nothing_to_choose_is_judged_without_a_program() {
    let mut alloc = Allocation::all_free(
        Measure::WorstCase,
        1e-4,
        vec![(1e-7, 1e-2); 3],
        vec![CostModel::Reciprocal { a: 0.0, b: 1e-3 }; 3],
    );
    alloc.free = vec![false, false, true];
    let mut linear = LinearSpec::one(
        DMatrix::from_row_slice(1, 3, &[1.0, 2.0, 0.0]),
        &[Dimension::Length; 3],
        alloc,
    );
    linear.tolerances = vec![Some(2e-5), Some(3e-5), Some(1e-3)];
    let a = allocate(&linear.problem(), &AllocateOptions::default()).unwrap();
    assert_eq!((a.status.clone(), a.solver.rounds), (Status::Solved, 0));
    assert_relative_eq!(
        a.achieved.as_ref().unwrap().position.value,
        8e-5,
        max_relative = 1e-12
    );
    // x3 at t_max = 1e-2: 1e-3 / 1e-2.
    assert_eq!(a.tolerances[2].value, 1e-2);
    assert_relative_eq!(a.total_cost.unwrap(), 0.1, max_relative = 1e-12);
    linear.tolerances = vec![Some(2e-5), Some(5e-5), Some(1e-3)];
    let a = allocate(&linear.problem(), &AllocateOptions::default()).unwrap();
    assert_eq!(a.status, Status::Infeasible);
    assert_relative_eq!(
        a.infeasibility.as_ref().unwrap().best,
        1.2e-4,
        max_relative = 1e-12
    );
}

/// Costs near the largest float: 1e303 / t at t = 1e-3 costs 1e306, and d cost*/dT =
/// −B/T² = −1e309 overflows, which the report printed as −inf. Such a cost is refused where it
/// is written.
#[test]
fn a_cost_near_the_largest_float_is_refused() {
    let linear = LinearSpec::one(
        DMatrix::from_row_slice(1, 1, &[1.0]),
        &[Dimension::Length],
        Allocation::all_free(
            Measure::WorstCase,
            1e-3,
            vec![(1e-6, 1e-2)],
            vec![CostModel::Reciprocal { a: 0.0, b: 1e303 }],
        ),
    );
    match Problem::from_toml_str(&linear.toml(), "p.toml") {
        Err(crate::Error::Input(e)) => {
            assert_eq!(e.key.as_deref(), Some("allocation.cost.parameters.x1"));
            assert!(e.message.contains("1e100"), "{}", e.message);
        }
        other => panic!("{:?}", other.map(|p| p.name().to_string())),
    }
}

/// The PUMA 560 over 200 random poses (seeds 1–4, the joint limits of the bundled allocation
/// problem, no tool) with α, a, d and θ free at costs 1/t (mm, deg), rss to 0.5 mm. One cone
/// per case left many nearly duplicate cones near the worst pose, and the solver stopped at
/// `AlmostSolved` (seed 1); the rows linear in the squares solve to the solver's full
/// tolerance, and the allocation is certified.
#[test]
fn rss_programs_solve_to_full_accuracy() {
    const RSS_200: &str = include_str!("../../tests/fixtures/puma560_rss_200.toml");
    let bundled = include_str!("../../problems/puma560_alloc.toml");
    let tool = "tool = { xyz = [\"0 mm\", \"0 mm\", \"100 mm\"], rpy = [0, 0, 0] }\n";
    assert!(bundled.contains(tool));
    let chain = &bundled[..bundled.find("[tolerances]").unwrap()].replace(tool, "");
    for seed in 1..=4 {
        let text = format!(
            "{chain}\n{}",
            RSS_200.replace("seed = 1", &format!("seed = {seed}"))
        );
        let p = Problem::from_toml_str(&text, "rss.toml").unwrap();
        assert_eq!(p.sources().iter().filter(|s| s.is_free()).count(), 24);
        let options = AllocateOptions::default();
        // The program over every case, scaled as the rounds scale it, solved once.
        let pre = presolve::Presolved::new(&p, &options).unwrap();
        let cases: Vec<usize> = (0..pre.eval.count).collect();
        let mut layout = Layout {
            free: pre.layout.free.clone(),
            t_const: pre.layout.t_const.clone(),
        };
        let worst_mid = pre.eval.worst_cases(&pre.mid_values, 1, &[false; 200])[0];
        layout.rescale_vars(&scale::estimate(&pre.eval, &layout, worst_mid));
        let built = build(&pre.eval, &layout, &cases);
        let settings = options.solver;
        let solution = crate::conic::solve(&built.program, &settings).unwrap();
        assert_eq!(
            solution.status,
            crate::conic::SolveStatus::Solved,
            "seed {seed}"
        );
        // And the allocation, by constraint generation.
        let a = solve(&p, &options).unwrap();
        assert_eq!(a.status, Status::Solved, "seed {seed}");
        let c = a.optimality.as_ref().unwrap();
        assert!(c.passed && c.relative_gap < 1e-6, "seed {seed}: {c:?}");
        let worst = a.achieved.as_ref().unwrap().position.value;
        assert!((worst - 5e-4).abs() < 5e-4 * 1e-6, "seed {seed}: {worst}");
    }
}
