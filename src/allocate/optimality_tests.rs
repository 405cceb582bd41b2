//! Optimality over random stack-ups and random cost models, against optima computed without the
//! conic solver.
//!
//! With one requirement the program is separable: `min Σ c_f(t_f)` s.t. `Σ_f a_f φ(t_f) ≤ T` on
//! a box, with `φ(t) = t` (worst case, `a_f = |S_f|`) or `φ(t) = t²` (RSS, `a_f = S_f² σ(1)²`,
//! `T → T²`). Its KKT conditions say every `t_f` minimises `c_f(t) + λ a_f φ(t)` on `[l_f, h_f]`
//! (a convex function of one variable: a bisection on its derivative), and `λ ≥ 0` makes the
//! constraint tight unless every tolerance fits at its upper bound (a bisection on `λ`). Two
//! requirement rows and two parameters are not separable, but the cheapest design sits on the
//! boundary `t₂ = t₂max(t₁)`, which is concave in `t₁`, so the cost along it is convex in `t₁`:
//! a golden-section search.

use super::*;
use crate::cost::CostModel;
use crate::test_support::{Allocation, LinearSpec, allocate};
use nalgebra::DMatrix;
use proptest::prelude::*;

/// A random cost model with cost `c` at `σ = √(lo hi)` (SI), of model `kind` (0..4), steepness
/// `s` in [0, 1] (the exponent k from 0.5 to 20, or M σ from 0.1 to 20 with M hi ≤ 400, so that
/// e^{−Mt} is a normal number on the whole box), fixed part `a`.
fn model(kind: u8, c: f64, (lo, hi): (f64, f64), s: f64, a: f64) -> CostModel {
    let sigma = (lo * hi).sqrt();
    match kind {
        0 => CostModel::Reciprocal { a, b: c * sigma },
        1 => {
            let k = 0.5 + 19.5 * s;
            CostModel::ReciprocalPower {
                a,
                b: c * sigma.powf(k),
                k,
            }
        }
        2 => {
            let m = ((0.1 + 19.9 * s) / sigma).min(400.0 / hi);
            CostModel::Exponential {
                a,
                b: c * (m * sigma).exp(),
                m,
            }
        }
        _ => {
            let k = 0.5 + 19.5 * s;
            let b = 2.0 * (1.0 - s) / sigma;
            CostModel::MichaelSiddall {
                a: c * sigma.powf(k) * (b * sigma).exp(),
                b,
                k,
            }
        }
    }
}

