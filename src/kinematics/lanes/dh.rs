//! The forward kinematics of a DH [`Chain`] for several perturbed copies of it at once.
//!
//! [`crate::kinematics::fk`] builds every link transform from scratch. Here the work that does not
//! change is hoisted out:
//!
//! * per pose (shared by every copy): sin and cos of the nominal joint angle `θ + q`, and the
//!   nominal offset `d` (plus `q` for a prismatic joint): [`PoseLink`];
//! * per copy (shared by every pose): sin and cos of the perturbed twist `α + δα`, sin and cos of
//!   the angle error `δθ`, the perturbed length and the offset error: [`LaneLink`], filled by
//!   whoever knows where the perturbations come from;
//! * per (copy, pose): `sin(θ + q + δθ) = sin(θ + q) cos δθ + cos(θ + q) sin δθ` and its cosine
//!   partner, then each elementary factor of the link product applied to the columns of the
//!   running rotation (a rotation about x or z mixes two columns, a translation adds one column),
//!   which is cheaper than forming the 3 × 3 link matrix and multiplying.
//!
//! `N` copies are evaluated side by side, one per lane of a [`Simd`] value, so every operation
//! above is one vector instruction for all of them. Every `a·b + c` is one fused multiply-add.
//!
//! The base transform is left out: a fixed base rotation `B` turns both the position error and the
//! rotation vector of `R_actual R_nominalᵀ` by `B` ([`pose_deviation`] applies it; norms,
//! [`pose_error`], do not need it), and the base translation cancels. The tool rotation cancels
//! from `R_actual R_nominalᵀ` for the same reason; only the tool offset matters.

use super::Simd;
use crate::kinematics::{Chain, Link, joint_values_of, rotation_vector, trig};
use nalgebra::Matrix3;

/// A 3-vector per lane.
type Vec3<V> = [V; 3];

/// Columns of a rotation matrix: `r[k]` is the frame's k-th axis.
pub(crate) type Columns = [[f64; 3]; 3];

/// The tool offset of `N` copies: `tool[axis][lane]`, in flange axes.
pub(crate) type LaneTool<const N: usize> = [[f64; N]; 3];

/// A rotation (as columns) and a position: the tool pose relative to frame 0 (base left out).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ToolPose {
    pub r: Columns,
    pub p: [f64; 3],
}

/// The tool poses of `N` copies: rotation columns `r[k]` and position, each per lane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LanePose<V> {
    pub r: [Vec3<V>; 3],
    pub p: Vec3<V>,
}

/// What one link of `N` copies contributes, independent of the pose.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LaneLink<const N: usize> {
    /// sin and cos of the perturbed twist α + δα.
    pub sa: [f64; N],
    pub ca: [f64; N],
    /// The perturbed length a + δa.
    pub a: [f64; N],
    /// sin and cos of the angle error δθ (zero offset and, for a revolute joint, resolution).
    pub sdt: [f64; N],
    pub cdt: [f64; N],
    /// The offset error δd (and, for a prismatic joint, its resolution).
    pub dd: [f64; N],
}

impl<const N: usize> Default for LaneLink<N> {
    /// A link with zero twist and length and no error: a placeholder until filled.
    fn default() -> Self {
        LaneLink {
            sa: [0.0; N],
            ca: [1.0; N],
            a: [0.0; N],
            sdt: [0.0; N],
            cdt: [1.0; N],
            dd: [0.0; N],
        }
    }
}

impl<const N: usize> LaneLink<N> {
    /// Sets lane `lane` to `link` perturbed by twist sine and cosine `(sa, ca)`, length error
    /// `da`, angle error sine and cosine `(sdt, cdt)` and offset error `dd`.
    #[inline]
    pub fn set(
        &mut self,
        lane: usize,
        link: &Link,
        (sa, ca): (f64, f64),
        da: f64,
        dt: (f64, f64),
        dd: f64,
    ) {
        self.sa[lane] = sa;
        self.ca[lane] = ca;
        self.a[lane] = link.a + da;
        self.sdt[lane] = dt.0;
        self.cdt[lane] = dt.1;
        self.dd[lane] = dd;
    }
}

/// What one link contributes at one pose, for the nominal chain.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PoseLink {
    st: f64,
    ct: f64,
    d: f64,
}

