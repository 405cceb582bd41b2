//! The measures as functions of the joint variables: value, gradient, and interval bounds.
//!
//! At pose `q` the measure of a target is `m(q) = linear_error(settings, R(q), t)` with `R` the
//! target's rows of the parameter Jacobian ([`crate::measures::linear_error`]). With
//! `eₐ = Σₛ Rₐₛ tₛ`, `uₐ = Σₛ |Rₐₛ| tₛ` and `σₛ` the RSS standard deviations:
//!
//! * paper: `m² = Σₐ eₐ²`;
//! * worst-case: `m² = Σₐ uₐ²`;
//! * rss: `m² = Σₐ Σₛ Rₐₛ² σₛ²`.
//!
//! The gradient is `∂m/∂qₖ = (∂m²/∂qₖ) / 2m` by the chain rule through `∂R/∂qₖ`
//! ([`super::model::jacobian_derivative`]). Two points are not smooth:
//!
//! * `|Rₐₛ|` at `Rₐₛ = 0` (worst-case): the derivative of |x| is taken as sign(x) with sign(0) = 0,
//!   an element of Clarke's generalised gradient [−1, 1]. Such kinks are local minima of |x|, so a
//!   maximiser crosses them and does not stop on them; the interval bounds use the whole [−1, 1];
//! * `m = 0` (the norm): the gradient is taken as 0 there, a minimum of the measure.

use super::WorkspaceError;
use super::interval::Interval;
use super::model::{
    ChainModel, IntervalJacobian, MotionTable, jacobian_derivative,
    jacobian_derivative_enclosure_part,
};
use crate::measures::{Measure, Settings};
use nalgebra::Matrix6xX;
use serde::Deserialize;
use std::ops::Range;

/// What a measure is computed for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// The tool point (Jacobian rows 0..3), every toleranced source.
    Position,
    /// The tool orientation (rows 3..6), every toleranced source.
    Orientation,
    /// The tool point with only the joint-resolution sources (section 3.4 of the paper).
    Repeatability,
}

impl Target {
    /// All three, in report order.
    pub const ALL: [Target; 3] = [Target::Position, Target::Orientation, Target::Repeatability];

    /// The name used in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Target::Position => "position",
            Target::Orientation => "orientation",
            Target::Repeatability => "repeatability",
        }
    }

    /// The Jacobian rows the target reads.
    pub fn rows(self) -> Range<usize> {
        match self {
            Target::Position | Target::Repeatability => 0..3,
            Target::Orientation => 3..6,
        }
    }
}

/// Tolerances of every source of a chain, SI, validated: finite and non-negative, 0 where a
/// source is exact.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    values: Vec<f64>,
}

impl Tolerances {
    /// From one optional tolerance per source (source order); `None` is an exact source.
    pub fn new<M: ChainModel>(model: &M, t: &[Option<f64>]) -> Result<Self, WorkspaceError> {
        let values: Vec<f64> = t.iter().map(|t| t.unwrap_or(0.0)).collect();
        Self::from_values(model, &values)
    }

    /// From one tolerance per source (source order); 0 is an exact source.
    pub fn from_values<M: ChainModel>(model: &M, t: &[f64]) -> Result<Self, WorkspaceError> {
        if t.len() != model.source_count() {
            return Err(WorkspaceError::Length {
                what: "tolerances (one per source)",
                expected: model.source_count(),
                found: t.len(),
            });
        }
        if let Some((index, &value)) = t
            .iter()
            .enumerate()
            .find(|(_, t)| !(t.is_finite() && **t >= 0.0))
        {
            return Err(WorkspaceError::Tolerance { index, value });
        }
        Ok(Tolerances { values: t.to_vec() })
    }

    /// The tolerances, source order, SI.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// A measure of one target under given tolerances, as a function of the pose: the objective of
/// the worst-pose search and of the bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    settings: Settings,
    target: Target,
    /// `(source, weight)` of every source that varies: `tₛ` for paper and worst-case, `σₛ²` for
    /// rss. Exact sources are left out, which is also what makes the evaluation cheap.
    weights: Vec<(usize, f64)>,
    /// Every source's tolerance as this target sees it (0 where it does not vary).
    effective: Vec<f64>,
    /// The chain's number of joints.
    dof: usize,
}

/// Scratch space of an objective's evaluation, one per thread.
#[derive(Clone, Debug)]
pub struct Scratch<M: ChainModel> {
    pub(crate) model: M::Buffers,
    pub(crate) jacobian: Matrix6xX<f64>,
    pub(crate) derivative: Vec<Matrix6xX<f64>>,
    pub(crate) table: super::model::MotionTable,
}