/// The root in `[lo, hi]` of an increasing function, or the end it is pinned to.
fn increasing_root(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    if f(lo) >= 0.0 {
        return lo;
    }
    if f(hi) <= 0.0 {
        return hi;
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..200 {
        let m = (a * b).sqrt();
        if f(m) > 0.0 { b = m } else { a = m }
    }
    (a * b).sqrt()
}

/// The separable optimum (see the module docs): the tolerances and their cost.
fn separable_optimum(
    models: &[CostModel],
    bounds: &[(f64, f64)],
    a: &[f64],
    squared: bool,
    budget: f64,
) -> (Vec<f64>, f64) {
    let phi = |t: f64| if squared { t * t } else { t };
    let dphi = |t: f64| if squared { 2.0 * t } else { 1.0 };
    let t_of = |lambda: f64| -> Vec<f64> {
        (0..models.len())
            .map(|f| {
                increasing_root(bounds[f].0, bounds[f].1, |t| {
                    crate::cost::derivative(&models[f], t) + lambda * a[f] * dphi(t)
                })
            })
            .collect()
    };
    let used = |t: &[f64]| (0..t.len()).map(|f| a[f] * phi(t[f])).sum::<f64>();
    let t = if used(&t_of(0.0)) <= budget {
        t_of(0.0)
    } else {
        let (mut lo, mut hi) = (1e-300f64, 1e300f64);
        for _ in 0..400 {
            let mid = (lo * hi).sqrt();
            if used(&t_of(mid)) > budget {
                lo = mid
            } else {
                hi = mid
            }
        }
        t_of(hi)
    };
    let cost = (0..t.len()).map(|f| models[f].cost(t[f])).sum();
    (t, cost)
}

/// One parameter of a random stack-up.
#[derive(Clone, Debug)]
struct Param {
    /// |sensitivity|.
    s: f64,
    bounds: (f64, f64),
    model: CostModel,
}

/// A random stack-up: per parameter a sensitivity, a unit (µm, mm or m), bounds, a cost model
/// (any of the four, steep or flat, cost at σ over six decades, a fixed part); and where the
/// target lies between the tightest and the loosest achievable (log10 of the fraction).
fn stackup() -> impl Strategy<Value = (Vec<Param>, f64)> {
    (
        prop::collection::vec(
            (
                -1.0..1.0f64, // log10 |S|
                0usize..3,    // unit: µm, mm, m
                -2.0..0.0f64, // log10 (l / unit)
                1.0..4.0f64,  // log10 (h / l)
                0u8..4,       // cost model
                0.0..1.0f64,  // steepness
                -3.0..3.0f64, // log10 cost at σ
                0.0..5.0f64,  // fixed cost A
            )
                .prop_map(|(s, u, l, r, kind, steep, c, a)| {
                    let unit = [1e-6, 1e-3, 1.0][u];
                    let lo = unit * 10f64.powf(l);
                    let hi = lo * 10f64.powf(r);
                    Param {
                        s: 10f64.powf(s),
                        bounds: (lo, hi),
                        model: model(kind, 10f64.powf(c), (lo, hi), steep, a),
                    }
                }),
            1..6,
        ),
        -4.0..0.0f64,
    )
}

/// The stack-up as a problem file, `None` where the file format refuses it (a cost the program
/// cannot compute with at a bound, an exponent out of range).
fn linear_problem(
    rows: DMatrix<f64>,
    dims: &[crate::units::Dimension],
    spec: Allocation,
) -> Option<crate::problem::Problem> {
    crate::problem::Problem::from_toml_str(
        &LinearSpec::one(rows, dims, spec).toml(),
        "stackup.toml",
    )
    .ok()
}

/// The allocation of a one-requirement stack-up against its separable optimum: solved, within
/// the certificate's tolerance above the optimum and never below it, with a bound below it.
fn check_separable(params: &[Param], where_: f64, rss: bool) -> Result<(), TestCaseError> {
    let n = params.len();
    let s: Vec<f64> = params.iter().map(|p| p.s).collect();
    let bounds: Vec<(f64, f64)> = params.iter().map(|p| p.bounds).collect();
    let models: Vec<CostModel> = params.iter().map(|p| p.model).collect();
    // What a problem file may hold: costs that are normal floating-point numbers at both
    // bounds (the parser rejects a cost curve that under- or overflows there).
    let representable = params.iter().all(|p| {
        [p.bounds.0, p.bounds.1].iter().all(|&t| {
            let v = crate::cost::variable_part(&p.model, t);
            v.is_normal() && v.is_finite()
        })
    });
    if !representable {
        return Err(TestCaseError::reject(
            "a cost curve the parser would reject",
        ));
    }
    let (measure, k) = if rss {
        (Measure::Rss, 1.0 / 3f64.sqrt())
    } else {
        (Measure::WorstCase, 1.0)
    };
    // The target between the measure at every lower bound and at every upper bound.
    let at = |pick: fn(&(f64, f64)) -> f64| -> f64 {
        if rss {
            k * (0..n)
                .map(|f| (s[f] * pick(&bounds[f])).powi(2))
                .sum::<f64>()
                .sqrt()
        } else {
            (0..n).map(|f| s[f] * pick(&bounds[f])).sum()
        }
    };
    let (tight, loose) = (at(|b| b.0), at(|b| b.1));
    let target = tight + (loose - tight) * 10f64.powf(where_);
    let Some(p) = linear_problem(
        DMatrix::from_row_slice(1, n, &s),
        &vec![crate::units::Dimension::Length; n],
        Allocation::all_free(measure, target, bounds.clone(), models.clone()),
    ) else {
        return Err(TestCaseError::reject("a stack-up the file format refuses"));
    };
    let result = allocate(&p, &AllocateOptions::default()).unwrap();
    prop_assert_eq!(
        &result.status,
        &Status::Solved,
        "{:?}",
        result.check.as_ref().map(|c| &c.failures)
    );
    let a: Vec<f64> = s
        .iter()
        .map(|s| if rss { (s * k).powi(2) } else { *s })
        .collect();
    let budget = if rss { target * target } else { target };
    let (t, cost) = separable_optimum(&models, &bounds, &a, rss, budget);
    let variable: f64 = (0..n)
        .map(|f| crate::cost::variable_part(&models[f], t[f]))
        .sum();
    let got = result.total_cost.unwrap();
    // The allocation is a feasible design, so never cheaper than the optimum (beyond the
    // bisection's own resolution), and certified within the gap tolerance above it.
    prop_assert!(
        got >= cost - 1e-9 * variable - 1e-14 * cost
            && got <= cost + 2e-6 * variable.max(1e-9 * cost) + 1e-14 * cost,
        "cost {got} vs independent {cost} (variable {variable}); t {:?} vs {t:?}",
        result
            .tolerances
            .iter()
            .map(|r| r.value)
            .collect::<Vec<_>>()
    );
    let c = result.optimality.as_ref().unwrap();
    prop_assert!(
        c.lower_bound <= cost * (1.0 + 1e-9) + 1e-9 * variable,
        "bound {} above the optimum {cost}",
        c.lower_bound
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { max_global_rejects: 10_000, ..ProptestConfig::with_cases(96) })]

    /// One requirement, worst case or RSS, every cost model steep or flat, units from µm to m:
    /// the allocation is certified and its cost is the separable optimum's.
    #[test]
    fn separable_stackups_reach_the_independent_optimum(
        (params, where_) in stackup(),
        rss: bool,
    ) {
        check_separable(&params, where_, rss)?;
    }

    /// Two requirement rows over two parameters (worst case), every cost model: the golden-section
    /// optimum along the boundary of the feasible set.
    #[test]
    fn two_row_stackups_reach_the_boundary_optimum(
        rows in prop::array::uniform4(0.1..2.0f64),
        kinds in prop::array::uniform2(0u8..4),
        steep in prop::array::uniform2(0.0..1.0f64),
        cost_at in prop::array::uniform2(-2.0..2.0f64),
        where_ in -2.0..-0.05f64,
    ) {
        let (l, h) = (1e-6f64, 1e-3f64);
        let models: Vec<CostModel> = (0..2)
            .map(|f| model(kinds[f], 10f64.powf(cost_at[f]), (l, h), steep[f], 0.0))
            .collect();
        let r = DMatrix::from_row_slice(2, 2, &rows);
        let g = |t1: f64, t2: f64| ((r[(0, 0)] * t1 + r[(0, 1)] * t2).powi(2) + (r[(1, 0)] * t1 + r[(1, 1)] * t2).powi(2)).sqrt();
        let (tight, loose) = (g(l, l), g(h, h));
        let target = tight + (loose - tight) * 10f64.powf(where_);
        // For given t1, the largest t2 with g ≤ T (g increasing in t2), within the bounds.
        let t2_of = |t1: f64| -> Option<f64> {
            if g(t1, l) > target {
                return None;
            }
            if g(t1, h) <= target {
                return Some(h);
            }
            let (mut a, mut b) = (l, h);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if g(t1, m) > target { b = m } else { a = m }
            }
            Some(a)
        };
        let t1_max = {
            let (mut a, mut b) = (l, h);
            if g(h, l) <= target { a = h } else {
                for _ in 0..200 {
                    let m = 0.5 * (a + b);
                    if g(m, l) > target { b = m } else { a = m }
                }
            }
            a
        };
        let f = |t1: f64| models[0].cost(t1) + models[1].cost(t2_of(t1).unwrap_or(l));
        let (mut a, mut b) = (l, t1_max);
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..300 {
            let (c, d) = (b - phi * (b - a), a + phi * (b - a));
            if f(c) < f(d) { b = d } else { a = c }
        }
        let best = f(0.5 * (a + b)).min(f(l)).min(f(t1_max));
        let Some(p) = linear_problem(
            r.clone(),
            &[crate::units::Dimension::Length; 2],
            Allocation::all_free(Measure::WorstCase, target, vec![(l, h); 2], models.clone()),
        ) else {
            return Err(TestCaseError::reject("a stack-up the file format refuses"));
        };
        let result = allocate(&p, &AllocateOptions::default()).unwrap();
        prop_assert_eq!(&result.status, &Status::Solved);
        let got = result.total_cost.unwrap();
        let t = [result.tolerances[0].value, result.tolerances[1].value];
        let variable: f64 = (0..2).map(|f| crate::cost::variable_part(&models[f], t[f])).sum();
        prop_assert!(
            got >= best - 1e-9 * variable - 1e-14 * best
                && got <= best + 2e-6 * variable.max(1e-9 * best) + 1e-14 * best,
            "cost {got} vs golden section {best}"
        );
    }
}