/// The nominal per-link data of `chain` at joint values `q`, into `out` (one per link).
///
/// The joint angles' sines and cosines are computed several at a time ([`trig::batch`]).
#[inline(always)]
pub(crate) fn pose_links_into(chain: &Chain, q: &[f64], out: &mut [PoseLink]) {
    debug_assert_eq!(q.len(), chain.dof());
    let pieces = chain.links.chunks(trig::BATCH).zip(q.chunks(trig::BATCH));
    for ((links, q), out) in pieces.zip(out.chunks_mut(trig::BATCH)) {
        let (angles, offsets) = joint_values_of(links, q);
        let mut sc = [(0.0, 1.0); trig::BATCH];
        trig::batch(&angles, &mut sc);
        for (slot, (&(st, ct), &d)) in out.iter_mut().zip(sc.iter().zip(&offsets)) {
            *slot = PoseLink { st, ct, d };
        }
    }
}

/// One link of `N` copies as lane values: a [`LaneLink`] loaded, or made by a [`Copies`] from
/// its own data.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LinkLanes<V> {
    pub sa: V,
    pub ca: V,
    pub a: V,
    pub sdt: V,
    pub cdt: V,
    pub dd: V,
}

/// The `N` copies [`tool_pose_of`] evaluates: each link's lane values and the tool offset.
/// Implementations are `#[inline(always)]`, for the reason given at [`angle`].
pub(crate) trait Copies<const N: usize, V: Simd<N>> {
    /// Link `j`.
    fn link(&self, j: usize) -> LinkLanes<V>;
    /// The tool offset per axis, in flange axes.
    fn tool(&self) -> [V; 3];
}

/// Copies stored lane by lane: a [`LaneLink`] per link and a [`LaneTool`].
struct Stored<'a, const N: usize> {
    links: &'a [LaneLink<N>],
    tool: &'a LaneTool<N>,
}

impl<const N: usize, V: Simd<N>> Copies<N, V> for Stored<'_, N> {
    #[inline(always)]
    fn link(&self, j: usize) -> LinkLanes<V> {
        let l = &self.links[j];
        LinkLanes {
            sa: V::load(&l.sa),
            ca: V::load(&l.ca),
            a: V::load(&l.a),
            sdt: V::load(&l.sdt),
            cdt: V::load(&l.cdt),
            dd: V::load(&l.dd),
        }
    }

    #[inline(always)]
    fn tool(&self) -> [V; 3] {
        [
            V::load(&self.tool[0]),
            V::load(&self.tool[1]),
            V::load(&self.tool[2]),
        ]
    }
}

/// The tool poses (base frame left out, see the module docs) of `N` copies at one pose, the
/// copies stored lane by lane ([`tool_pose_of`]).
#[inline(always)]
pub(crate) fn tool_pose<const MODIFIED: bool, const N: usize, V: Simd<N>>(
    links: &[LaneLink<N>],
    tool: &LaneTool<N>,
    pose: &[PoseLink],
) -> LanePose<V> {
    tool_pose_of::<MODIFIED, N, V, _>(&Stored { links, tool }, pose)
}