impl<M: ChainModel> Scratch<M> {
    /// Buffers sized for `model`.
    pub fn new(model: &M) -> Self {
        let s = model.source_count();
        Scratch {
            model: M::Buffers::default(),
            jacobian: Matrix6xX::zeros(s),
            derivative: vec![Matrix6xX::zeros(s); model.dof()],
            table: model.motions(),
        }
    }
}

impl Objective {
    /// The measure `settings` of `target` under `tolerances` (one per source of `model`).
    pub fn new<M: ChainModel>(
        model: &M,
        settings: Settings,
        target: Target,
        tolerances: &Tolerances,
    ) -> Result<Self, WorkspaceError> {
        if tolerances.values().len() != model.source_count() {
            return Err(WorkspaceError::Length {
                what: "tolerances (one per source)",
                expected: model.source_count(),
                found: tolerances.values().len(),
            });
        }
        let table = model.motions();
        let joint_columns: Vec<usize> = table.joints.iter().map(|j| j.column).collect();
        let effective: Vec<f64> = tolerances
            .values()
            .iter()
            .enumerate()
            .map(|(s, &t)| {
                if target != Target::Repeatability || joint_columns.contains(&s) {
                    t
                } else {
                    0.0
                }
            })
            .collect();
        let weights = effective
            .iter()
            .enumerate()
            .filter(|&(_, &t)| t > 0.0)
            .map(|(s, &t)| {
                let w = match settings.measure {
                    Measure::Paper | Measure::WorstCase => t,
                    Measure::Rss => settings.distribution.sigma(t).powi(2),
                };
                (s, w)
            })
            .collect();
        Ok(Objective {
            settings,
            target,
            weights,
            effective,
            dof: model.dof(),
        })
    }

    /// Checks that the objective was made for a chain of `model`'s size: the entry points call
    /// this, so a mismatch is an error and not an out-of-range index.
    pub(crate) fn check<M: ChainModel>(&self, model: &M) -> Result<(), WorkspaceError> {
        if self.effective.len() != model.source_count() || self.dof != model.dof() {
            return Err(WorkspaceError::Length {
                what: "sources of the objective's chain",
                expected: model.source_count(),
                found: self.effective.len(),
            });
        }
        Ok(())
    }

    /// The measure and distribution.
    pub fn settings(&self) -> Settings {
        self.settings
    }

    /// The target.
    pub fn target(&self) -> Target {
        self.target
    }

    /// The per-source tolerances as `linear_error` takes them: 0 for sources that do not vary
    /// (for repeatability, every source but the joint resolutions).
    pub fn tolerances(&self) -> &[f64] {
        &self.effective
    }

    /// `m²` from a Jacobian.
    fn squared(&self, j: &Matrix6xX<f64>) -> f64 {
        let mut total = 0.0;
        for a in self.target.rows() {
            match self.settings.measure {
                Measure::Paper => {
                    let e: f64 = self.weights.iter().map(|&(s, t)| j[(a, s)] * t).sum();
                    total += e * e;
                }
                Measure::WorstCase => {
                    let u: f64 = self.weights.iter().map(|&(s, t)| j[(a, s)].abs() * t).sum();
                    total += u * u;
                }
                Measure::Rss => {
                    total += self
                        .weights
                        .iter()
                        .map(|&(s, w)| j[(a, s)] * j[(a, s)] * w)
                        .sum::<f64>();
                }
            }
        }
        total
    }

    /// The measure from a parameter Jacobian (6 × S).
    pub fn value_of_jacobian(&self, j: &Matrix6xX<f64>) -> f64 {
        self.squared(j).sqrt()
    }

    /// The measure at pose `q`.
    pub fn value<M: ChainModel>(&self, model: &M, q: &[f64], scratch: &mut Scratch<M>) -> f64 {
        model.parameter_jacobian_into(q, &mut scratch.model, &mut scratch.jacobian);
        self.value_of_jacobian(&scratch.jacobian)
    }