/// The stack-up that returned 82.01 for an optimum of 41.51, with the status solved and the
/// target missed: x + 0.698 y ≤ 0.5 mm, cost 1/x (mm) for x and, for y, 1/y⁷, 1/y⁸, 1/y¹⁰ and
/// Michael–Siddall y⁻⁸ e^{−y} (mm), whose costs were 2×, 7×, 600× and more too high.
#[test]
fn steep_costs_of_the_stackup_reach_their_optimum() {
    let mm: f64 = 1e-3;
    let steep = [
        CostModel::ReciprocalPower {
            a: 0.0,
            b: mm.powi(7),
            k: 7.0,
        },
        CostModel::ReciprocalPower {
            a: 0.0,
            b: mm.powi(8),
            k: 8.0,
        },
        CostModel::ReciprocalPower {
            a: 0.0,
            b: mm.powi(10),
            k: 10.0,
        },
        CostModel::MichaelSiddall {
            a: mm.powi(8),
            b: 1.0 / mm,
            k: 8.0,
        },
    ];
    for y in steep {
        let models = vec![CostModel::Reciprocal { a: 0.0, b: mm }, y];
        let p = linear_problem(
            DMatrix::from_row_slice(1, 2, &[1.0, 0.698]),
            &[crate::units::Dimension::Length; 2],
            Allocation::all_free(
                Measure::WorstCase,
                0.5 * mm,
                vec![(1e-3 * mm, mm); 2],
                models.clone(),
            ),
        )
        .expect("a valid stack-up");
        let result = allocate(&p, &AllocateOptions::default()).unwrap();
        assert_eq!(result.status, Status::Solved, "{y:?}");
        let (_, cost) =
            separable_optimum(&models, &[(1e-6, 1e-3); 2], &[1.0, 0.698], false, 0.5 * mm);
        approx::assert_relative_eq!(result.total_cost.unwrap(), cost, max_relative = 2e-6);
        let achieved = result.achieved.as_ref().unwrap().position.value;
        approx::assert_relative_eq!(achieved, 0.5 * mm, max_relative = 1e-6);
    }
    // The issue's own figure, by the one-variable minimisation of 1/(0.5 − 0.698 y) + 1/y⁷.
    let (t, cost) = separable_optimum(
        &[CostModel::Reciprocal { a: 0.0, b: mm }, steep[0]],
        &[(1e-6, 1e-3); 2],
        &[1.0, 0.698],
        false,
        0.5 * mm,
    );
    approx::assert_relative_eq!(cost, 41.5057, max_relative = 1e-5);
    approx::assert_relative_eq!(t[1], 0.64029e-3, max_relative = 1e-4);
}

