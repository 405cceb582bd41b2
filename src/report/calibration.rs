//! Reports of calibrated problems: the identification, the uncalibrated and calibrated figures
//! side by side, the allocation's saving and relaxed tolerances, the rounds of the simulated
//! check, the calibrated Monte Carlo and the chosen calibration poses. Text and JSON; JSON values
//! in the problem's display units, named in `units` (`length`, `angle`), as the other documents.

use crate::calibrated::{CalibratedAnalysis, CalibratedOutcome, PoseChoice};
use crate::calibration::poses::Observability;
use crate::calibration::{Identification, NOISE_COVERAGE, NoiseFigure};
use crate::problem::Problem;
use crate::report::{Sig, format_sig};
use crate::units::Dimension;
use crate::verify::calibrated::{CalibratedReport, Percentiles};
use serde_json::{Value, json};

fn num(x: f64) -> String {
    format_sig(x, Sig::REPORT)
}

/// A finite number, else JSON null.
fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn length(problem: &Problem, x: f64) -> f64 {
    problem.units().from_si(Dimension::Length, x)
}

fn angle(problem: &Problem, x: f64) -> f64 {
    problem.units().from_si(Dimension::Angle, x)
}

fn units_json(problem: &Problem) -> Value {
    let u = problem.units();
    json!({"length": u.symbol(Dimension::Length), "angle": u.symbol(Dimension::Angle)})
}

fn source_name(problem: &Problem, i: usize) -> &str {
    problem.sources()[i].name()
}

/// The identification report as JSON.
pub fn identification_json(problem: &Problem) -> Value {
    let Some(spec) = problem.calibration() else {
        return Value::Null;
    };
    let l = spec.linear();
    let id: &Identification = &l.identification;
    json!({
        "sources": spec.sources_text(),
        "calibrated": l.calibrated.iter().map(|&i| source_name(problem, i)).collect::<Vec<_>>(),
        "poses": l.poses,
        "measure": l.measured.name(),
        "noise": {
            "kind": crate::keyword::Keyword::word(l.noise.kind),
            "position": length(problem, l.noise.position),
            "orientation": angle(problem, l.noise.orientation),
        },
        "measurements": id.measurements,
        "rank": id.rank,
        "rank_tolerance": id.rank_tolerance,
        "smallest_singular_value": id.smallest_singular_value,
        "condition_number": finite(id.condition_number),
        "singular_values": id.singular_values,
        "unidentifiable": id.unidentifiable.iter().map(|c| json!({
            "terms": c.terms.iter().map(|&(s, x)| json!({"source": source_name(problem, s), "coefficient": x})).collect::<Vec<_>>(),
            "relative_singular_value": c.relative_singular_value,
        })).collect::<Vec<_>>(),
    })
}

/// The identification report as text.
pub fn identification_text(problem: &Problem, out: &mut String) {
    let Some(spec) = problem.calibration() else {
        return;
    };
    let l = spec.linear();
    let id = &l.identification;
    let u = problem.units();
    out.push_str(&format!(
        "Calibration: {} ({} sources) identified from the {} at {} poses ({} measurements)\n",
        spec.sources_text(),
        id.calibrated,
        l.measured.name(),
        l.poses,
        id.measurements
    ));
    let kind = match l.noise.kind {
        crate::calibration::NoiseKind::Bound => "bound ±",
        crate::calibration::NoiseKind::Sigma => "σ ",
    };
    out.push_str(&format!(
        "  measurement noise per axis: {kind}{} {} position, {kind}{} {} orientation\n",
        num(length(problem, l.noise.position)),
        u.symbol(Dimension::Length),
        num(angle(problem, l.noise.orientation)),
        u.symbol(Dimension::Angle)
    ));
    let condition = if id.condition_number.is_finite() {
        num(id.condition_number)
    } else {
        "unbounded".into()
    };
    out.push_str(&format!(
        "  rank {} of {} (relative tolerance {:e}); smallest singular value {} (column-scaled), condition number {}\n",
        id.rank,
        id.calibrated,
        id.rank_tolerance,
        num(id.smallest_singular_value),
        condition
    ));
    if id.unidentifiable.is_empty() {
        out.push_str("  every calibrated source is identifiable from these poses\n");
    } else {
        out.push_str(&format!(
            "  {} combination(s) the poses cannot identify (only the rest is compensated):\n",
            id.unidentifiable.len()
        ));
        for c in &id.unidentifiable {
            let terms: Vec<String> = c
                .terms
                .iter()
                .map(|&(s, x)| format!("{:+.3}·{}", x, source_name(problem, s)))
                .collect();
            out.push_str(&format!("    {}\n", terms.join(" ")));
        }
    }
}