    /// The measure at pose `q` and its gradient with respect to the joints into `gradient`.
    pub fn value_and_gradient<M: ChainModel>(
        &self,
        model: &M,
        q: &[f64],
        scratch: &mut Scratch<M>,
        gradient: &mut [f64],
    ) -> f64 {
        model.parameter_jacobian_into(q, &mut scratch.model, &mut scratch.jacobian);
        jacobian_derivative(&scratch.table, &scratch.jacobian, &mut scratch.derivative);
        let j = &scratch.jacobian;
        let m = self.value_of_jacobian(j);
        for (g, dj) in gradient.iter_mut().zip(&scratch.derivative) {
            let mut d2 = 0.0;
            for a in self.target.rows() {
                d2 += match self.settings.measure {
                    Measure::Paper => {
                        let e: f64 = self.weights.iter().map(|&(s, t)| j[(a, s)] * t).sum();
                        let de: f64 = self.weights.iter().map(|&(s, t)| dj[(a, s)] * t).sum();
                        2.0 * e * de
                    }
                    Measure::WorstCase => {
                        let u: f64 = self.weights.iter().map(|&(s, t)| j[(a, s)].abs() * t).sum();
                        let du: f64 = self
                            .weights
                            .iter()
                            .map(|&(s, t)| sign(j[(a, s)]) * dj[(a, s)] * t)
                            .sum();
                        2.0 * u * du
                    }
                    Measure::Rss => self
                        .weights
                        .iter()
                        .map(|&(s, w)| 2.0 * j[(a, s)] * dj[(a, s)] * w)
                        .sum(),
                };
            }
            *g = if m > 0.0 { d2 / (2.0 * m) } else { 0.0 };
        }
        m
    }

    /// An upper bound of `m²` over every Jacobian in the enclosure `j` (the natural interval
    /// extension: each entry at its largest magnitude), rounded upwards.
    pub fn squared_upper_bound(&self, j: &IntervalJacobian) -> f64 {
        let mut total = Interval::point(0.0);
        for a in self.target.rows() {
            match self.settings.measure {
                Measure::Paper => {
                    let mut e = Interval::point(0.0);
                    for &(s, t) in &self.weights {
                        e = e + j.columns[s][a].scale(t);
                    }
                    total = total + e.sqr();
                }
                Measure::WorstCase => {
                    let mut u = Interval::point(0.0);
                    for &(s, t) in &self.weights {
                        u = u + j.columns[s][a].abs().scale(t);
                    }
                    total = total + u.sqr();
                }
                Measure::Rss => {
                    for &(s, w) in &self.weights {
                        total = total + j.columns[s][a].sqr().scale(w);
                    }
                }
            }
        }
        total.hi()
    }

    /// Enclosures of `∂m²/∂qₖ` for every joint over a box, from the enclosure `j` of the
    /// Jacobian over it (through [`jacobian_derivative_enclosure_part`] for the target's rows and
    /// toleranced sources). For worst-case the derivative of |Rₐₛ| is enclosed by
    /// [`Interval::sign`], which holds Clarke's generalised gradient where `Rₐₛ` may vanish.
    pub fn squared_derivative_enclosure(
        &self,
        table: &MotionTable,
        j: &IntervalJacobian,
    ) -> Vec<Interval> {
        let zero = Interval::point(0.0);
        let columns: Vec<usize> = self.weights.iter().map(|w| w.0).collect();
        let rows = self.target.rows();
        let dj = jacobian_derivative_enclosure_part(table, j, rows.start == 3, &columns);
        // Per row, the factor that does not depend on the joint: eₐ (paper) or uₐ (worst-case).
        let factors: Vec<Interval> = rows
            .clone()
            .map(|a| match self.settings.measure {
                Measure::Paper => self
                    .weights
                    .iter()
                    .fold(zero, |e, &(s, t)| e + j.columns[s][a].scale(t)),
                Measure::WorstCase => self
                    .weights
                    .iter()
                    .fold(zero, |u, &(s, t)| u + j.columns[s][a].abs().scale(t)),
                Measure::Rss => zero,
            })
            .collect();
        dj.iter()
            .map(|djk| {
                let mut d2 = zero;
                for (r, a) in rows.clone().enumerate() {
                    let mut inner = zero;
                    for (i, &(s, w)) in self.weights.iter().enumerate() {
                        let d = djk[i].0[r];
                        inner = inner
                            + match self.settings.measure {
                                Measure::Paper => d.scale(w),
                                Measure::WorstCase => d.times_sign(j.columns[s][a].sign()).scale(w),
                                Measure::Rss => (j.columns[s][a] * d).scale(w),
                            };
                    }
                    let term = match self.settings.measure {
                        Measure::Paper | Measure::WorstCase => factors[r] * inner,
                        Measure::Rss => inner,
                    };
                    d2 = d2 + term.scale(2.0);
                }
                d2
            })
            .collect()
    }
}

/// sign(x) with sign(0) = 0.
#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
