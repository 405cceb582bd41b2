//! Where the program is scaled: an estimate of the optimal tolerances before the first solve.
//!
//! The program's variables are `u = t/σ` and each cost is normalised by its value at `σ`
//! ([`super::build`]). Clarabel's duality-gap test is relative to `max(1, |objective|)`, so it
//! is absolute for an objective below 1: when the optimal cost is many decades below the cost
//! at `σ` (a steep curve such as `1/t⁷`, or `e^{−Mt}` with large `M t`, normalised at the middle
//! of wide bounds) the solver stops as soon as the normalised objective is below its tolerance,
//! far from the optimum; when it is many decades above, the interior-point steps lose accuracy.
//! Scaling at the optimum makes both the variables and the objective O(1) there. Before the
//! first solve the optimum is estimated from a separable relaxation of the worst case; after
//! each solve the next program is scaled at the solution ([`super::build::Layout::rescale`]).
//!
//! The relaxation replaces each targeted measure at one case by a separable bound:
//! `‖|R| t‖ ≤ Σ_s ‖R_s‖ t_s` (worst case, and the paper's measure) and, exactly,
//! `Σ_s σ(t_s)² ‖R_s‖²` (RSS). The separable program `min Σ c_f(t_f)` s.t.
//! `Σ w_f φ(t_f) ≤ B` is solved by its KKT conditions: each `t_f` minimises
//! `c_f(t) + λ w_f φ(t)` on its bounds (a bisection on the derivative), `λ` by bisection on the
//! budget. It is only a scale: its tolerances are never reported.

use super::TargetKind;
use super::build::Layout;
use super::rows::Evaluator;
use crate::cost;
use crate::measures::Measure;
use nalgebra::DMatrix;

/// Bisection steps of the inner (per tolerance) and outer (multiplier) searches: far more than
/// a scale needs, still negligible beside a solve.
const STEPS: usize = 60;

/// Estimated optimal tolerance of every variable of `layout` (in its order), from the targets at
/// `case`.
pub(crate) fn estimate(eval: &Evaluator, layout: &Layout, case: usize) -> Vec<f64> {
    let mut t: Vec<f64> = layout.free.iter().map(|f| f.2.1).collect();
    let mut buf = eval.buffer();
    let targets = eval.targets;
    let target = |kind| eval.target(case, kind);
    eval.with_rows(case, &mut buf, |pos, ori| {
        let mut constraints: Vec<(&DMatrix<f64>, f64, bool)> =
            vec![(pos, target(TargetKind::Position), false)];
        if let (Some(_), Some(ori)) = (targets.orientation, ori) {
            constraints.push((ori, target(TargetKind::Orientation), false));
        }
        if targets.repeatability.is_some() {
            constraints.push((pos, target(TargetKind::Repeatability), true));
        }
        for (rows, target, joint_only) in constraints {
            let kind = if joint_only {
                TargetKind::Repeatability
            } else {
                TargetKind::Position
            };
            let one = separable(eval, layout, rows, target, kind);
            for (a, b) in t.iter_mut().zip(one) {
                *a = a.min(b);
            }
        }
    });
    t
}

/// The separable optimum for one targeted measure at one case.
fn separable(
    eval: &Evaluator,
    layout: &Layout,
    rows: &DMatrix<f64>,
    target: f64,
    kind: TargetKind,
) -> Vec<f64> {
    let keep = |s: usize| kind != TargetKind::Repeatability || eval.joint[s];
    let squared = eval.settings.measure == Measure::Rss;
    let k = eval.settings.distribution.sigma(1.0);
    let weight = |s: usize| {
        let n = rows.column(s).norm();
        match (keep(s), squared) {
            (false, _) => 0.0,
            (true, false) => n,
            (true, true) => (k * n).powi(2),
        }
    };
    let phi = |t: f64| if squared { t * t } else { t };
    let fixed: f64 = (0..rows.ncols())
        .map(|s| weight(s) * phi(layout.t_const[s]))
        .sum();
    let budget = phi(target) - fixed;
    let w: Vec<f64> = layout.free.iter().map(|f| weight(f.0)).collect();
    let upper: Vec<f64> = layout.free.iter().map(|f| f.2.1).collect();
    if budget <= 0.0 {
        return upper;
    }
    let at = |lambda: f64| -> Vec<f64> {
        layout
            .free
            .iter()
            .zip(&w)
            .map(|(&(_, _, (lo, hi), model), &w)| {
                let slope = |t: f64| {
                    cost::derivative(&model, t) + lambda * w * if squared { 2.0 * t } else { 1.0 }
                };
                if w == 0.0 || slope(hi) <= 0.0 {
                    return hi;
                }
                if slope(lo) >= 0.0 {
                    return lo;
                }
                let (mut a, mut b) = (lo, hi);
                for _ in 0..STEPS {
                    let m = (a * b).sqrt();
                    if slope(m) > 0.0 { b = m } else { a = m }
                }
                (a * b).sqrt()
            })
            .collect()
    };
    let used = |t: &[f64]| t.iter().zip(&w).map(|(&t, &w)| w * phi(t)).sum::<f64>();
    if used(&upper) <= budget {
        return upper;
    }
    // λ over every representable scale; the budget is met at the upper end of the bracket.
    let (mut lo, mut hi) = (-700.0f64, 700.0f64);
    for _ in 0..STEPS {
        let m = 0.5 * (lo + hi);
        if used(&at(m.exp())) > budget {
            lo = m
        } else {
            hi = m
        }
    }
    at(hi.exp())
}
