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
//! fixed by the tolerances, tabulated once. Nothing is allocated per pose. [`nonlinear_reference`]
//! is the same definition evaluated one perturbed chain at a time with [`crate::kinematics::fk`]:
//! the scalar path any chain model can take, and the kernel's reference in tests.

use super::{Case, Measure, Settings};
use crate::error_model::lanes::as_built_lane;
use crate::error_model::{Robot, source_count};
use crate::kinematics::lanes::dh::{
    LaneLink, LaneTool, PoseLink, ToolPose, lane_pose, pose_deviation, pose_links_into, tool_pose,
};
use crate::kinematics::lanes::{Isa, LaneKernel, Simd};
use crate::kinematics::{Chain, Convention, Frame, JointKind};
use nalgebra::{DMatrix, Vector3};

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

/// One tolerance set, tabulated for a chain.
struct SetTable {
    /// Per source the amplitude `h` (0 where the source does not vary).
    h: Vec<f64>,
    /// Sources with `h > 0`, ascending.
    varied: Vec<usize>,
    /// Per source all bits set (−1) where `h > 0`, else 0: a mask.
    varies: Vec<isize>,
    links: Vec<LinkTable>,
    /// The tool offset per axis, by the sign of its source.
    tool: [[f64; 3]; 3],
}

impl SetTable {
    fn new(chain: &Chain, h: Vec<f64>) -> Self {
        let n = chain.dof();
        let signs = [-1.0, 0.0, 1.0];
        let links = chain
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
                LinkTable {
                    twist: signs.map(|s| (link.alpha + s * ha).sin_cos()),
                    a: signs.map(|s| link.a + s * hl),
                    angle: signs.map(|st| signs.map(|sq| (st * ht + sq * angle_q).sin_cos())),
                    offset: signs.map(|sd| signs.map(|sq| sd * hd + sq * offset_q)),
                }
            })
            .collect();
        let tool = [0, 1, 2].map(|axis| signs.map(|s| chain.tool.p[axis] + s * h[4 * n + axis]));
        let varied = (0..h.len()).filter(|&s| h[s] > 0.0).collect();
        let varies = h.iter().map(|&h| -isize::from(h > 0.0)).collect();
        SetTable {
            h,
            varied,
            varies,
            links,
            tool,
        }
    }

    /// Vertices (lanes) of this set under `measure`.
    fn vertices(&self, measure: Measure) -> usize {
        match measure {
            Measure::Paper => 2,
            Measure::WorstCase => 12,
            Measure::Rss => 2 * self.varied.len(),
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

    /// Sets lane `lane` to the chain perturbed by the signs of `slots` (as in [`Self::fill`]) and
    /// lane `lane + 1` to its mirror, every sign flipped; `links` and `tools` are all the groups.
    #[inline]
    fn fill_pair<const N: usize>(
        &self,
        slots: &[usize],
        lane: usize,
        links: &mut [LaneLink<N>],
        tools: &mut [LaneTool<N>],
    ) {
        let n = self.links.len();
        let (g, l, m) = (lane / N, lane % N, lane % N + 1);
        if m == N {
            // The mirror starts the next group.
            let (first, second) = links.split_at_mut((g + 1) * n);
            let (t0, t1) = tools.split_at_mut(g + 1);
            self.fill(|s| slots[s], l, &mut first[g * n..], &mut t0[g]);
            self.fill(|s| 2 - slots[s], 0, &mut second[..n], &mut t1[0]);
            return;
        }
        let at = |s: usize| slots[s];
        for (j, (table, out)) in self
            .links
            .iter()
            .zip(&mut links[g * n..(g + 1) * n])
            .enumerate()
        {
            let (a, len, d, th, q) = (
                at(4 * j),
                at(4 * j + 1),
                at(4 * j + 2),
                at(4 * j + 3),
                at(4 * n + 3 + j),
            );
            for (lane, (a, len, d, th, q)) in [
                (l, (a, len, d, th, q)),
                (m, (2 - a, 2 - len, 2 - d, 2 - th, 2 - q)),
            ] {
                let (sa, ca) = table.twist[a];
                let (sdt, cdt) = table.angle[th][q];
                out.sa[lane] = sa;
                out.ca[lane] = ca;
                out.a[lane] = table.a[len];
                out.sdt[lane] = sdt;
                out.cdt[lane] = cdt;
                out.dd[lane] = table.offset[d][q];
            }
        }
        for (axis, t) in tools[g].iter_mut().enumerate() {
            let s = at(4 * n + axis);
            t[l] = self.tool[axis][s];
            t[m] = self.tool[axis][2 - s];
        }
    }
}

/// One measure's nonlinear values for several tolerance sets of a DH chain, pose after pose.
pub(crate) struct Nonlinear<'a> {
    chain: &'a Chain,
    measure: Measure,
    sets: Vec<SetTable>,
    /// The first lane of each set's vertices; lane 0 is the nominal chain.
    offsets: Vec<usize>,
    lanes: usize,
}

