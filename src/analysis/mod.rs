//! Repeatability, accuracy and degree of influence of a problem (sections 3.4-3.5 of the
//! paper).
//!
//! The cases are streamed: each parallel chunk builds its cases' Jacobians in buffers reused from
//! case to case, evaluates the three tolerance sets (joint resolutions, every source, static
//! sources) linearly and, for a chain, nonlinearly (all three sets at once in the lanes of
//! `measures::nonlinear`), and keeps only maxima, the worst cases and, when asked, one
//! row of figures per case. Memory is independent of the number of cases unless the per-case rows
//! are kept, and nothing is allocated per case.

use crate::error_model::identifiability::{
    Identifiability, IdentifiabilityOptions, identifiability,
};
use crate::error_model::{Group, JacobianWorkspace, Robot};
use crate::kinematics::Frame;
use crate::measures::nonlinear::{PoseInput, PoseStream};
use crate::measures::plan::Plan;
use crate::measures::{
    Case, CaseFigures, ErrorValue, LinearSets, RowBuffer, Settings, linear_error,
};
use crate::problem::{Model, PoseSet, Problem};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::ops::Range;

/// Cases per parallel chunk.
const CHUNK: usize = 512;

/// Cases listed in [`Analysis::worst_cases`].
pub const WORST_LISTED: usize = 10;

/// A dependence that holds at this many spread cases is taken as structural; checking every
/// pair at every case of a 100,000-pose set would dominate the analysis.
const DEPENDENCE_CASES: usize = 64;

/// Whether an analysis keeps one row of figures per case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PerCase {
    /// Keep them (`Analysis::per_case` is `Some`).
    Keep,
    /// Keep only maxima and the worst cases: memory independent of the case count.
    Drop,
}

/// A measure over a case set: its largest values and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetSummary {
    /// Index of the case with the largest linear position error (the last of equals).
    pub worst: usize,
    /// Largest linear values over the set (position and orientation maximised separately).
    pub max_linear: ErrorValue,
    /// Largest nonlinear values over the set (chains only).
    pub max_nonlinear: Option<ErrorValue>,
}

/// The figures of one case: repeatability and accuracy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseRow {
    /// Only the joint resolutions vary.
    pub repeatability: CaseFigures,
    /// Every toleranced source varies.
    pub accuracy: CaseFigures,
}

/// The analysis of a problem under one measure. All values SI.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The measure and distribution used.
    pub settings: Settings,
    /// Number of cases (poses or requirements).
    pub case_count: usize,
    /// Only the joint resolutions vary (section 3.4).
    pub repeatability: SetSummary,
    /// Every toleranced source varies.
    pub accuracy: SetSummary,
    /// Every toleranced static source varies (no joint resolution): the reference of the degree
    /// of influence.
    pub static_accuracy: SetSummary,
    /// The [`WORST_LISTED`] cases of largest accuracy position error, largest first (the first
    /// of equals first), with their figures.
    pub worst_cases: Vec<(usize, CaseRow)>,
    /// Every case's figures, in case order, when kept ([`PerCase::Keep`]).
    pub per_case: Option<Vec<CaseRow>>,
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
    /// A frame chain's joints, each with its toleranced static sources varied alone, at
    /// `influence_case` (linear model); empty for a DH chain or a linear model.
    pub joint_influence: Vec<JointInfluence>,
    /// Which toleranced sources the pose set can tell apart (chains only).
    pub identifiability: Option<PoseSetIdentifiability>,
}

/// The degree of influence of one joint of a frame chain: its origin errors and zero offset.
#[derive(Clone, Debug)]
pub struct JointInfluence {
    /// The joint's URDF name.
    pub joint: String,
    /// Position accuracy with only this joint's static sources varied (linear), m.
    pub accuracy: f64,
    /// `accuracy / static accuracy`.
    pub degree: f64,
}

/// The identifiability of a problem's toleranced sources over (a spread of) its poses: see
/// [`crate::error_model::identifiability`]. Columns are scaled by the tolerances, rotation rows
/// by the chain's reach, so the threshold is a tool displacement in metres.
#[derive(Clone, Debug)]
pub struct PoseSetIdentifiability {
    /// The poses stacked (all of them, or every k-th beyond [`IDENTIFIABILITY_POSES`]).
    pub poses: usize,
    /// The problem's index of each source examined (the toleranced ones), in source order; the
    /// indices inside `result` are into this list.
    pub sources: Vec<usize>,
    /// Rank, dependent groups, a minimal independent set.
    pub result: Identifiability,
}

