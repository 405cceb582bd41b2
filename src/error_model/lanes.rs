//! The as-built chain of the error model in the lanes of the DH kernel
//! ([`crate::kinematics::lanes::dh`]): [`perturb`](super::perturb) for one lane; and of the frame
//! chain's ([`crate::kinematics::lanes::frames`]).

use super::{frames, source_count};
use crate::kinematics::frames::{FrameChain, Motion};
use crate::kinematics::lanes::dh::{LaneLink, LaneTool};
use crate::kinematics::lanes::frames::FrameLanes;
use crate::kinematics::trig::sin_cos_small;
use crate::kinematics::{Chain, JointKind};

/// Sets lane `lane` of `links` and `tool` to the chain with every source shifted by `delta`
/// (source order, SI): the lane form of [`perturb`](super::perturb).
///
/// A joint's resolution error adds to its zero offset (θ of a revolute joint, d of a prismatic
/// one), as the joint variable does.
pub(crate) fn as_built_lane<const N: usize>(
    chain: &Chain,
    delta: &[f64],
    lane: usize,
    links: &mut [LaneLink<N>],
    tool: &mut LaneTool<N>,
) {
    let n = chain.dof();
    set_lane(chain, delta, lane, links, tool, |j, joint| {
        let resolution = delta[4 * n + 3 + j];
        let (dt, dd) = match joint {
            JointKind::Revolute => (delta[4 * j + 3] + resolution, delta[4 * j + 2]),
            JointKind::Prismatic => (delta[4 * j + 3], delta[4 * j + 2] + resolution),
        };
        (dt.sin_cos(), dd)
    });
}

/// Sets lane `lane` of `links` and `tool` to the chain with its static sources shifted by
/// `delta` (source order, SI; the joint-resolution entries are left out): the robot whose joints
/// are then moved by [`joint_errors_lane`]. The angle errors' sines and cosines are
/// [`sin_cos_small`]'s.
pub(crate) fn static_lane<const N: usize>(
    chain: &Chain,
    delta: &[f64],
    lane: usize,
    links: &mut [LaneLink<N>],
    tool: &mut LaneTool<N>,
) {
    set_lane(chain, delta, lane, links, tool, |j, _| {
        (sin_cos_small(delta[4 * j + 3]), delta[4 * j + 2])
    });
}

/// Lane `lane` of the chain shifted by `delta`, each joint's angle error (sine, cosine) and
/// offset error given by `joint(j, kind)`.
#[inline(always)]
fn set_lane<const N: usize>(
    chain: &Chain,
    delta: &[f64],
    lane: usize,
    links: &mut [LaneLink<N>],
    tool: &mut LaneTool<N>,
    joint: impl Fn(usize, JointKind) -> ((f64, f64), f64),
) {
    let n = chain.dof();
    debug_assert_eq!(delta.len(), source_count(n));
    for (j, (link, slot)) in chain.links.iter().zip(links.iter_mut()).enumerate() {
        let twist = (link.alpha + delta[4 * j]).sin_cos();
        let (dt, dd) = joint(j, link.joint);
        slot.set(lane, link, twist, delta[4 * j + 1], dt, dd);
    }
    for (axis, t) in tool.iter_mut().enumerate() {
        t[lane] = chain.tool.p[axis] + delta[4 * n + axis];
    }
}

/// Moves the joints of lane `lane` of `links`, a robot made by [`static_lane`] from `delta`,
/// each by its error `dq[j]`: a revolute joint's angle error becomes `δθ + dq` (its sine and
/// cosine by [`sin_cos_small`]), a prismatic joint's offset error `δd + dq`.
#[inline]
pub(crate) fn joint_errors_lane<const N: usize>(
    chain: &Chain,
    delta: &[f64],
    dq: &[f64],
    lane: usize,
    links: &mut [LaneLink<N>],
) {
    for (j, ((link, slot), &e)) in chain.links.iter().zip(links.iter_mut()).zip(dq).enumerate() {
        match link.joint {
            JointKind::Revolute => {
                let (s, c) = sin_cos_small(delta[4 * j + 3] + e);
                slot.sdt[lane] = s;
                slot.cdt[lane] = c;
            }
            JointKind::Prismatic => slot.dd[lane] = delta[4 * j + 2] + e,
        }
    }
}

