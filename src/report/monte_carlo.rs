//! A plain-text table of a Monte Carlo report, for people.

use super::{Sig, csv_field, format_sig};
use crate::measures::Distribution;
use crate::units::Dimension;
use crate::units::DisplayUnits;
use crate::verify::{ErrorStats, LinearPrediction, MonteCarloReport, PoseReport};
use serde::Serialize;
use std::fmt::Write;

/// `x` with four significant digits, the precision the percentiles can claim.
fn sig(x: f64) -> String {
    format_sig(x, Sig::PERCENTILE)
}

/// What `write` writes of `report` in `units`, as one string.
fn written(
    write: fn(&MonteCarloReport, DisplayUnits, &mut dyn Write),
    report: &MonteCarloReport,
    units: DisplayUnits,
) -> String {
    let mut out = String::new();
    write(report, units, &mut out);
    out
}

/// The report as two tables (position, orientation) with one row per pose and one for all poses,
/// each beside the linear worst-case bound and RSS prediction, then the within-target fraction.
/// Values are in `units`.
pub fn format_table(report: &MonteCarloReport, units: DisplayUnits) -> String {
    written(write_table, report, units)
}

/// [`format_table`] written to `out` line by line (a report of a million poses need not be held
/// as text too). Errors of `out` are the writer's to keep.
pub fn write_table(report: &MonteCarloReport, units: DisplayUnits, out: &mut dyn Write) {
    let dist = match report.draws.distribution {
        Distribution::Uniform => "uniform on ±t".to_string(),
        Distribution::Normal { k } => format!("normal, t = {k}σ"),
    };
    let _ = writeln!(
        out,
        "Monte Carlo of the nonlinear kinematics: {} robots × {} poses = {} evaluations ({dist}, seed {})",
        report.draws.samples,
        report.poses.len(),
        report.evaluations,
        report.draws.seed
    );
    type Pick = fn(&ErrorStats) -> f64;
    /// One of the two tables: its title and dimension, its statistics per pose and over all
    /// poses, and its linear predictions (worst case, RSS).
    type Quantity<'r> = (
        &'static str,
        Dimension,
        fn(&PoseReport) -> &ErrorStats,
        &'r ErrorStats,
        fn(&LinearPrediction) -> (f64, f64),
    );
    let quantities: [Quantity; 2] = [
        (
            "position",
            Dimension::Length,
            |p| &p.position,
            &report.position,
            |l| (l.position_worst_case, l.position_rss),
        ),
        (
            "orientation",
            Dimension::Angle,
            |p| &p.orientation,
            &report.orientation,
            |l| (l.orientation_worst_case, l.orientation_rss),
        ),
    ];
    let columns: [(&str, Pick); 6] = [
        ("max", |s| s.max),
        ("99.73%", |s| s.p99_73),
        ("99%", |s| s.p99),
        ("95%", |s| s.p95),
        ("mean", |s| s.mean),
        ("rms", |s| s.rms),
    ];
    let name_width = report
        .poses
        .iter()
        .map(|p| p.name.chars().count())
        .chain([9])
        .max()
        .unwrap_or(9);
    for (title, dim, pick, overall, linear) in quantities {
        let conv = |x: f64| sig(units.from_si(dim, x));
        let _ = writeln!(out, "\n{title} error ({})", units.symbol(dim));
        let _ = write!(out, "{:<name_width$}", "pose");
        for (h, _) in columns {
            let _ = write!(out, " {h:>10}");
        }
        let _ = writeln!(out, " {:>10} {:>10}", "lin. worst", "lin. RSS");
        let mut row = |name: &str, s: &ErrorStats, l: &LinearPrediction| {
            let _ = write!(out, "{name:<name_width$}");
            for (_, f) in columns {
                let _ = write!(out, " {:>10}", conv(f(s)));
            }
            let (wc, rss) = linear(l);
            let _ = writeln!(out, " {:>10} {:>10}", conv(wc), conv(rss));
        };
        for p in &report.poses {
            row(&p.name, pick(p), &p.linear);
        }
        row("all poses", overall, &report.linear);
        let _ = writeln!(
            out,
            "(percentiles within {} {}; linear columns of \"all poses\" are maxima over poses)",
            conv(overall.resolution),
            units.symbol(dim)
        );
        if overall.overflow > 0 {
            let _ = writeln!(
                out,
                "warning: {} errors beyond {} × the linear worst case; percentiles there are reported as the max",
                overall.overflow,
                crate::verify::range_factor(report.draws.distribution)
            );
        }
    }
    if let Some(f) = report.within_target {
        let mut targets = Vec::new();
        if let Some(t) = report.thresholds.position {
            targets.push(format!(
                "position ≤ {} {}",
                sig(units.from_si(Dimension::Length, t)),
                units.length
            ));
        }
        if let Some(t) = report.thresholds.orientation {
            targets.push(format!(
                "orientation ≤ {} {}",
                sig(units.from_si(Dimension::Angle, t)),
                units.angle
            ));
        }
        let _ = writeln!(
            out,
            "\nwithin target ({}): {:.4}% of (robot, pose) pairs",
            targets.join(", "),
            100.0 * f
        );
    }
}

/// `stats` with every value divided by `unit` (SI per display unit).
fn scale_stats(stats: &ErrorStats, unit: f64) -> ErrorStats {
    ErrorStats {
        max: stats.max / unit,
        p99_73: stats.p99_73 / unit,
        p99: stats.p99 / unit,
        p95: stats.p95 / unit,
        mean: stats.mean / unit,
        rms: stats.rms / unit,
        resolution: stats.resolution / unit,
        overflow: stats.overflow,
    }
}

