//! The `analyze` report: repeatability, accuracy, worst pose, degree of influence, ranking.
//!
//! JSON schema (stable; lengths in the problem's display length unit, angles in its angle unit,
//! both named in `units`):
//!
//! ```text
//! {
//!   "problem": str, "file": str | null,
//!   "measure": "paper" | "worst-case" | "rss",
//!   "distribution": {"kind": "uniform"} | {"kind": "normal", "k": num},
//!   "units": {"length": str, "angle": str},
//!   "repeatability":   Figure,   // joint resolution only
//!   "accuracy":        Figure,   // every toleranced source
//!   "static_accuracy": Figure,   // every static source: the degree-of-influence reference
//!   "worst_pose": {"name": str, "index": int, "q": [num] | null},   // of `accuracy`
//!   "pose_count": int,
//!   "poses": [{"name": str, "repeatability": Value, "accuracy": Value}] | null,
//!                      // every pose; null when not kept (large pose sets, see `analyze`)
//!   "worst_poses": [{"name": str, "repeatability": Value, "accuracy": Value}],
//!                      // the 10 of largest accuracy position error, largest first
//!   "degree_of_influence_pose": str,     // the worst pose of static_accuracy
//!   "degree_of_influence": [{"parameters": [group], "accuracy": num,
//!                            "accuracy_nonlinear": num | null, "degree": num}],
//!   "ranking": [{"name": str, "group": str, "accuracy": num, "degree": num}],
//!   "exact": [str], "no_influence": [str], "dependent": [[str]],
//!   "degree_of_influence_by_joint": [{"joint": str, "accuracy": num, "degree": num}],
//!                      // URDF chains only (absent otherwise)
//!   "identifiability": {"poses": int, "sources": int, "rank": int, "tolerance": num,
//!                       "independent": [str], "groups": [{"sources": [str], "redundancy": int}]}
//!                      // chains only (absent otherwise): the toleranced sources, columns
//!                      // scaled by their tolerances; tolerance a length
//! }
//! A pose of `poses` and `worst_poses` of a chain also has
//! "nominal": {"position": [x, y, z], "rpy": [roll, pitch, yaw]}: the nominal tool pose.
//! Figure = {"position": num, "position_nonlinear": num | null,
//!           "orientation": num | null, "orientation_nonlinear": num | null, "worst_pose": str}
//! Value  = the same without "worst_pose".
//! ```
//!
//! Groups are `d`, `a`, `alpha`, `theta`, `tool` for DH chains, `translation`, `rotation`,
//! `offset`, `tool` for URDF chains, and `parameter` for linear models.

use crate::analysis::{Analysis, CaseRow, SetSummary};
use crate::exchange::Survey;
use crate::measures::{CaseFigures, Distribution, Measure};
use crate::problem::{Model, Problem};
use crate::report::{Sig, Table, csv_field, format_sig};
use crate::units::{Dimension, DisplayUnits};
use serde::Serialize;

/// A measure's value in display units.
#[derive(Clone, Debug, Serialize)]
pub struct Value {
    /// Position, linear model.
    position: f64,
    /// Position, nonlinear model.
    position_nonlinear: Option<f64>,
    /// Orientation, linear model.
    orientation: Option<f64>,
    /// Orientation, nonlinear model.
    orientation_nonlinear: Option<f64>,
}

/// A measure over the pose set in display units, with its worst pose.
#[derive(Clone, Debug, Serialize)]
pub struct Figure {
    /// Largest values over the pose set.
    #[serde(flatten)]
    value: Value,
    /// The pose with the largest linear position error.
    worst_pose: String,
}

/// One degree-of-influence row.
#[derive(Clone, Debug, Serialize)]
pub struct InfluenceJson {
    /// The groups varied.
    parameters: Vec<String>,
    /// Accuracy with only those groups varied (linear).
    accuracy: f64,
    /// The same, nonlinear.
    accuracy_nonlinear: Option<f64>,
    /// Degree of influence.
    degree: f64,
}

/// One ranking entry.
#[derive(Clone, Debug, Serialize)]
pub struct RankJson {
    /// Source name.
    name: String,
    /// Its group.
    group: String,
    /// Accuracy with only this source varied.
    accuracy: f64,
    /// Degree of influence.
    degree: f64,
}

