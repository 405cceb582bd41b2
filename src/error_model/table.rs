//! The parameter Jacobians of a whole pose set, computed once and kept.
//!
//! An allocation passes over its poses several times (the presolve, every round of constraint
//! generation, the check's linear and nonlinear passes), each needing every pose's Jacobian. A
//! pose set small enough to keep its Jacobians is given them once, in parallel; a larger one has
//! them recomputed on every pass, where they are a few hundred nanoseconds each.

use super::{JacobianWorkspace, Robot};
use nalgebra::Matrix6xX;
use rayon::prelude::*;

/// Poses per parallel work item.
const CHUNK: usize = 256;

/// The 6 × S parameter Jacobians (column-major, rows `[v; ω]`) of every pose of a set.
#[derive(Clone, Debug)]
pub struct JacobianTable {
    /// Values per pose: 6 × S.
    stride: usize,
    data: Vec<f64>,
}

impl JacobianTable {
    /// The bytes a table of `poses` poses of a chain with `sources` sources takes.
    pub fn bytes(poses: usize, sources: usize) -> usize {
        poses
            .saturating_mul(6 * sources)
            .saturating_mul(std::mem::size_of::<f64>())
    }

    /// The Jacobians of `robot` at `count` poses, pose `i` at joint values `q(i)`, computed in
    /// parallel; each is [`Robot::parameter_jacobian_into`]'s, bit for bit.
    pub fn compute<'q>(robot: &Robot, count: usize, q: impl Fn(usize) -> &'q [f64] + Sync) -> Self {
        let sources = robot.source_count();
        let stride = 6 * sources;
        let mut data = vec![0.0; count * stride];
        if stride > 0 {
            data.par_chunks_mut(CHUNK * stride)
                .enumerate()
                .for_each(|(k, chunk)| {
                    let mut ws = JacobianWorkspace::new();
                    let mut j = Matrix6xX::zeros(sources);
                    for (i, out) in chunk.chunks_exact_mut(stride).enumerate() {
                        robot.parameter_jacobian_into(q(k * CHUNK + i), &mut ws, &mut j);
                        out.copy_from_slice(j.as_slice());
                    }
                });
        }
        JacobianTable { stride, data }
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.stride).unwrap_or(0)
    }

    /// True without poses.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The Jacobian of pose `i`, 6 × S column-major.
    pub fn get(&self, i: usize) -> &[f64] {
        &self.data[i * self.stride..(i + 1) * self.stride]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Chain, Convention, Link};

    #[test]
    fn rows_are_the_jacobians_of_their_poses() {
        let links = (0..3)
            .map(|k| Link::revolute(0.3 * k as f64, 0.1 + 0.05 * k as f64, 0.02, 0.0))
            .collect();
        let robot = Robot::Dh(Chain::new(Convention::Modified, links));
        let q: Vec<f64> = (0..15).map(|k| 0.37 * k as f64 - 2.0).collect();
        let table = JacobianTable::compute(&robot, 5, |i| &q[3 * i..3 * i + 3]);
        assert_eq!(table.len(), 5);
        for i in 0..5 {
            let alone = robot.parameter_jacobian(&q[3 * i..3 * i + 3]);
            assert_eq!(table.get(i), alone.as_slice(), "pose {i}");
        }
        assert_eq!(
            JacobianTable::bytes(5, robot.source_count()),
            5 * 6 * 18 * 8
        );
    }
}
