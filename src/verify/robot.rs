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
//! [`LANES`] robots are evaluated side by side, one per lane of a [`Simd`] value, so every
//! operation above is one vector instruction for all of them. The lane type is explicit rather
//! than left to the auto-vectoriser, which packed the 4 × 3 × 3 arrays of the previous
//! formulation into a mix of scalar operations and shuffles. Every `a·b + c` is one fused
//! multiply-add, which cuts the arithmetic of a link by a third.
//!
//! The base transform is left out: a fixed base rotation `B` turns both the position error and the
//! rotation vector of `R_actual R_nominalᵀ` by `B` without changing their norms, and the base
//! translation cancels. The tool rotation cancels from `R_actual R_nominalᵀ` for the same reason;
//! only the tool offset matters.

use crate::error_model::source_count;
use crate::kinematics::{Chain, Convention, JointKind};
use std::ops::{Add, Mul, Neg, Sub};

/// Robots evaluated side by side.
pub(super) const LANES: usize = 4;

/// One value per robot of a lane group, in memory.
pub(super) type Lanes = [f64; LANES];

/// [`LANES`] values operated on together.
///
/// Every operation is the IEEE operation applied lane by lane, the fused multiply-adds rounded
/// once as IEEE 754 defines them, with no reassociation, so all implementations give the same
/// bits: the processor does not change a report.
///
/// The portable fused multiply-add is `f64::mul_add`, a hardware instruction where the target has
/// one and otherwise a (correct, slower) library call; only x86-64 processors without FMA take
/// that path.
pub(super) trait Simd:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn load(x: &Lanes) -> Self;
    fn store(self) -> Lanes;
    fn sqrt(self) -> Self;
    /// `self · b + c`, rounded once.
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// `self · b − c`, rounded once.
    fn mul_sub(self, b: Self, c: Self) -> Self;
    /// `c − self · b`, rounded once.
    fn neg_mul_add(self, b: Self, c: Self) -> Self;
    /// `if self < hi { self } else { hi }` per lane, so a NaN lane gives `hi`.
    fn min(self, hi: Self) -> Self;
    /// `if self > lo { self } else { lo }` per lane.
    fn max(self, lo: Self) -> Self;
    /// The lanes truncated toward zero, as unsigned integers (zero-extended to `usize` for
    /// free); each must lie in `[0, 2³¹)`.
    fn truncate(self) -> [u32; LANES];
    /// Bit `l` set where lane `l` of `self` is `< other`.
    fn lt(self, other: Self) -> u32;
    /// Bit `l` set where lane `l` of `self` is `≤ other`.
    fn le(self, other: Self) -> u32;
}

/// The plain-array implementation of [`Simd`], for any processor.
#[derive(Clone, Copy, Debug)]
pub(super) struct Portable(Lanes);

