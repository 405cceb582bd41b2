//! The nonlinear value of a measure for a frame chain (URDF), in the lanes of the frame kernel
//! ([`crate::kinematics::lanes::frames`]): the same definition as
//! [`nonlinear_scalar`](super::nonlinear::nonlinear_scalar), the nominal chain in lane 0 and
//! every vertex of every tolerance set in the lanes after it.
//!
//! A vertex shifts each source by `σ h` with a sign `σ ∈ {−1, 0, +1}`, its resolutions folded
//! into the origins as in the Monte Carlo. The paper's and rss vertices do not depend on the
//! pose and are filled once ([`as_built_frame_lane`]). The worst case's take the signs (±1) of
//! each pose's Jacobian rows ([`Nonlinear::signs`]) and are filled pose by pose: per joint its
//! origin's rotation errors and its zero offset and resolution take one of at most 32 sign
//! patterns, each pattern's origin tabulated once per set ([`JointTable`]), so a vertex's
//! origins are table look-ups plus the translation errors `σ h`. Per pose the joint motions are
//! computed once for every lane ([`pose_motions_into`]).

use super::Measure;
use super::Settings;
use super::nonlinear::{
    LanePlan, Nonlinear, PoseStream, Run, SIGNED_LANES, SetLanes, VERTICES, deviations, fixed_sign,
};
use crate::error_model::frames::source_count;
use crate::error_model::lanes::as_built_frame_lane;
use crate::kinematics::Frame;
use crate::kinematics::frames::{FrameChain, axis_rotation};
use crate::kinematics::lanes::frames::{
    FrameLanes, PoseMotion, frame_tool_pose, pose_motions_into,
};
use crate::kinematics::lanes::{Isa, Simd};
use nalgebra::Vector3;

/// One joint of one tolerance set: its as-built origin for every sign pattern of its rotation
/// errors `rx, ry, rz` and, for a moving joint, its zero offset and resolution (bit `k` set:
/// the `k`-th of these at `+h`, clear: at `−h`; a source with `h = 0` gives the same origin
/// either way). The translation errors are added per vertex.
struct JointTable {
    /// Source indices: the six origin errors, then the offset and the resolution if it moves.
    sources: [usize; 8],
    moving: bool,
    /// Per pattern the origin rotation and the translation the folded motion adds (a prismatic
    /// joint's; zero for a revolute or fixed joint).
    origins: Vec<Frame>,
}

/// One tolerance set, tabulated for a frame chain.
struct SetTable {
    /// Per source the amplitude `h` (0 where the source does not vary).
    h: Vec<f64>,
    /// Sources with `h > 0`, ascending.
    varied: Vec<usize>,
    joints: Vec<JointTable>,
}

impl SetTable {
    fn new(chain: &FrameChain, h: Vec<f64>) -> Self {
        let s = source_count(chain);
        let first_resolution = s - chain.dof();
        let mut c = 0;
        let mut moving_index = 0;
        let joints = chain
            .joints
            .iter()
            .map(|joint| {
                let moving = joint.motion.is_moving();
                let mut sources = [0; 8];
                for (k, slot) in sources.iter_mut().take(6).enumerate() {
                    *slot = c + k;
                }
                c += 6;
                if moving {
                    sources[6] = c;
                    sources[7] = first_resolution + moving_index;
                    c += 1;
                    moving_index += 1;
                }
                let patterns = if moving { 32 } else { 8 };
                let origins = (0..patterns)
                    .map(|bits| {
                        let sign = |k: usize| if bits >> k & 1 == 1 { 1.0 } else { -1.0 };
                        let e = |k: usize, src: usize| sign(k) * h[src];
                        // As in `perturb_into`: R(rpy) · Rx(rx) · Ry(ry) · Rz(rz), then the
                        // zero offset's motion, then (as in the Monte Carlo) the resolution's.
                        let small = axis_rotation(&Vector3::x_axis(), e(0, sources[3]))
                            * axis_rotation(&Vector3::y_axis(), e(1, sources[4]))
                            * axis_rotation(&Vector3::z_axis(), e(2, sources[5]));
                        let mut origin = Frame {
                            r: joint.origin.r * small,
                            p: Vector3::zeros(),
                        };
                        if moving {
                            origin = origin * joint.motion.transform(e(3, sources[6]));
                            let res = e(4, sources[7]);
                            if res != 0.0 {
                                origin = origin * joint.motion.transform(res);
                            }
                        }
                        origin
                    })
                    .collect();
                JointTable {
                    sources,
                    moving,
                    origins,
                }
            })
            .collect();
        let varied = (0..h.len()).filter(|&s| h[s] > 0.0).collect();
        SetTable { h, varied, joints }
    }

