//! The nonlinear value of a measure: the as-built chain's forward kinematics at the vertices of
//! the tolerance box the measure picks, instead of the Jacobian.
//!
//! Each measure perturbs the chain by `δₛ = σₛ hₛ` with signs `σₛ ∈ {−1, 0, +1}` and amplitudes
//! `hₛ` (the tolerance, or for rss its standard deviation):
//!
//! * paper: every source at `+t`, and every source at `−t`; per axis the larger |error|, then the
//!   norm;
//! * worst-case: per axis, the vertex the linear model picks for that axis (the signs of that
//!   Jacobian row) and its mirror; the larger |error| on that axis, then the norm;
//! * rss: sigma points, each source alone at `±σ`; the root of the summed mean squared errors
//!   (exact for a linear model, and free of sampling noise).
//!
//! [`Nonlinear`] evaluates one measure for several tolerance sets at once, pose after pose, with
//! the DH lane kernel ([`crate::kinematics::lanes::dh`]): the nominal chain and every vertex of
//! every set are the lanes of a few vector groups. Per pose only the nominal joint sines and
//! cosines are computed; every perturbed twist and angle error is one of a few values per link
//! fixed by the tolerances. The paper's and rss vertices do not depend on the pose and are
//! filled once; the worst case's take the signs of each pose's Jacobian rows, and the kernel
//! makes their lanes from those signs and per-link sums ([`SignedLink`]). Nothing is allocated
//! per pose. A frame chain's vertices go through the frame kernel the same way
//! (`frame_nonlinear.rs`). [`nonlinear_scalar`] is the same definition evaluated one perturbed
//! chain at a time, the kernels' reference in tests.

use super::{Case, Measure, Settings};
#[cfg(test)]
use crate::error_model::Robot;
use crate::error_model::lanes::as_built_lane;
use crate::error_model::source_count;
use crate::kinematics::lanes::dh::{
    Copies, LaneLink, LanePose, LaneTool, LinkLanes, PoseLink, ToolPose, lane_pose, pose_deviation,
    pose_links_into, tool_pose, tool_pose_of,
};
use crate::kinematics::lanes::{Isa, LaneKernel, Simd};
use crate::kinematics::{Chain, Convention, JointKind};
use nalgebra::{DMatrix, Matrix3};

/// One pose handed to [`Nonlinear::run`]: its joint values and the position and orientation rows
/// (3 × S each) of its parameter Jacobian, whose signs the worst-case measure reads.
pub(crate) struct PoseInput<'a> {
    pub q: &'a [f64],
    pub position: &'a DMatrix<f64>,
    pub orientation: &'a DMatrix<f64>,
}

impl<'a> PoseInput<'a> {
    /// The pose of a chain case.
    ///
    /// # Panics
    /// If `case` has no joint values or no orientation rows (a linear case).
    pub fn of_case(case: &'a Case) -> Self {
        PoseInput {
            q: case.q.as_deref().expect("a chain case has joint values"),
            position: &case.position,
            orientation: case
                .orientation
                .as_ref()
                .expect("a chain case has orientation rows"),
        }
    }
}

/// The poses of a [`Nonlinear::run`] and where their values go.
pub(crate) trait PoseStream {
    /// The next pose, or `None` when there is none left.
    fn next_pose(&mut self) -> Option<PoseInput<'_>>;
    /// The values at the pose last handed out: per tolerance set, (position m, orientation rad).
    fn values(&mut self, values: &[(f64, f64)]);
}

/// Index of a sign in the tables: −1, 0, +1 → 0, 1, 2.
fn slot(sign: i8) -> usize {
    (sign + 1) as usize
}

/// What one link of a perturbed chain is, by the signs of its sources (indices from [`slot`]).
struct LinkTable {
    /// sin and cos of `α + σ h_α`, by σ.
    twist: [(f64, f64); 3],
    /// `a + σ h_a`, by σ.
    a: [f64; 3],
    /// sin and cos of the angle error, by the signs of (θ, joint resolution); the resolution of
    /// a prismatic joint is an offset, not an angle.
    angle: [[(f64, f64); 3]; 3],
    /// The offset error, by the signs of (d, joint resolution).
    offset: [[f64; 3]; 3],
}

/// What one link of a worst-case vertex is, as sums over the signs `σ` of its sources: with
/// `σ ∈ {−1, +1}` where a source varies and 0 where it does not (its `h` is then 0),
/// `sin(α + σh) = sin α cos h + σ cos α sin h`, and the angle error `σ_θ x + σ_q y` has sine
/// `σ_θ sin x cos y + σ_q cos x sin y` and cosine `cos x cos y − σ_θ σ_q sin x sin y`. The worst
/// case's signs change from pose to pose, and the kernel makes its lanes from these sums
/// ([`Signed`]) without a table look-up.
struct SignedLink {
    /// `sin α cos h_α`, `cos α sin h_α`, `cos α cos h_α`, `sin α sin h_α`.
    twist: [f64; 4],
    /// `a` and `h_a`.
    a: (f64, f64),
    /// With `x = h_θ` and `y` the resolution's angle: `sin x cos y`, `cos x sin y`, `cos x cos y`,
    /// `sin x sin y`.
    angle: [f64; 4],
    /// `h_d` and the resolution's offset.
    offset: (f64, f64),
}