/// The worst pose.
#[derive(Clone, Debug, Serialize)]
pub struct PoseJson {
    /// Its name.
    name: String,
    /// Its index in the pose set.
    index: usize,
    /// Joint values in display units (None for linear models).
    q: Option<Vec<f64>>,
}

/// One pose's values.
#[derive(Clone, Debug, Serialize)]
pub struct PoseValues {
    /// Pose name.
    name: String,
    /// Repeatability there.
    repeatability: Value,
    /// Accuracy there.
    accuracy: Value,
    /// The nominal tool pose (chains only).
    #[serde(skip_serializing_if = "Option::is_none")]
    nominal: Option<NominalJson>,
}

/// A nominal tool pose in display units: position, and roll-pitch-yaw (`Rz(yaw) Ry(pitch)
/// Rx(roll)`, URDF's convention) of the tool frame in the world frame.
#[derive(Clone, Debug, Serialize)]
pub struct NominalJson {
    /// x, y, z.
    position: [f64; 3],
    /// Roll, pitch, yaw.
    rpy: [f64; 3],
}

/// One joint's degree of influence.
#[derive(Clone, Debug, Serialize)]
pub struct JointInfluenceJson {
    /// The URDF joint name.
    joint: String,
    /// Position accuracy with only this joint's static sources varied.
    accuracy: f64,
    /// Relative to the static accuracy.
    degree: f64,
}

/// Sources whose effects are linked.
#[derive(Clone, Debug, Serialize)]
pub struct GroupJson {
    /// Their names.
    sources: Vec<String>,
    /// How many of them are redundant.
    redundancy: usize,
}

/// What the pose set can identify.
#[derive(Clone, Debug, Serialize)]
pub struct IdentifiabilityJson {
    /// Poses stacked.
    poses: usize,
    /// Toleranced sources examined.
    sources: usize,
    /// Rank of the stacked, scaled Jacobian.
    rank: usize,
    /// The singular-value threshold, a tool displacement in the display length unit.
    tolerance: f64,
    /// A minimal independent set.
    independent: Vec<String>,
    /// Dependent groups (and sources without effect).
    groups: Vec<GroupJson>,
}

/// The whole `analyze` JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct AnalysisJson {
    /// Problem name.
    problem: String,
    /// Problem file.
    file: Option<String>,
    /// Measure name.
    measure: &'static str,
    /// Distribution assumed by rss.
    distribution: Distribution,
    /// Display units.
    units: DisplayUnits,
    /// Joint resolution only.
    repeatability: Figure,
    /// Every source.
    accuracy: Figure,
    /// Every static source.
    static_accuracy: Figure,
    /// Worst pose of `accuracy`.
    worst_pose: PoseJson,
    /// Number of poses (or cases).
    pose_count: usize,
    /// Every pose, when the analysis kept them.
    poses: Option<Vec<PoseValues>>,
    /// The poses of largest accuracy position error, largest first.
    worst_poses: Vec<PoseValues>,
    /// The pose the degree of influence is evaluated at.
    degree_of_influence_pose: String,
    /// Degree-of-influence rows.
    degree_of_influence: Vec<InfluenceJson>,
    /// Per-parameter ranking.
    ranking: Vec<RankJson>,
    /// Sources without tolerance.
    exact: Vec<String>,
    /// Sources with no influence.
    no_influence: Vec<String>,
    /// Dependent groups.
    dependent: Vec<Vec<String>>,
    /// A frame chain's joints, each varied alone (empty for DH chains and linear models).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    degree_of_influence_by_joint: Vec<JointInfluenceJson>,
    /// What the pose set can identify (chains only).
    #[serde(skip_serializing_if = "Option::is_none")]
    identifiability: Option<IdentifiabilityJson>,
    /// The accuracy over the `[workspace]` region, when asked for (`analyze --workspace`).
    #[serde(skip_serializing_if = "Option::is_none")]
    workspace: Option<super::workspace::JsonSurvey>,
}

/// The nominal tool pose of pose `i` in display units, for a chain problem.
pub fn nominal(problem: &Problem, i: usize) -> Option<NominalJson> {
    let u = problem.units();
    let f = crate::analysis::nominal_tool_pose(problem, i)?;
    let rpy = crate::kinematics::frames::rpy_from_rotation(&f.r);
    Some(NominalJson {
        position: [0, 1, 2].map(|k| u.from_si(Dimension::Length, f.p[k])),
        rpy: [0, 1, 2].map(|k| u.from_si(Dimension::Angle, rpy[k])),
    })
}