    /// Sets lane `lane` of `copies` to the chain shifted by `σₛ hₛ`, `sigma(s)` the sign of
    /// source `s`: ±1 (any where `hₛ = 0`), as in a worst-case vertex.
    #[inline]
    fn fill<const N: usize>(
        &self,
        chain: &FrameChain,
        sigma: impl Fn(usize) -> f64,
        lane: usize,
        copies: &mut FrameLanes<N>,
    ) {
        for (j, (table, joint)) in self.joints.iter().zip(&chain.joints).enumerate() {
            let src = &table.sources;
            let mut bits = 0;
            let patterns = if table.moving { 5 } else { 3 };
            for k in 0..patterns {
                if sigma(src[3 + k]) > 0.0 {
                    bits |= 1 << k;
                }
            }
            let o = &table.origins[bits];
            let d = |k: usize| sigma(src[k]) * self.h[src[k]];
            let p = joint.origin.p + Vector3::new(d(0), d(1), d(2)) + o.p;
            copies.set_origin(lane, j, &Frame { r: o.r, p });
        }
        let tool = source_count(chain) - chain.dof() - 3;
        for (axis, t) in copies.tool.iter_mut().enumerate() {
            t[lane] = chain.tool.p[axis] + sigma(tool + axis) * self.h[tool + axis];
        }
    }
}

/// One measure's nonlinear values for several tolerance sets of a frame chain, pose after pose.
pub(crate) struct FrameNonlinear<'a> {
    chain: &'a FrameChain,
    layout: SetLanes<SetTable>,
}

impl<'a> FrameNonlinear<'a> {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI, 0 where a source
    /// does not vary).
    pub fn new(settings: &Settings, chain: &'a FrameChain, sets: &[&[f64]]) -> Self {
        debug_assert!(sets.iter().all(|t| t.len() == source_count(chain)));
        let layout = SetLanes::new(settings, sets, |h| SetTable::new(chain, h));
        FrameNonlinear { chain, layout }
    }

    /// Evaluates every pose of `poses`, with the widest lanes of this processor.
    pub fn run(&self, poses: &mut dyn PoseStream) {
        Isa::detect().run(Run { plan: self, poses })
    }

    /// [`Self::run`] with lanes `isa` (which must be supported); every choice gives the same bits.
    #[cfg(test)]
    pub fn run_on(&self, isa: Isa, poses: &mut dyn PoseStream) {
        isa.run(Run { plan: self, poses })
    }

    /// Lanes of `groups` groups: the nominal chain everywhere but the vertices, and the paper's
    /// and rss vertices (the worst case's are filled per pose).
    fn fill_fixed<const N: usize>(&self, groups: &mut [FrameLanes<N>]) {
        let exact = vec![0.0; source_count(self.chain)];
        let mut scratch = self.chain.clone();
        let lanes = groups.len() * N;
        for lane in 0..lanes {
            as_built_frame_lane(
                self.chain,
                &exact,
                &mut scratch,
                lane % N,
                &mut groups[lane / N],
            );
        }
        if self.layout.measure == Measure::WorstCase {
            return;
        }
        let mut delta = exact;
        for (set, offset, vertices) in self.layout.placed() {
            for v in 0..vertices {
                for (s, d) in delta.iter_mut().enumerate() {
                    *d = f64::from(fixed_sign(self.layout.measure, &set.h, &set.varied, v, s))
                        * set.h[s];
                }
                let lane = offset + v;
                as_built_frame_lane(
                    self.chain,
                    &delta,
                    &mut scratch,
                    lane % N,
                    &mut groups[lane / N],
                );
            }
        }
    }
}