/// The tool poses (base frame left out, see the module docs) of the `N` copies `copies` at one
/// pose, whose per-link data is `pose` (one per link).
///
/// `MODIFIED` selects the convention at compile time, so the per-link loop has no branch. The
/// first link starts from the identity, so its product is written out instead of multiplied.
/// Each mix of two columns is computed row by row, which keeps the running pose (12 vectors) and
/// the temporaries within 16 vector registers.
#[inline(always)]
pub(crate) fn tool_pose_of<const MODIFIED: bool, const N: usize, V: Simd<N>, C: Copies<N, V>>(
    copies: &C,
    pose: &[PoseLink],
) -> LanePose<V> {
    let zero = V::splat(0.0);
    let first = copies.link(0);
    let (st, ct, d) = angle::<N, V>(&first, &pose[0]);
    let (sa, ca, a) = (first.sa, first.ca, first.a);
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
    for (j, n) in pose.iter().enumerate().skip(1) {
        let l = copies.link(j);
        let (st, ct, d) = angle::<N, V>(&l, n);
        let (sa, ca, a) = (l.sa, l.ca, l.a);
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
    let t = copies.tool();
    for i in 0..3 {
        p[i] = t[0].mul_add(r[0][i], p[i]);
        p[i] = t[1].mul_add(r[1][i], p[i]);
        p[i] = t[2].mul_add(r[2][i], p[i]);
    }
    LanePose { r, p }
}

/// sin and cos of `θ + q + δθ` by angle addition, and `d + δd`.
///
/// Here and below, no closures or `array::map`: they are not inlined into the vector builds,
/// whose intrinsics would then become calls.
#[inline(always)]
fn angle<const N: usize, V: Simd<N>>(l: &LinkLanes<V>, n: &PoseLink) -> (V, V, V) {
    let (sdt, cdt) = (l.sdt, l.cdt);
    let (nst, nct) = (V::splat(n.st), V::splat(n.ct));
    (
        nst.mul_add(cdt, nct * sdt),
        nct.mul_sub(cdt, nst * sdt),
        V::splat(n.d) + l.dd,
    )
}

/// Lane `lane` of a lane pose, as a plain pose.
#[inline(always)]
pub(crate) fn lane_pose<const N: usize, V: Simd<N>>(pose: &LanePose<V>, lane: usize) -> ToolPose {
    let mut out = ToolPose {
        r: [[0.0; 3]; 3],
        p: [0.0; 3],
    };
    for k in 0..3 {
        for i in 0..3 {
            out.r[k][i] = pose.r[k][i].store()[lane];
        }
        out.p[k] = pose.p[k].store()[lane];
    }
    out
}

/// What copies are compared with: one pose in every lane ([`ToolPose`]) or a pose per lane
/// ([`LanePose`]). The one pose is splatted where it is used, not held in registers.
pub(crate) trait Reference<const N: usize, V: Simd<N>> {
    /// Rotation column `k`, per lane.
    fn column(&self, k: usize) -> Vec3<V>;
    /// The position, per lane.
    fn position(&self) -> Vec3<V>;
    /// The rotation columns of lane `lane`.
    fn columns_of(&self, lane: usize) -> Columns;
}

impl<const N: usize, V: Simd<N>> Reference<N, V> for ToolPose {
    #[inline(always)]
    fn column(&self, k: usize) -> Vec3<V> {
        let c = &self.r[k];
        [V::splat(c[0]), V::splat(c[1]), V::splat(c[2])]
    }

    #[inline(always)]
    fn position(&self) -> Vec3<V> {
        [
            V::splat(self.p[0]),
            V::splat(self.p[1]),
            V::splat(self.p[2]),
        ]
    }

    fn columns_of(&self, _lane: usize) -> Columns {
        self.r
    }
}

impl<const N: usize, V: Simd<N>> Reference<N, V> for LanePose<V> {
    #[inline(always)]
    fn column(&self, k: usize) -> Vec3<V> {
        self.r[k]
    }

    #[inline(always)]
    fn position(&self) -> Vec3<V> {
        self.p
    }

    fn columns_of(&self, lane: usize) -> Columns {
        lane_pose(self, lane).r
    }
}

/// The position difference `p_actual − p_nominal` per lane.
#[inline(always)]
fn position_difference<const N: usize, V: Simd<N>, R: Reference<N, V>>(
    actual: &LanePose<V>,
    nominal: &R,
) -> Vec3<V> {
    let p = nominal.position();
    [actual.p[0] - p[0], actual.p[1] - p[1], actual.p[2] - p[2]]
}

/// `w = Σₖ nₖ × aₖ`, twice the skew part of `M = R_a R_nᵀ = Σₖ aₖ nₖᵀ` (aₖ, nₖ the columns), and
/// `tr M = Σₖ aₖ·nₖ`, each sum of products one chain of fused multiply-adds.
///
/// The cross products are taken with `eₖ = aₖ − nₖ`, the same thing since nₖ × nₖ = 0: their terms
/// are small, so the sum has no rounding floor, and an exact copy's `w` is exactly zero.
// The index loop over the three columns: its iterator form compiled to more instructions
// (callgrind, worst-case and rss `analyze`).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn rotation_parts<const N: usize, V: Simd<N>, R: Reference<N, V>>(
    actual: &LanePose<V>,
    nominal: &R,
) -> (Vec3<V>, V) {
    let mut w = [V::splat(0.0); 3];
    let mut tr = V::splat(0.0);
    let a = &actual.r;
    for k in 0..3 {
        let u = nominal.column(k);
        let v = a[k];
        let e = [v[0] - u[0], v[1] - u[1], v[2] - u[2]];
        w[0] = u[2].neg_mul_add(e[1], u[1].mul_add(e[2], w[0]));
        w[1] = u[0].neg_mul_add(e[2], u[2].mul_add(e[0], w[1]));
        w[2] = u[1].neg_mul_add(e[0], u[0].mul_add(e[1], w[2]));
        tr = u[2].mul_add(v[2], u[1].mul_add(v[1], u[0].mul_add(v[0], tr)));
    }
    (w, tr)
}

/// `sin` and `cos` of the rotation angle of `M` from [`rotation_parts`]: `½ |w|` and
/// `(tr M − 1) / 2`, and the lanes where `asin(sin)` may be taken by its series
/// (`sin < 10⁻²` and `cos > 0`, so the angle is below 0.01 rad): bit `l` set for lane `l`.
#[inline(always)]
fn angle_parts<const N: usize, V: Simd<N>>(w: &Vec3<V>, tr: V) -> (V, V, u32) {
    let half = V::splat(0.5);
    let sin = half * w[2].mul_add(w[2], w[1].mul_add(w[1], w[0] * w[0])).sqrt();
    let cos = half * (tr - V::splat(1.0));
    let small = sin.lt(V::splat(1e-2)) & V::splat(0.0).lt(cos);
    (sin, cos, small)
}

