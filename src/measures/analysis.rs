//! Repeatability, accuracy and degree of influence of a problem (sections 3.4-3.5).

use super::{Case, SetFigures, Settings, cases, evaluate, linear_error};
use crate::error_model::Group;
use crate::problem::{Model, Problem};
use serde::Serialize;

/// The analysis of a problem under one measure. All values SI.
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    /// The measure and distribution used.
    pub settings: Settings,
    /// Only the joint resolutions vary (section 3.4).
    pub repeatability: SetFigures,
    /// Every toleranced source varies.
    pub accuracy: SetFigures,
    /// Every toleranced static source varies (no joint resolution): the reference of the degree
    /// of influence.
    pub static_accuracy: SetFigures,
    /// The case the degree of influence is evaluated at: the worst case of `static_accuracy`.
    pub influence_case: usize,
    /// Degree of influence of groups and their combinations, at `influence_case` (linear model).
    pub degree_of_influence: Vec<InfluenceRow>,
    /// Every toleranced static source alone, most influential first.
    pub ranking: Vec<ParameterInfluence>,
    /// Sources without a tolerance (taken as exact).
    pub exact: Vec<String>,
    /// Toleranced sources that move the tool at no case (within 1e-12 relative).
    pub no_influence: Vec<String>,
    /// Groups of sources whose effects are parallel at every case (dependent parameters: only
    /// their combination is determined, as for the d of links with parallel axes).
    pub dependent: Vec<Vec<String>>,
}

/// One row of the degree-of-influence table.
#[derive(Clone, Debug, Serialize)]
pub struct InfluenceRow {
    /// The groups that vary.
    pub groups: Vec<Group>,
    /// Position accuracy with only those groups varied (linear), m.
    pub accuracy: f64,
    /// The same, nonlinear (chains only), m.
    pub accuracy_nonlinear: Option<f64>,
    /// `accuracy / static accuracy`.
    pub degree: f64,
}

/// The influence of one source alone.
#[derive(Clone, Debug, Serialize)]
pub struct ParameterInfluence {
    /// Source name.
    pub name: String,
    /// Its group.
    pub group: Group,
    /// Position accuracy with only this source varied (linear), m.
    pub accuracy: f64,
    /// `accuracy / static accuracy`.
    pub degree: f64,
}

/// Every non-empty combination of `groups`, by size then in the given order: for `[d, a, α]` the
/// rows of the paper's Table 3 (d; a; α; d,a; d,α; a,α; d,a,α).
pub fn group_combinations(groups: &[Group]) -> Vec<Vec<Group>> {
    let n = groups.len();
    let mut masks: Vec<u32> = (1..(1u32 << n)).collect();
    // Within one size, order by the first differing group's position (lexicographic in `groups`).
    let key = |m: u32| -> (u32, Vec<usize>) {
        (
            m.count_ones(),
            (0..n).filter(|i| m & (1 << i) != 0).collect(),
        )
    };
    masks.sort_by_key(|&m| key(m));
    masks
        .into_iter()
        .map(|m| {
            (0..n)
                .filter(|i| m & (1 << i) != 0)
                .map(|i| groups[i])
                .collect()
        })
        .collect()
}

/// Analyse a problem: repeatability, accuracy, degree of influence, parameter ranking.
///
/// ```
/// use tolalloc::measures::{analyze, Measure, Settings, Distribution};
/// let problem = tolalloc::Problem::from_path("problems/puma560.toml").unwrap();
/// let settings = Settings { measure: Measure::Paper, distribution: Distribution::Uniform };
/// let analysis = analyze(&problem, &settings);
/// // The paper's repeatability of the PUMA 560: ±0.1034 mm.
/// assert!((analysis.repeatability.max_linear.position * 1e3 - 0.1034).abs() < 5e-5);
/// ```
pub fn analyze(problem: &Problem, settings: &Settings) -> Analysis {
    let cases = cases(problem);
    analyze_cases(problem, settings, &cases)
}

