//! The analytic parameter Jacobian of the tool pose.
//!
//! Each source moves the tool as an elementary motion of one intermediate frame: a twist α or
//! angle θ is a rotation about that frame's x or z axis, a length a or offset d a translation
//! along it, a tool offset a translation along a flange axis. For a rotation about a unit axis `u`
//! through `o` the tool point moves by `u × (p − o)` and turns by `u`; for a translation along `u`
//! it moves by `u`. This is the base-frame reading of the influence-matrix product of eq. (9):
//! `∂T/∂x = ⁰Tᵢ₋₁ · ⁱ⁻¹Tᵢ · T*ₓ · ⁱTₙ`.

use super::source_count;
use crate::kinematics::{Chain, Convention, Frame, JointKind, link_frames_with};
use nalgebra::{Matrix6xX, Vector3};

/// Buffers reused across calls of [`parameter_jacobian_into`], so the Jacobian of many poses
/// allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct JacobianWorkspace {
    frames: Vec<Frame>,
    /// The twists α of the chain last seen, and their sines and cosines: a chain's twists do not
    /// change from pose to pose.
    alphas: Vec<f64>,
    twists: Vec<(f64, f64)>,
    /// The buffers of the frame model's Jacobian, for a [`super::Robot::Frames`].
    pub(crate) frame_model: super::frames::FrameJacobianWorkspace,
}

impl JacobianWorkspace {
    /// An empty workspace; it grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// Makes `twists` the sines and cosines of `chain`'s twists, recomputed only when they are not those of the
    /// chain last seen (compared bit for bit).
    fn refresh_twists(&mut self, chain: &Chain) {
        let same = self.alphas.len() == chain.dof()
            && chain
                .links
                .iter()
                .zip(&self.alphas)
                .all(|(l, a)| l.alpha.to_bits() == a.to_bits());
        if !same {
            self.alphas = chain.links.iter().map(|l| l.alpha).collect();
            self.twists = self.alphas.iter().map(|a| a.sin_cos()).collect();
        }
    }
}

/// The 6 × S Jacobian of the tool pose with respect to every error source, at joint values `q`.
///
/// Rows are `[v; ω]`: the tool-point displacement (m per unit source) and the tool-frame rotation
/// (rad per unit source), both in the base (world) frame. Columns are in source order (see
/// [`crate::error_model`]): the static parameters, then the tool offset, then one joint-resolution
/// column per joint (equal to the column of the parameter that joint drives).
///
/// ```
/// use tolalloc::error_model::parameter_jacobian;
/// use tolalloc::kinematics::{Chain, Convention, Link};
/// // Planar 2R arm, unit links, at q = 0: turning joint 1 moves the tool along +y at 2 m/rad.
/// let chain = Chain::new(Convention::Standard, vec![Link::revolute(0.0, 1.0, 0.0, 0.0); 2]);
/// let j = parameter_jacobian(&chain, &[0.0, 0.0]);
/// assert_eq!(j.ncols(), 13);
/// assert!((j[(1, 3)] - 2.0).abs() < 1e-12); // column theta1, row v_y
/// ```
pub fn parameter_jacobian(chain: &Chain, q: &[f64]) -> Matrix6xX<f64> {
    let mut out = Matrix6xX::zeros(source_count(chain.dof()));
    parameter_jacobian_into(chain, q, &mut JacobianWorkspace::new(), &mut out);
    out
}

