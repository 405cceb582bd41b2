//! The workspace region's figures in reports: the survey of given tolerances (worst poses, the
//! statement from uniform poses, the certified bound) and the rounds of an allocation over it.

use super::table::{Sig, format_sig};
use crate::exchange::{Survey, TargetSurvey};
use crate::problem::{Problem, Region};
use crate::units::Dimension;
use crate::workflow::RegionOutcome;
use crate::workspace::{BoundStop, Target, Unreachable, UnreachablePose};
use serde::Serialize;
use std::fmt::Write;

/// The unit dimension of a target's values.
fn dimension(target: Target) -> Dimension {
    match target {
        Target::Orientation => Dimension::Angle,
        Target::Position | Target::Repeatability => Dimension::Length,
    }
}

/// A pose's joint values in display units.
fn joints(problem: &Problem, q: &[f64]) -> Vec<f64> {
    q.iter()
        .enumerate()
        .map(|(j, &x)| problem.units().from_si(problem.joint_dimension(j), x))
        .collect()
}

/// A finite value, or `None`.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A local maximum in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonMaximum {
    /// The measure there, in display units.
    value: f64,
    /// Joint values, display units.
    q: Vec<f64>,
    /// The local ascent stopped by its convergence test, not its step limit.
    converged: bool,
}

/// The statement from uniform poses, in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonCoverage {
    /// Uniform poses judged (reachable ones, for a task region).
    samples: usize,
    /// The threshold they were judged against (display units): `T (1 + ε)`, or the worst value
    /// the search found.
    threshold: f64,
    /// How many exceeded it.
    above: usize,
    /// The largest value among them (display units); `null` with no sample.
    max_value: Option<f64>,
    /// At 95 % confidence, the fraction of the region above the threshold is below this.
    fraction_bound: f64,
    /// `3/N` when none was above (the rule of three).
    rule_of_three: Option<f64>,
}

/// A certified bound in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonCertificate {
    /// No pose of the region has a larger measure (display units).
    upper_bound: f64,
    /// The best value found by the branch and bound.
    best_value: f64,
    /// `(upper − best) / best`.
    gap: f64,
    /// Boxes bounded.
    boxes: usize,
    /// Boxes still open when it stopped.
    open_boxes: usize,
    /// Why it stopped: `gap`, `box-budget` or `time-budget`.
    stop: &'static str,
    /// Seconds it ran.
    elapsed_s: f64,
}

/// One target's figures in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonTargetSurvey {
    /// `position`, `orientation` or `repeatability`.
    target: &'static str,
    /// Display unit of the values.
    unit: &'static str,
    /// The target value judged against, if any.
    limit: Option<f64>,
    /// The worst pose found.
    worst: JsonMaximum,
    /// The next distinct local maxima, best first.
    others: Vec<JsonMaximum>,
    /// Space-filling starts evaluated.
    starts: usize,
    /// Local searches run.
    local_searches: usize,
    /// The best start before refinement.
    best_start: f64,
    /// The statement from uniform poses.
    coverage: JsonCoverage,
    /// The certified bound, if asked for.
    certificate: Option<JsonCertificate>,
}

/// A sample of a task region the robot cannot reach.
#[derive(Clone, Debug, Serialize)]
pub struct JsonUnreachable {
    /// The tool point asked for (display units).
    point: [f64; 3],
    /// `out-of-reach` or `outside-configuration`.
    reason: &'static str,
    /// The closest approach's position error (display units).
    position_residual: f64,
}

/// A task region's image in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonTask {
    /// Task samples of the search.
    image_samples: usize,
    /// Their joint-space poses.
    image_poses: usize,
    /// How many of the search's samples are unreachable.
    image_unreachable: usize,
    /// Uniform task samples of the statement.
    coverage_drawn: usize,
    /// How many of those are unreachable (not counted in the statement).
    coverage_unreachable: usize,
    /// The first unreachable samples (at most ten).
    unreachable: Vec<JsonUnreachable>,
}

/// A survey in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonSurvey {
    /// `joints` or `task`.
    region: &'static str,
    /// The measure.
    measure: &'static str,
    /// One per target.
    targets: Vec<JsonTargetSurvey>,
    /// For a task region.
    task: Option<JsonTask>,
}

/// The samples of a report's unreachable list.
const UNREACHABLE_LISTED: usize = 10;

fn reason(r: Unreachable) -> &'static str {
    match r {
        Unreachable::OutOfReach => "out-of-reach",
        Unreachable::OutsideConfiguration => "outside-configuration",
    }
}

fn stop(s: BoundStop) -> &'static str {
    match s {
        BoundStop::GapReached => "gap",
        BoundStop::BoxBudget => "box-budget",
        BoundStop::TimeBudget => "time-budget",
    }
}

fn region_kind(problem: &Problem) -> &'static str {
    match problem.workspace().map(|w| &w.region) {
        Some(Region::Task(_)) => "task",
        _ => "joints",
    }
}

