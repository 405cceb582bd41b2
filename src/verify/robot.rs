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

use crate::kinematics::{Chain, JointKind};

/// `L` values, one per robot evaluated side by side. Element-wise loops over such arrays compile
/// to vector instructions, with no shuffles, which halves the instruction count against a scalar
/// 3-vector formulation whose lanes are x, y, z.
pub(super) type Lanes<const L: usize> = [f64; L];

/// A 3-vector per lane.
type Vec3<const L: usize> = [Lanes<L>; 3];

/// Columns of a rotation matrix: `r[k]` is the frame's k-th axis.
pub(super) type Columns = [[f64; 3]; 3];

/// A rotation (as columns) and a position: the tool pose relative to the base frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct ToolPose {
    pub r: Columns,
    pub p: [f64; 3],
}

/// What one link of `L` robots contributes, independent of the pose.
#[derive(Clone, Copy, Debug)]
pub(super) struct RobotLink<const L: usize> {
    sa: Lanes<L>,
    ca: Lanes<L>,
    a: Lanes<L>,
    /// sin and cos of the angle error δθ.
    sdt: Lanes<L>,
    cdt: Lanes<L>,
    /// Offset error δd.
    dd: Lanes<L>,
}

impl<const L: usize> Default for RobotLink<L> {
    fn default() -> Self {
        RobotLink {
            sa: [0.0; L],
            ca: [1.0; L],
            a: [0.0; L],
            sdt: [0.0; L],
            cdt: [1.0; L],
            dd: [0.0; L],
        }
    }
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

/// Fills lane `lane` of `links` and `tool` with the robot built with source errors `delta`
/// (source order).
pub(super) fn robot_links<const L: usize>(
    chain: &Chain,
    delta: &[f64],
    lane: usize,
    links: &mut [RobotLink<L>],
    tool: &mut Vec3<L>,
) {
    let n = chain.dof();
    for (j, (link, slot)) in chain.links.iter().zip(links.iter_mut()).enumerate() {
        let resolution = delta[4 * n + 3 + j];
        let (dt, dd) = match link.joint {
            JointKind::Revolute => (delta[4 * j + 3] + resolution, delta[4 * j + 2]),
            JointKind::Prismatic => (delta[4 * j + 3], delta[4 * j + 2] + resolution),
        };
        let (sa, ca) = (link.alpha + delta[4 * j]).sin_cos();
        let (sdt, cdt) = dt.sin_cos();
        slot.sa[lane] = sa;
        slot.ca[lane] = ca;
        slot.a[lane] = link.a + delta[4 * j + 1];
        slot.sdt[lane] = sdt;
        slot.cdt[lane] = cdt;
        slot.dd[lane] = dd;
    }
    for (axis, t) in tool.iter_mut().enumerate() {
        t[lane] = chain.tool.p[axis] + delta[4 * n + axis];
    }
}

/// `x·u + y·v` per lane.
#[inline(always)]
fn comb<const L: usize>(x: Lanes<L>, u: Vec3<L>, y: Lanes<L>, v: Vec3<L>) -> Vec3<L> {
    // Plain loops: `array::from_fn` here did not vectorise.
    let mut out = [[0.0; L]; 3];
    for i in 0..3 {
        for l in 0..L {
            out[i][l] = x[l] * u[i][l] + y[l] * v[i][l];
        }
    }
    out
}

/// `p += s·u` per lane.
#[inline(always)]
fn add_scaled<const L: usize>(p: &mut Vec3<L>, s: Lanes<L>, u: Vec3<L>) {
    for i in 0..3 {
        for l in 0..L {
            p[i][l] += s[l] * u[i][l];
        }
    }
}

#[inline(always)]
fn neg<const L: usize>(mut x: Lanes<L>) -> Lanes<L> {
    for v in &mut x {
        *v = -*v;
    }
    x
}

/// The tool poses (base frame left out, see the module docs) of `L` robots at one pose: the
/// rotation columns and the position, each per lane.
///
/// `MODIFIED` selects the convention at compile time, so the per-link loop has no branch. The
/// first link starts from the identity, so its product is written out instead of multiplied.
#[inline(always)]
pub(super) fn tool_pose<const MODIFIED: bool, const L: usize>(
    robot: &[RobotLink<L>],
    tool: &Vec3<L>,
    pose: &[PoseLink],
) -> ([Vec3<L>; 3], Vec3<L>) {
    let angle = |l: &RobotLink<L>, n: &PoseLink| -> (Lanes<L>, Lanes<L>, Lanes<L>) {
        let (mut st, mut ct, mut d) = ([0.0; L], [0.0; L], [0.0; L]);
        for k in 0..L {
            st[k] = n.st * l.cdt[k] + n.ct * l.sdt[k];
            ct[k] = n.ct * l.cdt[k] - n.st * l.sdt[k];
            d[k] = n.d + l.dd[k];
        }
        (st, ct, d)
    };
    let zero = [0.0; L];
    let (first, first_pose) = (&robot[0], &pose[0]);
    let (st, ct, d) = angle(first, first_pose);
    let (sa, ca, a) = (first.sa, first.ca, first.a);
    let mul = |x: Lanes<L>, y: Lanes<L>| -> Lanes<L> {
        let mut out = x;
        for k in 0..L {
            out[k] *= y[k];
        }
        out
    };
    let (mut r, mut p): ([Vec3<L>; 3], Vec3<L>) = if MODIFIED {
        // Rx(α) Tx(a) Rz(θ) Tz(d) from the identity.
        (
            [
                [ct, mul(ca, st), mul(sa, st)],
                [neg(st), mul(ca, ct), mul(sa, ct)],
                [zero, neg(sa), ca],
            ],
            [a, neg(mul(sa, d)), mul(ca, d)],
        )
    } else {
        // Rz(θ) Tz(d) Tx(a) Rx(α) from the identity.
        (
            [
                [ct, st, zero],
                [neg(mul(ca, st)), mul(ca, ct), sa],
                [mul(sa, st), neg(mul(sa, ct)), ca],
            ],
            [mul(a, ct), mul(a, st), d],
        )
    };
    for (l, n) in robot.iter().zip(pose).skip(1) {
        let (st, ct, d) = angle(l, n);
        if MODIFIED {
            // Rx(α) · Tx(a) · Rz(θ) · Tz(d)
            let c1 = comb(l.ca, r[1], l.sa, r[2]);
            let c2 = comb(neg(l.sa), r[1], l.ca, r[2]);
            add_scaled(&mut p, l.a, r[0]);
            let c0 = comb(ct, r[0], st, c1);
            let c1 = comb(neg(st), r[0], ct, c1);
            add_scaled(&mut p, d, c2);
            r = [c0, c1, c2];
        } else {
            // Rz(θ) · Tz(d) · Tx(a) · Rx(α)
            add_scaled(&mut p, d, r[2]);
            let c0 = comb(ct, r[0], st, r[1]);
            let c1 = comb(neg(st), r[0], ct, r[1]);
            add_scaled(&mut p, l.a, c0);
            let c2 = comb(neg(l.sa), c1, l.ca, r[2]);
            let c1 = comb(l.ca, c1, l.sa, r[2]);
            r = [c0, c1, c2];
        }
    }
    add_scaled(&mut p, tool[0], r[0]);
    add_scaled(&mut p, tool[1], r[1]);
    add_scaled(&mut p, tool[2], r[2]);
    (r, p)
}

/// Lane `lane` of a lane pose, as a plain pose.
pub(super) fn lane_pose<const L: usize>(pose: &([Vec3<L>; 3], Vec3<L>), lane: usize) -> ToolPose {
    ToolPose {
        r: pose.0.map(|c| c.map(|x| x[lane])),
        p: pose.1.map(|x| x[lane]),
    }
}

/// Position errors (m) and orientation errors (rad) of `L` robots against `nominal`.
///
/// The orientation error is the angle of `M = R_a R_nᵀ = Σₖ aₖ nₖᵀ` (aₖ, nₖ the columns): its skew
/// part is `½ Σₖ nₖ × aₖ` with norm `s = sin(angle)`, and `tr M = Σₖ aₖ·nₖ`, as in
/// [`crate::kinematics::rotation_vector`]. For small angles `angle = asin(s)` is evaluated by its
/// series, which with `s < 10⁻²` is exact to rounding after four terms (the next is
/// `35/1152 · s⁹`) and saves the `atan2` call that would otherwise dominate the error evaluation.
#[inline(always)]
pub(super) fn pose_error<const L: usize>(
    actual: &([Vec3<L>; 3], Vec3<L>),
    nominal: &ToolPose,
) -> (Lanes<L>, Lanes<L>) {
    let (a, ap) = actual;
    let n = &nominal.r;
    let mut position = [0.0; L];
    for l in 0..L {
        let d = [
            ap[0][l] - nominal.p[0],
            ap[1][l] - nominal.p[1],
            ap[2][l] - nominal.p[2],
        ];
        position[l] = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    }
    // sin and cos of the angle, per lane: ½ |Σₖ nₖ × aₖ| and (Σₖ aₖ·nₖ − 1) / 2.
    let mut sin = [0.0; L];
    let mut cos = [0.0; L];
    for l in 0..L {
        let mut w = [0.0; 3];
        let mut tr = 0.0;
        for k in 0..3 {
            let (u, v) = (n[k], [a[k][0][l], a[k][1][l], a[k][2][l]]);
            w[0] += u[1] * v[2] - u[2] * v[1];
            w[1] += u[2] * v[0] - u[0] * v[2];
            w[2] += u[0] * v[1] - u[1] * v[0];
            tr += u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        }
        sin[l] = 0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        cos[l] = 0.5 * (tr - 1.0);
    }
    let orientation = std::array::from_fn(|l| {
        let (s, c) = (sin[l], cos[l]);
        if s < 1e-2 && c > 0.0 {
            let s2 = s * s;
            s * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0))))
        } else {
            s.atan2(c)
        }
    });
    (position, orientation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error_model::{perturb, source_count};
    use crate::kinematics::{Convention, Frame, Link, fk};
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
            // Lane 1 holds the exact robot: lanes must not leak into each other.
            let mut robot = [RobotLink::<2>::default(); 4];
            let mut tool = [[0.0; 2]; 3];
            robot_links(&chain, &delta, 0, &mut robot, &mut tool);
            robot_links(&chain, &vec![0.0; delta.len()], 1, &mut robot, &mut tool);
            let lanes = match convention {
                Convention::Modified => tool_pose::<true, 2>(&robot, &tool, &poses),
                Convention::Standard => tool_pose::<false, 2>(&robot, &tool, &poses),
            };
            for (lane, expected) in [(0, expected), (1, fk(&chain, &q))] {
                let t = lane_pose(&lanes, lane);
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
            let one_lane = (a.r.map(|c| c.map(|x| [x])), a.p.map(|x| [x]));
            let ([pos], [ori]) = pose_error(&one_lane, &n);
            assert_relative_eq!(pos, 5e-5, max_relative = 1e-9);
            let expected = crate::kinematics::rotation_vector(&(ra * rn.transpose())).norm();
            assert_relative_eq!(ori, expected, epsilon = 1e-15, max_relative = 1e-12);
            assert_relative_eq!(ori, angle, epsilon = 1e-15, max_relative = 1e-9);
        }
    }
}
