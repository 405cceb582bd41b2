//! The cost of accuracy: allocations over a range of position targets.

use super::{AllocateError, AllocateOptions, Status, solve};
use crate::problem::Problem;
use serde::Serialize;

/// One allocation of a Pareto sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParetoPoint {
    /// Position target (m).
    pub target: f64,
    /// Optimal total cost; `None` when there is no solution.
    pub total_cost: Option<f64>,
    /// `d cost*/d T` at this target (cost per metre), when solved.
    pub marginal_cost: Option<f64>,
    /// How the allocation ended.
    pub status: Status,
}

/// Allocate at `steps` position targets evenly spaced from `from` to `to` (m, both included);
/// each point is a full allocation (constraint generation included) without the check.
pub fn pareto(
    problem: &Problem,
    options: &AllocateOptions,
    from: f64,
    to: f64,
    steps: usize,
) -> Result<Vec<ParetoPoint>, AllocateError> {
    let bad = |reason| {
        Err(AllocateError::Sweep {
            from,
            to,
            steps,
            reason,
        })
    };
    if steps == 0 {
        return bad("at least one step is needed");
    }
    if !(from > 0.0 && to > 0.0 && from.is_finite() && to.is_finite()) {
        return bad("targets must be positive and finite");
    }
    (0..steps)
        .map(|i| {
            let target = if steps == 1 {
                from
            } else {
                from + (to - from) * i as f64 / (steps - 1) as f64
            };
            let options = AllocateOptions {
                target_position: Some(target),
                ..options.clone()
            };
            let a = solve(problem, &options)?;
            Ok(ParetoPoint {
                target,
                total_cost: a.total_cost,
                marginal_cost: a.marginal_cost,
                status: a.status,
            })
        })
        .collect()
}
