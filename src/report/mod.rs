//! Reports for people and scripts: text tables, JSON, CSV and SVG. Nothing here computes a result
//! or prints; it converts SI values to display units and renders strings.

pub mod allocation;
pub mod analysis;
pub mod histogram_svg;
pub mod monte_carlo;
pub mod pareto_svg;
mod table;

pub use table::{Table, format_sig};