/// Worst-case vertices per set: for each of the 6 axes the linear model's vertex and its mirror.
pub(super) const VERTICES: usize = 12;

/// Signs per source and set in the worst-case sign table: [`VERTICES`] rounded up to the widest
/// lanes (8). A set's lanes are its vertices rounded up to whole groups ([`worst_stride`]), so
/// that each group holds the vertices of one set only; the lanes past the vertices have every
/// sign 0, the nominal chain.
pub(super) const SIGNED_LANES: usize = 16;

/// Lanes per worst-case set with `N` lanes to a group.
const fn worst_stride<const N: usize>() -> usize {
    VERTICES.div_ceil(N) * N
}

/// One tolerance set, tabulated for a chain.
struct SetTable {
    /// Per source the amplitude `h` (0 where the source does not vary).
    h: Vec<f64>,
    /// Sources with `h > 0`, ascending.
    varied: Vec<usize>,
    links: Vec<LinkTable>,
    /// The same links for the worst case's lanes.
    signed: Vec<SignedLink>,
    /// The tool offset per axis, by the sign of its source.
    tool: [[f64; 3]; 3],
}

impl SetTable {
    fn new(chain: &Chain, h: Vec<f64>) -> Self {
        let n = chain.dof();
        let signs = [-1.0, 0.0, 1.0];
        let (links, signed): (Vec<_>, Vec<_>) = chain
            .links
            .iter()
            .enumerate()
            .map(|(j, link)| {
                let (ha, hl, hd, ht, hq) = (
                    h[4 * j],
                    h[4 * j + 1],
                    h[4 * j + 2],
                    h[4 * j + 3],
                    h[4 * n + 3 + j],
                );
                let (angle_q, offset_q) = match link.joint {
                    JointKind::Revolute => (hq, 0.0),
                    JointKind::Prismatic => (0.0, hq),
                };
                let (sa, ca) = link.alpha.sin_cos();
                let (sh, ch) = ha.sin_cos();
                let (sx, cx) = ht.sin_cos();
                let (sy, cy) = angle_q.sin_cos();
                let signed = SignedLink {
                    twist: [sa * ch, ca * sh, ca * ch, sa * sh],
                    a: (link.a, hl),
                    angle: [sx * cy, cx * sy, cx * cy, sx * sy],
                    offset: (hd, offset_q),
                };
                let table = LinkTable {
                    twist: signs.map(|s| (link.alpha + s * ha).sin_cos()),
                    a: signs.map(|s| link.a + s * hl),
                    angle: signs.map(|st| signs.map(|sq| (st * ht + sq * angle_q).sin_cos())),
                    offset: signs.map(|sd| signs.map(|sq| sd * hd + sq * offset_q)),
                };
                (table, signed)
            })
            .unzip();
        let tool = [0, 1, 2].map(|axis| signs.map(|s| chain.tool.p[axis] + s * h[4 * n + axis]));
        let varied = (0..h.len()).filter(|&s| h[s] > 0.0).collect();
        SetTable {
            h,
            varied,
            links,
            signed,
            tool,
        }
    }

    /// Sets lane `lane` of `links` and `tool` to the chain perturbed by `σₛ hₛ`, where
    /// `slot(s)` is the index ([`slot`]) of `σₛ`, which must be 0 wherever `hₛ = 0`.
    #[inline]
    fn fill<const N: usize>(
        &self,
        slot: impl Fn(usize) -> usize,
        lane: usize,
        links: &mut [LaneLink<N>],
        tool: &mut LaneTool<N>,
    ) {
        let n = self.links.len();
        for (j, (table, out)) in self.links.iter().zip(links.iter_mut()).enumerate() {
            let q = slot(4 * n + 3 + j);
            let (sa, ca) = table.twist[slot(4 * j)];
            let (sdt, cdt) = table.angle[slot(4 * j + 3)][q];
            out.sa[lane] = sa;
            out.ca[lane] = ca;
            out.a[lane] = table.a[slot(4 * j + 1)];
            out.sdt[lane] = sdt;
            out.cdt[lane] = cdt;
            out.dd[lane] = table.offset[slot(4 * j + 2)][q];
        }
        for (axis, t) in tool.iter_mut().enumerate() {
            t[lane] = self.tool[axis][slot(4 * n + axis)];
        }
    }
}

