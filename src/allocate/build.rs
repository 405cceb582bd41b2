//! The allocation as a conic program over a subset of the cases.
//!
//! Variables, all O(1): the scaled tolerance `u_f = t_f / σ_f` of every free source (`σ_f` the
//! geometric mean of its bounds), its normalised cost epigraph `z_f` (see [`crate::cost`]), and the
//! auxiliaries some cost encodings need. The objective is `Σ c₀_f z_f / C` with `C = Σ c₀_f`, so
//! that it is O(1) too; the cost is `C · objective + constants`.
//!
//! Constraints, every row divided by its target `T` so that the bound entry is 1 (each case's
//! own target: for a calibrated problem the stated target less that pose's noise,
//! [`super::rows::Evaluator::target`]):
//!
//! * bounds `u_min ≤ u ≤ u_max`: two nonnegative rows per free source;
//! * per case and targeted measure, one second-order cone `(1, e/T)`:
//!   * worst-case `‖ |R| t ‖ ≤ T`: `e_a = Σ_s |R_as| t_s` per row `a` (dimension m + 1);
//!   * paper `‖ R t ‖ ≤ T`: `e_a = Σ_s R_as t_s` (the paper's measure exactly when t ≥ 0);
//! * rss `√(Σ_s ‖R_s‖² σ(t_s)²) ≤ T`, squared, is linear in the squares: one nonnegative row
//!   `1 − Σ_f (‖R_f‖ k σ_f / T)² v_f − (fixed part / T)² ≥ 0` per case, with `σ(t) = k t` and one
//!   variable `v_f ≥ u_f²` per free source (a three-row cone shared by every case). At an optimum
//!   `v_f = u_f²` wherever a case binds. Stated as one cone per case instead, the program held a
//!   full-dimension cone for every case, and the many cases near the worst one (a continuum of
//!   poses has many near-maxima) made those cones nearly duplicate at the optimum: the solver
//!   lost accuracy in its last iterations and stopped short of its tolerance.
//!
//!   Position uses the position rows and every source, orientation the orientation rows,
//!   repeatability the position rows and the joint resolutions only (section 3.4).

use super::Targets;
use super::rows::Evaluator;
use crate::conic::{Affine, Cone, ConicProgram};
use crate::cost;
use crate::cost::CostModel;
use crate::measures::Measure;
use nalgebra::DMatrix;
use serde::Serialize;

/// Which target a constraint block states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TargetKind {
    /// Tool position accuracy (m).
    Position,
    /// Tool orientation accuracy (rad).
    Orientation,
    /// Repeatability (m, joint resolutions only).
    Repeatability,
}

impl TargetKind {
    /// The name used in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            TargetKind::Position => "position",
            TargetKind::Orientation => "orientation",
            TargetKind::Repeatability => "repeatability",
        }
    }
}

/// One free source as a variable of the program.
#[derive(Clone, Debug)]
pub(crate) struct Var {
    pub source: usize,
    pub sigma: f64,
    pub bounds: (f64, f64),
    pub u: usize,
    /// The variable `v ≥ u²` of the rss rows, when the measure is rss.
    pub square: Option<usize>,
    /// Rows of `u − u_min ≥ 0` and `u_max − u ≥ 0`.
    pub lower_row: usize,
    pub upper_row: usize,
}

/// One accuracy constraint of the program.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Block {
    pub case: usize,
    pub kind: TargetKind,
    /// The cone's first row (the bound, 1 after scaling), or the rss row.
    pub row: usize,
    pub target: f64,
    /// The row states the measure squared (rss): its multiplier is per unit of (m / T)².
    pub squared: bool,
}

/// A built program and what its rows and columns mean.
pub(crate) struct Built {
    pub program: ConicProgram,
    pub vars: Vec<Var>,
    pub blocks: Vec<Block>,
    /// `C`: cost units per unit of objective.
    pub norm: f64,
}

/// Free sources, their scales, and the fixed part of the tolerance vector.
pub(crate) struct Layout {
    /// `(source, σ, (t_min, t_max), cost)` of each variable.
    pub free: Vec<(usize, f64, (f64, f64), CostModel)>,
    /// The tolerance vector with 0 at the variables (S, SI).
    pub t_const: Vec<f64>,
}

impl Layout {
    /// Scale every variable at its tolerance in `t` (clamped into its bounds), so that the next
    /// program's variables and normalised costs are 1 there.
    pub fn rescale(&mut self, t: &[f64]) {
        let per_var: Vec<f64> = self.free.iter().map(|f| t[f.0]).collect();
        self.rescale_vars(&per_var);
    }

    /// [`Self::rescale`] from one tolerance per variable, in the order of `free`.
    pub fn rescale_vars(&mut self, t: &[f64]) {
        for ((_, sigma, (lo, hi), _), &x) in self.free.iter_mut().zip(t) {
            let x = x.clamp(*lo, *hi);
            if x > 0.0 && x.is_finite() {
                *sigma = x;
            }
        }
    }
}

