//! The Lagrangian of the allocation in original units, shared by its certificate and its polish.
//!
//! The allocation is `min c(t) = Σ_f c_f(t_f)` over the box `l ≤ t ≤ h` subject to
//! `g_b(t) ≤ T_b` for every accuracy constraint `b` (one per case and target). Each `g_b` is a
//! norm `‖A t‖` (see [`Block`]), so with multipliers `λ ≥ 0` the Lagrangian
//! `L(t) = c(t) + Σ_b λ_b (g_b(t) − T_b)` is convex in `t`, with the closed-form derivatives
//! `∇g = AᵀA t / g` and `∇²g = (AᵀA − ∇g ∇gᵀ) / g`.

use super::TargetKind;
use super::rows::Evaluator;
use crate::cost;
use crate::cost::CostModel;
use crate::measures::Measure;
use nalgebra::{DMatrix, DVector};

/// Most steps of a one-dimensional minimisation: as bisections in log t, from 10⁻¹² to 10⁶ m
/// they would resolve t to 10⁻¹² relative.
const BISECTION_STEPS: usize = 64;

/// The root in `bounds` of an increasing function `f` with derivative, or the end it is pinned
/// to: Newton's method from `start`, kept inside a bracket that shrinks with every evaluation
/// (a step that leaves it, or a derivative that is not positive, bisects the bracket instead).
/// From a nearby start it converges in a few evaluations, where a bisection takes
/// [`BISECTION_STEPS`]; it stops when a step moves by less than 10⁻¹⁵ of the point.
pub(crate) fn increasing_root_newton(
    (lo, hi): (f64, f64),
    start: f64,
    f: impl Fn(f64) -> (f64, f64),
) -> f64 {
    if f(lo).0 >= 0.0 {
        return lo;
    }
    if f(hi).0 <= 0.0 {
        return hi;
    }
    let (mut a, mut b) = (lo, hi);
    let mut x = if start > lo && start < hi {
        start
    } else {
        (lo * hi).sqrt()
    };
    for _ in 0..BISECTION_STEPS {
        let (fx, dfx) = f(x);
        if fx > 0.0 {
            b = x;
        } else if fx < 0.0 {
            a = x;
        } else {
            return x;
        }
        let newton = x - fx / dfx;
        let next = if dfx > 0.0 && newton > a && newton < b {
            newton
        } else {
            (a * b).sqrt()
        };
        if (next - x).abs() <= 1e-15 * x || b - a <= 1e-15 * a {
            return next;
        }
        x = next;
    }
    x
}

/// One accuracy constraint of the program with its multiplier.
#[derive(Clone, Debug, PartialEq)]
pub struct Multiplier {
    /// Index of the case.
    pub case: usize,
    /// Which target.
    pub kind: TargetKind,
    /// The target (m or rad).
    pub target: f64,
    /// λ ≥ 0: cost per unit (m or rad) of the measure at this case.
    pub dual: f64,
}

/// One free source: its bounds and cost.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Variable {
    pub source: usize,
    pub bounds: (f64, f64),
    pub cost: CostModel,
}

/// One constraint `g(t) = ‖A t‖ ≤ T` with its multiplier. The linear measure of
/// [`crate::measures::linear_error`] is such a norm: `A = |R|` (worst case) or `R` (paper), or,
/// for RSS, `A = diag(σ(1) ‖R_s‖)`; only the joint resolutions' columns count for
/// repeatability.
pub(crate) struct Block {
    operator: Operator,
    pub multiplier: Multiplier,
}

enum Operator {
    /// `A` as an m × S matrix.
    Dense(DMatrix<f64>),
    /// `A = diag(√w)`: `‖A t‖² = Σ_s w_s t_s²`.
    Diagonal(Vec<f64>),
}

impl Block {
    /// The constraint of `m`, its rows from the evaluator.
    pub fn new(eval: &Evaluator, m: &Multiplier, buf: &mut super::rows::Buffer) -> Self {
        let keep = |s: usize| m.kind != TargetKind::Repeatability || eval.joint[s];
        let operator = eval.with_rows(m.case, buf, |pos, ori| {
            let rows = match m.kind {
                TargetKind::Orientation => ori.expect("orientation rows of a chain"),
                TargetKind::Position | TargetKind::Repeatability => pos,
            };
            match eval.settings.measure {
                Measure::WorstCase | Measure::Paper => {
                    let signed = eval.settings.measure == Measure::Paper;
                    Operator::Dense(DMatrix::from_fn(rows.nrows(), rows.ncols(), |a, s| match (
                        keep(s),
                        signed,
                    ) {
                        (false, _) => 0.0,
                        (true, true) => rows[(a, s)],
                        (true, false) => rows[(a, s)].abs(),
                    }))
                }
                Measure::Rss => {
                    let k = eval.settings.distribution.sigma(1.0);
                    Operator::Diagonal(
                        (0..rows.ncols())
                            .map(|s| {
                                if keep(s) {
                                    k * k * rows.column(s).norm_squared()
                                } else {
                                    0.0
                                }
                            })
                            .collect(),
                    )
                }
            }
        });
        Block {
            operator,
            multiplier: m.clone(),
        }
    }

