//! A rigid transform stored as a rotation matrix and a translation.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use std::ops::Mul;

/// A rigid transform `x ↦ r·x + p`: the pose of a frame in its parent frame.
///
/// Kept as a plain 3 × 3 rotation matrix because the kinematics read its columns (the frame's
/// axes) directly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Rotation; its columns are the frame's x, y, z axes in the parent frame.
    pub r: Matrix3<f64>,
    /// Origin of the frame in the parent frame (m).
    pub p: Vector3<f64>,
}

impl Frame {
    /// The identity transform.
    pub fn identity() -> Self {
        Frame {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }

    /// A pure rotation.
    pub fn from_rotation(r: Matrix3<f64>) -> Self {
        Frame {
            r,
            p: Vector3::zeros(),
        }
    }

    /// A pure translation.
    pub fn from_translation(p: Vector3<f64>) -> Self {
        Frame {
            r: Matrix3::identity(),
            p,
        }
    }

    /// Translation `p` then rotation from roll-pitch-yaw angles (rad) about fixed x, y, z axes.
    pub fn from_xyz_rpy(p: Vector3<f64>, rpy: Vector3<f64>) -> Self {
        Frame {
            r: *Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z).matrix(),
            p,
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Self {
        let rt = self.r.transpose();
        Frame {
            r: rt,
            p: -(rt * self.p),
        }
    }

    /// The 4 × 4 homogeneous matrix.
    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.r);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.p);
        m
    }

    /// The rotation vector (axis × angle, rad) of `self.r · other.rᵀ`: the small rotation that
    /// takes `other`'s orientation to `self`'s, in the parent frame.
    pub fn rotation_error(&self, other: &Frame) -> Vector3<f64> {
        rotation_vector(&(self.r * other.r.transpose()))
    }
}

impl Mul for Frame {
    type Output = Frame;

    #[inline]
    fn mul(self, rhs: Frame) -> Frame {
        Frame {
            r: self.r * rhs.r,
            p: self.p + self.r * rhs.p,
        }
    }
}

/// The rotation vector (axis × angle) of a rotation matrix, accurate for small angles.
///
/// The angle comes from `atan2(|skew|, (tr − 1)/2)`, not from `acos` of the trace, which loses
/// half the digits near the identity where tolerance errors live.
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let skew = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = skew.norm();
    let c = (r.trace() - 1.0) * 0.5;
    let angle = s.atan2(c);
    if angle < 3.0 {
        // sin(angle) = s; the factor angle / s tends to 1 at the identity.
        return if s > 0.0 { skew * (angle / s) } else { skew };
    }
    // Near π the skew part vanishes; nalgebra's eigen-based axis is accurate there.
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}
