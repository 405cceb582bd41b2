//! The nonlinear forward kinematics of one as-built robot, specialised for Monte Carlo.
//!
//! [`crate::kinematics::fk`] builds every link transform from scratch. Here the work that does not
//! change is hoisted out of the sample loop:
//!
//! * per pose (shared by every robot): sin and cos of the nominal joint angle `θ + q`, and the
//!   nominal offset `d` (plus `q` for a prismatic joint);
//! * per robot (shared by every pose): sin and cos of the perturbed twist `α + δα`, sin and cos of
//!   the angle error `δθ` (the zero-offset error plus a revolute joint's resolution error), the
//!   perturbed length and the offset error;
//! * per (robot, pose): `sin(θ + q + δθ) = sin(θ + q) cos δθ + cos(θ + q) sin δθ` and its cosine
//!   partner, then each elementary factor of the link product applied to the columns of the running
//!   rotation (a rotation about x or z mixes two columns, a translation adds one column), which is
//!   cheaper than forming the 3 × 3 link matrix and multiplying.
//!
//! The base transform is left out: a fixed base rotation `B` turns both the position error and the
//! rotation vector of `R_actual R_nominalᵀ` by `B` without changing their norms, and the base
//! translation cancels. The tool rotation cancels from `R_actual R_nominalᵀ` for the same reason;
//! only the tool offset matters.

use crate::kinematics::{Chain, Convention, JointKind};

/// Columns of a rotation matrix: `r[k]` is the frame's k-th axis.
pub(super) type Columns = [[f64; 3]; 3];

/// A rotation (as columns) and a position: the tool pose relative to the base frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct ToolPose {
    pub r: Columns,
    pub p: [f64; 3],
}

/// What one link of one robot contributes, independent of the pose.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RobotLink {
    sa: f64,
    ca: f64,
    a: f64,
    /// sin and cos of the angle error δθ.
    sdt: f64,
    cdt: f64,
    /// Offset error δd.
    dd: f64,
}

/// What one link contributes at one pose, for the nominal robot.
#[derive(Clone, Copy, Debug)]
pub(super) struct PoseLink {
    st: f64,
    ct: f64,
    d: f64,
}

/// The nominal per-link data of every pose, laid out pose after pose.
pub(super) fn pose_links(chain: &Chain, poses: &[&[f64]]) -> Vec<PoseLink> {
    let mut out = Vec::with_capacity(poses.len() * chain.dof());
    for q in poses {
        for (link, &qi) in chain.links.iter().zip(q.iter()) {
            let (theta, d) = link.joint_values(qi);
            let (st, ct) = theta.sin_cos();
            out.push(PoseLink { st, ct, d });
        }
    }
    out
}

/// The per-link data of the robot built with source errors `delta` (source order), and its tool
/// offset.
pub(super) fn robot_links(chain: &Chain, delta: &[f64], out: &mut [RobotLink]) -> [f64; 3] {
    let n = chain.dof();
    for (j, (link, slot)) in chain.links.iter().zip(out.iter_mut()).enumerate() {
        let resolution = delta[4 * n + 3 + j];
        let (dt, dd) = match link.joint {
            JointKind::Revolute => (delta[4 * j + 3] + resolution, delta[4 * j + 2]),
            JointKind::Prismatic => (delta[4 * j + 3], delta[4 * j + 2] + resolution),
        };
        let (sa, ca) = (link.alpha + delta[4 * j]).sin_cos();
        let (sdt, cdt) = dt.sin_cos();
        *slot = RobotLink {
            sa,
            ca,
            a: link.a + delta[4 * j + 1],
            sdt,
            cdt,
            dd,
        };
    }
    let t = chain.tool.p;
    [
        t.x + delta[4 * n],
        t.y + delta[4 * n + 1],
        t.z + delta[4 * n + 2],
    ]
}