/// A certificate is never below a cost some feasible design attains: the bound at any feasible
/// point (here the loosest design that meets the target) is at most that point's cost.
#[test]
fn the_certificate_bound_is_below_feasible_costs() {
    let models = vec![
        CostModel::Reciprocal { a: 1.0, b: 1e-3 },
        CostModel::Exponential {
            a: 0.0,
            b: 2.0,
            m: 1e3,
        },
    ];
    let p = linear_problem(
        DMatrix::from_row_slice(1, 2, &[1.0, 2.0]),
        &[crate::units::Dimension::Length; 2],
        Allocation::all_free(
            Measure::WorstCase,
            1e-3,
            vec![(1e-6, 1e-3); 2],
            models.clone(),
        ),
    )
    .expect("a valid stack-up");
    let result = allocate(&p, &AllocateOptions::default()).unwrap();
    let bound = result.optimality.as_ref().unwrap().lower_bound;
    for t1 in [1e-6f64, 1e-5, 1e-4, 5e-4, 9e-4] {
        let t2 = ((1e-3 - t1) / 2.0).min(1e-3);
        let feasible_cost = models[0].cost(t1) + models[1].cost(t2);
        assert!(
            bound <= feasible_cost,
            "bound {bound} above feasible cost {feasible_cost}"
        );
    }
}

/// Stack-ups the property tests found wrong, each named after what broke. One parameter a line:
/// |sensitivity|, bounds, cost model.
#[rustfmt::skip]
mod regressions {
    use super::*;
    use crate::test_support::{exponential, michael_siddall, reciprocal, reciprocal_power};

    fn param(s: f64, bounds: (f64, f64), model: CostModel) -> Param {
        Param { s, bounds, model }
    }

    /// 1/t^18 scaled at the middle of bounds a decade apart: the optimum costs 10⁹ times the
    /// cost at the scale, and the solver gave up (insufficient progress).
    #[test]
    fn steep_power_far_from_its_scale() {
        let p = [
            param(1.0, (1e-6, 1e-5), reciprocal_power(0.0, 7.288531131453893e-101, 18.206792724886956)),
        ];
        check_separable(&p, -2.407176128445671, false).unwrap();
    }

    /// A fixed cost A = 2.42 beside a variable part of 10⁻¹⁶: computed as cost − A, the
    /// variable part was 0, the source dropped out of the objective and went to its lower
    /// bound at a cost of 10²⁷.
    #[test]
    fn variable_part_below_the_fixed_cost() {
        let p = [
            param(1.0, (1.0, 321.61454365865836), reciprocal_power(0.0, 3.789357812077195e19, 16.983369898396)),
            param(1.0, (0.001, 1.1464863888510084), reciprocal_power(2.4219624792976044, 3.310755509421222e-28, 18.689915181000565)),
        ];
        check_separable(&p, -0.7078621395998974, true).unwrap();
    }