/// Build the program over `cases` (indices into the evaluator's case set).
pub(crate) fn build(eval: &Evaluator, layout: &Layout, cases: &[usize]) -> Built {
    let mut program = ConicProgram::new();
    let cols: Vec<usize> = layout
        .free
        .iter()
        .map(|_| program.add_variable(0.0))
        .collect();
    let scales: Vec<f64> = layout
        .free
        .iter()
        .map(|&(_, sigma, _, c)| cost::variable_part(&c, sigma))
        .collect();
    let total: f64 = scales.iter().filter(|c| c.is_finite() && **c > 0.0).sum();
    let norm = if total > 0.0 { total } else { 1.0 };
    let mut vars = Vec::with_capacity(layout.free.len());
    for (&(source, sigma, bounds, cost_model), &u) in layout.free.iter().zip(&cols) {
        cost::encode(&cost_model, sigma, u, 1.0 / norm, &mut program);
        vars.push(Var {
            source,
            sigma,
            bounds,
            u,
            square: None,
            lower_row: 0,
            upper_row: 0,
        });
    }
    if eval.settings.measure == Measure::Rss {
        for var in &mut vars {
            // u² ≤ v  ⇔  ‖(2u, v − 1)‖ ≤ v + 1.
            let v = program.add_variable(0.0);
            program.push_cone(
                Cone::SecondOrder(3),
                &[
                    Affine::new(1.0, &[(v, 1.0)]),
                    Affine::new(0.0, &[(var.u, 2.0)]),
                    Affine::new(-1.0, &[(v, 1.0)]),
                ],
            );
            var.square = Some(v);
        }
    }
    for var in &mut vars {
        let (lo, hi) = (var.bounds.0 / var.sigma, var.bounds.1 / var.sigma);
        let rows = program.push_cone(
            Cone::Nonnegative(2),
            &[
                Affine::new(-lo, &[(var.u, 1.0)]),
                Affine::new(hi, &[(var.u, -1.0)]),
            ],
        );
        var.lower_row = rows.start;
        var.upper_row = rows.start + 1;
    }

    let mut blocks = Vec::new();
    let mut buf = eval.buffer();
    let targets: Targets = eval.targets;
    for &case in cases {
        eval.with_rows(case, &mut buf, |pos, ori| {
            let mut push =
                |kind: TargetKind, rows: &DMatrix<f64>, target: f64, joint_only: bool| {
                    let block = TargetRows {
                        eval,
                        layout,
                        vars: &vars,
                        rows,
                        target,
                        joint_only,
                    };
                    let (cone, entries) = match eval.settings.measure {
                        Measure::Rss => (Cone::Nonnegative(1), vec![block.rss_row()]),
                        Measure::WorstCase | Measure::Paper => {
                            let entries = block.cone_entries();
                            (Cone::SecondOrder(entries.len()), entries)
                        }
                    };
                    let range = program.push_cone(cone, &entries);
                    blocks.push(Block {
                        case,
                        kind,
                        row: range.start,
                        target,
                        squared: eval.settings.measure == Measure::Rss,
                    });
                };
            // Each case's own target: the stated one less its calibration noise.
            let target = |kind| eval.target(case, kind);
            push(
                TargetKind::Position,
                pos,
                target(TargetKind::Position),
                false,
            );
            if let (Some(_), Some(o)) = (targets.orientation, ori) {
                push(
                    TargetKind::Orientation,
                    o,
                    target(TargetKind::Orientation),
                    false,
                );
            }
            if targets.repeatability.is_some() {
                push(
                    TargetKind::Repeatability,
                    pos,
                    target(TargetKind::Repeatability),
                    true,
                );
            }
        });
    }
    Built {
        program,
        vars,
        blocks,
        norm,
    }
}

/// One target at one case: the rows of its measure over the program's variables.
struct TargetRows<'a> {
    eval: &'a Evaluator<'a>,
    layout: &'a Layout,
    vars: &'a [Var],
    /// The case's Jacobian rows of the target (position or orientation).
    rows: &'a DMatrix<f64>,
    target: f64,
    /// Only the joint resolutions count (repeatability).
    joint_only: bool,
}

impl TargetRows<'_> {
    fn keep(&self, s: usize) -> bool {
        !self.joint_only || self.eval.joint[s]
    }

    /// The slack entries `(1, e/T)` of a worst-case or paper cone (see the module docs).
    fn cone_entries(&self) -> Vec<Affine> {
        let (rows, target) = (self.rows, self.target);
        let signed = self.eval.settings.measure == Measure::Paper;
        let coef = |x: f64| if signed { x } else { x.abs() };
        let mut out = vec![Affine::constant(1.0)];
        for r in rows.row_iter() {
            let constant = (0..rows.ncols())
                .filter(|&s| self.keep(s))
                .map(|s| coef(r[s]) * self.layout.t_const[s])
                .sum::<f64>()
                / target;
            let terms = self
                .vars
                .iter()
                .filter(|v| self.keep(v.source))
                .map(|v| (v.u, coef(r[v.source]) * v.sigma / target))
                .collect();
            out.push(Affine { constant, terms });
        }
        if out.len() == 1 {
            out.push(Affine::constant(0.0));
        }
        out
    }

    /// The slack `1 − (rss / T)²` of an rss row, linear in the squares `v` (see the module
    /// docs).
    fn rss_row(&self) -> Affine {
        let (rows, target) = (self.rows, self.target);
        // σ(t) is linear in t for both distributions.
        let k = self.eval.settings.distribution.sigma(1.0);
        let fixed: f64 = (0..rows.ncols())
            .filter(|&s| self.keep(s))
            .map(|s| (rows.column(s).norm() * k * self.layout.t_const[s] / target).powi(2))
            .sum();
        let terms = self
            .vars
            .iter()
            .filter(|v| self.keep(v.source))
            .filter_map(|v| {
                let w = rows.column(v.source).norm() * k * v.sigma / target;
                Some((v.square?, -w * w)).filter(|&(_, c)| c != 0.0)
            })
            .collect();
        Affine {
            constant: 1.0 - fixed,
            terms,
        }
    }
}