/// [`parameter_jacobian`] into a preallocated 6 × S matrix.
///
/// # Panics
/// If `q` or `out` has the wrong size.
pub fn parameter_jacobian_into(
    chain: &Chain,
    q: &[f64],
    ws: &mut JacobianWorkspace,
    out: &mut Matrix6xX<f64>,
) {
    let n = chain.dof();
    assert_eq!(out.ncols(), source_count(n), "one column per source");
    ws.refresh_twists(chain);
    link_frames_with(chain, q, &ws.twists, &mut ws.frames);
    let tool = ws.frames[n];
    let p = tool.p;

    let cols = out.as_mut_slice();
    let rotation = |u: Vector3<f64>, o: Vector3<f64>| {
        let v = u.cross(&(p - o));
        [v.x, v.y, v.z, u.x, u.y, u.z]
    };
    let translation = |u: Vector3<f64>| [u.x, u.y, u.z, 0.0, 0.0, 0.0];
    let mut prev = chain.base;
    for j in 0..n {
        let next = ws.frames[j];
        // (frame, axis) of α and a, then of θ and d.
        let (xf, zf) = match chain.convention {
            // Rx(α) Tx(a) act along x of frame j-1; Rz(θ) Tz(d) along z of frame j.
            Convention::Modified => (prev, next),
            // Rz(θ) Tz(d) act along z of frame j-1; Tx(a) Rx(α) along x of frame j.
            Convention::Standard => (next, prev),
        };
        let x = xf.r.column(0).into_owned();
        let z = zf.r.column(2).into_owned();
        let link_cols = [
            rotation(x, xf.p),
            translation(x),
            translation(z),
            rotation(z, zf.p),
        ];
        cols[24 * j..24 * j + 24].copy_from_slice(link_cols.as_flattened());
        prev = next;
    }
    // Tool offset: translations along the flange axes.
    let flange = prev;
    for axis in 0..3 {
        let c = 4 * n + axis;
        cols[6 * c..6 * c + 6].copy_from_slice(&translation(flange.r.column(axis).into_owned()));
    }
    // Joint resolution: the column of the parameter the joint drives.
    for (j, link) in chain.links.iter().enumerate() {
        let from = match link.joint {
            JointKind::Revolute => 4 * j + 3,
            JointKind::Prismatic => 4 * j + 2,
        };
        let to = 4 * n + 3 + j;
        cols.copy_within(6 * from..6 * from + 6, 6 * to);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error_model::{SourceKind, influence_matrix, sources};
    use crate::kinematics::fk;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Random chains of 1 to 6 links with a pose ([`crate::test_support::dh_chain_and_pose`]).
    fn chain_strategy() -> impl Strategy<Value = (Chain, Vec<f64>)> {
        crate::test_support::dh_chain_and_pose(1..7)
    }

    proptest! {
        /// The Jacobian equals the influence-matrix product of eq. (9), ∂T = ⁰Tᵢ · T*ₓ · ⁱTₙ, read
        /// as a base-frame twist: the two derivations agree column by column.
        #[test]
        fn jacobian_matches_influence_matrix_product((chain, q) in chain_strategy()) {
            let j = parameter_jacobian(&chain, &q);
            let tool = fk(&chain, &q).to_homogeneous();
            let tool_inv = tool.try_inverse().unwrap();
            for (col, source) in sources(&chain).iter().enumerate() {
                let SourceKind::Link { link, param } = source.kind else { continue };
                // ⁰Tᵢ (including link i) and ⁱTₙ·tool.
                let mut upto = chain.base.to_homogeneous();
                for (l, &qk) in chain.links.iter().zip(&q).take(link + 1) {
                    let (th, d) = l.joint_values(qk);
                    upto *= crate::kinematics::link_transform(chain.convention, l.alpha, l.a, th, d).to_homogeneous();
                }
                let dt = upto * influence_matrix(chain.convention, param, &chain.links[link], q[link])
                    * upto.try_inverse().unwrap() * tool;
                // dT · T⁻¹ = [ω̂, v − ω × p]: recover the tool-point velocity and the rotation.
                let s = dt * tool_inv;
                let w = nalgebra::Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]);
                let p = tool.fixed_view::<3, 1>(0, 3).into_owned();
                let v = s.fixed_view::<3, 1>(0, 3).into_owned() + w.cross(&p);
                assert_relative_eq!(j.column(col).fixed_rows::<3>(0).into_owned(), v, epsilon = 1e-10);
                assert_relative_eq!(j.column(col).fixed_rows::<3>(3).into_owned(), w, epsilon = 1e-10);
            }
        }
    }
}