fn value(problem: &Problem, c: &CaseFigures) -> Value {
    let u = &problem.units();
    let len = |x: f64| u.from_si(Dimension::Length, x);
    let ang = |x: f64| u.from_si(Dimension::Angle, x);
    Value {
        position: len(c.linear.position),
        position_nonlinear: c.nonlinear.map(|n| len(n.position)),
        orientation: c.linear.orientation.map(ang),
        orientation_nonlinear: c.nonlinear.and_then(|n| n.orientation).map(ang),
    }
}

fn figure(problem: &Problem, s: &SetSummary) -> Figure {
    let max = CaseFigures {
        linear: s.max_linear,
        nonlinear: s.max_nonlinear,
    };
    Figure {
        value: value(problem, &max),
        worst_pose: problem.case_name(s.worst),
    }
}

fn pose_values(problem: &Problem, i: usize, row: &CaseRow) -> PoseValues {
    PoseValues {
        name: problem.case_name(i),
        repeatability: value(problem, &row.repeatability),
        accuracy: value(problem, &row.accuracy),
        nominal: nominal(problem, i),
    }
}

/// The JSON document of an analysis, with the survey of the problem's `[workspace]` region when
/// one was made (`analyze --workspace`).
pub fn to_json(problem: &Problem, a: &Analysis, survey: Option<&Survey>) -> AnalysisJson {
    let u = &problem.units();
    let len = |x: f64| u.from_si(Dimension::Length, x);
    let worst = a.accuracy.worst;
    let q = problem.poses().map(|poses| {
        poses
            .q(worst)
            .iter()
            .enumerate()
            .map(|(j, &q)| u.from_si(problem.joint_dimension(j), q))
            .collect()
    });
    AnalysisJson {
        problem: problem.name().to_string(),
        file: problem.path().map(|p| p.display().to_string()),
        measure: a.settings.measure.name(),
        distribution: a.settings.distribution,
        units: *u,
        repeatability: figure(problem, &a.repeatability),
        accuracy: figure(problem, &a.accuracy),
        static_accuracy: figure(problem, &a.static_accuracy),
        worst_pose: PoseJson {
            name: problem.case_name(worst),
            index: worst,
            q,
        },
        pose_count: a.case_count,
        poses: a.per_case.as_ref().map(|rows| {
            rows.iter()
                .enumerate()
                .map(|(i, row)| pose_values(problem, i, row))
                .collect()
        }),
        worst_poses: a
            .worst_cases
            .iter()
            .map(|(i, row)| pose_values(problem, *i, row))
            .collect(),
        degree_of_influence_pose: problem.case_name(a.influence_case),
        degree_of_influence: a
            .degree_of_influence
            .iter()
            .map(|r| InfluenceJson {
                parameters: r.groups.iter().map(|g| g.name().to_string()).collect(),
                accuracy: len(r.accuracy),
                accuracy_nonlinear: r.accuracy_nonlinear.map(len),
                degree: r.degree,
            })
            .collect(),
        ranking: a
            .ranking
            .iter()
            .map(|r| RankJson {
                name: r.name.clone(),
                group: r.group.name().to_string(),
                accuracy: len(r.accuracy),
                degree: r.degree,
            })
            .collect(),
        exact: a.exact.clone(),
        no_influence: a.no_influence.clone(),
        dependent: a.dependent.clone(),
        degree_of_influence_by_joint: a
            .joint_influence
            .iter()
            .map(|r| JointInfluenceJson {
                joint: r.joint.clone(),
                accuracy: len(r.accuracy),
                degree: r.degree,
            })
            .collect(),
        identifiability: a.identifiability.as_ref().map(|id| {
            let name = |k: usize| problem.sources()[id.sources[k]].name().to_string();
            IdentifiabilityJson {
                poses: id.poses,
                sources: id.sources.len(),
                rank: id.result.rank(),
                tolerance: len(id.result.tolerance),
                independent: id.result.independent.iter().map(|&k| name(k)).collect(),
                groups: id
                    .result
                    .groups
                    .iter()
                    .map(|g| GroupJson {
                        sources: g.sources.iter().map(|&k| name(k)).collect(),
                        redundancy: g.redundancy,
                    })
                    .collect(),
            }
        }),
        workspace: survey.map(|s| super::workspace::survey_json(problem, s)),
    }
}

