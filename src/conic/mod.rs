//! The conic program in the solver's standard form, as plain data.
//!
//! ```text
//! minimise  qᵀx   subject to   A x + s = b,   s ∈ K = K₁ × K₂ × …
//! ```
//!
//! (`P = 0`: every program here is linear in its objective.) This is Clarabel's standard form,
//! but nothing outside the `clarabel` submodule knows the solver: the program can be built,
//! inspected and tested without solving it, and [`solve`] is the one way to solve it.

mod clarabel;

pub use clarabel::solve;

use std::ops::Range;

/// One cone of `K`. Row order inside a cone is the order its slack entries are pushed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cone {
    /// `s = 0` (equalities), of the given dimension.
    Zero(usize),
    /// `s ≥ 0` componentwise, of the given dimension.
    Nonnegative(usize),
    /// `s₀ ≥ ‖(s₁, …, s_{n−1})‖₂`, of dimension `n ≥ 2`.
    SecondOrder(usize),
    /// `{(x, y, z) : y > 0, y·e^{x/y} ≤ z}` (closure), dimension 3.
    Exponential,
    /// `{(x, y, z) : x, y ≥ 0, x^α · y^{1−α} ≥ |z|}` with `0 < α < 1`, dimension 3.
    Power(f64),
}

impl Cone {
    /// Number of slack entries (rows) of the cone.
    pub fn dim(&self) -> usize {
        match *self {
            Cone::Zero(n) | Cone::Nonnegative(n) | Cone::SecondOrder(n) => n,
            Cone::Exponential | Cone::Power(_) => 3,
        }
    }
}

/// One slack entry as an affine expression of the variables: `s = constant + Σ coef · x[var]`.
///
/// Writing slacks this way keeps encodings readable (`s₀ = z + u`); in the standard form it is the
/// row `A = −coef`, `b = constant`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Affine {
    /// The constant part.
    pub constant: f64,
    /// `(variable, coefficient)` pairs; a variable appears at most once.
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    /// The constant `c`.
    pub fn constant(c: f64) -> Self {
        Affine {
            constant: c,
            terms: Vec::new(),
        }
    }

    /// `Σ coef · x[var] + constant`.
    pub fn new(constant: f64, terms: &[(usize, f64)]) -> Self {
        Affine {
            constant,
            terms: terms.to_vec(),
        }
    }
}

/// A conic program `min qᵀx  s.t.  A x + s = b, s ∈ K`, with `A` as (row, column, value) triplets.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConicProgram {
    /// Objective coefficients, one per variable.
    pub q: Vec<f64>,
    /// Nonzeros of `A` as `(row, column, value)`; no (row, column) pair appears twice.
    pub a: Vec<(usize, usize, f64)>,
    /// Right-hand side, one per row.
    pub b: Vec<f64>,
    /// The cones, in row order; their dimensions sum to the number of rows.
    pub cones: Vec<Cone>,
}

impl ConicProgram {
    /// An empty program.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of variables.
    pub fn variables(&self) -> usize {
        self.q.len()
    }

    /// Number of rows of `A` (slack entries).
    pub fn rows(&self) -> usize {
        self.b.len()
    }

    /// Add a variable with objective coefficient `cost`; returns its index.
    pub fn add_variable(&mut self, cost: f64) -> usize {
        self.q.push(cost);
        self.q.len() - 1
    }

    /// Append a cone whose slack entries are `rows` (`rows.len()` must equal `cone.dim()`);
    /// returns the rows it occupies. Adjacent zero or nonnegative cones are merged into one, as a
    /// solver would, so many scalar bounds cost one cone.
    pub fn push_cone(&mut self, cone: Cone, rows: &[Affine]) -> Range<usize> {
        debug_assert_eq!(rows.len(), cone.dim(), "one slack expression per cone row");
        let first = self.b.len();
        for (k, row) in rows.iter().enumerate() {
            for &(var, coef) in &row.terms {
                if coef != 0.0 {
                    self.a.push((first + k, var, -coef));
                }
            }
            self.b.push(row.constant);
        }
        match (self.cones.last_mut(), cone) {
            (Some(Cone::Nonnegative(n)), Cone::Nonnegative(m))
            | (Some(Cone::Zero(n)), Cone::Zero(m)) => *n += m,
            _ => self.cones.push(cone),
        }
        first..self.b.len()
    }