/// `N` worst-case lanes of one set: its vertices `start..start + N` at the pose whose signs are
/// `sign` (per source, the sign of that source in each vertex). Each link's lane values are made
/// in the kernel from the set's [`SignedLink`] sums: with every sign ±1 or 0 each product of a
/// sign is exact, so a fused multiply-add gives the same bits as a product and a sum.
///
/// A source that does not vary in the set (`h = 0`) needs no sign of 0: every sum it enters
/// has a factor `sin h` or `h`, which is then zero.
struct Signed<'a> {
    set: &'a SetTable,
    sign: &'a [[f64; SIGNED_LANES]],
    start: usize,
}

impl Signed<'_> {
    /// The signs of source `s` in this group's lanes.
    #[inline(always)]
    fn sigma<const N: usize, V: Simd<N>>(&self, s: usize) -> V {
        let lanes: &[f64; N] = self.sign[s][self.start..self.start + N]
            .try_into()
            .expect("a group lies within its set's lanes");
        V::load(lanes)
    }
}

impl<const N: usize, V: Simd<N>> Copies<N, V> for Signed<'_> {
    #[inline(always)]
    fn link(&self, j: usize) -> LinkLanes<V> {
        let n = self.set.links.len();
        let l = &self.set.signed[j];
        let (sa, sl, sd, st, sq) = (
            self.sigma::<N, V>(4 * j),
            self.sigma::<N, V>(4 * j + 1),
            self.sigma::<N, V>(4 * j + 2),
            self.sigma::<N, V>(4 * j + 3),
            self.sigma::<N, V>(4 * n + 3 + j),
        );
        let [t0, t1, t2, t3] = l.twist;
        let [g0, g1, g2, g3] = l.angle;
        LinkLanes {
            sa: sa.mul_add(V::splat(t1), V::splat(t0)),
            ca: sa.neg_mul_add(V::splat(t3), V::splat(t2)),
            a: sl.mul_add(V::splat(l.a.1), V::splat(l.a.0)),
            sdt: st.mul_add(V::splat(g0), sq * V::splat(g1)),
            cdt: (st * sq).neg_mul_add(V::splat(g3), V::splat(g2)),
            dd: sd.mul_add(V::splat(l.offset.0), sq * V::splat(l.offset.1)),
        }
    }

    #[inline(always)]
    fn tool(&self) -> [V; 3] {
        let n = self.set.links.len();
        let mut t = [V::splat(0.0); 3];
        for (k, t) in t.iter_mut().enumerate() {
            let s = 4 * n + k;
            *t = self
                .sigma::<N, V>(s)
                .mul_add(V::splat(self.set.h[s]), V::splat(self.set.tool[k][1]));
        }
        t
    }
}

/// One measure's nonlinear values for several tolerance sets of a DH chain, pose after pose.
pub(crate) struct Nonlinear<'a> {
    chain: &'a Chain,
    /// The sets and their lanes under the paper and rss measures. (The worst case's lanes are
    /// laid out by lane width: [`worst_offsets`].)
    layout: SetLanes<SetTable>,
}

/// Tolerance sets tabulated for a chain (`T`) and laid out in lanes: lane 0 the nominal chain,
/// then each set's vertices under the measure.
pub(super) struct SetLanes<T> {
    pub measure: Measure,
    pub sets: Vec<T>,
    /// The first lane of each set's vertices.
    pub offsets: Vec<usize>,
    /// The vertices of each set under the measure.
    pub vertices: Vec<usize>,
    /// Lanes in all.
    pub lanes: usize,
}

impl<T> SetLanes<T> {
    /// The tolerance vectors `sets` under `settings`, each tabulated by `table` from its
    /// amplitudes ([`amplitudes`]).
    pub fn new(settings: &Settings, sets: &[&[f64]], table: impl Fn(Vec<f64>) -> T) -> Self {
        let measure = settings.measure;
        let (sets, vertices): (Vec<T>, Vec<usize>) = sets
            .iter()
            .map(|t| {
                let h = amplitudes(settings, t);
                let varied = h.iter().filter(|&&h| h > 0.0).count();
                (table(h), vertex_count(measure, varied))
            })
            .unzip();
        let (offsets, lanes) = lane_offsets(vertices.iter().copied());
        SetLanes {
            measure,
            sets,
            offsets,
            vertices,
            lanes,
        }
    }

    /// Each set with its first lane and its vertices under the measure.
    pub fn placed(&self) -> impl Iterator<Item = (&T, usize, usize)> {
        let lanes = self.offsets.iter().zip(&self.vertices);
        self.sets
            .iter()
            .zip(lanes)
            .map(|(set, (&o, &v))| (set, o, v))
    }

    /// The values of every set from the deviations of every lane ([`combine`]), each set's
    /// first lane at `offsets`.
    #[inline(always)]
    pub fn combine<const N: usize>(
        &self,
        offsets: &[usize],
        dev: &[[[f64; N]; 6]],
        out: &mut [(f64, f64)],
    ) {
        let sets = offsets.iter().copied().zip(self.vertices.iter().copied());
        combine(self.measure, sets, dev, out);
    }
}