impl Portable {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Portable(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Portable(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    fn zip3(self, b: Self, c: Self, f: impl Fn(f64, f64, f64) -> f64) -> Self {
        Portable(std::array::from_fn(|l| f(self.0[l], b.0[l], c.0[l])))
    }

    #[inline(always)]
    fn mask(self, o: Self, f: impl Fn(f64, f64) -> bool) -> u32 {
        (0..LANES).fold(0, |m, l| m | (u32::from(f(self.0[l], o.0[l])) << l))
    }
}

impl Add for Portable {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl Sub for Portable {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl Mul for Portable {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
}

impl Neg for Portable {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl Simd for Portable {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn load(x: &Lanes) -> Self {
        Portable(*x)
    }
    #[inline(always)]
    fn store(self) -> Lanes {
        self.0
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, f64::mul_add)
    }
    #[inline(always)]
    fn mul_sub(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, |a, b, c| a.mul_add(b, -c))
    }
    #[inline(always)]
    fn neg_mul_add(self, b: Self, c: Self) -> Self {
        self.zip3(b, c, |a, b, c| (-a).mul_add(b, c))
    }
    #[inline(always)]
    fn min(self, hi: Self) -> Self {
        self.zip(hi, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, lo: Self) -> Self {
        self.zip(lo, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn truncate(self) -> [u32; LANES] {
        self.0.map(|a| a as u32)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u32 {
        self.mask(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> u32 {
        self.mask(o, |a, b| a <= b)
    }
}

/// [`Simd`] in one 256-bit AVX register, with FMA instructions.
#[cfg(target_arch = "x86_64")]
pub(super) mod avx {
    use super::{LANES, Lanes, Simd};
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Neg, Sub};

    /// Four lanes in a `ymm` register.
    ///
    /// Values exist only inside functions compiled with
    /// `#[target_feature(enable = "avx,fma")]`,
    /// which are entered after checking the processor (`Simulation::run_chunk`); the methods are
    /// `inline(always)` so that each intrinsic is compiled into such a function. That is the
    /// safety argument of every `unsafe` block below.
    #[derive(Clone, Copy, Debug)]
    pub(in crate::verify) struct Avx(__m256d);

    impl Add for Avx {
        type Output = Self;
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_add_pd(self.0, o.0) })
        }
    }

    impl Sub for Avx {
        type Output = Self;
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
    }

    impl Mul for Avx {
        type Output = Self;
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_mul_pd(self.0, o.0) })
        }
    }

    impl Neg for Avx {
        type Output = Self;
        #[inline(always)]
        fn neg(self) -> Self {
            // Flipping the sign bit is what `-x` does to an f64.
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl Simd for Avx {
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn load(x: &Lanes) -> Self {
            // SAFETY: see the type's docs; `x` is 4 readable f64.
            Avx(unsafe { _mm256_loadu_pd(x.as_ptr()) })
        }
        #[inline(always)]
        fn store(self) -> Lanes {
            let mut out = [0.0; LANES];
            // SAFETY: see the type's docs; `out` is 4 writable f64.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn mul_add(self, b: Self, c: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_fmadd_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn mul_sub(self, b: Self, c: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_fmsub_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn neg_mul_add(self, b: Self, c: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_fnmadd_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn min(self, hi: Self) -> Self {
            // `minpd a, b` is `a < b ? a : b`, NaN included.
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_min_pd(self.0, hi.0) })
        }
        #[inline(always)]
        fn max(self, lo: Self) -> Self {
            // SAFETY: see the type's docs.
            Avx(unsafe { _mm256_max_pd(self.0, lo.0) })
        }
        #[inline(always)]
        fn truncate(self) -> [u32; LANES] {
            let mut out = [0; LANES];
            // SAFETY: see the type's docs; `out` is 16 writable bytes.
            unsafe {
                _mm_storeu_si128(out.as_mut_ptr().cast(), _mm256_cvttpd_epi32(self.0));
            }
            out
        }
        #[inline(always)]
        fn lt(self, o: Self) -> u32 {
            // SAFETY: see the type's docs.
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn le(self, o: Self) -> u32 {
            // SAFETY: see the type's docs.
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) as u32 }
        }
    }
}

/// A 3-vector per lane.
type Vec3<V> = [V; 3];

/// Columns of a rotation matrix: `r[k]` is the frame's k-th axis.
pub(super) type Columns = [[f64; 3]; 3];

/// A rotation (as columns) and a position: the tool pose relative to the base frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct ToolPose {
    pub r: Columns,
    pub p: [f64; 3],
}

/// The tool poses of a lane group: rotation columns `r[k]` and position, each per lane.
#[derive(Clone, Copy, Debug)]
pub(super) struct LanePose<V> {
    pub r: [Vec3<V>; 3],
    pub p: Vec3<V>,
}

/// What one link of [`LANES`] robots contributes, independent of the pose.
#[derive(Clone, Copy, Debug)]
pub(super) struct RobotLink {
    sa: Lanes,
    ca: Lanes,
    a: Lanes,
    /// sin and cos of the angle error δθ.
    sdt: Lanes,
    cdt: Lanes,
    /// Offset error δd.
    dd: Lanes,
}

