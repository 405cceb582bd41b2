//! A hand-written SVG histogram of the Monte Carlo position error.

use super::svg::{Canvas, label, nice_step, open};
use crate::units::LengthUnit;
use crate::verify::MonteCarloReport;
use std::fmt::Write;

const CANVAS: Canvas = Canvas {
    width: 760.0,
    height: 440.0,
    margins: [70.0, 20.0, 40.0, 60.0],
};

/// The histogram of the overall position error as an SVG document: bars, axes with ticks and
/// labels in `units`, vertical lines for `target` (m) and for the linear worst-case bound and RSS
/// prediction (maxima over poses), and a legend.
pub fn histogram_svg(report: &MonteCarloReport, target: Option<f64>, units: LengthUnit) -> String {
    let h = &report.histogram;
    let lin = &report.linear;
    let u = |x: f64| units.from_si(x);
    let data_end = h.bin_width * h.counts.len() as f64;
    let x_span = u([
        data_end,
        lin.position_worst_case,
        lin.position_rss,
        target.unwrap_or(0.0),
    ]
    .into_iter()
    .fold(0.0, f64::max)
        * 1.05)
    .max(f64::MIN_POSITIVE);
    let x_step = nice_step(x_span, 8);
    let x_max = (x_span / x_step).ceil() * x_step;
    let peak = h.counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let y_step = nice_step(peak, 5).max(1.0);
    let y_max = (peak / y_step).ceil() * y_step;
    let (width, height, left, top, pw, ph) = CANVAS.layout();
    let sx = |x: f64| left + x / x_max * pw;
    let sy = |y: f64| top + ph - y / y_max * ph;

    let title = format!(
        "Tool position error: {} robots × {} poses",
        report.draws.samples,
        report.poses.len()
    );
    let mut s = open(width, height, &title, 22.0, 14);
    // Bars.
    let bw = u(h.bin_width);
    for (i, &c) in h.counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let (x0, x1) = (sx(i as f64 * bw), sx((i + 1) as f64 * bw));
        let y = sy(c as f64);
        let _ = writeln!(
            s,
            r##"<rect x="{x0:.2}" y="{y:.2}" width="{:.2}" height="{:.2}" fill="#9ab8d8" stroke="#4a6f96" stroke-width="0.5"/>"##,
            (x1 - x0).max(0.5),
            top + ph - y
        );
    }
    // Axes, ticks, labels.
    let _ = writeln!(
        s,
        r#"<path d="M{left},{top} V{} H{}" fill="none" stroke="black"/>"#,
        top + ph,
        left + pw
    );
    let mut x = 0.0;
    while x <= x_max * (1.0 + 1e-9) {
        let px = sx(x);
        let _ = writeln!(
            s,
            r#"<line x1="{px:.2}" y1="{}" x2="{px:.2}" y2="{}" stroke="black"/><text x="{px:.2}" y="{}" text-anchor="middle">{}</text>"#,
            top + ph,
            top + ph + 5.0,
            top + ph + 18.0,
            label(x, x_step)
        );
        x += x_step;
    }
    let mut y = 0.0;
    while y <= y_max * (1.0 + 1e-9) {
        let py = sy(y);
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{py:.2}" x2="{left}" y2="{py:.2}" stroke="black"/><text x="{}" y="{:.2}" text-anchor="end">{}</text>"#,
            left - 5.0,
            left - 8.0,
            py + 4.0,
            y
        );
        y += y_step;
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">position error ({units})</text>"#,
        left + pw / 2.0,
        height - 18.0
    );
    let _ = writeln!(
        s,
        r#"<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">(robot, pose) pairs per bin</text>"#,
        top + ph / 2.0,
        top + ph / 2.0
    );
    // Vertical lines and the legend.
    let mut lines = vec![
        (
            "linear worst case",
            lin.position_worst_case,
            "#000000",
            "none",
        ),
        ("linear RSS", lin.position_rss, "#1f5fbf", "6,3"),
    ];
    if let Some(t) = target {
        lines.push(("target", t, "#c0392b", "2,2"));
    }
    for &(_, value, colour, dash) in &lines {
        let px = sx(u(value));
        let _ = writeln!(
            s,
            r#"<line x1="{px:.2}" y1="{top}" x2="{px:.2}" y2="{}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}"/>"#,
            top + ph
        );
    }
    // The legend sits on a white box so the lines it names don't cross its text.
    let legend_x = left + pw - 190.0;
    let _ = writeln!(
        s,
        r##"<rect x="{}" y="{}" width="188" height="{}" fill="white" fill-opacity="0.9" stroke="#999999"/>"##,
        legend_x - 8.0,
        top + 2.0,
        18.0 * lines.len() as f64 + 6.0
    );
    for (k, (name, value, colour, dash)) in lines.into_iter().enumerate() {
        let ly = top + 14.0 + 18.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{legend_x}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}"/><text x="{}" y="{}">{name} {} {units}</text>"#,
            legend_x + 24.0,
            legend_x + 30.0,
            ly + 4.0,
            label(u(value), x_step / 100.0)
        );
    }
    if h.overflow > 0 {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{} beyond the last bar</text>"#,
            left + pw,
            top + ph - 6.0,
            h.overflow
        );
    }
    s.push_str("</svg>\n");
    s
}