impl LanePlan for FrameNonlinear<'_> {
    #[inline(always)]
    fn run_lanes<const N: usize, V: Simd<N>>(&self, poses: &mut dyn PoseStream) {
        let chain = self.chain;
        let layout = &self.layout;
        let mut groups: Vec<FrameLanes<N>> = (0..layout.lanes.div_ceil(N))
            .map(|_| FrameLanes::new(chain.joints.len()))
            .collect();
        self.fill_fixed(&mut groups);
        let mut motions = vec![PoseMotion::Fixed; chain.joints.len()];
        let mut sign = vec![[0.0; SIGNED_LANES]; source_count(chain)];
        let mut dev = vec![[[0.0; N]; 6]; groups.len()];
        let mut out = vec![(0.0, 0.0); layout.sets.len()];
        while let Some(input) = poses.next_pose() {
            pose_motions_into(chain, input.q, &mut motions);
            if layout.measure == Measure::WorstCase {
                Nonlinear::signs(&input, &mut sign);
                for (set, &offset) in layout.sets.iter().zip(&layout.offsets) {
                    for (v, lane) in (offset..offset + VERTICES).enumerate() {
                        set.fill(chain, |s| sign[s][v], lane % N, &mut groups[lane / N]);
                    }
                }
            }
            deviations(&mut dev, &chain.base.r, |g| {
                frame_tool_pose::<N, V>(&groups[g], &motions)
            });
            layout.combine(&layout.offsets, &dev, &mut out);
            poses.values(&out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error_model::Robot;
    use crate::error_model::frames::parameter_jacobian;
    use crate::kinematics::frames::testing::chain_and_pose;
    use crate::measures::Distribution;
    use crate::measures::nonlinear::tests::{Poses, random_sets};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

        /// Over random frame chains (revolute, prismatic and fixed joints on oblique axes, random
        /// origins, base and tool), poses, tolerance sets (some sources exact) and every measure,
        /// the frame kernel agrees with the one-chain-at-a-time definition to rounding (relative
        /// 1e-9 of values near 1e-4), and every lane type gives the portable bits.
        #[test]
        fn frame_kernel_matches_the_definition_and_portable_bits(
            (chain, q) in chain_and_pose(),
            seed in 0u64..1_000_000,
        ) {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let sets = random_sets(&mut rng, source_count(&chain));
            let set_refs: Vec<&[f64]> = sets.iter().map(Vec::as_slice).collect();
            let scale = rng.random_range(0.2..1.5);
            let qs: Vec<Vec<f64>> = vec![q.clone(), q.iter().map(|x| x * scale).collect()];
            let robot = Robot::Frames(chain.clone());
            let poses = || Poses::with(qs.clone(), |q| parameter_jacobian(&chain, q));
            for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
                let settings = Settings {
                    measure,
                    distribution: Distribution::Normal { k: 2.0 },
                };
                let plan = FrameNonlinear::new(&settings, &chain, &set_refs);
                let mut portable = poses();
                plan.run_on(Isa::Portable, &mut portable);
                for isa in Isa::vector_or_skip() {
                    let mut other = poses();
                    plan.run_on(isa, &mut other);
                    proptest::prop_assert_eq!(other.bits(), portable.bits(), "{:?}", isa);
                }
                let departure = portable.departure(&settings, &robot, &sets, 1e-16);
                proptest::prop_assert_eq!(departure, None);
            }
        }
    }
}