    /// The structural check a solver would make: cone dimensions add up to the rows, every
    /// triplet is inside `A`, no entry is repeated, every number is finite, cone parameters are
    /// valid.
    pub fn check(&self) -> Result<(), String> {
        let cone_rows: usize = self.cones.iter().map(Cone::dim).sum();
        if cone_rows != self.rows() {
            return Err(format!(
                "cones cover {cone_rows} rows, A has {}",
                self.rows()
            ));
        }
        for cone in &self.cones {
            match *cone {
                Cone::SecondOrder(n) if n < 2 => {
                    return Err(format!("second-order cone of dimension {n}"));
                }
                Cone::Power(alpha) if !(alpha > 0.0 && alpha < 1.0) => {
                    return Err(format!("power cone with α = {alpha}"));
                }
                _ => {}
            }
        }
        let mut seen: Vec<(usize, usize)> = self.a.iter().map(|&(r, c, _)| (c, r)).collect();
        seen.sort_unstable();
        if seen.windows(2).any(|w| w[0] == w[1]) {
            return Err("an entry of A is given twice".into());
        }
        for &(r, c, v) in &self.a {
            if r >= self.rows() || c >= self.variables() {
                return Err(format!(
                    "entry ({r}, {c}) outside A ({} × {})",
                    self.rows(),
                    self.variables()
                ));
            }
            if !v.is_finite() {
                return Err(format!("A[{r}, {c}] = {v}"));
            }
        }
        if let Some(v) = self.b.iter().chain(&self.q).find(|v| !v.is_finite()) {
            return Err(format!("non-finite coefficient {v} in b or q"));
        }
        Ok(())
    }

    /// The slack `b − A x` of every row at `x` (for tests and diagnostics).
    pub fn slack(&self, x: &[f64]) -> Vec<f64> {
        let mut s = self.b.clone();
        for &(r, c, v) in &self.a {
            s[r] -= v * x[c];
        }
        s
    }
}

/// How a solver ended.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveStatus {
    /// Optimal to the requested tolerances.
    Solved,
    /// Optimal to reduced tolerances only.
    AlmostSolved,
    /// The constraints have no solution (a certificate was found).
    PrimalInfeasible,
    /// The objective is unbounded below.
    DualInfeasible,
    /// Anything else (iteration or time limit, numerical error), with the solver's name for it.
    Failed(String),
}

/// A solver's answer in standard-form terms.
#[derive(Clone, Debug)]
pub struct ConicSolution {
    /// How it ended.
    pub status: SolveStatus,
    /// Primal variables.
    pub x: Vec<f64>,
    /// Dual variables, one per row, in the dual cone: `q + Aᵀz = 0` at optimality, so the
    /// derivative of the optimal objective with respect to `b[i]` is `−z[i]`.
    pub z: Vec<f64>,
    /// Slacks, one per row.
    pub s: Vec<f64>,
    /// What the solve took.
    pub effort: Effort,
}

/// What solves took: interior-point iterations and solver time (s), summed over solves with
/// `+=`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Effort {
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the solver (s).
    pub time: f64,
}

impl std::ops::AddAssign for Effort {
    fn add_assign(&mut self, other: Effort) {
        self.iterations += other.iterations;
        self.time += other.time;
    }
}

/// Solver settings that do not depend on the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// Relative and absolute gap and feasibility tolerance.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: u32,
    /// Largest fraction of the step to the cone boundary an interior-point iteration takes.
    pub step_fraction: f64,
    /// Static regularisation of the KKT systems.
    pub regularization: f64,
}

impl SolverSettings {
    /// Shorter steps and a lighter regularisation, more so at each `level` (1, 2, ...): slower,
    /// but more accurate on programs whose variables span many decades of cost, where the
    /// default regularisation biases the solution. Used to retry a solve that failed or could
    /// not be certified.
    pub fn careful(self, level: usize) -> Self {
        if level == 0 {
            return self;
        }
        SolverSettings {
            step_fraction: 0.9,
            regularization: if level % 2 == 1 { 1e-10 } else { 1e-12 },
            ..self
        }
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 1e-8,
            max_iterations: 200,
            step_fraction: 0.99,
            regularization: 1e-8,
        }
    }
}