/// `asin(s) / s` for `s < 10⁻²` by its series `1 + s²/6 + 3s⁴/40 + 5s⁶/112`, exact to rounding
/// there (the next term is `35/1152 · s⁸`, below 10⁻¹⁷).
#[inline(always)]
fn asin_ratio<const N: usize, V: Simd<N>>(sin: V) -> V {
    let s2 = sin * sin;
    let poly = s2.mul_add(V::splat(5.0 / 112.0), V::splat(3.0 / 40.0));
    let poly = s2.mul_add(poly, V::splat(1.0 / 6.0));
    s2.mul_add(poly, V::splat(1.0))
}

/// Position errors (m) and orientation errors (rad) of `N` copies against `nominal`: the norm of
/// the position difference and the angle of `R_a R_nᵀ`, as in
/// [`crate::kinematics::rotation_vector`].
///
/// For small angles `angle = asin(s)` is evaluated by its series ([`asin_ratio`]), which saves the
/// `atan2` call that would otherwise dominate the error evaluation; only lanes outside that range
/// call `atan2`.
#[inline(always)]
pub(crate) fn pose_error<const N: usize, V: Simd<N>>(
    actual: &LanePose<V>,
    nominal: &ToolPose,
) -> (V, V) {
    let d = position_difference(actual, nominal);
    let position = d[2].mul_add(d[2], d[1].mul_add(d[1], d[0] * d[0])).sqrt();
    let (w, tr) = rotation_parts(actual, nominal);
    let (sin, cos, small) = angle_parts(&w, tr);
    let series = sin * asin_ratio(sin);
    if small == (1 << N) - 1 {
        return (position, series);
    }
    let (s, c, mut out) = (sin.store(), cos.store(), series.store());
    for l in 0..N {
        if small & (1 << l) == 0 {
            out[l] = s[l].atan2(c[l]);
        }
    }
    (position, V::load(&out))
}

/// The deviations of `N` copies from `nominal` (one pose, or one a lane) as vectors in the base
/// frame, lane by lane: rows 0-2 the position difference `p_a − p_n` (m), rows 3-5 the rotation
/// vector of `R_a R_nᵀ` (rad). `base` is the base rotation (the chain's `base.r`).
///
/// The rotation vector is `½ w · asin(s)/s` (see [`rotation_parts`], [`asin_ratio`]) where the
/// angle is small; other lanes take [`crate::kinematics::rotation_vector`] of the rebuilt matrix,
/// which also handles angles near π.
#[inline(always)]
pub(crate) fn pose_deviation<const N: usize, V: Simd<N>, R: Reference<N, V>>(
    actual: &LanePose<V>,
    nominal: &R,
    base: &Matrix3<f64>,
) -> [[f64; N]; 6] {
    let d = position_difference(actual, nominal);
    let (w, tr) = rotation_parts(actual, nominal);
    let (sin, _, small) = angle_parts(&w, tr);
    let scale = V::splat(0.5) * asin_ratio(sin);
    let rv = [w[0] * scale, w[1] * scale, w[2] * scale];
    let mut out = [[0.0; N]; 6];
    for i in 0..3 {
        let b = [
            V::splat(base[(i, 0)]),
            V::splat(base[(i, 1)]),
            V::splat(base[(i, 2)]),
        ];
        out[i] = b[2].mul_add(d[2], b[1].mul_add(d[1], b[0] * d[0])).store();
        out[3 + i] = b[2]
            .mul_add(rv[2], b[1].mul_add(rv[1], b[0] * rv[0]))
            .store();
    }
    if small != (1 << N) - 1 {
        for l in 0..N {
            if small & (1 << l) == 0 {
                let v =
                    base * exact_rotation_vector(&lane_pose(actual, l).r, &nominal.columns_of(l));
                for (row, &x) in out[3..].iter_mut().zip(v.iter()) {
                    row[l] = x;
                }
            }
        }
    }
    out
}

/// The rotation vector of `R_a R_nᵀ` from the two sets of columns, by
/// [`crate::kinematics::rotation_vector`].
fn exact_rotation_vector(a: &Columns, n: &Columns) -> nalgebra::Vector3<f64> {
    let m = Matrix3::from_fn(|i, j| (0..3).map(|k| a[k][i] * n[k][j]).sum());
    rotation_vector(&m)
}