/// Sets lane `lane` of `copies` to the as-built frame chain of `chain` for source errors `delta`
/// (source order, SI): the lane form of [`frames::perturb`], each moving joint's resolution
/// folded into its origin (a motion about a fixed axis commutes with itself). `scratch` holds the
/// as-built chain ([`frames::perturb_into`]) between calls.
pub(crate) fn as_built_frame_lane<const N: usize>(
    chain: &FrameChain,
    delta: &[f64],
    scratch: &mut FrameChain,
    lane: usize,
    copies: &mut FrameLanes<N>,
) {
    frames::perturb_into(chain, delta, scratch);
    let mut resolutions = delta[frames::source_count(chain) - chain.dof()..].iter();
    for (j, joint) in scratch.joints.iter().enumerate() {
        let origin = match joint.motion {
            Motion::Fixed => joint.origin,
            motion => match *resolutions.next().expect("one resolution per moving joint") {
                0.0 => joint.origin,
                e => joint.origin * motion.transform(e),
            },
        };
        copies.set_origin(lane, j, &origin);
    }
    for (axis, t) in copies.tool.iter_mut().enumerate() {
        t[lane] = scratch.tool.p[axis];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error_model::perturb;
    use crate::kinematics::frames::fk as frames_fk;
    use crate::kinematics::lanes::dh::{
        LanePose, PoseLink, lane_pose, pose_deviation, pose_error, pose_links_into, tool_pose,
    };
    use crate::kinematics::lanes::frames::{PoseMotion, frame_tool_pose, pose_motions_into};
    use crate::kinematics::lanes::{Isa, LaneKernel, Simd};
    use crate::kinematics::{Convention, Frame, Link, fk};
    use crate::test_support::random_chain;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Source errors for copy `copy` of a lane test: copy 0 exact, then small errors, and every
    /// fifth copy a large one (angles near and beyond the series branch, up to π).
    fn random_delta(rng: &mut Xoshiro256PlusPlus, sources: usize, copy: usize) -> Vec<f64> {
        let scale = match copy % 5 {
            _ if copy == 0 => 0.0,
            0 => rng.random_range(0.01..1.5),
            1 => 1e-9,
            _ => 1e-4,
        };
        (0..sources)
            .map(|_| scale * rng.random_range(-1.0..1.0))
            .collect()
    }

    /// A chain model whose as-built copies the lane kernels evaluate.
    trait LaneChain {
        /// Its sources.
        fn sources(&self) -> usize;
        /// The tool poses (base left out) of `group`'s copies at `q`, lanes past the group
        /// exact.
        fn pose<const N: usize, V: Simd<N>>(&self, q: &[f64], group: &[Vec<f64>]) -> LanePose<V>;
        /// The base, and the tool's rotation.
        fn ends(&self) -> (Frame, Frame);
        /// The forward kinematics of the copy shifted by `delta`.
        fn fk_of(&self, q: &[f64], delta: &[f64]) -> Frame;
        /// The forward kinematics of the chain itself.
        fn nominal_fk(&self, q: &[f64]) -> Frame;
    }

    impl LaneChain for Chain {
        fn sources(&self) -> usize {
            source_count(self.dof())
        }

        #[inline(always)]
        fn pose<const N: usize, V: Simd<N>>(&self, q: &[f64], group: &[Vec<f64>]) -> LanePose<V> {
            let mut pose = vec![PoseLink::default(); self.dof()];
            pose_links_into(self, q, &mut pose);
            let mut links = vec![LaneLink::<N>::default(); self.dof()];
            let mut tool: LaneTool<N> = [[0.0; N]; 3];
            let zero = vec![0.0; self.sources()];
            for lane in 0..N {
                let delta = group.get(lane).unwrap_or(&zero);
                as_built_lane(self, delta, lane, &mut links, &mut tool);
            }
            match self.convention {
                Convention::Modified => tool_pose::<true, N, V>(&links, &tool, &pose),
                Convention::Standard => tool_pose::<false, N, V>(&links, &tool, &pose),
            }
        }

        fn ends(&self) -> (Frame, Frame) {
            (self.base, Frame::from_rotation(self.tool.r))
        }

        fn fk_of(&self, q: &[f64], delta: &[f64]) -> Frame {
            let (built, q) = perturb(self, q, delta);
            fk(&built, &q)
        }

        fn nominal_fk(&self, q: &[f64]) -> Frame {
            fk(self, q)
        }
    }

    impl LaneChain for FrameChain {
        fn sources(&self) -> usize {
            frames::source_count(self)
        }

        #[inline(always)]
        fn pose<const N: usize, V: Simd<N>>(&self, q: &[f64], group: &[Vec<f64>]) -> LanePose<V> {
            let mut motions = vec![PoseMotion::Fixed; self.joints.len()];
            pose_motions_into(self, q, &mut motions);
            let mut scratch = self.clone();
            let mut copies = FrameLanes::<N>::new(self.joints.len());
            let zero = vec![0.0; self.sources()];
            for lane in 0..N {
                let delta = group.get(lane).unwrap_or(&zero);
                as_built_frame_lane(self, delta, &mut scratch, lane, &mut copies);
            }
            frame_tool_pose(&copies, &motions)
        }

        fn ends(&self) -> (Frame, Frame) {
            (self.base, Frame::from_rotation(self.tool.r))
        }

        fn fk_of(&self, q: &[f64], delta: &[f64]) -> Frame {
            let (built, q) = frames::perturb(self, q, delta);
            frames_fk(&built, &q)
        }

        fn nominal_fk(&self, q: &[f64]) -> Frame {
            frames_fk(self, q)
        }
    }

    /// A lane kernel on `deltas` as-built copies of a chain at one pose: every tool pose, error
    /// and deviation against copy 0 (the exact chain), as bits.
    struct Kernel<'a, C> {
        chain: &'a C,
        q: &'a [f64],
        deltas: &'a [Vec<f64>],
    }

    impl<C: LaneChain> LaneKernel for Kernel<'_, C> {
        type Output = Vec<u64>;

        #[inline(always)]
        fn run<const N: usize, V: Simd<N>>(self) -> Vec<u64> {
            let mut out = Vec::new();
            let mut nominal = None;
            let base = self.chain.ends().0.r;
            for group in self.deltas.chunks(N) {
                let actual: LanePose<V> = self.chain.pose(self.q, group);
                let nominal = *nominal.get_or_insert(lane_pose(&actual, 0));
                let (pos, ori) = pose_error(&actual, &nominal);
                let dev = pose_deviation(&actual, &nominal, &base);
                for lane in 0..group.len() {
                    let t = lane_pose(&actual, lane);
                    out.extend(t.r.as_flattened().iter().chain(&t.p).map(|x| x.to_bits()));
                    out.push(pos.store()[lane].to_bits());
                    out.push(ori.store()[lane].to_bits());
                    out.extend(dev.iter().map(|row| row[lane].to_bits()));
                }
            }
            out
        }
    }

    /// `deltas` random copies (see [`random_delta`]) of `chain` at `q`: every lane type gives the
    /// portable bits, and those equal the forward kinematics of the perturbed chain (T = base ·
    /// T_lanes · tool rotation) to 1e-12, the errors and deviations too.
    fn assert_kernel_matches_portable_and_fk<C: LaneChain>(
        chain: &C,
        q: &[f64],
        deltas: &[Vec<f64>],
        what: &str,
    ) {
        let kernel = || Kernel { chain, q, deltas };
        let portable = Isa::Portable.run(kernel());
        for isa in Isa::vector_or_skip() {
            assert_eq!(isa.run(kernel()), portable, "{isa:?}, {what}");
        }
        let nominal = chain.nominal_fk(q);
        let (base, tool) = chain.ends();
        for (delta, bits) in deltas.iter().zip(portable.chunks_exact(20)) {
            let x: Vec<f64> = bits.iter().map(|&b| f64::from_bits(b)).collect();
            let r = Matrix3::from_fn(|i, k| x[3 * k + i]);
            let p = Vector3::new(x[9], x[10], x[11]);
            let got = base * Frame { r, p } * tool;
            let expected = chain.fk_of(q, delta);
            assert_relative_eq!(got.r, expected.r, epsilon = 1e-12);
            assert_relative_eq!(got.p, expected.p, epsilon = 1e-12);
            let dp = expected.p - nominal.p;
            let rv = expected.rotation_error(&nominal);
            assert_relative_eq!(x[12], dp.norm(), epsilon = 1e-12);
            assert_relative_eq!(x[13], rv.norm(), epsilon = 1e-12);
            assert_relative_eq!(Vector3::new(x[14], x[15], x[16]), dp, epsilon = 1e-12);
            assert_relative_eq!(Vector3::new(x[17], x[18], x[19]), rv, epsilon = 1e-12);
        }
    }

    /// Over random chains, poses and perturbations, every lane type gives the portable bits for the
    /// tool poses, the errors and the deviations, and those equal the crate's forward kinematics of
    /// the perturbed chain: positions and rotation vectors to 1e-12, the error norms to 1e-12 too.
    #[test]
    fn dh_kernel_matches_portable_and_fk() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for case in 0..200 {
            let convention = if case % 2 == 0 {
                Convention::Modified
            } else {
                Convention::Standard
            };
            let chain = random_chain(&mut rng, convention);
            let n = chain.dof();
            let q: Vec<f64> = (0..n).map(|_| rng.random_range(-3.2..3.2)).collect();
            let sources = source_count(n);
            let copies = rng.random_range(1..=19);
            let deltas: Vec<Vec<f64>> = (0..copies)
                .map(|c| random_delta(&mut rng, sources, c))
                .collect();
            assert_kernel_matches_portable_and_fk(&chain, &q, &deltas, &format!("case {case}"));
        }
    }

    /// Beyond the series' range the rotation vector comes from the exact branch: a single
    /// joint turned by δθ deviates by δθ about its axis, up to nearly a half turn.
    #[test]
    fn large_angles_take_the_exact_branch() {
        let chain = Chain::new(
            Convention::Standard,
            vec![Link::revolute(0.0, 1.0, 0.0, 0.0)],
        );
        let turns = [0.0, 0.009, 0.011, 0.5, 2.5, 3.1];
        let deltas: Vec<Vec<f64>> = turns
            .iter()
            .map(|&dt| {
                let mut delta = vec![0.0; source_count(1)];
                delta[3] = dt;
                delta
            })
            .collect();
        for isa in [Isa::Portable].into_iter().chain(Isa::vector_or_skip()) {
            let x: Vec<f64> = isa
                .run(Kernel {
                    chain: &chain,
                    q: &[0.3],
                    deltas: &deltas,
                })
                .iter()
                .map(|&b| f64::from_bits(b))
                .collect();
            for (copy, &dt) in x.chunks_exact(x.len() / turns.len()).zip(&turns) {
                assert_relative_eq!(copy[13], dt, epsilon = 1e-12);
                assert_relative_eq!(copy[19], dt, epsilon = 1e-12);
                assert_relative_eq!(copy[12], 2.0 * (dt / 2.0).sin(), epsilon = 1e-12);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]

        /// Over random frame chains (revolute, prismatic and fixed joints on oblique axes,
        /// random origins, base and tool), poses and as-built copies (exact, tiny, small and
        /// large errors, resolutions included): every lane type gives the portable bits, and
        /// those equal the forward kinematics of the perturbed chain to 1e-12, its position and
        /// orientation errors and deviations too.
        #[test]
        fn frame_kernel_matches_portable_and_fk(
            (chain, q) in crate::kinematics::frames::testing::chain_and_pose(),
            seed in 0u64..1_000_000,
            copies in 1usize..=19,
        ) {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let sources = frames::source_count(&chain);
            let deltas: Vec<Vec<f64>> = (0..copies)
                .map(|c| random_delta(&mut rng, sources, c))
                .collect();
            assert_kernel_matches_portable_and_fk(&chain, &q, &deltas, &format!("seed {seed}"));
        }
    }
}
