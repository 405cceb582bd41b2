//! Reports for people and scripts: text tables, JSON, CSV and SVG. Nothing here computes a result
//! or prints; it converts SI values to display units and renders strings.

pub mod allocation;
pub mod analysis;
pub mod calibration;
pub mod histogram_svg;
pub mod monte_carlo;
pub mod pareto_svg;
mod svg;
mod table;
pub mod workspace;

pub use table::{Sig, Table, csv_field, format_sig};

/// A JSON document as the command line prints it: pretty, keys in alphabetical order at every
/// level (the order a `serde_json::Value` keeps), a final newline.
pub fn json_text(document: &impl serde::Serialize) -> String {
    let value = serde_json::to_value(document).expect("plain data serialises");
    serde_json::to_string_pretty(&value).expect("plain data serialises") + "\n"
}