/// [`analyze`] with the cases already built.
pub fn analyze_cases(problem: &Problem, settings: &Settings, cases: &[Case]) -> Analysis {
    let chain = match &problem.model {
        Model::Chain { chain, .. } => Some(chain),
        Model::Linear { .. } => None,
    };
    let tol = |keep: &dyn Fn(Group) -> bool| -> Vec<f64> {
        problem
            .sources
            .iter()
            .zip(&problem.tolerances)
            .map(|(s, t)| if keep(s.group) { t.unwrap_or(0.0) } else { 0.0 })
            .collect()
    };
    let all = tol(&|_| true);
    let joint = tol(&|g| g == Group::Joint);
    let statics = tol(&|g| g != Group::Joint);
    let repeatability = evaluate(settings, chain, cases, &joint, true);
    let accuracy = evaluate(settings, chain, cases, &all, true);
    let static_accuracy = evaluate(settings, chain, cases, &statics, true);

    let k = static_accuracy.worst;
    let case = &cases[k];
    let reference = static_accuracy.cases[k].linear.position;
    let ratio = |x: f64| if reference > 0.0 { x / reference } else { 0.0 };

    // Groups that carry a tolerance, in Table 3 order first.
    let present = |g: Group| {
        problem
            .sources
            .iter()
            .zip(&problem.tolerances)
            .any(|(s, t)| s.group == g && t.is_some())
    };
    let dh: Vec<Group> = Group::DH_STATIC
        .into_iter()
        .filter(|&g| present(g))
        .collect();
    let mut rows_groups = group_combinations(&dh);
    for extra in [Group::Theta, Group::Tool] {
        if present(extra) {
            rows_groups.push(vec![extra]);
        }
    }
    let others: Vec<Group> = Group::STATIC.into_iter().filter(|&g| present(g)).collect();
    if others.len() > dh.len() && !rows_groups.contains(&others) {
        rows_groups.push(others);
    }
    let degree_of_influence = rows_groups
        .into_iter()
        .map(|groups| {
            let t = tol(&|g| groups.contains(&g));
            let accuracy = linear_error(settings, &case.position, &t);
            let accuracy_nonlinear = chain.map(|c| super::nonlinear_error(settings, c, case, &t).0);
            InfluenceRow {
                groups,
                accuracy,
                accuracy_nonlinear,
                degree: ratio(accuracy),
            }
        })
        .collect();

    let mut ranking: Vec<ParameterInfluence> = Vec::new();
    let mut single = vec![0.0; all.len()];
    for (i, s) in problem.sources.iter().enumerate() {
        if s.group == Group::Joint || statics[i] == 0.0 {
            continue;
        }
        single[i] = statics[i];
        let accuracy = linear_error(settings, &case.position, &single);
        single[i] = 0.0;
        ranking.push(ParameterInfluence {
            name: s.name.clone(),
            group: s.group,
            accuracy,
            degree: ratio(accuracy),
        });
    }
    ranking.sort_by(|a, b| b.accuracy.total_cmp(&a.accuracy));

    let exact = problem
        .sources
        .iter()
        .zip(&problem.tolerances)
        .filter(|(_, t)| t.is_none())
        .map(|(s, _)| s.name.clone())
        .collect();
    let (no_influence, dependent) = structure(problem, cases, &all);
    Analysis {
        settings: *settings,
        repeatability,
        accuracy,
        static_accuracy,
        influence_case: k,
        degree_of_influence,
        ranking,
        exact,
        no_influence,
        dependent,
    }
}

/// Sources with no influence at any case, and groups of sources whose columns are parallel at
/// every case. Only toleranced sources (`t > 0`) are examined.
fn structure(problem: &Problem, cases: &[Case], t: &[f64]) -> (Vec<String>, Vec<Vec<String>>) {
    // Columns scaled by their tolerance: the displacement each source causes, comparable across
    // lengths and angles. Position and orientation rows stacked.
    let column = |case: &Case, s: usize| -> Vec<f64> {
        let mut v: Vec<f64> = case.position.column(s).iter().map(|x| x * t[s]).collect();
        if let Some(o) = &case.orientation {
            v.extend(o.column(s).iter().map(|x| x * t[s]));
        }
        v
    };
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let active: Vec<usize> = (0..t.len()).filter(|&s| t[s] > 0.0).collect();
    let scale = cases
        .iter()
        .flat_map(|c| active.iter().map(move |&s| (c, s)))
        .map(|(c, s)| norm(&column(c, s)))
        .fold(0.0, f64::max);
    let tiny = 1e-12 * scale.max(f64::MIN_POSITIVE);
    let influential: Vec<bool> = (0..t.len())
        .map(|s| t[s] > 0.0 && cases.iter().any(|c| norm(&column(c, s)) > tiny))
        .collect();
    let no_influence = active
        .iter()
        .filter(|&&s| !influential[s])
        .map(|&s| problem.sources[s].name.clone())
        .collect();

    // Parallel at every case: |cos| = 1 within 1e-9. Joint resolutions duplicate the offset of
    // their joint by construction, so only static sources are compared.
    let statics: Vec<usize> = (0..t.len())
        .filter(|&s| influential[s] && problem.sources[s].group != Group::Joint)
        .collect();
    // A dependence that holds at 64 spread cases is taken as structural; checking every pair at
    // every case of a 100,000-pose set would dominate the analysis.
    let stride = cases.len().div_ceil(64).max(1);
    let parallel = |a: usize, b: usize| {
        cases.iter().step_by(stride).all(|c| {
            let (u, v) = (column(c, a), column(c, b));
            let (nu, nv) = (norm(&u), norm(&v));
            if nu <= tiny && nv <= tiny {
                return true;
            }
            if nu <= tiny || nv <= tiny {
                return false;
            }
            let dot: f64 = u.iter().zip(&v).map(|(x, y)| x * y).sum();
            (dot.abs() / (nu * nv) - 1.0).abs() < 1e-9
        })
    };
    let mut assigned = vec![false; t.len()];
    let mut dependent = Vec::new();
    for (i, &a) in statics.iter().enumerate() {
        if assigned[a] {
            continue;
        }
        let mut group = vec![a];
        for &b in &statics[i + 1..] {
            if !assigned[b] && parallel(a, b) {
                assigned[b] = true;
                group.push(b);
            }
        }
        if group.len() > 1 {
            dependent.push(
                group
                    .iter()
                    .map(|&s| problem.sources[s].name.clone())
                    .collect(),
            );
        }
    }
    (no_influence, dependent)
}