impl Default for RobotLink {
    fn default() -> Self {
        RobotLink {
            sa: [0.0; LANES],
            ca: [1.0; LANES],
            a: [0.0; LANES],
            sdt: [0.0; LANES],
            cdt: [1.0; LANES],
            dd: [0.0; LANES],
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
pub(super) fn robot_links(
    chain: &Chain,
    delta: &[f64],
    lane: usize,
    links: &mut [RobotLink],
    tool: &mut [Lanes; 3],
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

/// The tool poses (base frame left out, see the module docs) of a lane group at one pose.
///
/// `MODIFIED` selects the convention at compile time, so the per-link loop has no branch. The
/// first link starts from the identity, so its product is written out instead of multiplied.
/// Each mix of two columns is computed row by row, which keeps the running pose (12 vectors) and
/// the temporaries within the 16 vector registers.
#[inline(always)]
pub(super) fn tool_pose<const MODIFIED: bool, V: Simd>(
    robot: &[RobotLink],
    tool: &[Lanes; 3],
    pose: &[PoseLink],
) -> LanePose<V> {
    let zero = V::splat(0.0);
    let first = &robot[0];
    let (st, ct, d) = angle::<V>(first, &pose[0]);
    let (sa, ca, a) = (V::load(&first.sa), V::load(&first.ca), V::load(&first.a));
    let (mut r, mut p) = if MODIFIED {
        // Rx(α) Tx(a) Rz(θ) Tz(d) from the identity.
        (
            [
                [ct, ca * st, sa * st],
                [-st, ca * ct, sa * ct],
                [zero, -sa, ca],
            ],
            [a, -(sa * d), ca * d],
        )
    } else {
        // Rz(θ) Tz(d) Tx(a) Rx(α) from the identity.
        (
            [
                [ct, st, zero],
                [-(ca * st), ca * ct, sa],
                [sa * st, -(sa * ct), ca],
            ],
            [a * ct, a * st, d],
        )
    };
    for (l, n) in robot[1..].iter().zip(&pose[1..]) {
        let (st, ct, d) = angle::<V>(l, n);
        let (sa, ca, a) = (V::load(&l.sa), V::load(&l.ca), V::load(&l.a));
        for i in 0..3 {
            if MODIFIED {
                // Rx(α) · Tx(a) · Rz(θ) · Tz(d): x' = x, y' = cα y + sα z, z' = cα z − sα y,
                // then x'' = cθ x' + sθ y', y'' = cθ y' − sθ x'.
                let (x, y, z) = (r[0][i], r[1][i], r[2][i]);
                let y1 = ca.mul_add(y, sa * z);
                let z1 = ca.mul_sub(z, sa * y);
                p[i] = a.mul_add(x, p[i]);
                r[0][i] = ct.mul_add(x, st * y1);
                r[1][i] = ct.mul_sub(y1, st * x);
                r[2][i] = z1;
                p[i] = d.mul_add(z1, p[i]);
            } else {
                // Rz(θ) · Tz(d) · Tx(a) · Rx(α): the same mixes in the opposite order.
                let (x, y, z) = (r[0][i], r[1][i], r[2][i]);
                p[i] = d.mul_add(z, p[i]);
                let x1 = ct.mul_add(x, st * y);
                let y1 = ct.mul_sub(y, st * x);
                p[i] = a.mul_add(x1, p[i]);
                r[0][i] = x1;
                r[1][i] = ca.mul_add(y1, sa * z);
                r[2][i] = ca.mul_sub(z, sa * y1);
            }
        }
    }
    let t = [V::load(&tool[0]), V::load(&tool[1]), V::load(&tool[2])];
    for i in 0..3 {
        p[i] = t[0].mul_add(r[0][i], p[i]);
        p[i] = t[1].mul_add(r[1][i], p[i]);
        p[i] = t[2].mul_add(r[2][i], p[i]);
    }
    LanePose { r, p }
}

/// sin and cos of `θ + q + δθ` by angle addition, and `d + δd`.
///
/// Here and below, no closures or `array::map`: they are not inlined into the AVX build, whose
/// intrinsics would then become calls.
#[inline(always)]
fn angle<V: Simd>(l: &RobotLink, n: &PoseLink) -> (V, V, V) {
    let (sdt, cdt) = (V::load(&l.sdt), V::load(&l.cdt));
    let (nst, nct) = (V::splat(n.st), V::splat(n.ct));
    (
        nst.mul_add(cdt, nct * sdt),
        nct.mul_sub(cdt, nst * sdt),
        V::splat(n.d) + V::load(&l.dd),
    )
}

/// The exact robot's tool pose at every pose of `pose_links` (laid out as [`pose_links`] makes
/// them).
#[inline(always)]
pub(super) fn nominal_poses<V: Simd>(chain: &Chain, pose_links: &[PoseLink]) -> Vec<ToolPose> {
    let n = chain.dof();
    let mut exact = vec![RobotLink::default(); n];
    let mut tool = [[0.0; LANES]; 3];
    robot_links(chain, &vec![0.0; source_count(n)], 0, &mut exact, &mut tool);
    let mut out = Vec::with_capacity(pose_links.len() / n.max(1));
    for pl in pose_links.chunks_exact(n) {
        let pose: LanePose<V> = match chain.convention {
            Convention::Modified => tool_pose::<true, V>(&exact, &tool, pl),
            Convention::Standard => tool_pose::<false, V>(&exact, &tool, pl),
        };
        out.push(lane_pose(&pose, 0));
    }
    out
}

/// Lane `lane` of a lane pose, as a plain pose.
pub(super) fn lane_pose<V: Simd>(pose: &LanePose<V>, lane: usize) -> ToolPose {
    ToolPose {
        r: pose.r.map(|c| c.map(|x| x.store()[lane])),
        p: pose.p.map(|x| x.store()[lane]),
    }
}

/// Position errors (m) and orientation errors (rad) of a lane group against `nominal`.
///
/// The orientation error is the angle of `M = R_a R_nᵀ = Σₖ aₖ nₖᵀ` (aₖ, nₖ the columns): its skew
/// part is `½ Σₖ nₖ × aₖ` with norm `s = sin(angle)`, and `tr M = Σₖ aₖ·nₖ`, as in
/// [`crate::kinematics::rotation_vector`]. For small angles `angle = asin(s)` is evaluated by its
/// series, which with `s < 10⁻²` is exact to rounding after four terms (the next is
/// `35/1152 · s⁹`) and saves the `atan2` call that would otherwise dominate the error evaluation;
/// only lanes outside that range call `atan2`.
#[inline(always)]
pub(super) fn pose_error<V: Simd>(actual: &LanePose<V>, nominal: &ToolPose) -> (V, V) {
    let (a, n) = (&actual.r, &nominal.r);
    let d = [
        actual.p[0] - V::splat(nominal.p[0]),
        actual.p[1] - V::splat(nominal.p[1]),
        actual.p[2] - V::splat(nominal.p[2]),
    ];
    let position = d[2].mul_add(d[2], d[1].mul_add(d[1], d[0] * d[0])).sqrt();
    // sin and cos of the angle: ½ |Σₖ nₖ × aₖ| and (Σₖ aₖ·nₖ − 1) / 2, each sum of products one
    // chain of fused multiply-adds. The cross products are taken with `eₖ = aₖ − nₖ`, the same
    // thing since nₖ × nₖ = 0: their terms are small, so the sum has no rounding floor, and an
    // exact robot's error is exactly zero.
    let mut w = [V::splat(0.0); 3];
    let mut tr = V::splat(0.0);
    for k in 0..3 {
        let u = [V::splat(n[k][0]), V::splat(n[k][1]), V::splat(n[k][2])];
        let v = a[k];
        let e = [v[0] - u[0], v[1] - u[1], v[2] - u[2]];
        w[0] = u[2].neg_mul_add(e[1], u[1].mul_add(e[2], w[0]));
        w[1] = u[0].neg_mul_add(e[2], u[2].mul_add(e[0], w[1]));
        w[2] = u[1].neg_mul_add(e[0], u[0].mul_add(e[1], w[2]));
        tr = u[2].mul_add(v[2], u[1].mul_add(v[1], u[0].mul_add(v[0], tr)));
    }
    let half = V::splat(0.5);
    let sin = half * w[2].mul_add(w[2], w[1].mul_add(w[1], w[0] * w[0])).sqrt();
    let cos = half * (tr - V::splat(1.0));
    let s2 = sin * sin;
    let poly = s2.mul_add(V::splat(5.0 / 112.0), V::splat(3.0 / 40.0));
    let poly = s2.mul_add(poly, V::splat(1.0 / 6.0));
    let series = sin * s2.mul_add(poly, V::splat(1.0));
    let small = sin.lt(V::splat(1e-2)) & V::splat(0.0).lt(cos);
    if small == (1 << LANES) - 1 {
        return (position, series);
    }
    let (s, c, mut out) = (sin.store(), cos.store(), series.store());
    for l in 0..LANES {
        if small & (1 << l) == 0 {
            out[l] = s[l].atan2(c[l]);
        }
    }
    (position, V::load(&out))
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
            // Lane 1 holds the exact robot and lane 2 the perturbed one again: lanes must not
            // leak into each other.
            let mut robot = [RobotLink::default(); 4];
            let mut tool = [[0.0; LANES]; 3];
            robot_links(&chain, &delta, 0, &mut robot, &mut tool);
            robot_links(&chain, &vec![0.0; delta.len()], 1, &mut robot, &mut tool);
            robot_links(&chain, &delta, 2, &mut robot, &mut tool);
            let lanes: LanePose<Portable> = match convention {
                Convention::Modified => tool_pose::<true, _>(&robot, &tool, &poses),
                Convention::Standard => tool_pose::<false, _>(&robot, &tool, &poses),
            };
            for (lane, expected) in [(0, expected), (1, fk(&chain, &q)), (2, expected)] {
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
    /// [`crate::kinematics::rotation_vector`], for angles on both sides of the series branch,
    /// alone in a group or mixed with the other branch.
    #[test]
    fn pose_error_matches_rotation_vector() {
        let base = *nalgebra::Rotation3::from_euler_angles(0.3, -1.0, 2.0).matrix();
        let cols = |m: Matrix3<f64>| [0, 1, 2].map(|k| [m[(0, k)], m[(1, k)], m[(2, k)]]);
        let nominal = ToolPose {
            r: cols(base),
            p: [0.1, 0.2, 0.3],
        };
        let angles = [0.0, 1e-9, 1e-5, 9e-3, 1.1e-2, 0.3, 2.0];
        let rotated = |angle: f64| {
            let axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
            *nalgebra::Rotation3::from_axis_angle(&axis, angle).matrix() * base
        };
        for (i, &angle) in angles.iter().enumerate() {
            // The angle under test in lane 0, its neighbours in the others.
            let group: [f64; LANES] = std::array::from_fn(|l| angles[(i + l) % angles.len()]);
            let r = group.map(rotated);
            let actual = LanePose {
                r: std::array::from_fn(|k| {
                    std::array::from_fn(|row| Portable(r.map(|m| m[(row, k)])))
                }),
                p: [0.1, 0.2 + 3e-5, 0.3 - 4e-5].map(Portable::splat),
            };
            let (pos, ori) = pose_error(&actual, &nominal);
            assert_relative_eq!(pos.0[0], 5e-5, max_relative = 1e-9);
            let expected = crate::kinematics::rotation_vector(&(r[0] * base.transpose())).norm();
            assert_relative_eq!(ori.0[0], expected, epsilon = 1e-15, max_relative = 1e-12);
            assert_relative_eq!(ori.0[0], angle, epsilon = 1e-15, max_relative = 1e-9);
        }
    }

    /// The AVX lanes give the same bits as the portable ones, operation by operation.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_operations_match_portable() {
        if !(std::arch::is_x86_feature_detected!("avx")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return;
        }
        #[target_feature(enable = "avx,fma")]
        fn check() {
            use avx::Avx;
            let (x, y) = (
                [0.3, -1.7, f64::NAN, 1e300],
                [2.0, -1.7, 0.5, f64::INFINITY],
            );
            let (a, b) = (Avx::load(&x), Avx::load(&y));
            let (p, q) = (Portable::load(&x), Portable::load(&y));
            let same = |u: Avx, v: Portable| {
                assert_eq!(u.store().map(f64::to_bits), v.store().map(f64::to_bits))
            };
            same(a + b, p + q);
            same(a - b, p - q);
            same(a * b, p * q);
            same(-a, -p);
            same(a.sqrt(), p.sqrt());
            let (w, r) = ([1.0 + 1e-15, 3.0, -2.5, 0.1], [-1.0, 1e-17, 4.0, -0.3]);
            let (c, s) = (Avx::load(&w), Portable::load(&w));
            let (e, t) = (Avx::load(&r), Portable::load(&r));
            same(c.mul_add(c, e), s.mul_add(s, t));
            same(c.mul_sub(c, e), s.mul_sub(s, t));
            same(c.neg_mul_add(c, e), s.neg_mul_add(s, t));
            same(a.min(b), p.min(q));
            same(b.min(a), q.min(p));
            same(a.max(b), p.max(q));
            assert_eq!(a.lt(b), p.lt(q));
            assert_eq!(a.le(b), p.le(q));
            let z = [0.0, 0.99, 7.5, 2e9];
            assert_eq!(Avx::load(&z).truncate(), Portable::load(&z).truncate());
        }
        // SAFETY: AVX support checked above.
        unsafe { check() }
    }
}
