//! A plain-text table of a Monte Carlo report, for people.

use super::{ErrorStats, LinearPrediction, MonteCarloReport, PoseReport};
use crate::error_model::Dimension;
use crate::measures::Distribution;
use crate::units::DisplayUnits;
use std::fmt::Write;

/// `x` with four significant digits (fixed notation), the precision the percentiles can claim.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

/// The report as two tables (position, orientation) with one row per pose and one for all poses,
/// each beside the linear worst-case bound and RSS prediction, then the within-target fraction.
/// Values are in `units`.
pub fn format_table(report: &MonteCarloReport, units: DisplayUnits) -> String {
    let mut out = String::new();
    let dist = match report.distribution {
        Distribution::Uniform => "uniform on ±t".to_string(),
        Distribution::Normal { k } => format!("normal, t = {k}σ"),
    };
    let _ = writeln!(
        out,
        "Monte Carlo of the nonlinear kinematics: {} robots × {} poses = {} evaluations ({dist}, seed {})",
        report.samples,
        report.poses.len(),
        report.evaluations,
        report.seed
    );
    type Pick = fn(&ErrorStats) -> f64;
    /// One of the two tables: what it shows and where its numbers live.
    struct Quantity<'r> {
        title: &'static str,
        dim: Dimension,
        pick: fn(&PoseReport) -> &ErrorStats,
        overall: &'r ErrorStats,
        linear: fn(&LinearPrediction) -> (f64, f64),
    }
    let quantities = [
        Quantity {
            title: "position",
            dim: Dimension::Length,
            pick: |p| &p.position,
            overall: &report.position,
            linear: |l| (l.position_worst_case, l.position_rss),
        },
        Quantity {
            title: "orientation",
            dim: Dimension::Angle,
            pick: |p| &p.orientation,
            overall: &report.orientation,
            linear: |l| (l.orientation_worst_case, l.orientation_rss),
        },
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
    for Quantity {
        title,
        dim,
        pick,
        overall,
        linear,
    } in quantities
    {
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
                super::range_factor(report.distribution)
            );
        }
    }
    if let Some(f) = report.within_target {
        let mut targets = Vec::new();
        if let Some(t) = report.target_position {
            targets.push(format!(
                "position ≤ {} {}",
                sig(units.from_si(Dimension::Length, t)),
                units.length
            ));
        }
        if let Some(t) = report.target_orientation {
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
    out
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