    /// Costs from 10⁻¹³ to 1 of the total in one program: the default regularisation left
    /// the cheap Michael–Siddall source far from its optimum (gap 4.5e-6).
    #[test]
    fn costs_over_thirteen_decades() {
        let p = [
            param(0.17750794356735708, (1.0359234625452197e-5, 0.004589682657030705), reciprocal_power(0.0, 4.784584667604593e-25, 6.2918270222278805)),
            param(0.47674723695545135, (1.0, 37.95943631090702), reciprocal(0.0, 6.161122974824234)),
            param(0.6307564482118129, (1.6598288762394067e-8, 0.00016037902708769652), michael_siddall(0.0017565117240812493, 1198408.9521092076, 0.9359527635011171)),
            param(4.780302019335041, (1.0, 686.1056770220011), reciprocal_power(0.0, 5.6026554287787944e16, 12.37706530353331)),
        ];
        check_separable(&p, -2.636148593110326, false).unwrap();
    }

    /// The solver's solution exceeded the target by 1.3e-10; with 1/t^19 that was a cost
    /// 8e-9 below the true optimum, reported as optimal.
    #[test]
    fn a_hair_over_the_target_is_not_cheaper_than_the_optimum() {
        let p = [
            param(0.15410623985151864, (0.00015419792672688253, 0.042564068644461224), reciprocal_power(0.0, 2.3307030177386256e-50, 19.15249013971765)),
            param(1.0881865574686043, (0.00020637838756671853, 0.16873839173281294), reciprocal_power(0.0, 0.00048140532220654217, 1.4882900029689996)),
        ];
        check_separable(&p, -3.4277589587463617, false).unwrap();
    }

    /// Two exponential costs beside a steep Michael–Siddall one: every interior-point setting
    /// stopped 3e-5 above the optimum; Newton's method on the active set closes the gap.
    #[test]
    fn exponentials_beside_a_steep_michael_siddall() {
        let p = [
            param(9.599022887900801, (5.534534176357951e-7, 0.0019839025283692265), exponential(0.0, 113.81822903467021, 118839.41141944371)),
            param(0.12327449400622424, (1.1823417951140445e-7, 0.0008108719659687213), exponential(0.0, 5037.790633593388, 493296.12662355835)),
            param(4.832357608658462, (0.7692632649579848, 443.11671877390745), michael_siddall(5.101215532665431e23, 0.007116363432166509, 18.718970001027436)),
        ];
        check_separable(&p, -2.138760857931686, false).unwrap();
    }
}

/// A feasible design dearer than the optimum fails its certificate. min 1e-3/t₁ + 1e-3/t₂ with
/// t₁ + t₂ ≤ 1 mm has its optimum at t₁ = t₂ = 0.5 mm, cost 4; the design (0.2, 0.8) mm meets the
/// target at cost 6.25, and weak duality puts any certified bound at or below 4, so its gap is at
/// least 2.25 whatever multipliers certify it.
#[test]
fn a_design_dearer_than_the_optimum_is_not_certified() {
    let models = vec![CostModel::Reciprocal { a: 0.0, b: 1e-3 }; 2];
    let p = linear_problem(
        DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        &[crate::units::Dimension::Length; 2],
        Allocation::all_free(Measure::WorstCase, 1e-3, vec![(1e-6, 1e-3); 2], models),
    )
    .expect("a valid stack-up");
    let options = AllocateOptions::default();
    let optimum = allocate(&p, &options).unwrap();
    approx::assert_relative_eq!(optimum.total_cost.unwrap(), 4.0, max_relative = 1e-6);
    assert!(optimum.optimality.as_ref().unwrap().passed);

    let pre = presolve::Presolved::new(&p, &options).unwrap();
    let t = [0.2e-3, 0.8e-3];
    let ratio = pre.eval.worst_ratio(&pre.eval.evaluate_all(&t));
    assert!(ratio <= 1.0 + 1e-12, "the design meets the target");
    let c = certificate::certify(&pre.eval, &pre.certified, &t, &optimum.multipliers, ratio);
    approx::assert_relative_eq!(c.cost, 6.25, max_relative = 1e-12);
    assert!(!c.passed, "{c:?}");
    assert!(c.gap >= 2.25 * (1.0 - 1e-9), "{c:?}");
    assert!(c.relative_gap > GAP_TOLERANCE, "{c:?}");
}