    fn dual(&self) -> f64 {
        self.multiplier.dual
    }

    fn target(&self) -> f64 {
        self.multiplier.target
    }

    /// `A t` (dense), or `Σ_s w_s t_s²` as one entry (diagonal): what `g` is computed from.
    pub fn image(&self, t: &[f64]) -> Vec<f64> {
        match &self.operator {
            Operator::Dense(a) => (0..a.nrows())
                .map(|r| a.row(r).iter().zip(t).map(|(a, t)| a * t).sum())
                .collect(),
            Operator::Diagonal(w) => vec![w.iter().zip(t).map(|(w, t)| w * t * t).sum()],
        }
    }

    /// `g` from the image.
    pub fn value(&self, image: &[f64]) -> f64 {
        match &self.operator {
            Operator::Dense(_) => image.iter().map(|x| x * x).sum::<f64>().sqrt(),
            Operator::Diagonal(_) => image[0].max(0.0).sqrt(),
        }
    }

    /// `g(t)`.
    pub fn measure(&self, t: &[f64]) -> f64 {
        self.value(&self.image(t))
    }

    /// The image with source `s` changed from `from` to `to`.
    fn moved(&self, image: &mut [f64], s: usize, from: f64, to: f64) {
        match &self.operator {
            Operator::Dense(a) => {
                for (r, x) in image.iter_mut().enumerate() {
                    *x += a[(r, s)] * (to - from);
                }
            }
            Operator::Diagonal(w) => image[0] += w[s] * (to * to - from * from),
        }
    }

    /// `∂g/∂t_s` at `t` with image `image` and value `g`: `(AᵀA t)_s / g`.
    fn partial(&self, image: &[f64], g: f64, s: usize, t_s: f64) -> f64 {
        if g <= 0.0 {
            return 0.0;
        }
        match &self.operator {
            Operator::Dense(a) => {
                image
                    .iter()
                    .enumerate()
                    .map(|(r, x)| x * a[(r, s)])
                    .sum::<f64>()
                    / g
            }
            Operator::Diagonal(w) => w[s] * t_s / g,
        }
    }

    /// `∂²g/∂t_s²` at `t` with image `image`, value `g` and first partial `partial`:
    /// `((AᵀA)_{ss} − (∂g/∂t_s)²) / g`.
    fn second_partial(&self, g: f64, s: usize, partial: f64) -> f64 {
        if g <= 0.0 {
            return 0.0;
        }
        (self.gram(s, s) - partial * partial) / g
    }

    /// `(AᵀA)_{s s'}`.
    fn gram(&self, s: usize, s2: usize) -> f64 {
        match &self.operator {
            Operator::Dense(a) => a.column(s).dot(&a.column(s2)),
            Operator::Diagonal(w) => {
                if s == s2 {
                    w[s]
                } else {
                    0.0
                }
            }
        }
    }
}

/// `L(t) = Σ_f c_f(t_f) + Σ_b λ_b (g_b(t) − T_b)` over the free sources.
pub(crate) struct Lagrangian<'a> {
    pub vars: &'a [Variable],
    pub blocks: &'a [Block],
}

