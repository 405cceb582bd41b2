//! Reports for people and scripts: tables, JSON, CSV and SVG. Renders to strings; nothing here
//! prints.

pub mod allocation;
pub mod pareto_svg;
