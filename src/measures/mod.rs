//! Repeatability, accuracy and degree of influence (sections 3.4-3.5 of the paper).

use serde::{Deserialize, Serialize};

/// How a tolerance box becomes one error figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Measure {
    /// Eqs. (11)-(12) as the paper evaluated them: every source shifted together by +t, or all by
    /// −t; the per-axis maximum of |error|, then the Euclidean norm. Reproduces Table 3. Not a bound.
    Paper,
    /// Independent signs: per axis Σₛ |Jₐₛ| tₛ, then the norm. A guaranteed first-order bound.
    WorstCase,
    /// Statistical: the RMS radial error with independent source errors (see [`Distribution`]).
    Rss,
}

/// The distribution of each source error assumed by the RSS measure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum Distribution {
    /// Uniform on ±t: σ = t / √3.
    Uniform,
    /// Normal with t = k σ.
    Normal {
        /// Coverage factor k (t = k σ).
        k: f64,
    },
}

impl Distribution {
    /// The standard deviation of a source with tolerance `t`.
    pub fn sigma(&self, t: f64) -> f64 {
        match *self {
            Distribution::Uniform => t / 3f64.sqrt(),
            Distribution::Normal { k } => t / k,
        }
    }
}

mod analysis;
mod case;
mod value;

pub use analysis::{
    Analysis, InfluenceRow, ParameterInfluence, analyze, analyze_cases, group_combinations,
};
pub use case::{Case, case, cases};
pub use value::{CaseFigures, ErrorValue, SetFigures, evaluate, linear_error, nonlinear_error};

/// The measure and the distribution it assumes: everything that turns a tolerance box into one
/// figure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Which measure.
    pub measure: Measure,
    /// The distribution of source errors (used by [`Measure::Rss`] only).
    pub distribution: Distribution,
}

impl Measure {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Measure::Paper => "paper",
            Measure::WorstCase => "worst-case",
            Measure::Rss => "rss",
        }
    }
}

#[cfg(test)]
mod tests;