/// The most poses the identifiability stacks: beyond this, evenly spaced poses.
pub const IDENTIFIABILITY_POSES: usize = 200;

/// The nominal tool frame (world frame, SI) of pose `i` of a chain problem; `None` for a linear
/// model.
pub fn nominal_tool_pose(problem: &Problem, i: usize) -> Option<Frame> {
    let (robot, poses) = (problem.robot()?, problem.poses()?);
    Some(robot.fk(poses.q(i)))
}

/// The identifiability of `problem`'s toleranced sources over its poses (chains only).
fn pose_set_identifiability(problem: &Problem) -> Option<PoseSetIdentifiability> {
    let (robot, poses) = (problem.robot()?, problem.poses()?);
    let sources: Vec<usize> = (0..problem.sources().len())
        .filter(|&s| problem.sources()[s].tolerance().is_some())
        .collect();
    if sources.is_empty() {
        return None;
    }
    let stride = poses.len().div_ceil(IDENTIFIABILITY_POSES).max(1);
    let mut ws = JacobianWorkspace::new();
    let mut full = nalgebra::Matrix6xX::zeros(robot.source_count());
    let jacobians: Vec<nalgebra::Matrix6xX<f64>> = (0..poses.len())
        .step_by(stride)
        .map(|i| {
            robot.parameter_jacobian_into(poses.q(i), &mut ws, &mut full);
            nalgebra::Matrix6xX::from_fn(sources.len(), |r, c| full[(r, sources[c])])
        })
        .collect();
    let names: Vec<&str> = sources
        .iter()
        .map(|&s| problem.sources()[s].name())
        .collect();
    let scales: Vec<f64> = sources
        .iter()
        .map(|&s| problem.sources()[s].tolerance().unwrap_or(1.0))
        .collect();
    let options = IdentifiabilityOptions {
        length_scale: robot.reach().max(f64::MIN_POSITIVE),
        relative_tolerance: None,
    };
    identifiability(&jacobians, &names, &scales, &options)
        .ok()
        .map(|result| PoseSetIdentifiability {
            poses: jacobians.len(),
            sources,
            result,
        })
}