/// The first lane of each of `sets` worst-case sets with `N` lanes to a group: a whole group
/// for the nominal chain, then [`worst_stride`] lanes per set.
fn worst_offsets<const N: usize>(sets: usize) -> Vec<usize> {
    (0..sets).map(|k| N + k * worst_stride::<N>()).collect()
}

impl<'a> Nonlinear<'a> {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI, 0 where a source
    /// does not vary).
    pub fn new(settings: &Settings, chain: &'a Chain, sets: &[&[f64]]) -> Self {
        debug_assert!(sets.iter().all(|t| t.len() == source_count(chain.dof())));
        let layout = SetLanes::new(settings, sets, |h| SetTable::new(chain, h));
        Nonlinear { chain, layout }
    }

    /// Evaluates every pose of `poses`, with the widest lanes of this processor.
    pub fn run(&self, poses: &mut dyn PoseStream) {
        self.run_on(Isa::detect(), poses)
    }

    /// The values at one pose: per set, (position m, orientation rad).
    pub fn at(&self, input: PoseInput<'_>) -> Vec<(f64, f64)> {
        let mut one = OnePose::new(input);
        self.run(&mut one);
        one.values
    }

    /// [`Self::run`] with lanes `isa` (which must be supported); every choice gives the same bits.
    pub fn run_on(&self, isa: Isa, poses: &mut dyn PoseStream) {
        isa.run(Run { plan: self, poses })
    }

    /// The paper and rss measures, whose lanes are filled once.
    #[inline(always)]
    fn fixed<const MODIFIED: bool, const N: usize, V: Simd<N>>(&self, poses: &mut dyn PoseStream) {
        let chain = self.chain;
        let n = chain.dof();
        let groups = self.layout.lanes.div_ceil(N);
        let mut links = vec![LaneLink::<N>::default(); groups * n];
        let mut tools = vec![[[0.0; N]; 3]; groups];
        self.fill_fixed(&mut links, &mut tools);
        let mut pose = vec![PoseLink::default(); n];
        let mut dev = vec![[[0.0; N]; 6]; groups];
        let mut out = vec![(0.0, 0.0); self.layout.sets.len()];
        while let Some(input) = poses.next_pose() {
            pose_links_into(chain, input.q, &mut pose);
            deviations(&mut dev, &chain.base.r, |g| {
                tool_pose::<MODIFIED, N, V>(&links[g * n..(g + 1) * n], &tools[g], &pose)
            });
            self.layout.combine(&self.layout.offsets, &dev, &mut out);
            poses.values(&out);
        }
    }

    /// The worst case: group 0 the nominal chain, then each set's vertices, made in the kernel
    /// from the pose's signs ([`Signed`]).
    #[inline(always)]
    fn worst<const MODIFIED: bool, const N: usize, V: Simd<N>>(&self, poses: &mut dyn PoseStream) {
        let chain = self.chain;
        let n = chain.dof();
        let per_set = worst_stride::<N>() / N;
        let groups = 1 + self.layout.sets.len() * per_set;
        let offsets = worst_offsets::<N>(self.layout.sets.len());
        let exact = vec![0.0; source_count(n)];
        let mut nominal_links = vec![LaneLink::<N>::default(); n];
        let mut nominal_tool = [[0.0; N]; 3];
        for lane in 0..N {
            as_built_lane(chain, &exact, lane, &mut nominal_links, &mut nominal_tool);
        }
        let mut pose = vec![PoseLink::default(); n];
        let mut sign = vec![[0.0; SIGNED_LANES]; source_count(n)];
        let mut dev = vec![[[0.0; N]; 6]; groups];
        let mut out = vec![(0.0, 0.0); self.layout.sets.len()];
        let base = chain.base.r;
        while let Some(input) = poses.next_pose() {
            pose_links_into(chain, input.q, &mut pose);
            Nonlinear::signs(&input, &mut sign);
            let actual = tool_pose::<MODIFIED, N, V>(&nominal_links, &nominal_tool, &pose);
            let nominal = lane_pose(&actual, 0);
            for (g, dev) in dev.iter_mut().enumerate().skip(1) {
                let copies = Signed {
                    set: &self.layout.sets[(g - 1) / per_set],
                    sign: &sign,
                    start: (g - 1) % per_set * N,
                };
                let actual = tool_pose_of::<MODIFIED, N, V, _>(&copies, &pose);
                *dev = pose_deviation(&actual, &nominal, &base);
            }
            self.layout.combine(&offsets, &dev, &mut out);
            poses.values(&out);
        }
    }

    /// The sign of source `s` in vertex `v` of `set` under the paper or rss measure, whose
    /// vertices do not depend on the pose.
    fn fixed_sign(&self, set: &SetTable, v: usize, s: usize) -> i8 {
        fixed_sign(self.layout.measure, &set.h, &set.varied, v, s)
    }