#[inline(always)]
fn comb(x: f64, u: [f64; 3], y: f64, v: [f64; 3]) -> [f64; 3] {
    [
        x * u[0] + y * v[0],
        x * u[1] + y * v[1],
        x * u[2] + y * v[2],
    ]
}

#[inline(always)]
fn add_scaled(p: &mut [f64; 3], s: f64, u: [f64; 3]) {
    p[0] += s * u[0];
    p[1] += s * u[1];
    p[2] += s * u[2];
}

/// The tool pose (base frame left out, see the module docs) of one robot at one pose.
#[inline]
pub(super) fn tool_pose(
    convention: Convention,
    robot: &[RobotLink],
    tool: [f64; 3],
    pose: &[PoseLink],
) -> ToolPose {
    let mut r: Columns = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut p = [0.0; 3];
    for (l, n) in robot.iter().zip(pose) {
        let st = n.st * l.cdt + n.ct * l.sdt;
        let ct = n.ct * l.cdt - n.st * l.sdt;
        let d = n.d + l.dd;
        match convention {
            // Rx(α) · Tx(a) · Rz(θ) · Tz(d)
            Convention::Modified => {
                let c1 = comb(l.ca, r[1], l.sa, r[2]);
                let c2 = comb(-l.sa, r[1], l.ca, r[2]);
                add_scaled(&mut p, l.a, r[0]);
                let c0 = comb(ct, r[0], st, c1);
                let c1 = comb(-st, r[0], ct, c1);
                add_scaled(&mut p, d, c2);
                r = [c0, c1, c2];
            }
            // Rz(θ) · Tz(d) · Tx(a) · Rx(α)
            Convention::Standard => {
                add_scaled(&mut p, d, r[2]);
                let c0 = comb(ct, r[0], st, r[1]);
                let c1 = comb(-st, r[0], ct, r[1]);
                add_scaled(&mut p, l.a, c0);
                let c2 = comb(-l.sa, c1, l.ca, r[2]);
                let c1 = comb(l.ca, c1, l.sa, r[2]);
                r = [c0, c1, c2];
            }
        }
    }
    add_scaled(&mut p, tool[0], r[0]);
    add_scaled(&mut p, tool[1], r[1]);
    add_scaled(&mut p, tool[2], r[2]);
    ToolPose { r, p }
}

#[inline(always)]
fn cross(u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ]
}

#[inline(always)]
fn dot(u: [f64; 3], v: [f64; 3]) -> f64 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