/// The survey's JSON document, in the problem's display units.
pub fn survey_json(problem: &Problem, survey: &Survey) -> JsonSurvey {
    let units = problem.units();
    let targets = survey
        .targets
        .iter()
        .map(|t| {
            let dim = dimension(t.target);
            let v = |x: f64| units.from_si(dim, x);
            let maximum = |m: &crate::workspace::LocalMaximum| JsonMaximum {
                value: v(m.value),
                q: joints(problem, &m.q),
                converged: m.converged,
            };
            let c = &t.coverage;
            JsonTargetSurvey {
                target: t.target.name(),
                unit: units.symbol(dim),
                limit: t.limit.map(v),
                worst: maximum(&t.worst.worst),
                others: t.worst.others.iter().map(maximum).collect(),
                starts: t.worst.coverage.starts,
                local_searches: t.worst.coverage.local_searches,
                best_start: v(t.worst.coverage.best_start),
                coverage: JsonCoverage {
                    samples: c.samples,
                    threshold: v(c.threshold),
                    above: c.above,
                    max_value: finite(c.max_value).map(v),
                    fraction_bound: c.fraction_bound,
                    rule_of_three: c.rule_of_three,
                },
                certificate: t.certificate.as_ref().map(|c| JsonCertificate {
                    upper_bound: v(c.upper_bound),
                    best_value: v(c.best_value),
                    gap: c.gap,
                    boxes: c.boxes,
                    open_boxes: c.open_boxes,
                    stop: stop(c.stop),
                    elapsed_s: c.elapsed.as_secs_f64(),
                }),
            }
        })
        .collect();
    let len = |x: f64| units.from_si(Dimension::Length, x);
    let task = survey.task.as_ref().map(|t| JsonTask {
        image_samples: t.image.drawn,
        image_poses: t.image.solutions,
        image_unreachable: t.image.unreachable.len(),
        coverage_drawn: t.coverage.drawn,
        coverage_unreachable: t.coverage.unreachable.len(),
        unreachable: unreachable_listed(t)
            .map(|u| JsonUnreachable {
                point: [u.target.point.x, u.target.point.y, u.target.point.z].map(len),
                reason: reason(u.reason),
                position_residual: len(u.position_residual),
            })
            .collect(),
    });
    JsonSurvey {
        region: region_kind(problem),
        measure: survey.settings.measure.name(),
        targets,
        task,
    }
}

/// The unreachable samples a report lists: the search's first, then the statement's.
fn unreachable_listed(t: &crate::exchange::TaskSummary) -> impl Iterator<Item = &UnreachablePose> {
    t.image
        .unreachable
        .iter()
        .chain(&t.coverage.unreachable)
        .take(UNREACHABLE_LISTED)
}

/// One round of an allocation over a region, in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonRound {
    /// The allocation's cost over this round's poses.
    cost: Option<f64>,
    /// Poses in this round's pose set.
    poses: usize,
    /// The region's largest measure / target under this round's tolerances.
    worst_ratio: Option<f64>,
    /// Poses added for the next round.
    added: usize,
}

/// An allocation over a region, in a JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct JsonRegion {
    /// `ε`.
    tolerance: f64,
    /// The survey found no pose above `T (1 + ε)`.
    converged: bool,
    /// The cost over the file's pose set alone.
    pose_set_cost: Option<f64>,
    /// The cost over the region, less the pose set's, relative to the pose set's.
    cost_increase: Option<f64>,
    /// Poses the rounds added to the pose set.
    poses_added: usize,
    /// Every round.
    rounds: Vec<JsonRound>,
    /// The region's figures under the allocated tolerances.
    survey: Option<JsonSurvey>,
}

/// The region part of an allocation's JSON document.
pub fn region_json(problem: &Problem, region: &RegionOutcome, cost: Option<f64>) -> JsonRegion {
    JsonRegion {
        tolerance: region.tolerance,
        converged: region.converged,
        pose_set_cost: region.pose_set_cost(),
        cost_increase: cost_increase(region.pose_set_cost(), cost),
        poses_added: region.rounds.iter().map(|r| r.added).sum(),
        rounds: region
            .rounds
            .iter()
            .map(|r| JsonRound {
                cost: r.cost,
                poses: r.poses,
                worst_ratio: r.worst_ratio,
                added: r.added,
            })
            .collect(),
        survey: region.survey.as_ref().map(|s| survey_json(problem, s)),
    }
}

/// `(cost − base) / base`, when both exist and base is positive.
fn cost_increase(base: Option<f64>, cost: Option<f64>) -> Option<f64> {
    match (base, cost) {
        (Some(b), Some(c)) if b > 0.0 => finite((c - b) / b),
        _ => None,
    }
}

/// A value of `target` with its unit.
fn show(problem: &Problem, target: Target, x: f64) -> String {
    let dim = dimension(target);
    format!(
        "{} {}",
        format_sig(problem.units().from_si(dim, x), Sig::ANALYSIS),
        problem.units().symbol(dim)
    )
}

/// A pose's joint values as `(q1, q2, ...)` with the joints' units.
fn pose_text(problem: &Problem, q: &[f64]) -> String {
    let values: Vec<String> = joints(problem, q)
        .iter()
        .enumerate()
        .map(|(j, v)| {
            format!(
                "{} {}",
                format_sig(*v, Sig::ANALYSIS),
                problem.units().symbol(problem.joint_dimension(j))
            )
        })
        .collect();
    format!("({})", values.join(", "))
}