/// The side-by-side section of `analyze`.
pub fn analysis_text(problem: &Problem, a: &CalibratedAnalysis, out: &mut String) {
    let u = problem.units();
    let (lu, au) = (u.symbol(Dimension::Length), u.symbol(Dimension::Angle));
    out.push('\n');
    identification_text(problem, out);
    out.push_str(&format!(
        "\nAfter calibration ({} measure, linear model):\n",
        a.calibrated.settings.measure.name()
    ));
    out.push_str(&format!(
        "  {:<34} {:>14} {:>14}\n",
        "", "uncalibrated", "calibrated"
    ));
    let row =
        |out: &mut String, name: &str, x: f64, y: f64, unit: &str, si: fn(&Problem, f64) -> f64| {
            out.push_str(&format!(
                "  {:<34} {:>14} {:>14}  {unit}\n",
                name,
                num(si(problem, x)),
                num(si(problem, y))
            ));
        };
    let (un, ca) = (&a.uncalibrated, &a.calibrated);
    row(
        out,
        "accuracy, position (residual)",
        un.accuracy.max_linear.position,
        ca.accuracy.max_linear.position,
        lu,
        length,
    );
    if let (Some(x), Some(y)) = (
        un.accuracy.max_linear.orientation,
        ca.accuracy.max_linear.orientation,
    ) {
        row(out, "accuracy, orientation (residual)", x, y, au, angle);
    }
    for (name, x, y) in [
        (
            "static accuracy, position",
            un.static_accuracy.max_linear.position,
            ca.static_accuracy.max_linear.position,
        ),
        (
            "repeatability, position",
            un.repeatability.max_linear.position,
            ca.repeatability.max_linear.position,
        ),
        ("measurement noise, position", 0.0, a.noise.largest.position),
        ("  smallest over the poses", 0.0, a.noise.smallest.position),
        (
            "accuracy with noise, position",
            un.accuracy.max_linear.position,
            a.combined.position,
        ),
    ] {
        row(out, name, x, y, lu, length);
    }
    if let (Some(x), Some(y)) = (un.accuracy.max_linear.orientation, a.combined.orientation) {
        for (name, x, y) in [
            (
                "measurement noise, orientation",
                0.0,
                a.noise.largest.orientation,
            ),
            (
                "  smallest over the poses",
                0.0,
                a.noise.smallest.orientation,
            ),
            ("accuracy with noise, orientation", x, y),
        ] {
            row(out, name, x, y, au, angle);
        }
    }
    out.push_str(&format!(
        "  (measurement noise: the largest over the poses; with noise: each pose's residual and its own noise combined as the measure combines independent parts, summed for paper and worst-case, root-sum-square for rss, the largest over the poses; σ noise counts {NOISE_COVERAGE}σ in paper and worst-case)\n"
    ));
    out.push_str(
        "  nonlinear figures of a calibrated robot: tolalloc verify (simulated calibration)\n",
    );
}

/// The calibration object of `analyze --format json`.
pub fn analysis_json(problem: &Problem, a: &CalibratedAnalysis) -> Value {
    let fig = |v: &crate::measures::ErrorValue| {
        json!({
            "position": length(problem, v.position),
            "orientation": v.orientation.map(|o| angle(problem, o)),
        })
    };
    json!({
        "units": units_json(problem),
        "identification": identification_json(problem),
        "uncalibrated": {
            "accuracy": fig(&a.uncalibrated.accuracy.max_linear),
            "static_accuracy": fig(&a.uncalibrated.static_accuracy.max_linear),
            "repeatability": fig(&a.uncalibrated.repeatability.max_linear),
        },
        "calibrated": {
            "accuracy": fig(&a.calibrated.accuracy.max_linear),
            "static_accuracy": fig(&a.calibrated.static_accuracy.max_linear),
            "repeatability": fig(&a.calibrated.repeatability.max_linear),
            "noise": noise_json(problem, &a.noise.largest),
            "noise_smallest": noise_json(problem, &a.noise.smallest),
            "accuracy_with_noise": fig(&a.combined),
        },
    })
}

