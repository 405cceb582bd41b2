//! The TOML problem file: raw serde structs, then validation into a [`Problem`].

mod model;

pub use model::{AllocationSpec, AnalysisSettings, CostModel, LinearCase, Model, Pose, Problem};