impl<'a> Nonlinear<'a> {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI, 0 where a source
    /// does not vary).
    pub fn new(settings: &Settings, chain: &'a Chain, sets: &[&[f64]]) -> Self {
        let sets: Vec<SetTable> = sets
            .iter()
            .map(|t| {
                debug_assert_eq!(t.len(), source_count(chain.dof()));
                let h = match settings.measure {
                    Measure::Rss => t.iter().map(|&t| settings.distribution.sigma(t)).collect(),
                    Measure::Paper | Measure::WorstCase => t.to_vec(),
                };
                SetTable::new(chain, h)
            })
            .collect();
        let mut offsets = Vec::with_capacity(sets.len());
        let mut lanes = 1;
        for set in &sets {
            offsets.push(lanes);
            lanes += set.vertices(settings.measure);
        }
        Nonlinear {
            chain,
            measure: settings.measure,
            sets,
            offsets,
            lanes,
        }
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

    /// The sign of source `s` in vertex `v` of `set` under the paper or rss measure, whose
    /// vertices do not depend on the pose.
    fn fixed_sign(&self, set: &SetTable, v: usize, s: usize) -> i8 {
        let toward = if v.is_multiple_of(2) { 1 } else { -1 };
        match self.measure {
            Measure::Paper if set.h[s] > 0.0 => toward,
            Measure::Rss if set.varied[v / 2] == s => toward,
            _ => 0,
        }
    }

    /// Fills every lane whose chain does not depend on the pose: the nominal chain in lane 0 and
    /// in the padding after the last vertex, and the paper and rss vertices.
    fn fill_fixed<const N: usize>(&self, links: &mut [LaneLink<N>], tools: &mut [LaneTool<N>]) {
        let n = self.chain.dof();
        // There may be no set at all (a problem whose every tolerance is exact has no groups to
        // rank), so the nominal lanes do not go through a set's tables.
        let exact = vec![0.0; source_count(n)];
        for lane in (0..1).chain(self.lanes..tools.len() * N) {
            let g = lane / N;
            let l = &mut links[g * n..(g + 1) * n];
            as_built_lane(self.chain, &exact, lane % N, l, &mut tools[g]);
        }
        if self.measure == Measure::WorstCase {
            return;
        }
        for (set, &offset) in self.sets.iter().zip(&self.offsets) {
            for v in 0..set.vertices(self.measure) {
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

    /// Fills the worst-case vertices of a pose: for axis `a` (position x, y, z, then orientation)
    /// the signs of Jacobian row `a`, and their mirror. `signs` and `slots` are buffers of any
    /// content, of one entry per source.
    fn fill_signed<const N: usize>(
        &self,
        input: &PoseInput<'_>,
        (signs, slots): (&mut [isize], &mut [usize]),
        links: &mut [LaneLink<N>],
        tools: &mut [LaneTool<N>],
    ) {
        for axis in 0..6 {
            let (rows, r) = match axis {
                0..3 => (input.position, axis),
                _ => (input.orientation, axis - 3),
            };
            // Column-major 3 × S: entry (r, s) at 3s + r. `t.copysign(j)`: a −0.0 entry gives −t.
            for (sign, column) in signs.iter_mut().zip(rows.as_slice().chunks_exact(3)) {
                *sign = if column[r].is_sign_negative() { -1 } else { 1 };
            }
            for (set, &offset) in self.sets.iter().zip(&self.offsets) {
                // The slot of +h·sign where the source varies, else of 0.
                for ((slot, &sign), &varies) in slots.iter_mut().zip(&*signs).zip(&set.varies) {
                    *slot = (1 + (sign & varies)) as usize;
                }
                set.fill_pair(slots, offset + 2 * axis, links, tools);
            }
        }
    }

    /// The values of every set from the deviations of every lane (rows 0-2 position, 3-5 rotation
    /// vector, base frame).
    fn combine<const N: usize>(&self, dev: &[[[f64; N]; 6]], out: &mut [(f64, f64)]) {
        let at = |lane: usize, row: usize| dev[lane / N][row][lane % N];
        for ((set, &offset), out) in self.sets.iter().zip(&self.offsets).zip(out.iter_mut()) {
            *out = match self.measure {
                Measure::Paper => {
                    let norm = |rows: std::ops::Range<usize>| {
                        rows.map(|r| {
                            let v = at(offset, r).abs().max(at(offset + 1, r).abs());
                            v * v
                        })
                        .sum::<f64>()
                        .sqrt()
                    };
                    (norm(0..3), norm(3..6))
                }
                Measure::WorstCase => {
                    let norm = |rows: std::ops::Range<usize>| {
                        rows.map(|a| {
                            let lane = offset + 2 * a;
                            let v = at(lane, a).abs().max(at(lane + 1, a).abs());
                            v * v
                        })
                        .sum::<f64>()
                        .sqrt()
                    };
                    (norm(0..3), norm(3..6))
                }
                Measure::Rss => {
                    let (mut p2, mut o2) = (0.0, 0.0);
                    for lane in offset..offset + set.vertices(Measure::Rss) {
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
}

/// [`Nonlinear::run`] as a lane kernel.
struct Run<'p, 's> {
    plan: &'p Nonlinear<'p>,
    poses: &'s mut dyn PoseStream,
}

impl LaneKernel for Run<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) {
        match self.plan.chain.convention {
            Convention::Modified => self.run_with::<true, N, V>(),
            Convention::Standard => self.run_with::<false, N, V>(),
        }
    }
}

impl Run<'_, '_> {
    #[inline(always)]
    fn run_with<const MODIFIED: bool, const N: usize, V: Simd<N>>(self) {
        let plan = self.plan;
        let chain = plan.chain;
        let n = chain.dof();
        let groups = plan.lanes.div_ceil(N);
        let mut links = vec![LaneLink::<N>::default(); groups * n];
        let mut tools = vec![[[0.0; N]; 3]; groups];
        plan.fill_fixed(&mut links, &mut tools);
        let mut pose = vec![PoseLink::default(); n];
        let (mut signs, mut slots) = (vec![0; source_count(n)], vec![1; source_count(n)]);
        let mut dev = vec![[[0.0; N]; 6]; groups];
        let mut out = vec![(0.0, 0.0); plan.sets.len()];
        let base = chain.base.r;
        while let Some(input) = self.poses.next_pose() {
            pose_links_into(chain, input.q, &mut pose);
            if plan.measure == Measure::WorstCase {
                plan.fill_signed(&input, (&mut signs, &mut slots), &mut links, &mut tools);
            }
            let mut nominal = ToolPose {
                r: [[0.0; 3]; 3],
                p: [0.0; 3],
            };
            for (g, (dev, tool)) in dev.iter_mut().zip(&tools).enumerate() {
                let actual = tool_pose::<MODIFIED, N, V>(&links[g * n..(g + 1) * n], tool, &pose);
                if g == 0 {
                    nominal = lane_pose(&actual, 0);
                }
                *dev = pose_deviation(&actual, &nominal, &base);
            }
            plan.combine(&dev, &mut out);
            self.poses.values(&out);
        }
    }
}

/// The nonlinear value of the measure of `settings` at joint values `q`, for tolerances `t`,
/// evaluated one perturbed chain at a time with [`crate::kinematics::fk`]; `position` and
/// `orientation` are the pose's Jacobian rows (for the worst-case signs). Returns (position m,
/// orientation rad). The definition [`Nonlinear`] implements with lanes, and its reference in
/// tests.
#[cfg(test)]
pub(crate) fn nonlinear_reference(
    settings: &Settings,
    chain: &Chain,
    q: &[f64],
    position: &DMatrix<f64>,
    orientation: &DMatrix<f64>,
    t: &[f64],
) -> (f64, f64) {
    let robot = Robot::Dh(chain.clone());
    nonlinear_scalar(settings, &robot, q, position, orientation, t)
}

/// The nonlinear value of the measure of `settings` at joint values `q` of any chain model, for
/// tolerances `t`, one as-built robot at a time ([`Robot::as_built_fk`]); `position` and
/// `orientation` are the pose's Jacobian rows (for the worst-case signs). Returns (position m,
/// orientation rad). The definition the DH lane kernel of [`Nonlinear`] implements.
pub(crate) fn nonlinear_scalar(
    settings: &Settings,
    robot: &Robot,
    q: &[f64],
    position: &DMatrix<f64>,
    orientation: &DMatrix<f64>,
    t: &[f64],
) -> (f64, f64) {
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

/// One measure's nonlinear values for several tolerance sets of a chain of either model: the DH
/// lane kernel for a DH chain, [`nonlinear_scalar`] pose by pose for a frame chain.
pub(crate) enum Plan<'a> {
    /// The lane kernel.
    Dh(Nonlinear<'a>),
    /// One as-built robot at a time.
    Scalar {
        settings: Settings,
        robot: &'a Robot,
        sets: Vec<Vec<f64>>,
    },
}

impl<'a> Plan<'a> {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI).
    pub fn new(settings: &Settings, robot: &'a Robot, sets: &[&[f64]]) -> Self {
        match robot {
            Robot::Dh(chain) => Plan::Dh(Nonlinear::new(settings, chain, sets)),
            Robot::Frames(_) => Plan::Scalar {
                settings: *settings,
                robot,
                sets: sets.iter().map(|t| t.to_vec()).collect(),
            },
        }
    }

    /// Evaluates every pose of `poses`.
    pub fn run(&self, poses: &mut dyn PoseStream) {
        match self {
            Plan::Dh(plan) => plan.run(poses),
            Plan::Scalar {
                settings,
                robot,
                sets,
            } => loop {
                let values: Vec<(f64, f64)> = {
                    let Some(input) = poses.next_pose() else {
                        break;
                    };
                    sets.iter()
                        .map(|t| {
                            nonlinear_scalar(
                                settings,
                                robot,
                                input.q,
                                input.position,
                                input.orientation,
                                t,
                            )
                        })
                        .collect()
                };
                poses.values(&values);
            },
        }
    }

    /// The values at one pose: per set, (position m, orientation rad).
    pub fn at(&self, input: PoseInput<'_>) -> Vec<(f64, f64)> {
        let mut one = OnePose::new(input);
        self.run(&mut one);
        one.values
    }
}

/// A [`PoseStream`] of one pose that keeps its values.
struct OnePose<'a> {
    input: Option<PoseInput<'a>>,
    values: Vec<(f64, f64)>,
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
mod tests {
    use super::*;
    use crate::error_model::parameter_jacobian;
    use crate::kinematics::{Frame, Link};
    use crate::measures::Distribution;
    use nalgebra::Matrix6xX;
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
    struct Poses {
        poses: Vec<(Vec<f64>, DMatrix<f64>, DMatrix<f64>)>,
        next: usize,
        values: Vec<Vec<(f64, f64)>>,
    }

    impl Poses {
        fn new(chain: &Chain, qs: Vec<Vec<f64>>) -> Self {
            let rows = |j: &Matrix6xX<f64>, from: usize| {
                DMatrix::from_fn(3, j.ncols(), |r, c| j[(from + r, c)])
            };
            let poses = qs
                .into_iter()
                .map(|q| {
                    let j = parameter_jacobian(chain, &q);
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

    /// Tolerance sets of a random chain: some sources exact, lengths to 0.1 mm and angles to
    /// 0.1 mrad, scaled per set.
    fn random_sets(rng: &mut Xoshiro256PlusPlus, chain: &Chain) -> Vec<Vec<f64>> {
        let s = source_count(chain.dof());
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
            let sets = random_sets(&mut rng, &chain);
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
                    let bits = |p: &Poses| -> Vec<u64> {
                        p.values
                            .iter()
                            .flatten()
                            .flat_map(|&(a, b)| [a.to_bits(), b.to_bits()])
                            .collect()
                    };
                    assert_eq!(bits(&other), bits(&portable), "{isa:?} {measure:?} {case}");
                }
                for ((q, position, orientation), values) in
                    portable.poses.iter().zip(&portable.values)
                {
                    for (t, &(p, o)) in sets.iter().zip(values) {
                        let (ep, eo) =
                            nonlinear_reference(&settings, &chain, q, position, orientation, t);
                        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs() + 1e-17;
                        assert!(close(p, ep), "{measure:?} {case}: position {p} vs {ep}");
                        assert!(close(o, eo), "{measure:?} {case}: orientation {o} vs {eo}");
                    }
                }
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