impl Lagrangian<'_> {
    /// `L(t)` and `∂L/∂t_f`, in the order of the variables.
    pub fn value_and_gradient(&self, t: &[f64]) -> (f64, Vec<f64>) {
        let mut value: f64 = self.vars.iter().map(|v| v.cost.cost(t[v.source])).sum();
        let mut grad: Vec<f64> = self
            .vars
            .iter()
            .map(|v| cost::derivative(&v.cost, t[v.source]))
            .collect();
        for b in self.blocks {
            let image = b.image(t);
            let g = b.value(&image);
            value += b.dual() * (g - b.target());
            for (gv, v) in grad.iter_mut().zip(self.vars) {
                *gv += b.dual() * b.partial(&image, g, v.source, t[v.source]);
            }
        }
        (value, grad)
    }

    /// The lower bound on `min_box L` from the linearisation at `t` (L is convex).
    pub fn bound(&self, t: &[f64], value: f64, grad: &[f64]) -> f64 {
        value
            + self
                .vars
                .iter()
                .zip(grad)
                .map(|(v, g)| {
                    let x = t[v.source];
                    (g * (v.bounds.0 - x)).min(g * (v.bounds.1 - x))
                })
                .sum::<f64>()
    }

    /// One sweep of coordinate-wise minimisation of `L` over the box, in place: along each
    /// coordinate `L` is convex, so its minimiser is the root of the partial derivative, found
    /// by a safeguarded Newton iteration from the current value ([`increasing_root_newton`]).
    pub fn sweep(&self, t: &mut [f64]) {
        let mut images: Vec<Vec<f64>> = self.blocks.iter().map(|b| b.image(t)).collect();
        for v in self.vars {
            let s = v.source;
            let now = t[s];
            // ∂L/∂t_s and ∂²L/∂t_s² at t_s = x.
            let slope = |x: f64| {
                let (mut first, mut second) = (
                    cost::derivative(&v.cost, x),
                    cost::second_derivative(&v.cost, x),
                );
                self.blocks.iter().zip(&images).for_each(|(b, image)| {
                    // A chain's images have 3 entries: copied on the stack, not the
                    // heap, in this innermost loop of the certificate.
                    let (mut stack, mut heap) = ([0.0; 8], Vec::new());
                    let moved: &mut [f64] = if image.len() <= stack.len() {
                        let m = &mut stack[..image.len()];
                        m.copy_from_slice(image);
                        m
                    } else {
                        heap.extend_from_slice(image);
                        &mut heap
                    };
                    b.moved(moved, s, now, x);
                    let g = b.value(moved);
                    let partial = b.partial(moved, g, s, x);
                    first += b.dual() * partial;
                    second += b.dual() * b.second_partial(g, s, partial);
                });
                (first, second)
            };
            let x = increasing_root_newton(v.bounds, now, slope);
            for (b, image) in self.blocks.iter().zip(images.iter_mut()) {
                b.moved(image, s, now, x);
            }
            t[s] = x;
        }
    }

    /// The Newton system of the KKT conditions at `t` over the variables `free` (indices into
    /// `vars`) and the constraints `active` (indices into `blocks`), each multiplier taken as
    /// unknown:
    ///
    /// ```text
    /// [ H  Gᵀ ] [ Δt ]   [ −c'(t)   ]
    /// [ G  0  ] [ λ  ] = [ T − g(t) ]
    /// ```
    ///
    /// with `H = diag(c'') + Σ λ_b ∇²g_b` at the current multipliers and `G` the gradients of
    /// the active constraints. Rows and columns are scaled so that every entry is in cost units
    /// per relative change of a tolerance or of a target.
    pub fn newton_step(
        &self,
        t: &[f64],
        free: &[usize],
        active: &[usize],
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let (nf, na) = (free.len(), active.len());
        let n = nf + na;
        let mut m = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DVector::<f64>::zeros(n);
        let images: Vec<Vec<f64>> = self.blocks.iter().map(|b| b.image(t)).collect();
        let values: Vec<f64> = self
            .blocks
            .iter()
            .zip(&images)
            .map(|(b, i)| b.value(i))
            .collect();
        let grads: Vec<Vec<f64>> = self
            .blocks
            .iter()
            .zip(&images)
            .zip(&values)
            .map(|((b, image), &g)| {
                free.iter()
                    .map(|&f| {
                        let s = self.vars[f].source;
                        b.partial(image, g, s, t[s])
                    })
                    .collect()
            })
            .collect();
        // Unknowns: δ_f = Δt_f / t_f and μ_b = λ_b T_b; stationarity rows times t_f, constraint
        // rows divided by T_b.
        for (i, &f) in free.iter().enumerate() {
            let v = &self.vars[f];
            let x = t[v.source];
            rhs[i] = -cost::derivative(&v.cost, x) * x;
            for (j, &f2) in free.iter().enumerate() {
                let x2 = t[self.vars[f2].source];
                let mut h = if i == j {
                    cost::second_derivative(&v.cost, x)
                } else {
                    0.0
                };
                for (b, block) in self.blocks.iter().enumerate() {
                    let g = values[b];
                    if g > 0.0 {
                        let gram = block.gram(v.source, self.vars[f2].source);
                        h += block.dual() * (gram - grads[b][i] * grads[b][j]) / g;
                    }
                }
                m[(i, j)] = h * x * x2;
            }
            for (k, &b) in active.iter().enumerate() {
                let value = grads[b][i] * x / self.blocks[b].target();
                m[(i, nf + k)] = value;
                m[(nf + k, i)] = value;
            }
        }
        for (k, &b) in active.iter().enumerate() {
            rhs[nf + k] = 1.0 - values[b] / self.blocks[b].target();
        }
        let solution = m.lu().solve(&rhs)?;
        let step = free
            .iter()
            .enumerate()
            .map(|(i, &f)| solution[i] * t[self.vars[f].source])
            .collect();
        let duals = active
            .iter()
            .enumerate()
            .map(|(k, &b)| solution[nf + k] / self.blocks[b].target())
            .collect();
        Some((step, duals))
    }
}
