//! A minimal aligned text table.

/// A text table: a header row and data rows, columns padded to their widest cell.
#[derive(Clone, Debug, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    /// Per column: right-align (numbers) or left-align (names).
    pub right: Vec<bool>,
}

impl Table {
    /// A table with the given header; columns after the first are right-aligned.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        let header: Vec<String> = header.into_iter().map(Into::into).collect();
        let right = (0..header.len()).map(|i| i > 0).collect();
        Table {
            header,
            rows: Vec::new(),
            right,
        }
    }

    /// Append a row.
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// Render with two spaces between columns, a rule under the header, each line indented by
    /// `indent` spaces.
    pub fn render(&self, indent: usize) -> String {
        let ncols = self.header.len();
        let mut width = vec![0usize; ncols];
        for r in std::iter::once(&self.header).chain(&self.rows) {
            for (i, c) in r.iter().enumerate().take(ncols) {
                width[i] = width[i].max(c.chars().count());
            }
        }
        let pad = " ".repeat(indent);
        let line = |r: &Vec<String>| {
            let cells: Vec<String> = (0..ncols)
                .map(|i| {
                    let c = r.get(i).map_or("", String::as_str);
                    if self.right[i] {
                        format!("{c:>w$}", w = width[i])
                    } else {
                        format!("{c:<w$}", w = width[i])
                    }
                })
                .collect();
            format!("{pad}{}\n", cells.join("  ").trim_end())
        };
        let mut out = line(&self.header);
        let total = width.iter().sum::<usize>() + 2 * ncols.saturating_sub(1);
        out.push_str(&format!("{pad}{}\n", "-".repeat(total)));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }
}

/// `x` with `digits` significant digits, in plain (not exponent) notation for everyday sizes.
///
/// ```
/// use tolalloc::report::format_sig;
/// assert_eq!(format_sig(0.103406, 4), "0.1034");
/// assert_eq!(format_sig(431.8, 4), "431.8");
/// assert_eq!(format_sig(0.0, 4), "0");
/// ```
pub fn format_sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    if !(-5..=9).contains(&magnitude) {
        return format!("{x:.prec$e}", prec = digits.saturating_sub(1));
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}
