//! Influence matrices `T*ₓ = T⁻¹ · ∂T/∂x` of one link transform (the paper's eqs. 6-8).
//!
//! Derived here from the transform products rather than copied from the paper, whose printed
//! T*_a and T*_α (eq. 8) are swapped: in the modified convention the length a is a translation,
//! so its influence matrix has only a translation column, and the twist α is a rotation, so its
//! matrix has the skew-symmetric block.

use super::DhParam;
use crate::kinematics::{Convention, Link};
use nalgebra::Matrix4;

/// The influence matrix `T*ₓ = T⁻¹ ∂T/∂x` of parameter `param` of `link` at joint value `q`.
///
/// Every influence matrix is a twist in the link's own frame i: a skew-symmetric rotation block
/// and a translation column. θ and d give constant matrices in the modified convention (the
/// paper's observation after eq. 9); α and a depend on θ and d.
///
/// ```
/// use nalgebra::Matrix4;
/// use tolalloc::error_model::{influence_matrix, DhParam};
/// use tolalloc::kinematics::{Convention, Link};
/// let link = Link::revolute(0.0, 0.5, 0.0, 0.0);
/// let t_theta = influence_matrix(Convention::Modified, DhParam::Theta, &link, 0.3);
/// #[rustfmt::skip]
/// let expected = Matrix4::new(0.0, -1.0, 0.0, 0.0,
///                             1.0,  0.0, 0.0, 0.0,
///                             0.0,  0.0, 0.0, 0.0,
///                             0.0,  0.0, 0.0, 0.0);
/// assert_eq!(t_theta, expected); // eq. (6)
/// ```
pub fn influence_matrix(
    convention: Convention,
    param: DhParam,
    link: &Link,
    q: f64,
) -> Matrix4<f64> {
    let (theta, d) = link.joint_values(q);
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = link.alpha.sin_cos();
    let a = link.a;
    // (rotation axis ω, translation v) of the twist in frame i.
    let (w, v) = match (convention, param) {
        // Rz(θ) Tz(d) is last: rotation about z_i through o_i (eq. 6).
        (Convention::Modified, DhParam::Theta) => ([0.0, 0.0, 1.0], [0.0; 3]),
        // Translation along z_i (eq. 7).
        (Convention::Modified, DhParam::D) => ([0.0; 3], [0.0, 0.0, 1.0]),
        // Translation along x_{i-1} = (cos θ, −sin θ, 0) in frame i (the paper prints this as T*_α).
        (Convention::Modified, DhParam::A) => ([0.0; 3], [ct, -st, 0.0]),
        // Rotation about x_{i-1}, which passes through (0, 0, −d) of frame i (printed as T*_a).
        (Convention::Modified, DhParam::Alpha) => ([ct, -st, 0.0], [-d * st, -d * ct, 0.0]),
        // Rx(α) is last: rotation about x_i through o_i.
        (Convention::Standard, DhParam::Alpha) => ([1.0, 0.0, 0.0], [0.0; 3]),
        // Translation along x_i.
        (Convention::Standard, DhParam::A) => ([0.0; 3], [1.0, 0.0, 0.0]),
        // Translation along z_{i-1} = (0, sin α, cos α) in frame i.
        (Convention::Standard, DhParam::D) => ([0.0; 3], [0.0, sa, ca]),
        // Rotation about z_{i-1}, which passes through (−a, 0, 0) of frame i.
        (Convention::Standard, DhParam::Theta) => ([0.0, sa, ca], [0.0, a * ca, -a * sa]),
    };
    twist_matrix(w, v)
}

/// The 4 × 4 matrix of the twist (ω, v): the skew-symmetric `[ω]×` and the column `v`.
#[rustfmt::skip]
fn twist_matrix([wx, wy, wz]: [f64; 3], [vx, vy, vz]: [f64; 3]) -> Matrix4<f64> {
    Matrix4::new(
        0.0, -wz,  wy, vx,
         wz, 0.0, -wx, vy,
        -wy,  wx, 0.0, vz,
        0.0, 0.0, 0.0, 0.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{JointKind, link_transform};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn transform(conv: Convention, link: &Link, q: f64) -> Matrix4<f64> {
        let (theta, d) = link.joint_values(q);
        link_transform(conv, link.alpha, link.a, theta, d).to_homogeneous()
    }

    fn shifted(link: &Link, param: DhParam, h: f64) -> Link {
        let mut l = *link;
        match param {
            DhParam::Alpha => l.alpha += h,
            DhParam::A => l.a += h,
            DhParam::D => l.d += h,
            DhParam::Theta => l.theta += h,
        }
        l
    }

    proptest! {
        /// T⁻¹ · (T(x + h) − T(x − h)) / 2h against the closed form, both conventions, both joints.
        #[test]
        fn influence_matrices_match_central_differences(
            alpha in -3.2..3.2f64, a in -1.0..1.0f64, d in -1.0..1.0f64, theta in -3.2..3.2f64,
            q in -3.0..3.0f64, prismatic: bool, standard: bool,
        ) {
            let conv = if standard { Convention::Standard } else { Convention::Modified };
            let mut link = Link::revolute(alpha, a, d, theta);
            if prismatic { link.joint = JointKind::Prismatic; }
            let t_inv = transform(conv, &link, q).try_inverse().unwrap();
            let h = 1e-6;
            for param in DhParam::ALL {
                let fd = (transform(conv, &shifted(&link, param, h), q)
                    - transform(conv, &shifted(&link, param, -h), q)) / (2.0 * h);
                let numeric = t_inv * fd;
                let analytic = influence_matrix(conv, param, &link, q);
                assert_relative_eq!(analytic, numeric, epsilon = 1e-8);
            }
        }
    }
}