fn noise_json(problem: &Problem, n: &NoiseFigure) -> Value {
    json!({"position": length(problem, n.position), "orientation": angle(problem, n.orientation)})
}

fn percentiles_json(problem: &Problem, p: &Percentiles, dim: Dimension) -> Value {
    let f = |x: f64| problem.units().from_si(dim, x);
    json!({"p50": f(p.p50), "p95": f(p.p95), "p99": f(p.p99), "max": f(p.max), "rms": f(p.rms)})
}

/// The calibrated Monte Carlo as JSON.
pub fn monte_carlo_json(problem: &Problem, r: &CalibratedReport) -> Value {
    json!({
        "units": units_json(problem),
        "samples": r.draws.samples,
        "seed": r.draws.seed,
        "iterations": r.iterations,
        "poses": r.poses,
        "calibration_poses": r.calibration_poses,
        "position": percentiles_json(problem, &r.nonlinear.position, Dimension::Length),
        "orientation": percentiles_json(problem, &r.nonlinear.orientation, Dimension::Angle),
        "linear_position": percentiles_json(problem, &r.linear.position, Dimension::Length),
        "linear_orientation": percentiles_json(problem, &r.linear.orientation, Dimension::Angle),
        "target_position": r.thresholds.position.map(|t| length(problem, t)),
        "target_orientation": r.thresholds.orientation.map(|t| angle(problem, t)),
        "within_target": r.nonlinear.within_target,
        "linear_within_target": r.linear.within_target,
        "robots_per_second": finite(r.robots_per_second()),
        "threads": r.threads,
    })
}

/// The calibrated Monte Carlo as text.
pub fn monte_carlo_text(problem: &Problem, r: &CalibratedReport, out: &mut String) {
    let u = problem.units();
    out.push_str(&format!(
        "Monte Carlo with simulated calibration: {} robots (seed {}), each measured at {} calibration poses and identified by {} Gauss-Newton steps, evaluated at {} poses\n",
        r.draws.samples, r.draws.seed, r.calibration_poses, r.iterations, r.poses
    ));
    out.push_str(&format!(
        "  {:<24} {:>12} {:>12} {:>12} {:>12} {:>12}\n",
        "", "p50", "p95", "p99", "max", "rms"
    ));
    let mut line = |name: &str, p: &Percentiles, dim: Dimension| {
        let f = |x: f64| num(u.from_si(dim, x));
        out.push_str(&format!(
            "  {:<24} {:>12} {:>12} {:>12} {:>12} {:>12}  {}\n",
            name,
            f(p.p50),
            f(p.p95),
            f(p.p99),
            f(p.max),
            f(p.rms),
            u.symbol(dim)
        ));
    };
    line(
        "position, nonlinear",
        &r.nonlinear.position,
        Dimension::Length,
    );
    line("position, linear", &r.linear.position, Dimension::Length);
    line(
        "orientation, nonlinear",
        &r.nonlinear.orientation,
        Dimension::Angle,
    );
    line(
        "orientation, linear",
        &r.linear.orientation,
        Dimension::Angle,
    );
    if let (Some(w), Some(l)) = (r.nonlinear.within_target, r.linear.within_target) {
        out.push_str(&format!(
            "  within target: {:.4} % of (robot, pose) pairs (linear prediction {:.4} %)\n",
            100.0 * w,
            100.0 * l
        ));
    }
    out.push_str(&format!(
        "  {:.0} robots/s on {} threads\n",
        r.robots_per_second(),
        r.threads
    ));
}