    /// Fills every lane whose chain does not depend on the pose: the nominal chain in lane 0 and
    /// in the padding before the first vertex and after the last, and the paper and rss
    /// vertices.
    fn fill_fixed<const N: usize>(&self, links: &mut [LaneLink<N>], tools: &mut [LaneTool<N>]) {
        let n = self.chain.dof();
        // There may be no set at all (a problem whose every tolerance is exact has no groups to
        // rank), so the nominal lanes do not go through a set's tables.
        let exact = vec![0.0; source_count(n)];
        let first = self
            .layout
            .offsets
            .first()
            .copied()
            .unwrap_or(self.layout.lanes);
        for lane in (0..first).chain(self.layout.lanes..tools.len() * N) {
            let g = lane / N;
            let l = &mut links[g * n..(g + 1) * n];
            as_built_lane(self.chain, &exact, lane % N, l, &mut tools[g]);
        }
        for (set, offset, vertices) in self.layout.placed() {
            for v in 0..vertices {
                let (lane, g) = (offset + v, (offset + v) / N);
                let l = &mut links[g * n..(g + 1) * n];
                set.fill(
                    |s| slot(self.fixed_sign(set, v, s)),
                    lane % N,
                    l,
                    &mut tools[g],
                );
            }
        }
    }

    /// The worst-case signs of a pose into `sign` (one row per source, whose entries past
    /// [`VERTICES`] stay 0): for axis `a` (position x, y, z, then orientation) vertex `2a` takes
    /// the signs of Jacobian row `a`, and vertex `2a + 1` their mirror.
    #[inline(always)]
    pub(super) fn signs(input: &PoseInput<'_>, sign: &mut [[f64; SIGNED_LANES]]) {
        // Column-major 3 × S: entry (r, s) at 3s + r. `1.0.copysign(j)`: a −0.0 entry gives −1.
        let rows = input.position.as_slice().chunks_exact(3);
        let columns = rows.zip(input.orientation.as_slice().chunks_exact(3));
        for (lanes, (p, o)) in sign.iter_mut().zip(columns) {
            for r in 0..3 {
                let (sp, so) = (1.0f64.copysign(p[r]), 1.0f64.copysign(o[r]));
                lanes[2 * r] = sp;
                lanes[2 * r + 1] = -sp;
                lanes[2 * r + 6] = so;
                lanes[2 * r + 7] = -so;
            }
        }
    }
}

/// The values of `measure` for every set from the deviations of every lane (rows 0-2 position,
/// 3-5 rotation vector, base frame): `sets` gives each set's first lane and its number of
/// vertices, in the order of the measure's vertices (paper: `+t`, `−t`; worst case: per axis the
/// vertex and its mirror; rss: per varied source `+σ`, `−σ`).
fn combine<const N: usize>(
    measure: Measure,
    sets: impl Iterator<Item = (usize, usize)>,
    dev: &[[[f64; N]; 6]],
    out: &mut [(f64, f64)],
) {
    let at = |lane: usize, row: usize| dev[lane / N][row][lane % N];
    for ((offset, vertices), out) in sets.zip(out.iter_mut()) {
        *out = match measure {
            Measure::Paper => {
                let lane = |_| offset;
                (pair_norm(dev, 0..3, lane), pair_norm(dev, 3..6, lane))
            }
            Measure::WorstCase => {
                let lane = |a| offset + 2 * a;
                (pair_norm(dev, 0..3, lane), pair_norm(dev, 3..6, lane))
            }
            Measure::Rss => {
                let (mut p2, mut o2) = (0.0, 0.0);
                for lane in offset..offset + vertices {
                    let sq = |rows: std::ops::Range<usize>| {
                        rows.map(|r| at(lane, r) * at(lane, r)).sum::<f64>()
                    };
                    p2 += 0.5 * sq(0..3);
                    o2 += 0.5 * sq(3..6);
                }
                (p2.sqrt(), o2.sqrt())
            }
        };
    }
}

/// `√Σᵣ max(|dev(lane(r), r)|, |dev(lane(r) + 1, r)|)²` over `rows`: a vertex and its mirror
/// per row.
#[inline(always)]
fn pair_norm<const N: usize>(
    dev: &[[[f64; N]; 6]],
    rows: std::ops::Range<usize>,
    lane: impl Fn(usize) -> usize,
) -> f64 {
    let at = |lane: usize, row: usize| dev[lane / N][row][lane % N];
    rows.map(|r| {
        let v = at(lane(r), r).abs().max(at(lane(r) + 1, r).abs());
        v * v
    })
    .sum::<f64>()
    .sqrt()
}

/// Per source the amplitude of a measure's vertices for tolerances `t`: the tolerance, or under
/// rss its standard deviation.
fn amplitudes(settings: &Settings, t: &[f64]) -> Vec<f64> {
    match settings.measure {
        Measure::Rss => t.iter().map(|&t| settings.distribution.sigma(t)).collect(),
        Measure::Paper | Measure::WorstCase => t.to_vec(),
    }
}