/// One row of the degree-of-influence table.
#[derive(Clone, Debug)]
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
#[derive(Clone, Debug)]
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
/// use tolalloc::analysis::{analyze, PerCase};
/// use tolalloc::measures::{Distribution, Measure, Settings};
/// let problem = tolalloc::Problem::from_path("problems/puma560.toml").unwrap();
/// let settings = Settings { measure: Measure::Paper, distribution: Distribution::Uniform };
/// let analysis = analyze(&problem, &settings, PerCase::Keep);
/// // The paper's repeatability of the PUMA 560: ±0.1034 mm.
/// assert!((analysis.repeatability.max_linear.position * 1e3 - 0.1034).abs() < 5e-5);
/// ```
pub fn analyze(problem: &Problem, settings: &Settings, per_case: PerCase) -> Analysis {
    let chain = problem.robot();
    let tol = |keep: &dyn Fn(Group) -> bool| -> Vec<f64> {
        problem
            .sources()
            .iter()
            .map(|s| {
                if keep(s.source().group) {
                    s.tolerance().unwrap_or(0.0)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let all = tol(&|_| true);
    let sets = [
        tol(&|g| g == Group::Joint),
        all.clone(),
        tol(&|g| g != Group::Joint),
    ];
    let count = problem.case_count();
    assert!(count > 0, "a problem has at least one case");

    // One pass over the cases, chunk by chunk on every core, merged in case order.
    let set_refs = sets.each_ref().map(|t| t.as_slice());
    let plan = chain.map(|c| Plan::new(settings, c, &set_refs));
    let linear_sets = LinearSets::new(settings, &set_refs);
    let sources = problem.sources().len();
    let chunks: Vec<Chunk> = (0..count.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let range = k * CHUNK..((k + 1) * CHUNK).min(count);
            let mut chunk = Chunk::new(sources, per_case);
            match (problem.model(), &plan) {
                (Model::Chain { robot, poses }, Some(plan)) => plan.run(&mut ChainCases {
                    chain: robot,
                    poses,
                    linear_sets: &linear_sets,
                    all: &all,
                    range,
                    rows: RowBuffer::new(robot).with_transform(problem.jacobian_transform()),
                    case: 0,
                    linear: [ErrorValue {
                        position: 0.0,
                        orientation: None,
                    }; 3],
                    chunk: &mut chunk,
                }),
                (Model::Linear { cases }, _) => {
                    for i in range {
                        let rows = &cases[i].rows;
                        chunk.columns(rows, None, &all);
                        let figures = sets.each_ref().map(|t| CaseFigures {
                            linear: linear_figures(settings, rows, None, t),
                            nonlinear: None,
                        });
                        chunk.push(i, figures);
                    }
                }
                (Model::Chain { .. }, None) => unreachable!("a chain has a nonlinear plan"),
            }
            chunk
        })
        .collect();
    let mut total = Chunk::new(sources, per_case);
    for chunk in chunks {
        total.merge(chunk);
    }
    let [repeatability, accuracy, static_accuracy] = total.summaries.map(|s| s.finish());

    let k = static_accuracy.worst;
    let influence = problem.case(k, &mut JacobianWorkspace::new());
    let reference = linear_error(settings, &influence.position, &sets[2]);
    let ratio = |x: f64| if reference > 0.0 { x / reference } else { 0.0 };

    // Groups that carry a tolerance, in Table 3 order first.
    let present = |g: Group| {
        problem
            .sources()
            .iter()
            .any(|s| s.source().group == g && s.tolerance().is_some())
    };
    // A DH chain's table is the paper's (d, a, α combined; θ and tool alone); a frame chain's
    // combines its origin translations and rotations, with its offsets and tool alone.
    let frames = chain.is_some_and(|c| c.frames().is_some());
    let (table, extras, all_static): (&[Group], [Group; 2], &[Group]) = if frames {
        (
            &Group::FRAME_ORIGIN,
            [Group::Offset, Group::Tool],
            &Group::FRAME_STATIC,
        )
    } else {
        (
            &Group::DH_STATIC,
            [Group::Theta, Group::Tool],
            &Group::STATIC,
        )
    };
    let dh: Vec<Group> = table.iter().copied().filter(|&g| present(g)).collect();
    let mut rows_groups = group_combinations(&dh);
    for extra in extras {
        if present(extra) {
            rows_groups.push(vec![extra]);
        }
    }
    let others: Vec<Group> = all_static.iter().copied().filter(|&g| present(g)).collect();
    if others.len() > dh.len() && !rows_groups.contains(&others) {
        rows_groups.push(others);
    }
    let row_tolerances: Vec<Vec<f64>> = rows_groups
        .iter()
        .map(|groups| tol(&|g| groups.contains(&g)))
        .collect();
    let row_nonlinear = chain.map(|c| nonlinear_rows(settings, c, &influence, &row_tolerances));
    let degree_of_influence = rows_groups
        .into_iter()
        .zip(&row_tolerances)
        .enumerate()
        .map(|(r, (groups, t))| {
            let accuracy = linear_error(settings, &influence.position, t);
            InfluenceRow {
                groups,
                accuracy,
                accuracy_nonlinear: row_nonlinear.as_ref().map(|v| v[r]),
                degree: ratio(accuracy),
            }
        })
        .collect();

    let statics = &sets[2];
    let mut ranking: Vec<ParameterInfluence> = Vec::new();
    let mut single = vec![0.0; all.len()];
    for (i, s) in problem.sources().iter().map(|s| s.source()).enumerate() {
        if s.group == Group::Joint || statics[i] == 0.0 {
            continue;
        }
        single[i] = statics[i];
        let accuracy = linear_error(settings, &influence.position, &single);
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
        .sources()
        .iter()
        .filter(|s| s.tolerance().is_none())
        .map(|s| s.name().to_string())
        .collect();
    let column_max: Vec<f64> = total.column_max.iter().map(|m| m.sqrt()).collect();
    let (no_influence, dependent) = structure(problem, &column_max, &all, count);
    let mut joint_influence = Vec::new();
    if let Some(frames) = chain.and_then(Robot::frames) {
        let owners = chain.map(Robot::source_joints).unwrap_or_default();
        for (j, joint) in frames.joints.iter().enumerate() {
            let t: Vec<f64> = (0..statics.len())
                .map(|s| {
                    if owners[s] == Some(j) {
                        statics[s]
                    } else {
                        0.0
                    }
                })
                .collect();
            if t.iter().all(|&x| x == 0.0) {
                continue;
            }
            let accuracy = linear_error(settings, &influence.position, &t);
            joint_influence.push(JointInfluence {
                joint: joint.name.clone(),
                accuracy,
                degree: ratio(accuracy),
            });
        }
    }
    let identifiability = pose_set_identifiability(problem);
    let calibrated = problem.calibration().is_some();
    let mut analysis = Analysis {
        settings: *settings,
        case_count: count,
        repeatability,
        accuracy,
        static_accuracy,
        worst_cases: total.worst,
        per_case: total.rows,
        influence_case: k,
        degree_of_influence,
        ranking,
        exact,
        no_influence,
        dependent,
        joint_influence,
        identifiability,
    };
    if calibrated {
        strip_nonlinear(&mut analysis);
    }
    analysis
}

/// Drops the nonlinear figures: those of a calibrated problem would be the nominal chain's,
/// uncompensated, while its linear figures are after calibration.
fn strip_nonlinear(a: &mut Analysis) {
    for s in [
        &mut a.repeatability,
        &mut a.accuracy,
        &mut a.static_accuracy,
    ] {
        s.max_nonlinear = None;
    }
    let rows = a.worst_cases.iter_mut().map(|(_, r)| r);
    for r in rows.chain(a.per_case.iter_mut().flatten()) {
        r.repeatability.nonlinear = None;
        r.accuracy.nonlinear = None;
    }
    for r in &mut a.degree_of_influence {
        r.accuracy_nonlinear = None;
    }
}

/// The linear value of a measure at one case.
fn linear_figures(
    settings: &Settings,
    position: &DMatrix<f64>,
    orientation: Option<&DMatrix<f64>>,
    t: &[f64],
) -> ErrorValue {
    ErrorValue {
        position: linear_error(settings, position, t),
        orientation: orientation.map(|o| linear_error(settings, o, t)),
    }
}

/// The nonlinear position value of each tolerance vector of `sets` at the chain case `case`,
/// all in one evaluation.
fn nonlinear_rows(settings: &Settings, chain: &Robot, case: &Case, sets: &[Vec<f64>]) -> Vec<f64> {
    let refs: Vec<&[f64]> = sets.iter().map(|t| t.as_slice()).collect();
    Plan::new(settings, chain, &refs)
        .at(PoseInput::of_case(case))
        .iter()
        .map(|v| v.0)
        .collect()
}

/// The poses of one chunk of a chain problem, handed to the nonlinear evaluation one at a time:
/// each pose's Jacobian rows and linear figures are made when it is handed out, and its row is
/// complete when its nonlinear values come back.
struct ChainCases<'a> {
    chain: &'a Robot,
    poses: &'a PoseSet,
    linear_sets: &'a LinearSets,
    all: &'a [f64],
    range: Range<usize>,
    rows: RowBuffer,
    /// The pose handed out last, and its linear figures per set.
    case: usize,
    linear: [ErrorValue; 3],
    chunk: &'a mut Chunk,
}

impl PoseStream for ChainCases<'_> {
    fn next_pose(&mut self) -> Option<PoseInput<'_>> {
        let i = self.range.next()?;
        let q = self.poses.q(i);
        let (position, orientation) = self.rows.rows(self.chain, q);
        self.linear_sets.figures(
            position.as_slice(),
            orientation.as_slice(),
            &mut self.linear,
        );
        self.chunk.columns(position, Some(orientation), self.all);
        self.case = i;
        Some(PoseInput {
            q,
            position,
            orientation,
        })
    }

    fn values(&mut self, values: &[(f64, f64)]) {
        let figures = [0, 1, 2].map(|k| CaseFigures {
            linear: self.linear[k],
            nonlinear: Some(ErrorValue {
                position: values[k].0,
                orientation: Some(values[k].1),
            }),
        });
        self.chunk.push(self.case, figures);
    }
}

/// The running maxima of one tolerance set.
#[derive(Clone, Copy, Debug)]
struct Running {
    worst: Option<(usize, f64)>,
    linear: ErrorValue,
    nonlinear: Option<ErrorValue>,
    /// False once a case has no orientation (a linear model): the maximum is then `None`.
    orientation: bool,
}

impl Running {
    fn new() -> Self {
        Running {
            worst: None,
            linear: ErrorValue {
                position: 0.0,
                orientation: Some(0.0),
            },
            nonlinear: Some(ErrorValue {
                position: 0.0,
                orientation: Some(0.0),
            }),
            orientation: true,
        }
    }

    fn push(&mut self, i: usize, f: &CaseFigures) {
        // The last of equal maxima, as `Iterator::max_by` picks.
        if self.worst.is_none_or(|(_, v)| f.linear.position >= v) {
            self.worst = Some((i, f.linear.position));
        }
        self.raise(&f.linear, f.nonlinear.as_ref());
        self.orientation &= f.linear.orientation.is_some();
    }

    fn merge(&mut self, other: Running) {
        if let Some((i, v)) = other.worst
            && self.worst.is_none_or(|(_, w)| v >= w)
        {
            self.worst = Some((i, v));
        }
        self.raise(&other.linear, other.nonlinear.as_ref());
        self.orientation &= other.orientation;
    }

    /// Raises the maxima to `linear` and `nonlinear`: a missing nonlinear value or orientation
    /// leaves its maximum missing.
    fn raise(&mut self, linear: &ErrorValue, nonlinear: Option<&ErrorValue>) {
        let max = |m: &mut ErrorValue, v: &ErrorValue| {
            m.position = m.position.max(v.position);
            m.orientation = match (m.orientation, v.orientation) {
                (Some(a), Some(b)) => Some(a.max(b)),
                _ => None,
            };
        };
        max(&mut self.linear, linear);
        match (&mut self.nonlinear, nonlinear) {
            (Some(m), Some(v)) => max(m, v),
            (m, _) => *m = None,
        }
    }

    fn finish(self) -> SetSummary {
        SetSummary {
            worst: self.worst.map_or(0, |w| w.0),
            max_linear: self.linear,
            max_nonlinear: self.nonlinear,
        }
    }
}

/// What one chunk of cases leaves behind.
struct Chunk {
    summaries: [Running; 3],
    /// The worst cases by accuracy position, largest first.
    worst: Vec<(usize, CaseRow)>,
    rows: Option<Vec<CaseRow>>,
    /// Per source, the largest squared norm of its column scaled by its tolerance over the
    /// cases (the square root is taken once, at the end: it is monotonic and correctly rounded,
    /// so the root of the largest square is the largest root).
    column_max: Vec<f64>,
}

impl Chunk {
    fn new(sources: usize, per_case: PerCase) -> Self {
        Chunk {
            summaries: [Running::new(); 3],
            worst: Vec::new(),
            rows: (per_case == PerCase::Keep).then(Vec::new),
            column_max: vec![0.0; sources],
        }
    }

    /// Adds the figures of case `i`.
    fn push(&mut self, i: usize, figures: [CaseFigures; 3]) {
        for (s, f) in self.summaries.iter_mut().zip(&figures) {
            s.push(i, f);
        }
        let row = CaseRow {
            repeatability: figures[0],
            accuracy: figures[1],
        };
        self.keep_worst(i, row);
        if let Some(rows) = &mut self.rows {
            rows.push(row);
        }
    }

    /// Adds a case's columns, scaled by the tolerances `t`, to the largest squared column norms.
    fn columns(&mut self, position: &DMatrix<f64>, orientation: Option<&DMatrix<f64>>, t: &[f64]) {
        if let Some(o) = orientation.filter(|o| position.nrows() == 3 && o.nrows() == 3) {
            chain_column_max(position.as_slice(), o.as_slice(), t, &mut self.column_max);
            return;
        }
        for (s, m) in self.column_max.iter_mut().enumerate() {
            *m = m.max(column_norm_squared(position, orientation, s, t[s]));
        }
    }

    /// Insert a case into the worst list, kept sorted by accuracy position, largest first;
    /// among equals the earlier case stays first.
    fn keep_worst(&mut self, i: usize, row: CaseRow) {
        let v = row.accuracy.linear.position;
        let at = self.worst.partition_point(|(j, r)| {
            r.accuracy.linear.position > v || (r.accuracy.linear.position == v && *j < i)
        });
        if at < WORST_LISTED {
            self.worst.insert(at, (i, row));
            self.worst.truncate(WORST_LISTED);
        }
    }

    fn merge(&mut self, other: Chunk) {
        for (s, o) in self.summaries.iter_mut().zip(other.summaries) {
            s.merge(o);
        }
        for (i, row) in other.worst {
            self.keep_worst(i, row);
        }
        if let (Some(rows), Some(more)) = (&mut self.rows, other.rows) {
            rows.extend(more);
        }
        for (m, o) in self.column_max.iter_mut().zip(other.column_max) {
            *m = m.max(o);
        }
    }
}

/// The displacement source `s` causes at a case with tolerance `t`: its column (position and
/// orientation rows stacked) scaled by `t`, comparable across lengths and angles.
fn column<'m>(
    position: &'m DMatrix<f64>,
    orientation: Option<&'m DMatrix<f64>>,
    s: usize,
    t: f64,
) -> impl Iterator<Item = f64> + 'm {
    // Column-major storage: column `s` is one run of `nrows` values.
    let of = move |m: &'m DMatrix<f64>| &m.as_slice()[s * m.nrows()..(s + 1) * m.nrows()];
    of(position)
        .iter()
        .chain(orientation.into_iter().flat_map(of))
        .map(move |x| x * t)
}

