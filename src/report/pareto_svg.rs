//! The cost-of-accuracy curve of a Pareto sweep as a hand-written SVG: total cost against the
//! position target, axes with ticks and labels in display units, points and the line through
//! them. Targets with no solution are marked by crosses on the target axis.

pub use super::svg::ticks;

use super::svg::{Canvas, label, open};
use crate::units::LengthUnit;
use std::fmt::Write;

const CANVAS: Canvas = Canvas {
    width: 640.0,
    height: 420.0,
    margins: [80.0, 24.0, 48.0, 64.0],
};

/// The SVG document of a cost curve, `points` of (target in m, optimal cost or `None` without
/// a solution: [`crate::allocate::Pareto::costs`]), the target axis in `unit`.
pub fn pareto_svg(points: &[(f64, Option<f64>)], unit: LengthUnit, title: &str) -> String {
    let solved: Vec<(f64, f64)> = points
        .iter()
        .filter_map(|&(target, cost)| cost.map(|c| (unit.from_si(target), c)))
        .collect();
    let unsolved: Vec<f64> = points
        .iter()
        .filter(|(_, cost)| cost.is_none())
        .map(|&(target, _)| unit.from_si(target))
        .collect();
    let xs = solved.iter().map(|p| p.0).chain(unsolved.iter().copied());
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (mut y0, mut y1) = solved
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    // Pad so that points do not sit on the frame; a flat range gets a unit-scale span.
    let pad = |lo: f64, hi: f64| {
        let span = if hi > lo {
            hi - lo
        } else {
            lo.abs().max(1.0) * 0.1
        };
        (lo - 0.05 * span, hi + 0.05 * span)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0.min(y1), y1);
    let (width, height, left, top, pw, ph) = CANVAS.layout();
    let sx = |x: f64| left + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| top + ph - (y - y0) / (y1 - y0) * ph;

    let mut o = open(width, height, title, 28.0, 16);
    // Grid, ticks and labels.
    let xt = ticks(x0, x1, 6);
    let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
    for &x in &xt {
        let px = sx(x);
        let _ = writeln!(
            o,
            r##"<line x1="{px:.1}" y1="{top}" x2="{px:.1}" y2="{:.1}" stroke="#e5e5e5"/>"##,
            top + ph
        );
        let _ = writeln!(
            o,
            r#"<line x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="black"/>"#,
            top + ph,
            top + ph + 5.0
        );
        let _ = writeln!(
            o,
            r#"<text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            top + ph + 19.0,
            label(x, xstep)
        );
    }
    let yt = ticks(y0, y1, 6);
    let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
    for &y in &yt {
        let py = sy(y);
        let _ = writeln!(
            o,
            r##"<line x1="{left}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e5e5e5"/>"##,
            left + pw
        );
        let _ = writeln!(
            o,
            r#"<line x1="{:.1}" y1="{py:.1}" x2="{left}" y2="{py:.1}" stroke="black"/>"#,
            left - 5.0
        );
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 8.0,
            py + 4.0,
            label(y, ystep)
        );
    }
    let _ = writeln!(
        o,
        r#"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        o,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">position target ({})</text>"#,
        left + pw / 2.0,
        height - 18.0,
        unit.symbol()
    );
    let _ = writeln!(
        o,
        r#"<text transform="translate(20 {:.1}) rotate(-90)" text-anchor="middle">total cost</text>"#,
        top + ph / 2.0
    );
    // The curve.
    if solved.len() > 1 {
        let path: Vec<String> = solved
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let _ = writeln!(
            o,
            r##"<polyline points="{}" fill="none" stroke="#1f5fa8" stroke-width="2"/>"##,
            path.join(" ")
        );
    }
    for &(x, y) in &solved {
        let _ = writeln!(
            o,
            r##"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="#1f5fa8"><title>{} {}: cost {}</title></circle>"##,
            sx(x),
            sy(y),
            label(x, xstep / 10.0),
            unit.symbol(),
            y
        );
    }
    for &x in &unsolved {
        let (px, py) = (sx(x), top + ph - 6.0);
        let _ = writeln!(
            o,
            r##"<path d="M{:.1} {:.1} l8 8 m0 -8 l-8 8" stroke="#b22222" stroke-width="2"><title>{} {}: no solution</title></path>"##,
            px - 4.0,
            py - 4.0,
            label(x, xstep / 10.0),
            unit.symbol()
        );
    }
    if !unsolved.is_empty() {
        let _ = writeln!(
            o,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" fill="#b22222">× no solution</text>"##,
            left + pw - 6.0,
            top + 16.0
        );
    }
    o.push_str("</svg>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let close = |a: Vec<f64>, b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
        };
        assert!(close(ticks(0.0, 1.0, 5), &[0.0, 0.2, 0.4, 0.6, 0.8, 1.0]));
        assert!(close(ticks(0.13, 0.97, 4), &[0.2, 0.4, 0.6, 0.8]));
        assert!(close(
            ticks(15.0, 101.0, 6),
            &[20.0, 40.0, 60.0, 80.0, 100.0]
        ));
        assert_eq!(ticks(3.0, 3.0, 5), vec![3.0]);
    }

    #[test]
    fn svg_has_points_line_axes_and_title() {
        let points = [
            (2e-4, None),
            (4e-4, Some(30.0)),
            (6e-4, Some(20.0)),
            (8e-4, Some(15.0)),
        ];
        let svg = pareto_svg(&points, LengthUnit::Mm, "PUMA <560>");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<circle").count(), 3);
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains("position target (mm)") && svg.contains("PUMA &lt;560&gt;"));
        assert!(svg.contains(">0.4<") && svg.contains("no solution"));
    }
}