/// The vertices of a set with `varied` varying sources under `measure`.
fn vertex_count(measure: Measure, varied: usize) -> usize {
    match measure {
        Measure::Paper => 2,
        Measure::WorstCase => VERTICES,
        Measure::Rss => 2 * varied,
    }
}

/// The sign of source `s` in vertex `v` of a set with amplitudes `h` and varying sources
/// `varied` under the paper or rss measure, whose vertices do not depend on the pose.
pub(super) fn fixed_sign(measure: Measure, h: &[f64], varied: &[usize], v: usize, s: usize) -> i8 {
    let toward = if v.is_multiple_of(2) { 1 } else { -1 };
    match measure {
        Measure::Paper if h[s] > 0.0 => toward,
        Measure::Rss if varied[v / 2] == s => toward,
        _ => 0,
    }
}

/// The first lane of each set whose vertex counts are `counts`, after lane 0 (the nominal
/// chain), and the lanes in all.
fn lane_offsets(counts: impl Iterator<Item = usize>) -> (Vec<usize>, usize) {
    let mut lanes = 1;
    let offsets = counts
        .map(|c| {
            let first = lanes;
            lanes += c;
            first
        })
        .collect();
    (offsets, lanes)
}

/// A plan evaluated in lanes: [`Run`] compiles its [`LanePlan::run_lanes`] with the lanes of
/// the processor.
pub(super) trait LanePlan {
    /// Evaluates every pose of `poses` with `N` lanes of type `V`.
    fn run_lanes<const N: usize, V: Simd<N>>(&self, poses: &mut dyn PoseStream);
}

impl LanePlan for Nonlinear<'_> {
    #[inline(always)]
    fn run_lanes<const N: usize, V: Simd<N>>(&self, poses: &mut dyn PoseStream) {
        match (self.chain.convention, self.layout.measure) {
            (Convention::Modified, Measure::WorstCase) => self.worst::<true, N, V>(poses),
            (Convention::Standard, Measure::WorstCase) => self.worst::<false, N, V>(poses),
            (Convention::Modified, _) => self.fixed::<true, N, V>(poses),
            (Convention::Standard, _) => self.fixed::<false, N, V>(poses),
        }
    }
}

/// A [`LanePlan`] and its poses as a lane kernel.
pub(super) struct Run<'p, 's, P> {
    pub plan: &'p P,
    pub poses: &'s mut dyn PoseStream,
}

impl<P: LanePlan> LaneKernel for Run<'_, '_, P> {
    type Output = ();

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) {
        self.plan.run_lanes::<N, V>(self.poses)
    }
}

/// Every group's deviations (`dev[g]`) from the nominal chain, lane 0 of group 0, at one pose:
/// `pose(g)` is the tool pose of group `g`'s lanes.
#[inline(always)]
pub(super) fn deviations<const N: usize, V: Simd<N>>(
    dev: &mut [[[f64; N]; 6]],
    base: &Matrix3<f64>,
    mut pose: impl FnMut(usize) -> LanePose<V>,
) {
    // `pose` is called at one place only, so that it is inlined into the kernel and compiled
    // with its instructions.
    let mut nominal = ToolPose {
        r: [[0.0; 3]; 3],
        p: [0.0; 3],
    };
    for (g, dev) in dev.iter_mut().enumerate() {
        let actual = pose(g);
        if g == 0 {
            nominal = lane_pose(&actual, 0);
        }
        *dev = pose_deviation(&actual, &nominal, base);
    }
}