fn scale_linear(l: &LinearPrediction, length: f64, angle: f64) -> LinearPrediction {
    LinearPrediction {
        position_worst_case: l.position_worst_case / length,
        position_rss: l.position_rss / length,
        orientation_worst_case: l.orientation_worst_case / angle,
        orientation_rss: l.orientation_rss / angle,
    }
}

/// The JSON document of a Monte Carlo: the fields of [`MonteCarloReport`] in display units
/// (position statistics, predictions, targets and histogram bin width in `units.length`,
/// orientation ones in `units.angle`) and `"units": {"length", "angle"}`.
#[derive(Clone, Debug, Serialize)]
pub struct MonteCarloDocument {
    #[serde(flatten)]
    report: MonteCarloReport,
    units: DisplayUnits,
}

/// The report as JSON text (keys in alphabetical order, as every document of the command line).
pub fn json(report: &MonteCarloReport, units: DisplayUnits) -> String {
    written(write_json, report, units)
}

/// [`json`] written to `out` pose by pose: the same text, without the document of every pose
/// held at once (a document tree of a million poses takes gigabytes).
pub fn write_json(report: &MonteCarloReport, units: DisplayUnits, out: &mut dyn Write) {
    let (length, angle) = (units.length.metres(), units.angle.radians());
    let outline = without_poses(report);
    let text = super::json_text(&document(&outline, units));
    // The outline has `"poses": []` at the first level; the poses go there, each printed as a
    // document of its own, indented to that depth.
    let marker = "\n  \"poses\": [],\n";
    let Some(at) = text.find(marker) else {
        let _ = out.write_str(&text);
        return;
    };
    let _ = out.write_str(&text[..at]);
    let _ = out.write_str("\n  \"poses\": [");
    for (i, p) in report.poses.iter().enumerate() {
        let pose = super::json_text(&scale_pose(p, length, angle));
        let _ = out.write_str(if i == 0 { "\n" } else { ",\n" });
        for (k, line) in pose.trim_end().lines().enumerate() {
            if k > 0 {
                let _ = out.write_str("\n");
            }
            let _ = write!(out, "    {line}");
        }
    }
    let _ = out.write_str(if report.poses.is_empty() {
        "],\n"
    } else {
        "\n  ],\n"
    });
    let _ = out.write_str(&text[at + marker.len()..]);
}

/// `report` without its per-pose statistics.
fn without_poses(report: &MonteCarloReport) -> MonteCarloReport {
    MonteCarloReport {
        poses: Vec::new(),
        histogram: report.histogram.clone(),
        ..*report
    }
}

/// One pose's report in display units.
fn scale_pose(p: &PoseReport, length: f64, angle: f64) -> PoseReport {
    PoseReport {
        name: p.name.clone(),
        position: scale_stats(&p.position, length),
        orientation: scale_stats(&p.orientation, angle),
        within_target: p.within_target,
        linear: scale_linear(&p.linear, length, angle),
    }
}

/// The report's document in display units.
pub fn document(report: &MonteCarloReport, units: DisplayUnits) -> MonteCarloDocument {
    let (length, angle) = (units.length.metres(), units.angle.radians());
    let scaled = MonteCarloReport {
        position: scale_stats(&report.position, length),
        orientation: scale_stats(&report.orientation, angle),
        thresholds: crate::verify::Thresholds {
            position: report.thresholds.position.map(|t| t / length),
            orientation: report.thresholds.orientation.map(|t| t / angle),
        },
        linear: scale_linear(&report.linear, length, angle),
        poses: report
            .poses
            .iter()
            .map(|p| scale_pose(p, length, angle))
            .collect(),
        histogram: crate::verify::Histogram {
            bin_width: report.histogram.bin_width / length,
            ..report.histogram.clone()
        },
        ..without_poses(report)
    };
    MonteCarloDocument {
        report: scaled,
        units,
    }
}

/// One CSV row per pose: position and orientation statistics in display units, the linear
/// predictions beside them, and the within-target fraction.
pub fn csv(report: &MonteCarloReport, units: DisplayUnits) -> String {
    written(write_csv, report, units)
}

/// [`csv`] written to `out` row by row.
pub fn write_csv(report: &MonteCarloReport, units: DisplayUnits, out: &mut dyn Write) {
    let (l, a) = (units.length.symbol(), units.angle.symbol());
    let _ = write!(out, "pose");
    for (q, u) in [("position", l), ("orientation", a)] {
        for c in [
            "max",
            "p99_73",
            "p99",
            "p95",
            "mean",
            "rms",
            "linear_worst_case",
            "linear_rss",
        ] {
            let _ = write!(out, ",{q}_{c}_{u}");
        }
    }
    let _ = writeln!(out, ",within_target");
    let (length, angle) = (units.length.metres(), units.angle.radians());
    for p in &report.poses {
        let _ = write!(out, "{}", csv_field(&p.name));
        for (s, wc, rss, unit) in [
            (
                &p.position,
                p.linear.position_worst_case,
                p.linear.position_rss,
                length,
            ),
            (
                &p.orientation,
                p.linear.orientation_worst_case,
                p.linear.orientation_rss,
                angle,
            ),
        ] {
            for v in [s.max, s.p99_73, s.p99, s.p95, s.mean, s.rms, wc, rss] {
                let _ = write!(out, ",{}", v / unit);
            }
        }
        let _ = writeln!(
            out,
            ",{}",
            p.within_target.map_or(String::new(), |w| w.to_string())
        );
    }
}

#[cfg(test)]
mod tests {
    use super::sig;

    #[test]
    fn four_significant_digits() {
        assert_eq!(sig(0.012345), "0.01235");
        assert_eq!(sig(1234.5), "1234");
        assert_eq!(sig(0.0), "0");
    }
}