/// Position error (m) and orientation error (rad) of `actual` against `nominal`.
///
/// The orientation error is the angle of `M = R_a R_nᵀ = Σₖ aₖ nₖᵀ` (aₖ, nₖ the columns): its skew
/// part is `½ Σₖ nₖ × aₖ` with norm `s = sin(angle)`, and `tr M = Σₖ aₖ·nₖ`, as in
/// [`crate::kinematics::rotation_vector`]. For small angles `angle = asin(s)` is evaluated by its
/// series, which with `s < 10⁻²` is exact to rounding after four terms (the next is
/// `35/1152 · s⁹`) and saves the `atan2` call that would otherwise dominate the error evaluation.
#[inline]
pub(super) fn pose_error(actual: &ToolPose, nominal: &ToolPose) -> (f64, f64) {
    let dp = [
        actual.p[0] - nominal.p[0],
        actual.p[1] - nominal.p[1],
        actual.p[2] - nominal.p[2],
    ];
    let position = dot(dp, dp).sqrt();
    let (a, n) = (&actual.r, &nominal.r);
    let w0 = cross(n[0], a[0]);
    let w1 = cross(n[1], a[1]);
    let w2 = cross(n[2], a[2]);
    let w = [
        0.5 * (w0[0] + w1[0] + w2[0]),
        0.5 * (w0[1] + w1[1] + w2[1]),
        0.5 * (w0[2] + w1[2] + w2[2]),
    ];
    let s = dot(w, w).sqrt();
    let c = 0.5 * (dot(a[0], n[0]) + dot(a[1], n[1]) + dot(a[2], n[2]) - 1.0);
    let orientation = if s < 1e-2 && c > 0.0 {
        let s2 = s * s;
        s * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0))))
    } else {
        s.atan2(c)
    };
    (position, orientation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error_model::{perturb, source_count};
    use crate::kinematics::{Frame, Link, fk};
    use approx::assert_relative_eq;
    use nalgebra::{Matrix3, Vector3};

    fn mixed_chain(convention: Convention) -> Chain {
        let mut chain = Chain::new(
            convention,
            vec![
                Link::revolute(0.3, 0.1, 0.2, 0.4),
                Link::prismatic(-1.2, 0.3, 0.05, -0.7),
                Link::revolute(std::f64::consts::FRAC_PI_2, 0.0, 0.4, 0.0),
                Link::revolute(-0.4, 0.25, -0.1, 2.0),
            ],
        );
        chain.base =
            Frame::from_xyz_rpy(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.2, 0.5, -1.0));
        chain.tool =
            Frame::from_xyz_rpy(Vector3::new(0.01, 0.02, 0.15), Vector3::new(0.3, -0.2, 0.1));
        chain
    }

    /// The specialised product equals the crate's forward kinematics of the perturbed chain, once
    /// the base (left out on purpose) is applied: `T_fk = base · T_here · tool_rotation`.
    #[test]
    fn tool_pose_equals_fk_of_the_perturbed_chain() {
        for convention in [Convention::Modified, Convention::Standard] {
            let chain = mixed_chain(convention);
            let q = [0.5, 0.12, -1.1, 0.8];
            let delta: Vec<f64> = (0..source_count(4))
                .map(|i| 1e-3 * ((i as f64 * 1.7).sin()))
                .collect();
            let (pc, pq) = perturb(&chain, &q, &delta);
            let expected = fk(&pc, &pq);

            let poses = pose_links(&chain, &[&q]);
            let mut robot = [RobotLink::default(); 4];
            let tool = robot_links(&chain, &delta, &mut robot);
            let t = tool_pose(convention, &robot, tool, &poses);
            let r = Matrix3::from_fn(|i, k| t.r[k][i]);
            let got = chain.base
                * Frame {
                    r,
                    p: Vector3::from(t.p),
                }
                * Frame::from_rotation(chain.tool.r);
            assert_relative_eq!(got.r, expected.r, epsilon = 1e-13);
            assert_relative_eq!(got.p, expected.p, epsilon = 1e-13);
        }
    }

    /// The errors equal the norms of the position difference and of
    /// [`crate::kinematics::rotation_vector`], for angles on both sides of the series branch.
    #[test]
    fn pose_error_matches_rotation_vector() {
        let nominal = ToolPose {
            r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            p: [0.1, 0.2, 0.3],
        };
        let base = *nalgebra::Rotation3::from_euler_angles(0.3, -1.0, 2.0).matrix();
        for angle in [0.0, 1e-9, 1e-5, 9e-3, 1.1e-2, 0.3, 2.0] {
            let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
            let d =
                *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
                    .matrix();
            let (ra, rn) = (d * base, base);
            let cols = |m: Matrix3<f64>| [0, 1, 2].map(|k| [m[(0, k)], m[(1, k)], m[(2, k)]]);
            let a = ToolPose {
                r: cols(ra),
                p: [0.1, 0.2 + 3e-5, 0.3 - 4e-5],
            };
            let n = ToolPose {
                r: cols(rn),
                ..nominal
            };
            let (pos, ori) = pose_error(&a, &n);
            assert_relative_eq!(pos, 5e-5, max_relative = 1e-9);
            let expected = crate::kinematics::rotation_vector(&(ra * rn.transpose())).norm();
            assert_relative_eq!(ori, expected, epsilon = 1e-15, max_relative = 1e-12);
            assert_relative_eq!(ori, angle, epsilon = 1e-15, max_relative = 1e-9);
        }
    }
}
