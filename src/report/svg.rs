//! Pieces shared by the hand-written SVG plots: the document's opening, round axis ticks and
//! their labels.

use std::fmt::Write;

/// Text for an SVG text node: `&`, `<` and `>` escaped.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A figure's size and the margins around its plot area (px).
pub struct Canvas {
    pub width: f64,
    pub height: f64,
    /// Left, right, top and bottom margins.
    pub margins: [f64; 4],
}

impl Canvas {
    /// `(width, height, left, top, plot width, plot height)`: the figure's size, the plot area's
    /// top left corner and its size.
    pub fn layout(&self) -> (f64, f64, f64, f64, f64, f64) {
        let [left, right, top, bottom] = self.margins;
        let (w, h) = (self.width, self.height);
        (w, h, left, top, w - left - right, h - top - bottom)
    }
}

/// The opening of a `width` × `height` plot on white, with `title` centred at height `y` in
/// `size`-point type.
pub fn open(width: f64, height: f64, title: &str, y: f64, size: u32) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{y}" text-anchor="middle" font-size="{size}">{}</text>"#,
        width / 2.0,
        escape(title)
    );
    s
}

/// The 1-2-5 × 10ᵏ step nearest (in ratio) to `span / count`: about `count` ticks over `span`.
pub fn nice_step(span: f64, count: usize) -> f64 {
    let raw = span / count.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .min_by(|a, b| (a / raw).ln().abs().total_cmp(&(b / raw).ln().abs()))
        .unwrap_or(mag)
}

/// Round tick positions (multiples of a 1-2-5 step) within `[lo, hi]`, about `count` of them.
pub fn ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let step = nice_step(hi - lo, count);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label with just enough decimals for `step`.
pub fn label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-2-5 step nearest in ratio to span / count.
    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(1.0, 5), 0.2);
        assert_eq!(nice_step(0.07, 8), 0.01);
        assert_eq!(nice_step(300.0, 5), 50.0);
    }
}
