//! The forward kinematics of a [`FrameChain`] for several as-built copies of it at once.
//!
//! A joint is `T_j = O_j · Motion(axis_j, q_j)`: its origin `O_j` (a frame) and its motion. Each
//! copy has origins of its own and the nominal axes, so the work splits as in the DH kernel
//! ([`super::dh`]):
//!
//! * per copy (shared by every pose): its origins, with anything that moves a joint by a fixed
//!   amount already folded in ([`FrameLanes`], filled by whoever knows the perturbations); a
//!   motion about a fixed axis commutes with itself, so `O · M(e) · M(q) = O · M(e + q)`;
//! * per pose (shared by every copy): each joint's motion `M(q_j)`, a rotation or a translation
//!   ([`PoseMotion`], [`pose_motions_into`]);
//! * per (copy, pose): the running frame times each origin, then times each motion, `N` copies
//!   side by side, one per lane of a [`Simd`] value, every `a·b + c` one fused multiply-add.
//!
//! As in the DH kernel the base transform is left out (a fixed base rotation turns both the
//! position error and the rotation vector, and the base translation cancels), and so is the tool
//! rotation (it cancels from `R_actual R_nominalᵀ`); the poses compare with
//! [`dh::pose_error`](super::dh::pose_error) and [`dh::pose_deviation`](super::dh::pose_deviation).

use super::Simd;
use super::dh::{Columns, LanePose, LaneTool};
use crate::kinematics::Frame;
use crate::kinematics::frames::{FrameChain, Motion};

/// One joint origin of `N` copies: rotation columns `r[k][i][lane]` and position `p[i][lane]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OriginLanes<const N: usize> {
    pub r: [[[f64; N]; 3]; 3],
    pub p: [[f64; N]; 3],
}

/// `N` as-built copies of a frame chain: an origin per joint (fixed joints included) and the
/// tool offset, each lane by lane.
#[derive(Clone, Debug)]
pub(crate) struct FrameLanes<const N: usize> {
    pub origins: Vec<OriginLanes<N>>,
    pub tool: LaneTool<N>,
}

impl<const N: usize> FrameLanes<N> {
    /// Copies of a chain of `joints` joints, all zero until set.
    pub fn new(joints: usize) -> Self {
        let zero = OriginLanes {
            r: [[[0.0; N]; 3]; 3],
            p: [[0.0; N]; 3],
        };
        FrameLanes {
            origins: vec![zero; joints],
            tool: [[0.0; N]; 3],
        }
    }

    /// Sets origin `j` of lane `lane` to `origin`.
    #[inline]
    pub fn set_origin(&mut self, lane: usize, j: usize, origin: &Frame) {
        let o = &mut self.origins[j];
        for k in 0..3 {
            for i in 0..3 {
                o.r[k][i][lane] = origin.r[(i, k)];
            }
            o.p[k][lane] = origin.p[k];
        }
    }
}

/// What one joint's motion is at one pose, the same for every copy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) enum PoseMotion {
    /// No motion (a fixed joint).
    #[default]
    Fixed,
    /// A rotation, as columns.
    Rotation(Columns),
    /// A translation.
    Translation([f64; 3]),
}

/// Each joint's motion of `chain` at joint values `q` (one per moving joint), into `out` (one
/// per joint, fixed joints included).
pub(crate) fn pose_motions_into(chain: &FrameChain, q: &[f64], out: &mut [PoseMotion]) {
    debug_assert_eq!(q.len(), chain.dof());
    debug_assert_eq!(out.len(), chain.joints.len());
    let mut q = q.iter();
    for (joint, slot) in chain.joints.iter().zip(out) {
        *slot = match joint.motion {
            Motion::Fixed => PoseMotion::Fixed,
            motion => {
                let m = motion.transform(*q.next().expect("one value per moving joint"));
                match motion {
                    Motion::Revolute(_) => PoseMotion::Rotation(
                        [0, 1, 2].map(|k| [m.r[(0, k)], m.r[(1, k)], m.r[(2, k)]]),
                    ),
                    _ => PoseMotion::Translation([m.p.x, m.p.y, m.p.z]),
                }
            }
        };
    }
}

/// A 3-vector per lane.
type Vec3<V> = [V; 3];

/// `R · M` for rotation columns `r` and `m`, per lane: column `c` of the product is
/// `Σₖ r[k] m[c][k]`.
// Index loops over the three columns and rows, as in the DH kernel.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn times<const N: usize, V: Simd<N>>(r: &[Vec3<V>; 3], m: &[Vec3<V>; 3]) -> [Vec3<V>; 3] {
    let zero = V::splat(0.0);
    let mut out = [[zero; 3]; 3];
    for c in 0..3 {
        for i in 0..3 {
            out[c][i] = r[2][i].mul_add(m[c][2], r[1][i].mul_add(m[c][1], r[0][i] * m[c][0]));
        }
    }
    out
}

/// `p + R · v` per lane.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn moved<const N: usize, V: Simd<N>>(p: &Vec3<V>, r: &[Vec3<V>; 3], v: &Vec3<V>) -> Vec3<V> {
    let mut out = *p;
    for i in 0..3 {
        out[i] = r[2][i].mul_add(v[2], r[1][i].mul_add(v[1], r[0][i].mul_add(v[0], p[i])));
    }
    out
}

/// The tool poses (base and tool rotation left out, see the module docs) of the `N` copies
/// `copies` at the pose whose motions are `motions` (one per joint).
#[inline(always)]
pub(crate) fn frame_tool_pose<const N: usize, V: Simd<N>>(
    copies: &FrameLanes<N>,
    motions: &[PoseMotion],
) -> LanePose<V> {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let mut r = [[one, zero, zero], [zero, one, zero], [zero, zero, one]];
    let mut p = [zero; 3];
    for (j, (o, m)) in copies.origins.iter().zip(motions).enumerate() {
        let or = [
            [
                V::load(&o.r[0][0]),
                V::load(&o.r[0][1]),
                V::load(&o.r[0][2]),
            ],
            [
                V::load(&o.r[1][0]),
                V::load(&o.r[1][1]),
                V::load(&o.r[1][2]),
            ],
            [
                V::load(&o.r[2][0]),
                V::load(&o.r[2][1]),
                V::load(&o.r[2][2]),
            ],
        ];
        let op = [V::load(&o.p[0]), V::load(&o.p[1]), V::load(&o.p[2])];
        if j == 0 {
            // From the identity: the first origin itself.
            (r, p) = (or, op);
        } else {
            p = moved(&p, &r, &op);
            r = times(&r, &or);
        }
        match m {
            PoseMotion::Fixed => {}
            PoseMotion::Rotation(c) => {
                let c = [
                    [V::splat(c[0][0]), V::splat(c[0][1]), V::splat(c[0][2])],
                    [V::splat(c[1][0]), V::splat(c[1][1]), V::splat(c[1][2])],
                    [V::splat(c[2][0]), V::splat(c[2][1]), V::splat(c[2][2])],
                ];
                r = times(&r, &c);
            }
            PoseMotion::Translation(t) => {
                p = moved(&p, &r, &[V::splat(t[0]), V::splat(t[1]), V::splat(t[2])]);
            }
        }
    }
    let t = &copies.tool;
    let p = moved(&p, &r, &[V::load(&t[0]), V::load(&t[1]), V::load(&t[2])]);
    LanePose { r, p }
}
