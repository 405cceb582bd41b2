//! The three error measures, linear and nonlinear, at one case (eqs. 11-12 of the paper and the
//! bounds beside them); [`crate::analysis`] applies them to a whole problem.

use serde::{Deserialize, Serialize};

/// How a tolerance box becomes one error figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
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

crate::keyword::keywords!(Measure "measure": Paper "paper", WorstCase "worst-case", Rss "rss");

/// A distribution as a caller names it, before its coverage factor is resolved
/// ([`Distribution::resolve`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistributionKind {
    /// Uniform on ±t.
    Uniform,
    /// Normal with t = k σ.
    Normal,
}

crate::keyword::keywords!(DistributionKind "distribution": Uniform "uniform", Normal "normal");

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
    /// The distribution a caller asks for over a default (the problem file's): `kind` picks the
    /// distribution (`None` keeps the default's unless `k` is given), `k` the coverage factor.
    /// `k` alone implies normal; normal without `k` keeps the default's k, else 3; uniform with a
    /// `k` is an error, as in the problem file. The command line's `--dist`/`--k` and the Python
    /// functions' `dist`/`k` follow these rules.
    ///
    /// ```
    /// use tolalloc::measures::{Distribution, DistributionKind};
    /// let file = Distribution::Uniform;
    /// let normal = Some(DistributionKind::Normal);
    /// assert_eq!(Distribution::resolve(None, None, file), Ok(file));
    /// assert_eq!(Distribution::resolve(normal, None, file), Ok(Distribution::Normal { k: 3.0 }));
    /// assert_eq!(Distribution::resolve(None, Some(2.0), file), Ok(Distribution::Normal { k: 2.0 }));
    /// assert!(Distribution::resolve(None, Some(-1.0), file).is_err());
    /// let uniform = Some(DistributionKind::Uniform);
    /// assert!(Distribution::resolve(uniform, Some(3.0), file).is_err());
    /// ```
    pub fn resolve(
        kind: Option<DistributionKind>,
        k: Option<f64>,
        default: Distribution,
    ) -> Result<Distribution, String> {
        let normal = kind.map(|d| d == DistributionKind::Normal);
        let (k_min, k_max) = crate::limits::COVERAGE_FACTOR;
        if let Some(k) = k
            && !(k_min..=k_max).contains(&k)
        {
            return Err(format!(
                "the coverage factor k must be a number from {k_min:e} to {k_max:e}, found {k}"
            ));
        }
        let default_k = match default {
            Distribution::Normal { k } => Some(k),
            Distribution::Uniform => None,
        };
        Ok(match (normal, k) {
            (Some(false), Some(_)) => {
                return Err(
                    "k applies to the normal distribution only (tolerance = k σ); a uniform one has none"
                        .into(),
                );
            }
            (Some(false), None) => Distribution::Uniform,
            (Some(true), k) => Distribution::Normal {
                k: k.or(default_k).unwrap_or(3.0),
            },
            (None, Some(k)) => Distribution::Normal { k },
            (None, None) => default,
        })
    }

    /// The standard deviation of a source with tolerance `t`.
    pub fn sigma(&self, t: f64) -> f64 {
        match *self {
            Distribution::Uniform => t / 3f64.sqrt(),
            Distribution::Normal { k } => t / k,
        }
    }
}

mod case;
mod frame_nonlinear;
pub(crate) mod nonlinear;
pub(crate) mod plan;
mod value;

pub(crate) use case::RowBuffer;
pub use case::{Case, JacobianTransform};
pub(crate) use value::LinearSets;
pub use value::{CaseFigures, ErrorValue, SetFigures, evaluate, linear_error, nonlinear_error};

/// The measure and the distribution it assumes: everything that turns a tolerance box into one
/// figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Which measure.
    pub measure: Measure,
    /// The distribution of source errors (used by [`Measure::Rss`] only).
    pub distribution: Distribution,
}

impl Measure {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        crate::keyword::Keyword::word(self)
    }
}