/// The calibration section of `allocate` (text).
pub fn allocation_text(problem: &Problem, o: &CalibratedOutcome, out: &mut String) {
    let u = problem.units();
    out.push('\n');
    identification_text(problem, out);
    let (n, lu, au) = (
        &o.noise,
        u.symbol(Dimension::Length),
        u.symbol(Dimension::Angle),
    );
    out.push_str(&format!(
        "  measurement noise over the poses: {} to {} {lu} position, {} to {} {au} orientation; each pose's target is the stated one less its own noise ({})\n",
        num(length(problem, n.smallest.position)),
        num(length(problem, n.largest.position)),
        num(angle(problem, n.smallest.orientation)),
        num(angle(problem, n.largest.orientation)),
        match o.outcome.allocation.settings.measure {
            crate::measures::Measure::Rss => "√(T² − n²), rss",
            _ => "T − n",
        }
    ));
    match (o.uncalibrated.total_cost, o.outcome.allocation.total_cost) {
        (Some(un), Some(ca)) => out.push_str(&format!(
            "  cost without calibration {} ({}), with calibration {}: saving {} ({:.1} %)\n",
            num(un),
            o.uncalibrated.status.name(),
            num(ca),
            num(un - ca),
            if un > 0.0 {
                100.0 * (un - ca) / un
            } else {
                0.0
            }
        )),
        (None, Some(ca)) => out.push_str(&format!(
            "  cost with calibration {}; without calibration the allocation is {}\n",
            num(ca),
            o.uncalibrated.status.name()
        )),
        _ => out.push_str(&format!(
            "  without calibration the allocation is {}\n",
            o.uncalibrated.status.name()
        )),
    }
    let relaxed = o.relaxed();
    if !relaxed.is_empty() {
        out.push_str("  tolerances calibration relaxed:\n");
        for r in &relaxed {
            let dim = problem.sources()[problem.source_index(&r.name).unwrap_or(0)].dimension();
            out.push_str(&format!(
                "    {:<10} {:>12} → {:>12} {}  (× {})\n",
                r.name,
                num(u.from_si(dim, r.uncalibrated)),
                num(u.from_si(dim, r.calibrated)),
                u.symbol(dim),
                num(r.calibrated / r.uncalibrated)
            ));
        }
    }
    if o.rounds.iter().any(|r| r.simulation.is_some()) {
        out.push_str("  rounds of the simulated check:\n");
        for (k, r) in o.rounds.iter().enumerate() {
            out.push_str(&format!(
                "    {}: target {} {}, cost {}, simulated {} {} → {}{}\n",
                k + 1,
                num(length(problem, r.target_position)),
                u.symbol(Dimension::Length),
                r.cost.map_or("-".into(), num),
                r.simulation
                    .map_or("-".into(), |s| num(length(problem, s.figure))),
                u.symbol(Dimension::Length),
                match r.simulation.map(|s| s.passed) {
                    Some(true) => "within target",
                    Some(false) => "misses the target",
                    None => "not simulated",
                },
                if r.capped > 0 {
                    format!(
                        "; {} relaxed tolerances capped for the next round",
                        r.capped
                    )
                } else {
                    String::new()
                }
            ));
        }
    }
    if let Some(mc) = &o.monte_carlo {
        out.push('\n');
        monte_carlo_text(problem, mc, out);
    }
}

/// The calibration object of `allocate --format json`.
pub fn allocation_json(problem: &Problem, o: &CalibratedOutcome) -> Value {
    json!({
        "units": units_json(problem),
        "identification": identification_json(problem),
        // Each pose's target is the stated one less its own noise; `noise_allowance` is the
        // largest noise, as documents of earlier versions held it.
        "noise": {
            "largest": noise_json(problem, &o.noise.largest),
            "smallest": noise_json(problem, &o.noise.smallest),
        },
        "noise_allowance": noise_json(problem, &o.noise.largest),
        "uncalibrated_status": o.uncalibrated.status.name(),
        "uncalibrated_cost": o.uncalibrated.total_cost,
        "saving": o.saving(),
        "relaxed": o.relaxed().iter().map(|r| {
            let dim = problem.sources()[problem.source_index(&r.name).unwrap_or(0)].dimension();
            json!({
                "name": r.name,
                "uncalibrated": problem.units().from_si(dim, r.uncalibrated),
                "calibrated": problem.units().from_si(dim, r.calibrated),
                "unit": problem.units().symbol(dim),
            })
        }).collect::<Vec<_>>(),
        "rounds": o.rounds.iter().map(|r| json!({
            "target_position": length(problem, r.target_position),
            "cost": r.cost,
            "simulated": r.simulation.map(|s| length(problem, s.figure)),
            "passed": r.simulation.map(|s| s.passed),
            "capped": r.capped,
        })).collect::<Vec<_>>(),
        "monte_carlo": o.monte_carlo.as_ref().map(|m| monte_carlo_json(problem, m)),
    })
}