fn target_text(problem: &Problem, t: &TargetSurvey, out: &mut String) {
    let w = &t.worst;
    let _ = writeln!(
        out,
        "  {}: worst {} at {}{}",
        t.target.name(),
        show(problem, t.target, w.worst.value),
        pose_text(problem, &w.worst.q),
        if w.worst.converged {
            ""
        } else {
            " (ascent at its step limit)"
        }
    );
    if let Some(limit) = t.limit {
        let _ = writeln!(
            out,
            "    target {}: worst / target = {:.7}",
            show(problem, t.target, limit),
            t.max_value() / limit
        );
    }
    for m in &w.others {
        let _ = writeln!(
            out,
            "    next maximum {} at {}",
            show(problem, t.target, m.value),
            pose_text(problem, &m.q)
        );
    }
    let _ = writeln!(
        out,
        "    search: {} starts, {} local searches, best start {}",
        w.coverage.starts,
        w.coverage.local_searches,
        show(problem, t.target, w.coverage.best_start)
    );
    let c = &t.coverage;
    let bound = match c.rule_of_three {
        Some(r) => format!(
            "none above: the fraction of the region above it is below {} at 95 % confidence (rule of three: 3/N = {})",
            format_sig(c.fraction_bound, Sig::REPORT),
            format_sig(r, Sig::REPORT)
        ),
        None => format!(
            "{} above (largest {}): the fraction of the region above it is below {} at 95 % confidence",
            c.above,
            finite(c.max_value).map_or("-".into(), |m| show(problem, t.target, m)),
            format_sig(c.fraction_bound, Sig::REPORT)
        ),
    };
    let _ = writeln!(
        out,
        "    {} uniform poses against {}: {bound}",
        c.samples,
        show(problem, t.target, c.threshold)
    );
    if let Some(cert) = &t.certificate {
        let _ = writeln!(
            out,
            "    certified: no pose above {} (best found {}, gap {}; {} boxes, {} open, stopped by {}, {:.1} s)",
            show(problem, t.target, cert.upper_bound),
            show(problem, t.target, cert.best_value),
            format_sig(cert.gap, Sig::REPORT),
            cert.boxes,
            cert.open_boxes,
            stop(cert.stop),
            cert.elapsed.as_secs_f64()
        );
    }
}

/// The survey as text lines.
pub fn survey_text(problem: &Problem, survey: &Survey, out: &mut String) {
    let _ = writeln!(
        out,
        "workspace ({} region, measure {}):",
        region_kind(problem),
        survey.settings.measure.name()
    );
    if let Some(t) = &survey.task {
        let _ = writeln!(
            out,
            "  task region: {} samples, {} joint-space poses, {} unreachable; {} uniform samples, {} unreachable",
            t.image.drawn,
            t.image.solutions,
            t.image.unreachable.len(),
            t.coverage.drawn,
            t.coverage.unreachable.len()
        );
        for u in unreachable_listed(t) {
            let p = u.target.point;
            let len =
                |x: f64| format_sig(problem.units().from_si(Dimension::Length, x), Sig::ANALYSIS);
            let _ = writeln!(
                out,
                "    unreachable ({}): point ({}, {}, {}) {}, closest {} {} away",
                reason(u.reason),
                len(p.x),
                len(p.y),
                len(p.z),
                problem.units().symbol(Dimension::Length),
                len(u.position_residual),
                problem.units().symbol(Dimension::Length)
            );
        }
    }
    for t in &survey.targets {
        target_text(problem, t, out);
    }
}

/// An allocation over a region as text lines.
pub fn region_text(problem: &Problem, region: &RegionOutcome, cost: Option<f64>, out: &mut String) {
    let added: usize = region.rounds.iter().map(|r| r.added).sum();
    let _ = writeln!(
        out,
        "workspace allocation: {} in {} round(s), {} pose(s) added (ε = {})",
        if region.converged {
            "no pose above target"
        } else {
            "POSES ABOVE TARGET REMAIN"
        },
        region.rounds.len(),
        added,
        region.tolerance
    );
    if let (Some(base), Some(c)) = (region.pose_set_cost(), cost) {
        let increase = cost_increase(Some(base), Some(c))
            .map_or(String::new(), |r| format!(" ({:+.2} %)", 100.0 * r));
        let _ = writeln!(
            out,
            "  cost {} over the region against {} over the pose set alone{increase}",
            format_sig(c, Sig::REPORT),
            format_sig(base, Sig::REPORT)
        );
    }
    for (i, r) in region.rounds.iter().enumerate() {
        let _ = writeln!(
            out,
            "  round {}: {} poses, cost {}, region worst / target {}, {} added",
            i + 1,
            r.poses,
            r.cost.map_or("-".into(), |c| format_sig(c, Sig::REPORT)),
            r.worst_ratio.map_or("-".into(), |w| format!("{w:.7}")),
            r.added
        );
    }
    if let Some(s) = &region.survey {
        survey_text(problem, s, out);
    }
}
