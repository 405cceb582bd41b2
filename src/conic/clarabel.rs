//! The one module that knows the solver: a [`ConicProgram`] to Clarabel's data and back.
//!
//! Clarabel 0.11 solves `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K` with the same cone
//! conventions as [`Cone`]: the exponential cone is `{(x, y, z): y e^{x/y} ≤ z}` and
//! `PowerConeT(α)` is `{(x, y, z): x^α y^{1−α} ≥ |z|}` (its `is_primal_feasible` checks exactly
//! these), second-order cones put the bound first.

use super::{Cone, ConicProgram, ConicSolution, Effort, SolveStatus, SolverSettings};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Solve `program`. An `Err` means the solver refused the data (a bug in the program builder,
/// since [`ConicProgram::check`] passed); every way a solve can end is a [`SolveStatus`].
pub fn solve(program: &ConicProgram, settings: &SolverSettings) -> Result<ConicSolution, String> {
    program.check()?;
    let (n, m) = (program.variables(), program.rows());
    let p = CscMatrix::<f64>::zeros((n, n));
    let a = csc(m, n, &program.a);
    let cones: Vec<SupportedConeT<f64>> = program
        .cones
        .iter()
        .map(|c| match *c {
            Cone::Zero(k) => SupportedConeT::ZeroConeT(k),
            Cone::Nonnegative(k) => SupportedConeT::NonnegativeConeT(k),
            Cone::SecondOrder(k) => SupportedConeT::SecondOrderConeT(k),
            Cone::Exponential => SupportedConeT::ExponentialConeT(),
            Cone::Power(alpha) => SupportedConeT::PowerConeT(alpha),
        })
        .collect();
    let tol = settings.tolerance;
    let solver_settings = DefaultSettings {
        verbose: false,
        max_iter: settings.max_iterations,
        max_step_fraction: settings.step_fraction,
        static_regularization_constant: settings.regularization,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        tol_infeas_abs: tol,
        tol_infeas_rel: tol,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &program.q, &a, &program.b, &cones, solver_settings)
        .map_err(|e| format!("{e:?}"))?;
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => SolveStatus::Solved,
        SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SolveStatus::PrimalInfeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            SolveStatus::DualInfeasible
        }
        other => SolveStatus::Failed(format!("{other:?}")),
    };
    Ok(ConicSolution {
        status,
        x: sol.x.clone(),
        z: sol.z.clone(),
        s: sol.s.clone(),
        effort: Effort {
            iterations: sol.iterations,
            time: sol.solve_time,
        },
    })
}

/// Compressed sparse columns from unique triplets.
fn csc(m: usize, n: usize, triplets: &[(usize, usize, f64)]) -> CscMatrix<f64> {
    let mut t = triplets.to_vec();
    t.sort_unstable_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0usize; n + 1];
    for &(_, c, _) in &t {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let rowval = t.iter().map(|&(r, _, _)| r).collect();
    let nzval = t.iter().map(|&(_, _, v)| v).collect();
    CscMatrix::new(m, n, colptr, rowval, nzval)
}
