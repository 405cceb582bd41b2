//! The linearised sensitivity of one case: a pose of a chain, or a requirement of a linear model.

use crate::error_model::{JacobianWorkspace, Robot};
use nalgebra::{DMatrix, Matrix6xX};

/// The linear error model at one case: `δposition = position · δx`, `δorientation = orientation · δx`.
#[derive(Clone, Debug)]
pub struct Case {
    /// Joint values of a chain pose; `None` for a linear case.
    pub q: Option<Vec<f64>>,
    /// Position rows (m × S; 3 rows for a chain, base frame, m per SI unit of each source).
    pub position: DMatrix<f64>,
    /// Orientation rows (3 × S, rad per SI unit, base frame); `None` for a linear case.
    pub orientation: Option<DMatrix<f64>>,
}

/// A change of the parameter Jacobian applied to every pose's rows (the residual Jacobian of a
/// calibration, [`crate::calibration`]). `scratch` is reused from pose to pose.
pub trait JacobianTransform: Send + Sync + std::fmt::Debug {
    /// Replaces `j` (6 × S) by its transform.
    fn apply(&self, j: &mut Matrix6xX<f64>, scratch: &mut Vec<f64>);
}

/// The rows of one chain pose at a time, in buffers reused from pose to pose, so that a pass over
/// many poses allocates nothing per pose.
#[derive(Clone, Debug)]
pub(crate) struct RowBuffer {
    ws: JacobianWorkspace,
    jacobian: Matrix6xX<f64>,
    position: DMatrix<f64>,
    orientation: DMatrix<f64>,
    transform: Option<std::sync::Arc<dyn JacobianTransform>>,
    scratch: Vec<f64>,
}

impl RowBuffer {
    /// Buffers for `robot`.
    pub fn new(robot: &Robot) -> Self {
        let s = robot.source_count();
        RowBuffer {
            ws: JacobianWorkspace::new(),
            jacobian: Matrix6xX::zeros(s),
            position: DMatrix::zeros(3, s),
            orientation: DMatrix::zeros(3, s),
            transform: None,
            scratch: Vec::new(),
        }
    }

    /// The same buffers with `transform` applied to every Jacobian.
    pub fn with_transform(
        mut self,
        transform: Option<std::sync::Arc<dyn JacobianTransform>>,
    ) -> Self {
        self.transform = transform;
        self
    }

    fn compute(&mut self, robot: &Robot, q: &[f64]) {
        robot.parameter_jacobian_into(q, &mut self.ws, &mut self.jacobian);
        if let Some(t) = &self.transform {
            t.apply(&mut self.jacobian, &mut self.scratch);
        }
    }

    /// The parameter Jacobian of `chain` at `q` (6 × S, rows `[v; ω]`).
    pub fn jacobian(&mut self, robot: &Robot, q: &[f64]) -> &Matrix6xX<f64> {
        self.compute(robot, q);
        &self.jacobian
    }

    /// The position and orientation rows (3 × S each) of `chain` at `q`, as [`Case`] holds them.
    pub fn rows(&mut self, robot: &Robot, q: &[f64]) -> (&DMatrix<f64>, &DMatrix<f64>) {
        self.rows_observing(robot, q, |_| {})
    }

    /// [`Self::rows`], with `observe` shown the parameter Jacobian before the transform (what
    /// the calibration's noise term is computed from).
    pub fn rows_observing(
        &mut self,
        robot: &Robot,
        q: &[f64],
        observe: impl FnOnce(&Matrix6xX<f64>),
    ) -> (&DMatrix<f64>, &DMatrix<f64>) {
        robot.parameter_jacobian_into(q, &mut self.ws, &mut self.jacobian);
        observe(&self.jacobian);
        if let Some(t) = &self.transform {
            t.apply(&mut self.jacobian, &mut self.scratch);
        }
        let j = self.jacobian.as_slice();
        let (p, o) = (
            self.position.as_mut_slice(),
            self.orientation.as_mut_slice(),
        );
        // Column-major 6 × S into two column-major 3 × S.
        for c in 0..j.len() / 6 {
            p[3 * c..3 * c + 3].copy_from_slice(&j[6 * c..6 * c + 3]);
            o[3 * c..3 * c + 3].copy_from_slice(&j[6 * c + 3..6 * c + 6]);
        }
        (&self.position, &self.orientation)
    }
}