/// The nonlinear value of the measure of `settings` at joint values `q` of any chain model, for
/// tolerances `t`, one as-built robot at a time ([`Robot::as_built_fk`]); `position` and
/// `orientation` are the pose's Jacobian rows (for the worst-case signs). Returns (position m,
/// orientation rad). The definition the lane kernels of [`Nonlinear`] and [`FrameNonlinear`]
/// implement, and their reference in tests.
#[cfg(test)]
pub(crate) fn nonlinear_scalar(
    settings: &Settings,
    robot: &Robot,
    q: &[f64],
    position: &DMatrix<f64>,
    orientation: &DMatrix<f64>,
    t: &[f64],
) -> (f64, f64) {
    use crate::kinematics::Frame;
    use nalgebra::Vector3;
    let nominal: Frame = robot.fk(q);
    let error = |delta: &[f64]| -> (Vector3<f64>, Vector3<f64>) {
        let actual = robot.as_built_fk(q, delta);
        (actual.p - nominal.p, actual.rotation_error(&nominal))
    };
    let scaled = |sign: f64| t.iter().map(|t| sign * t).collect::<Vec<_>>();
    match settings.measure {
        Measure::Paper => {
            let (pp, op) = error(&scaled(1.0));
            let (pm, om) = error(&scaled(-1.0));
            let per_axis = |a: Vector3<f64>, b: Vector3<f64>| a.abs().sup(&b.abs()).norm();
            (per_axis(pp, pm), per_axis(op, om))
        }
        Measure::WorstCase => {
            let mut out = [0.0f64; 2];
            for (k, rows) in [position, orientation].into_iter().enumerate() {
                let mut sq = 0.0;
                for axis in 0..3 {
                    let delta: Vec<f64> = rows
                        .row(axis)
                        .iter()
                        .zip(t)
                        .map(|(j, t)| t.copysign(*j))
                        .collect();
                    let neg: Vec<f64> = delta.iter().map(|d| -d).collect();
                    let pick = |e: (Vector3<f64>, Vector3<f64>)| {
                        if k == 0 { e.0[axis] } else { e.1[axis] }
                    };
                    let v = pick(error(&delta)).abs().max(pick(error(&neg)).abs());
                    sq += v * v;
                }
                out[k] = sq.sqrt();
            }
            (out[0], out[1])
        }
        Measure::Rss => {
            let (mut p2, mut o2) = (0.0, 0.0);
            let mut delta = vec![0.0; t.len()];
            for (s, &ts) in t.iter().enumerate() {
                if ts == 0.0 {
                    continue;
                }
                let sigma = settings.distribution.sigma(ts);
                for sign in [1.0, -1.0] {
                    delta[s] = sign * sigma;
                    let (p, o) = error(&delta);
                    p2 += 0.5 * p.norm_squared();
                    o2 += 0.5 * o.norm_squared();
                }
                delta[s] = 0.0;
            }
            (p2.sqrt(), o2.sqrt())
        }
    }
}

/// A [`PoseStream`] of one pose that keeps its values.
pub(super) struct OnePose<'a> {
    input: Option<PoseInput<'a>>,
    pub values: Vec<(f64, f64)>,
}

impl<'a> OnePose<'a> {
    pub fn new(input: PoseInput<'a>) -> Self {
        OnePose {
            input: Some(input),
            values: Vec::new(),
        }
    }
}