/// `document` with the calibration's figures (`analysis_json` or `allocation_json`) under its
/// key `calibration`, as one JSON value.
pub fn with_calibration(document: &impl serde::Serialize, calibration: Value) -> Value {
    let mut doc = serde_json::to_value(document).expect("plain data serialises");
    if let Value::Object(map) = &mut doc {
        map.insert("calibration".to_string(), calibration);
    }
    doc
}

fn observability_json(o: &Observability) -> Value {
    json!({
        "log_det": o.log_det,
        "smallest_singular_value": o.smallest_singular_value,
        "condition_number": finite(o.condition_number),
    })
}

/// The chosen poses as a `[calibration.poses]` TOML snippet (joint values in display units).
pub fn poses_toml(problem: &Problem, c: &PoseChoice) -> String {
    let mut out = String::from("[calibration.poses]\nlist = [\n");
    for &i in &c.selection.chosen {
        let q: Vec<String> = c.candidates[i]
            .iter()
            .enumerate()
            .map(|(j, &x)| {
                let dim = problem.joint_dimension(j);
                format!(
                    "\"{} {}\"",
                    format_sig(
                        problem.units().from_si(dim, x),
                        Sig {
                            digits: 8,
                            min_fixed: -9,
                            max_fixed: 9
                        }
                    ),
                    problem.units().symbol(dim)
                )
            })
            .collect();
        out.push_str(&format!("  [{}],\n", q.join(", ")));
    }
    out.push_str("]\n");
    out
}

/// The pose choice as text.
pub fn poses_text(problem: &Problem, c: &PoseChoice) -> String {
    let mut out = String::new();
    let s = &c.selection;
    out.push_str(&format!(
        "{} calibration poses chosen from {} candidates ({}, greedy exchange: {} swaps); rank counted {}\n",
        s.chosen.len(),
        c.candidates.len(),
        match c.criterion {
            crate::calibration::poses::Criterion::DOptimal => "D-optimal",
            crate::calibration::poses::Criterion::MinSingular => "largest smallest singular value",
        },
        s.exchanges,
        s.rank
    ));
    let line = |name: &str, o: &Observability| {
        format!(
            "  {:<28} log det {:>10}  smallest singular value {:>10}  condition {}\n",
            name,
            num(o.log_det),
            num(o.smallest_singular_value),
            if o.condition_number.is_finite() {
                num(o.condition_number)
            } else {
                "unbounded".into()
            }
        )
    };
    out.push_str(&line("chosen", &s.observability));
    let mut sorted = c.random.clone();
    sorted.sort_by(|a, b| a.log_det.total_cmp(&b.log_det));
    if let (Some(worst), Some(best)) = (sorted.first(), sorted.last()) {
        let median = &sorted[sorted.len() / 2];
        out.push_str(&line(&format!("random (best of {})", sorted.len()), best));
        out.push_str(&line("random (median)", median));
        out.push_str(&line("random (worst)", worst));
    }
    out.push_str(&line("the file's calibration poses", &c.current));
    out.push('\n');
    out.push_str(&poses_toml(problem, c));
    out
}

/// The pose choice as JSON.
pub fn poses_json(problem: &Problem, c: &PoseChoice) -> String {
    let doc = json!({
        "units": units_json(problem),
        "criterion": c.criterion,
        "candidates": c.candidates.len(),
        "chosen": c.selection.chosen.iter().map(|&i| c.candidates[i].iter().enumerate().map(|(j, &x)| problem.units().from_si(problem.joint_dimension(j), x)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "exchanges": c.selection.exchanges,
        "rank": c.selection.rank,
        "observability": observability_json(&c.selection.observability),
        "random": c.random.iter().map(observability_json).collect::<Vec<_>>(),
        "current": observability_json(&c.current),
    });
    super::json_text(&doc)
}

/// The document of `verify` of a calibrated problem: [`monte_carlo_json`] with, under
/// `monte_carlo`, the document plain `verify` writes ([`super::monte_carlo::document`]) of the
/// same robots: statistics per pose and over all poses, each beside the linear calibrated
/// model's worst-case and RSS figures, and the histogram.
pub fn verify_json(problem: &Problem, r: &CalibratedReport) -> Value {
    let mut doc = monte_carlo_json(problem, r);
    doc["monte_carlo"] = serde_json::to_value(super::monte_carlo::document(
        &r.monte_carlo,
        problem.units(),
    ))
    .expect("plain data serialises");
    doc
}
