//! The linearised sensitivity of one case: a pose of a chain, or a requirement of a linear model.

use crate::error_model::{JacobianWorkspace, parameter_jacobian_into, source_count};
use crate::problem::{Model, Problem};
use nalgebra::{DMatrix, Matrix6xX};

/// The linear error model at one case: `δposition = position · δx`, `δorientation = orientation · δx`.
#[derive(Clone, Debug)]
pub struct Case {
    /// The pose's or requirement's name.
    pub name: String,
    /// Joint values of a chain pose; `None` for a linear case.
    pub q: Option<Vec<f64>>,
    /// Position rows (m × S; 3 rows for a chain, base frame, m per SI unit of each source).
    pub position: DMatrix<f64>,
    /// Orientation rows (3 × S, rad per SI unit, base frame); `None` for a linear case.
    pub orientation: Option<DMatrix<f64>>,
}

/// The case of pose `index` (chain) or requirement `index` (linear model).
///
/// # Panics
/// If `index` is out of range.
pub fn case(problem: &Problem, index: usize, ws: &mut JacobianWorkspace) -> Case {
    match &problem.model {
        Model::Chain { chain, poses } => {
            let pose = &poses[index];
            let mut j = Matrix6xX::zeros(source_count(chain.dof()));
            parameter_jacobian_into(chain, &pose.q, ws, &mut j);
            Case {
                name: pose.name.clone(),
                q: Some(pose.q.clone()),
                position: j.fixed_rows::<3>(0).into_owned().resize_generic(
                    nalgebra::Dyn(3),
                    nalgebra::Dyn(j.ncols()),
                    0.0,
                ),
                orientation: Some(j.fixed_rows::<3>(3).into_owned().resize_generic(
                    nalgebra::Dyn(3),
                    nalgebra::Dyn(j.ncols()),
                    0.0,
                )),
            }
        }
        Model::Linear { cases } => Case {
            name: cases[index].name.clone(),
            q: None,
            position: cases[index].rows.clone(),
            orientation: None,
        },
    }
}

/// Every case of a problem, in order.
pub fn cases(problem: &Problem) -> Vec<Case> {
    let count = match &problem.model {
        Model::Chain { poses, .. } => poses.len(),
        Model::Linear { cases } => cases.len(),
    };
    let mut ws = JacobianWorkspace::new();
    (0..count).map(|i| case(problem, i, &mut ws)).collect()
}