impl PoseStream for OnePose<'_> {
    fn next_pose(&mut self) -> Option<PoseInput<'_>> {
        self.input.take()
    }

    fn values(&mut self, values: &[(f64, f64)]) {
        self.values = values.to_vec();
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::error_model::parameter_jacobian;
    use crate::kinematics::lanes::Portable;
    use crate::kinematics::{Frame, Link};
    use crate::measures::Distribution;
    use nalgebra::{Matrix6xX, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// A random chain: 1 to 7 links, both kinds of joint, random base and tool.
    fn random_chain(rng: &mut Xoshiro256PlusPlus) -> Chain {
        let convention = if rng.random() {
            Convention::Modified
        } else {
            Convention::Standard
        };
        let links = (0..rng.random_range(1..=7))
            .map(|_| {
                let p = [0; 4].map(|_| rng.random_range(-1.5..1.5));
                if rng.random_bool(0.25) {
                    Link::prismatic(p[0], p[1], p[2], p[3])
                } else {
                    Link::revolute(p[0], p[1], p[2], p[3])
                }
            })
            .collect();
        let mut chain = Chain::new(convention, links);
        let mut v = || Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        chain.base = Frame::from_xyz_rpy(v(), v() * 3.0);
        chain.tool = Frame::from_xyz_rpy(v() * 0.2, v() * 3.0);
        chain
    }

    /// Poses of random chains with their Jacobian rows, as a stream that records the values.
    pub(crate) struct Poses {
        pub poses: Vec<(Vec<f64>, DMatrix<f64>, DMatrix<f64>)>,
        next: usize,
        pub values: Vec<Vec<(f64, f64)>>,
    }

    impl Poses {
        fn new(chain: &Chain, qs: Vec<Vec<f64>>) -> Self {
            Poses::with(qs, |q| parameter_jacobian(chain, q))
        }

        /// The poses `qs` with the Jacobian `jacobian(q)` of each.
        pub(crate) fn with(qs: Vec<Vec<f64>>, jacobian: impl Fn(&[f64]) -> Matrix6xX<f64>) -> Self {
            let rows = |j: &Matrix6xX<f64>, from: usize| {
                DMatrix::from_fn(3, j.ncols(), |r, c| j[(from + r, c)])
            };
            let poses = qs
                .into_iter()
                .map(|q| {
                    let j = jacobian(&q);
                    (q, rows(&j, 0), rows(&j, 3))
                })
                .collect();
            Poses {
                poses,
                next: 0,
                values: Vec::new(),
            }
        }
    }

    impl Poses {
        /// Every value's bits, pose after pose.
        pub(crate) fn bits(&self) -> Vec<u64> {
            let values = self.values.iter().flatten();
            values
                .flat_map(|&(a, b)| [a.to_bits(), b.to_bits()])
                .collect()
        }

        /// The first value that departs from the definition ([`nonlinear_scalar`] of `robot`
        /// for tolerances `sets`) by more than 1e-9 of it plus `absolute`, if any.
        pub(crate) fn departure(
            &self,
            settings: &Settings,
            robot: &Robot,
            sets: &[Vec<f64>],
            absolute: f64,
        ) -> Option<String> {
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs() + absolute;
            for ((q, position, orientation), values) in self.poses.iter().zip(&self.values) {
                for (t, &(p, o)) in sets.iter().zip(values) {
                    let (ep, eo) = nonlinear_scalar(settings, robot, q, position, orientation, t);
                    if !close(p, ep) || !close(o, eo) {
                        let measure = settings.measure;
                        return Some(format!(
                            "{measure:?} at {q:?}: ({p}, {o}) against ({ep}, {eo})"
                        ));
                    }
                }
            }
            None
        }
    }

    impl PoseStream for Poses {
        fn next_pose(&mut self) -> Option<PoseInput<'_>> {
            let (q, position, orientation) = self.poses.get(self.next)?;
            self.next += 1;
            Some(PoseInput {
                q,
                position,
                orientation,
            })
        }

        fn values(&mut self, values: &[(f64, f64)]) {
            self.values.push(values.to_vec());
        }
    }

    /// Tolerance sets of `s` sources: some exact, lengths to 0.1 mm and angles to 0.1 mrad,
    /// scaled per set.
    pub(in crate::measures) fn random_sets(
        rng: &mut Xoshiro256PlusPlus,
        s: usize,
    ) -> Vec<Vec<f64>> {
        (0..rng.random_range(1..=3))
            .map(|k| {
                (0..s)
                    .map(|_| {
                        if rng.random_bool(0.3) {
                            0.0
                        } else {
                            // Lengths (m) and angles (rad) alike: 0.1 mm and 0.1 mrad.
                            1e-4 * rng.random_range(0.1..2.0) * (k + 1) as f64
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Over random chains, poses, tolerance sets and every measure, the lane kernel agrees with
    /// the one-chain-at-a-time reference to rounding (relative 1e-9 of values near 1e-4, far
    /// above rounding and far below any digit a report shows), and every lane implementation
    /// gives the portable bits.
    #[test]
    fn kernel_matches_reference_and_portable_bits() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let isas = Isa::vector_or_skip();
        for case in 0..60 {
            let chain = random_chain(&mut rng);
            let robot = Robot::Dh(chain.clone());
            let sets = random_sets(&mut rng, source_count(chain.dof()));
            let set_refs: Vec<&[f64]> = sets.iter().map(|t| t.as_slice()).collect();
            let qs: Vec<Vec<f64>> = (0..rng.random_range(1..=5))
                .map(|_| {
                    (0..chain.dof())
                        .map(|_| rng.random_range(-3.0..3.0))
                        .collect()
                })
                .collect();
            for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
                let settings = Settings {
                    measure,
                    distribution: Distribution::Normal { k: 2.0 },
                };
                let plan = Nonlinear::new(&settings, &chain, &set_refs);
                let mut portable = Poses::new(&chain, qs.clone());
                plan.run_on(Isa::Portable, &mut portable);
                for &isa in &isas {
                    let mut other = Poses::new(&chain, qs.clone());
                    plan.run_on(isa, &mut other);
                    assert_eq!(other.bits(), portable.bits(), "{isa:?} {measure:?} {case}");
                }
                // The lane layout of 8-lane groups (the AVX-512 width), on any processor.
                let mut eight = Poses::new(&chain, qs.clone());
                Run {
                    plan: &plan,
                    poses: &mut eight,
                }
                .run::<8, Portable<8>>();
                assert_eq!(eight.bits(), portable.bits(), "8 lanes {measure:?} {case}");
                let departure = portable.departure(&settings, &robot, &sets, 1e-17);
                assert_eq!(departure, None, "{case}");
            }
        }
    }

    /// With every tolerance zero the vertices are the nominal chain: exactly zero.
    #[test]
    fn exact_chain_has_zero_nonlinear_error() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let chain = random_chain(&mut rng);
        let zero = vec![0.0; source_count(chain.dof())];
        for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
            let settings = Settings {
                measure,
                distribution: Distribution::Uniform,
            };
            let mut poses = Poses::new(&chain, vec![vec![0.4; chain.dof()]]);
            Nonlinear::new(&settings, &chain, &[&zero, &zero]).run(&mut poses);
            assert_eq!(poses.values, vec![vec![(0.0, 0.0); 2]]);
            // No set at all (nothing to rank): one empty row of values, no panic.
            let mut poses = Poses::new(&chain, vec![vec![0.4; chain.dof()]]);
            Nonlinear::new(&settings, &chain, &[]).run(&mut poses);
            assert_eq!(poses.values, vec![Vec::new()]);
        }
    }
}
