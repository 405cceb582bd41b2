//! Reports for people and scripts: text tables and JSON. Nothing here computes a result; it only
//! converts SI values to display units and lays them out.

pub mod analysis;
mod table;

pub use table::{Table, format_sig};