/// A one-line description of what a measure computes, for report headers.
pub fn describe(measure: Measure, distribution: Distribution) -> String {
    match measure {
        Measure::Paper => "paper: every source shifted together by +t or by -t; per-axis max |error|, then the norm (eqs. 11-12; not a bound)".into(),
        Measure::WorstCase => "worst-case: independent signs; per axis sum |J| t, then the norm (first-order bound)".into(),
        Measure::Rss => match distribution {
            Distribution::Uniform => "rss: RMS radial error, errors independent and uniform on +-t".into(),
            Distribution::Normal { k } => format!("rss: RMS radial error, errors independent and normal with t = {k} sigma"),
        },
    }
}

/// The text report of an analysis.
pub fn to_text(problem: &Problem, a: &Analysis) -> String {
    let j = to_json(problem, a, None);
    let (lu, au) = (j.units.length, j.units.angle);
    let f = |x: f64| format_sig(x, Sig::ANALYSIS);
    let opt = |x: Option<f64>| x.map_or("-".to_string(), f);
    let mut out = String::new();
    out.push_str(problem.name());
    if let Some(p) = &j.file {
        out.push_str(&format!(" ({p})"));
    }
    out.push('\n');
    out.push_str(&format!(
        "measure: {}\n",
        describe(a.settings.measure, a.settings.distribution)
    ));
    let linear = matches!(problem.model(), Model::Linear { .. });
    let cases = if linear { "cases" } else { "poses" };
    out.push_str(&format!("{cases}: {}\n\n", a.case_count));

    let mut t = Table::new([
        String::new(),
        format!("position ({lu})"),
        "nonlinear".into(),
        format!("orientation ({au})"),
        "nonlinear".into(),
        "worst pose".into(),
    ]);
    // A stack-up has no joints: its repeatability is not a figure worth a row.
    for (name, fig) in [
        ("repeatability", &j.repeatability),
        ("accuracy", &j.accuracy),
        ("static accuracy", &j.static_accuracy),
    ]
    .into_iter()
    .filter(|(name, _)| !(linear && *name == "repeatability"))
    {
        let v = &fig.value;
        t.row([
            name.to_string(),
            f(v.position),
            opt(v.position_nonlinear),
            opt(v.orientation),
            opt(v.orientation_nonlinear),
            fig.worst_pose.clone(),
        ]);
    }
    out.push_str(&t.render(0));
    out.push_str("  repeatability: joint resolution only; accuracy: every toleranced source;\n");
    out.push_str("  static accuracy: every static source (the degree-of-influence reference)\n\n");

    if a.case_count > 1 {
        let title = if a.case_count > j.worst_poses.len() {
            format!(
                "The {} poses of largest accuracy error (of {}; all are in --format json)\n",
                j.worst_poses.len(),
                a.case_count
            )
        } else {
            "Every pose\n".to_string()
        };
        out.push_str(&title);
        let mut t = Table::new([
            "pose".to_string(),
            format!("repeatability ({lu})"),
            format!("accuracy ({lu})"),
            "nonlinear".into(),
            format!("orientation ({au})"),
        ]);
        for p in &j.worst_poses {
            t.row([
                p.name.clone(),
                f(p.repeatability.position),
                f(p.accuracy.position),
                opt(p.accuracy.position_nonlinear),
                opt(p.accuracy.orientation),
            ]);
        }
        out.push_str(&t.render(0));
        out.push('\n');
    }

    if !j.degree_of_influence.is_empty() {
        out.push_str(&format!(
            "Degree of influence at pose {} (position, linear model; nonlinear beside it)\n",
            j.degree_of_influence_pose
        ));
        let mut t = Table::new(["varied", &format!("accuracy ({lu})"), "nonlinear", "degree"]);
        for r in &j.degree_of_influence {
            t.row([
                r.parameters.join(", "),
                f(r.accuracy),
                opt(r.accuracy_nonlinear),
                format!("{:.3}", r.degree),
            ]);
        }
        out.push_str(&t.render(0));
    }
    out.push_str(&format!(
        "\nParameters ranked by influence (each alone, at {} {})\n",
        if linear { "case" } else { "pose" },
        j.degree_of_influence_pose
    ));
    let mut t = Table::new(["#", "parameter", &format!("accuracy ({lu})"), "degree"]);
    t.right = vec![true, false, true, true];
    for (i, r) in j.ranking.iter().enumerate() {
        t.row([
            (i + 1).to_string(),
            r.name.clone(),
            f(r.accuracy),
            format!("{:.3}", r.degree),
        ]);
    }
    out.push_str(&t.render(0));

    let list = |title: &str, names: &[String]| {
        if names.is_empty() {
            String::new()
        } else {
            format!("{title}: {}\n", names.join(", "))
        }
    };
    out.push('\n');
    out.push_str(&list("exact (no tolerance)", &j.exact));
    out.push_str(&list("no influence at any pose", &j.no_influence));
    for g in &j.dependent {
        out.push_str(&format!(
            "dependent (same effect at every pose; only their combination matters): {}\n",
            g.join(", ")
        ));
    }
    if !j.degree_of_influence_by_joint.is_empty() {
        out.push_str(&format!(
            "\nDegree of influence by joint (its origin errors and zero offset alone, at pose {})\n",
            j.degree_of_influence_pose
        ));
        let mut t = Table::new(["joint", &format!("accuracy ({lu})"), "degree"]);
        t.right = vec![false, true, true];
        for r in &j.degree_of_influence_by_joint {
            t.row([r.joint.clone(), f(r.accuracy), format!("{:.3}", r.degree)]);
        }
        out.push_str(&t.render(0));
    }
    if problem.robot().is_some() {
        let shown = a.case_count.min(NOMINAL_LISTED);
        out.push_str(&format!(
            "\nNominal tool pose (world frame; roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll)){}\n",
            if shown < a.case_count {
                format!(
                    ", the first {shown} of {} poses (all in --format json)",
                    a.case_count
                )
            } else {
                String::new()
            }
        ));
        let mut t = Table::new([
            "pose".to_string(),
            format!("x ({lu})"),
            format!("y ({lu})"),
            format!("z ({lu})"),
            format!("roll ({au})"),
            format!("pitch ({au})"),
            format!("yaw ({au})"),
        ]);
        t.right = vec![false, true, true, true, true, true, true];
        for i in 0..shown {
            if let Some(n) = nominal(problem, i) {
                let mut row = vec![problem.case_name(i)];
                row.extend(n.position.iter().chain(&n.rpy).map(|&x| fixed(x)));
                t.row(row);
            }
        }
        out.push_str(&t.render(0));
    }
    if let Some(id) = &j.identifiability {
        out.push_str(&format!(
            "\nIdentifiability over {} poses: rank {} of {} toleranced sources (singular values below {} {lu} of tool displacement at the tolerances count as zero)\n",
            id.poses,
            id.rank,
            id.sources,
            format_sig(id.tolerance, Sig::ANALYSIS)
        ));
        for g in &id.groups {
            let what = if g.sources.len() == 1 {
                "no effect at any pose".to_string()
            } else {
                format!("dependent, {} redundant", g.redundancy)
            };
            out.push_str(&format!("  {what}: {}\n", g.sources.join(", ")));
        }
        if id.rank < id.sources {
            out.push_str(&format!(
                "  a minimal independent set ({}): {}\n",
                id.independent.len(),
                id.independent.join(", ")
            ));
        }
    }
    out
}

