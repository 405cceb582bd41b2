//! The optimality certificate of an allocation, computed from the problem's own data and not
//! from the solver's: whatever the solver reported, a result is called optimal only when this
//! bound says so.
//!
//! The allocation is the convex program `min c(t) = Σ_f c_f(t_f)` over the box `l ≤ t ≤ h`
//! subject to `g_b(t) ≤ T_b` for every accuracy constraint `b` (one per case and target; `g_b`
//! the linear measure, a norm of an affine function of `t`, so convex). For any multipliers
//! `λ ≥ 0` the Lagrangian `L(t) = c(t) + Σ_b λ_b (g_b(t) − T_b)` gives the dual bound
//! `d(λ) = min_{t ∈ box} L(t) ≤ c*` (weak duality), and since `L` is convex, at any point `t̂` of
//! the box
//!
//! ```text
//! d(λ) ≥ L(t̂) + Σ_f min(∂L/∂t_f · (l_f − t̂_f), ∂L/∂t_f · (h_f − t̂_f)).
//! ```
//!
//! This lower bound on the optimum is computed in the original units with the solver's
//! multipliers (converted to cost per unit of measure) and the closed-form derivatives of the
//! costs and measures: at `t̂` = the allocation; when that is not tight, at the point that a few
//! sweeps of coordinate-wise minimisation of `L` reach from it (any point of the box gives a
//! valid bound; the sweeps only tighten it); and with `λ = 0`, whose bound is the cost at the
//! upper bounds. The allocation's own cost is an upper bound on `c*` when it meets every
//! target, which the check confirms at every case. Their difference, the duality gap, bounds
//! how far the allocation's cost can be above the optimum.

use super::lagrangian::{Block, Lagrangian, Multiplier, Variable};
use super::rows::Evaluator;
use crate::cost;

/// Largest duality gap, relative to the variable part of the cost, of a result called optimal.
pub const GAP_TOLERANCE: f64 = 1e-6;

/// Coordinate sweeps taken to tighten the dual bound when it is not tight at the allocation.
const POLISH_SWEEPS: usize = 3;

/// What the certificate found, in cost units and relative figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// The allocation's cost of the free sources (an upper bound on the optimum when feasible).
    pub cost: f64,
    /// The certified lower bound on the optimal cost.
    pub lower_bound: f64,
    /// `cost − lower_bound` (cost units).
    pub gap: f64,
    /// `gap` over the variable part of the cost (the part the tolerances can change).
    pub relative_gap: f64,
    /// Largest `∂L/∂t · t` of a source strictly inside its bounds, over the variable part of the
    /// cost: the stationarity residual (0 at an exact optimum).
    pub stationarity: f64,
    /// Largest `λ (T − g) / variable cost` of a constraint: complementary slackness (0 at an
    /// exact optimum; a positive multiplier on a constraint that is not tight is a wrong answer).
    pub complementarity: f64,
    /// Smallest multiplier before it was taken as ≥ 0, relative to the largest (dual
    /// feasibility: never much below 0).
    pub dual_infeasibility: f64,
    /// Largest relative excess of a measure over its target at any case (primal feasibility:
    /// 0 for a design that meets every target).
    pub primal_infeasibility: f64,
    /// True when `relative_gap` and `primal_infeasibility` are at most [`GAP_TOLERANCE`].
    pub passed: bool,
}

/// Certify `t` (every source, SI) with the multipliers `duals`; `worst_ratio` is the largest
/// measure / target over every case at `t` (the cost is an upper bound on the optimum only
/// when it is at most 1).
pub(crate) fn certify(
    eval: &Evaluator,
    vars: &[Variable],
    t: &[f64],
    duals: &[Multiplier],
    worst_ratio: f64,
) -> Certificate {
    let cost: f64 = vars.iter().map(|v| v.cost.cost(t[v.source])).sum();
    // The reference of relative figures: the part of the cost the tolerances change, or a
    // billionth of the whole where that part is negligible (a cost curve that has fallen to
    // nothing at the allocated tolerances).
    let variable: f64 = vars
        .iter()
        .map(|v| cost::variable_part(&v.cost, t[v.source]))
        .sum::<f64>()
        .max(1e-9 * cost.abs())
        .max(f64::MIN_POSITIVE);

    let largest = duals.iter().map(|d| d.dual.abs()).fold(0.0, f64::max);
    let smallest = duals.iter().map(|d| d.dual).fold(0.0, f64::min);
    // Any λ ≥ 0 gives a bound: multipliers too small to matter (the many near-zero ones of an
    // interior-point solution) are taken as 0, which only saves work.
    let mut buf = eval.buffer();
    let blocks: Vec<Block> = duals
        .iter()
        .filter(|d| d.dual * d.target > 1e-15 * variable)
        .map(|d| Block::new(eval, d, &mut buf))
        .collect();
    let lagrangian = Lagrangian {
        vars,
        blocks: &blocks,
    };

    let (value, grad) = lagrangian.value_and_gradient(t);
    let mut lower_bound = lagrangian.bound(t, value, &grad);
    let stationarity = vars
        .iter()
        .zip(&grad)
        .filter(|(v, _)| {
            let x = t[v.source];
            x > v.bounds.0 * (1.0 + 1e-6) && x < v.bounds.1 * (1.0 - 1e-6)
        })
        .map(|(v, g)| (g * t[v.source]).abs())
        .fold(0.0, f64::max)
        / variable;
    let complementarity = blocks
        .iter()
        .map(|b| (b.multiplier.dual * (b.multiplier.target - b.measure(t))).abs())
        .fold(0.0, f64::max)
        / variable;

    // Any point of the box gives a bound; the closer to the minimiser of L, the tighter. When
    // the bound at t is not tight enough, minimise L coordinate by coordinate from t (L is
    // convex along each coordinate: a bisection on its partial derivative) and bound again.
    if cost - lower_bound > GAP_TOLERANCE * variable {
        let mut point = t.to_vec();
        for _ in 0..POLISH_SWEEPS {
            lagrangian.sweep(&mut point);
            let (value, grad) = lagrangian.value_and_gradient(&point);
            let bound = lagrangian.bound(&point, value, &grad);
            if bound.is_finite() {
                lower_bound = lower_bound.max(bound);
            }
        }
    }

    // λ = 0 is a multiplier too: its bound is the cost with every tolerance at its upper bound
    // (every cost model falls as t grows), exact when nothing is binding.
    let unconstrained: f64 = vars.iter().map(|v| v.cost.cost(v.bounds.1)).sum();
    let lower_bound = lower_bound.max(unconstrained);
    let gap = (cost - lower_bound).max(0.0);
    let relative_gap = gap / variable;
    Certificate {
        cost,
        lower_bound,
        gap,
        relative_gap,
        stationarity,
        complementarity,
        dual_infeasibility: if smallest < 0.0 {
            -smallest / largest
        } else {
            0.0
        },
        primal_infeasibility: (worst_ratio - 1.0).max(0.0),
        passed: relative_gap <= GAP_TOLERANCE && worst_ratio <= 1.0 + GAP_TOLERANCE,
    }
}