fn column_norm_squared(
    position: &DMatrix<f64>,
    orientation: Option<&DMatrix<f64>>,
    s: usize,
    t: f64,
) -> f64 {
    // The sum of `column(..).map(|x| x * x)`, in its order, without the iterator chain.
    let mut sum = -0.0;
    for m in [Some(position), orientation].into_iter().flatten() {
        let r = m.nrows();
        for &x in &m.as_slice()[s * r..(s + 1) * r] {
            let x = x * t;
            sum += x * x;
        }
    }
    sum
}

/// [`column_norm_squared`] of every source of a chain case (3 position and 3 orientation rows),
/// folded into the running maxima `column_max`: the same sums in the same order, one source
/// after another without the per-source slicing.
fn chain_column_max(position: &[f64], orientation: &[f64], t: &[f64], column_max: &mut [f64]) {
    let columns = position.chunks_exact(3).zip(orientation.chunks_exact(3));
    for ((m, &t), (p, o)) in column_max.iter_mut().zip(t).zip(columns) {
        let mut sum = -0.0;
        for &x in p {
            let x = x * t;
            sum += x * x;
        }
        for &x in o {
            let x = x * t;
            sum += x * x;
        }
        *m = m.max(sum);
    }
}

/// Sources with no influence at any case, and groups of sources whose columns are parallel at
/// every case. Only toleranced sources (`t > 0`) are examined.
fn structure(
    problem: &Problem,
    column_max: &[f64],
    t: &[f64],
    count: usize,
) -> (Vec<String>, Vec<Vec<String>>) {
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let active: Vec<usize> = (0..t.len()).filter(|&s| t[s] > 0.0).collect();
    let scale = active.iter().map(|&s| column_max[s]).fold(0.0, f64::max);
    let tiny = 1e-12 * scale.max(f64::MIN_POSITIVE);
    let influential: Vec<bool> = (0..t.len())
        .map(|s| t[s] > 0.0 && column_max[s] > tiny)
        .collect();
    let no_influence = active
        .iter()
        .filter(|&&s| !influential[s])
        .map(|&s| problem.sources()[s].name().to_string())
        .collect();

    // Parallel at every spread case: |cos| = 1 within 1e-9. Joint resolutions duplicate the
    // offset of their joint by construction, so only static sources are compared.
    let statics: Vec<usize> = (0..t.len())
        .filter(|&s| influential[s] && problem.sources()[s].source().group != Group::Joint)
        .collect();
    let stride = count.div_ceil(DEPENDENCE_CASES).max(1);
    let mut ws = JacobianWorkspace::new();
    // Per spread case, the scaled column of every compared source.
    let spread: Vec<Vec<Vec<f64>>> = (0..count)
        .step_by(stride)
        .map(|i| {
            let c = problem.case(i, &mut ws);
            let mut columns = vec![Vec::new(); t.len()];
            for &s in &statics {
                columns[s] = column(&c.position, c.orientation.as_ref(), s, t[s]).collect();
            }
            columns
        })
        .collect();
    let parallel = |a: usize, b: usize| {
        spread.iter().all(|c| {
            let (u, v) = (&c[a], &c[b]);
            let (nu, nv) = (norm(u), norm(v));
            if nu <= tiny && nv <= tiny {
                return true;
            }
            if nu <= tiny || nv <= tiny {
                return false;
            }
            let dot: f64 = u.iter().zip(v).map(|(x, y)| x * y).sum();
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
                    .map(|&s| problem.sources()[s].name().to_string())
                    .collect(),
            );
        }
    }
    (no_influence, dependent)
}

#[cfg(test)]
mod tests;