/// Poses whose nominal tool pose the text report lists.
const NOMINAL_LISTED: usize = 20;

/// A coordinate of a nominal pose: six significant digits, fixed point, no `-0`.
fn fixed(x: f64) -> String {
    let s = format_sig(x, Sig::ANALYSIS);
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// One CSV row per pose: repeatability and accuracy, position and orientation, linear and
/// nonlinear, in display units. Only the worst poses when the analysis did not keep every one.
pub fn to_csv(problem: &Problem, a: &Analysis) -> String {
    let j = to_json(problem, a, None);
    let (l, g) = (j.units.length.symbol(), j.units.angle.symbol());
    let mut out = String::from("pose");
    for what in ["repeatability", "accuracy"] {
        for (q, u) in [("position", l), ("orientation", g)] {
            out.push_str(&format!(",{what}_{q}_{u},{what}_{q}_nonlinear_{u}"));
        }
    }
    out.push('\n');
    let cell = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
    for p in j.poses.as_ref().unwrap_or(&j.worst_poses) {
        out.push_str(&csv_field(&p.name));
        for v in [&p.repeatability, &p.accuracy] {
            for x in [
                Some(v.position),
                v.position_nonlinear,
                v.orientation,
                v.orientation_nonlinear,
            ] {
                out.push(',');
                out.push_str(&cell(x));
            }
        }
        out.push('\n');
    }
    out
}
