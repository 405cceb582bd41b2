//! One piece of the Monte Carlo: the robots of one chunk at the poses of one block, evaluated
//! [`lanes`](crate::kinematics::lanes) robots at a time by the lane kernel of their chain model
//! (DH or frames).

use super::stream::{Binning, Moments};
use super::{CHUNK, LinearPrediction, Simulation, mix};
use crate::error_model::lanes::{as_built_frame_lane, as_built_lane};
use crate::error_model::{Robot, frames, source_count};
use crate::kinematics::frames::FrameChain;
use crate::kinematics::lanes::dh::{
    LaneLink, LanePose, LaneTool, PoseLink, ToolPose, lane_pose, pose_error, tool_pose,
};
use crate::kinematics::lanes::frames::{FrameLanes, PoseMotion, frame_tool_pose};
use crate::kinematics::lanes::{LaneKernel, Simd};
use crate::kinematics::{Chain, Convention};
use crate::measures::Distribution;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// What a block of poses shares across its chunks: per pose the nominal link data, the nominal
/// tool pose and the histogram bins.
pub(super) struct Block {
    /// The first pose's index.
    pub first: usize,
    /// `dof` entries per pose, pose after pose.
    pub pose_links: Vec<PoseLink>,
    pub nominal: Vec<ToolPose>,
    /// A frame chain's motions, one per joint, pose after pose (empty for a DH chain).
    pub motions: Vec<PoseMotion>,
    /// (position, orientation) bins per pose.
    pub bins: Vec<(Binning, Binning)>,
    /// The linear predictions per pose.
    pub linear: Vec<LinearPrediction>,
}

impl Block {
    pub fn len(&self) -> usize {
        self.nominal.len()
    }
}

/// The statistics of one chunk's robots at one block's poses.
pub(super) struct Piece {
    pub robots: u64,
    /// (position, orientation) per pose of the block, sums in robot order.
    pub moments: Vec<[Moments; 2]>,
    /// Per pose of the block its position then its orientation histogram slots: at most
    /// [`CHUNK`] robots count in a slot, so 16 bits are enough.
    pub counts: Vec<u16>,
    /// Robots meeting every target, per pose of the block.
    pub within: Vec<u32>,
    /// The histograms over every pose of the block: position, orientation.
    pub overall: [Vec<u32>; 2],
}

const _: () = assert!(CHUNK <= u16::MAX as u64, "a chunk's counts fit in 16 bits");

impl Piece {
    /// Chunk `chunk`'s piece at `poses` poses, nothing counted yet.
    fn empty(sim: &Simulation<'_>, chunk: u64, poses: usize) -> Piece {
        Piece {
            robots: (sim.options.draws.samples - chunk * CHUNK).min(CHUNK),
            moments: vec![[Moments::default(); 2]; poses],
            counts: vec![0; 2 * sim.pose_slots * poses],
            within: vec![0; poses],
            overall: [sim.overall.0.zeros(), sim.overall.1.zeros()],
        }
    }

    /// The histograms over every pose of the block, and the counters of each pose in turn.
    #[inline(always)]
    fn split(
        &mut self,
        slots: usize,
    ) -> (&mut [Vec<u32>; 2], impl Iterator<Item = PoseCounts<'_>>) {
        let per_pose = self
            .moments
            .iter_mut()
            .zip(self.counts.chunks_exact_mut(2 * slots))
            .zip(&mut self.within)
            .map(|((moments, counts), within)| PoseCounts {
                moments,
                counts,
                within,
            });
        (&mut self.overall, per_pose)
    }
}

/// The counters of one pose of a piece.
struct PoseCounts<'a> {
    moments: &'a mut [Moments; 2],
    /// The position histogram's slots, then the orientation histogram's.
    counts: &'a mut [u16],
    within: &'a mut u32,
}

impl PoseCounts<'_> {
    /// Counts one robot's errors `pos` and `ori` at this pose (histogram `bins`) and in the
    /// histograms over every pose of the block (`overall`).
    #[inline(always)]
    fn push(
        &mut self,
        sim: &Simulation<'_>,
        overall: &mut [Vec<u32>; 2],
        bins: &(Binning, Binning),
        targets: Targets,
        pos: f64,
        ori: f64,
    ) {
        let (pos_counts, ori_counts) = self.counts.split_at_mut(sim.pose_slots);
        sim.overall.0.push(&mut overall[0], pos);
        sim.overall.1.push(&mut overall[1], ori);
        self.moments[0].push(pos);
        self.moments[1].push(ori);
        bins.0.push(pos_counts, pos);
        bins.1.push(ori_counts, ori);
        *self.within += targets.met(pos, ori);
    }
}

/// The simulation's targets, an absent one infinite.
#[derive(Clone, Copy)]
struct Targets {
    /// Whether either target is given: with none, no robot is counted as meeting them.
    any: bool,
    position: f64,
    orientation: f64,
}

impl Targets {
    fn of(sim: &Simulation<'_>) -> Targets {
        let t = sim.options.thresholds;
        Targets {
            any: t.any(),
            position: t.position.unwrap_or(f64::INFINITY),
            orientation: t.orientation.unwrap_or(f64::INFINITY),
        }
    }

    /// 1 if errors `pos` and `ori` meet every target, else 0.
    #[inline(always)]
    fn met(self, pos: f64, ori: f64) -> u32 {
        u32::from(self.any && pos <= self.position && ori <= self.orientation)
    }
}

/// The random stream of chunk `chunk`, from which its robots are drawn one after another.
fn stream(sim: &Simulation<'_>, chunk: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(mix(sim.options.draws.seed) ^ chunk)
}

/// Draws one robot's sources from `rng` into `delta` (the sources not drawn are left alone).
#[inline(always)]
fn draw(sim: &Simulation<'_>, rng: &mut Xoshiro256PlusPlus, delta: &mut [f64]) {
    let uniform = sim.options.draws.distribution == Distribution::Uniform;
    for &(i, scale) in &sim.drawn {
        delta[i] = if uniform {
            scale * (2.0 * rng.random::<f64>() - 1.0)
        } else {
            scale * rng.sample::<f64, _>(StandardNormal)
        };
    }
}

/// The nominal tool poses of a block, from the exact robot in lane 0.
pub(super) struct NominalKernel<'a> {
    pub chain: &'a Chain,
    pub pose_links: &'a [PoseLink],
}

impl LaneKernel for NominalKernel<'_> {
    type Output = Vec<ToolPose>;

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) -> Vec<ToolPose> {
        let n = self.chain.dof();
        let mut exact = vec![LaneLink::<N>::default(); n];
        let mut tool = [[0.0; N]; 3];
        as_built_lane(
            self.chain,
            &vec![0.0; source_count(n)],
            0,
            &mut exact,
            &mut tool,
        );
        let mut out = Vec::with_capacity(self.pose_links.len() / n.max(1));
        for pl in self.pose_links.chunks_exact(n) {
            let pose: LanePose<V> = match self.chain.convention {
                Convention::Modified => tool_pose::<true, N, V>(&exact, &tool, pl),
                Convention::Standard => tool_pose::<false, N, V>(&exact, &tool, pl),
            };
            out.push(lane_pose(&pose, 0));
        }
        out
    }
}

/// The nominal tool poses of a frame chain's block, from the exact robot in lane 0.
pub(super) struct FrameNominalKernel<'a> {
    pub chain: &'a FrameChain,
    /// One motion per joint, pose after pose.
    pub motions: &'a [PoseMotion],
    pub poses: usize,
}

impl LaneKernel for FrameNominalKernel<'_> {
    type Output = Vec<ToolPose>;

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) -> Vec<ToolPose> {
        let mut robots = FrameRobots::<N>::new(self.chain);
        robots.set(0, &vec![0.0; frames::source_count(self.chain)]);
        let j = self.chain.joints.len();
        (0..self.poses)
            .map(|k| {
                let m = &self.motions[k * j..k * j + j];
                lane_pose(&frame_tool_pose::<N, V>(&robots.copies, m), 0)
            })
            .collect()
    }
}

/// The robots of a lane group: each lane set from its source errors, all evaluated at a pose
/// of a block.
trait LaneRobots<const N: usize, V: Simd<N>> {
    /// Lane `lane` becomes the robot with source errors `delta`.
    fn set(&mut self, lane: usize, delta: &[f64]);
    /// The tool poses (base left out) at pose `k` of `block`.
    fn at(&self, block: &Block, k: usize) -> LanePose<V>;
}

/// DH robots in lanes, for one convention (`MODIFIED`).
struct DhRobots<'a, const MODIFIED: bool, const N: usize> {
    chain: &'a Chain,
    links: Vec<LaneLink<N>>,
    tool: LaneTool<N>,
}

impl<'a, const MODIFIED: bool, const N: usize> DhRobots<'a, MODIFIED, N> {
    fn new(chain: &'a Chain) -> Self {
        DhRobots {
            chain,
            links: vec![LaneLink::default(); chain.dof()],
            tool: [[0.0; N]; 3],
        }
    }
}

impl<const MODIFIED: bool, const N: usize, V: Simd<N>> LaneRobots<N, V>
    for DhRobots<'_, MODIFIED, N>
{
    #[inline(always)]
    fn set(&mut self, lane: usize, delta: &[f64]) {
        as_built_lane(self.chain, delta, lane, &mut self.links, &mut self.tool);
    }

    #[inline(always)]
    fn at(&self, block: &Block, k: usize) -> LanePose<V> {
        let n = self.chain.dof();
        tool_pose::<MODIFIED, N, V>(&self.links, &self.tool, &block.pose_links[k * n..k * n + n])
    }
}

/// Frame-chain robots in lanes, and the as-built chain each is made from in turn.
struct FrameRobots<'a, const N: usize> {
    chain: &'a FrameChain,
    built: FrameChain,
    copies: FrameLanes<N>,
}

impl<'a, const N: usize> FrameRobots<'a, N> {
    fn new(chain: &'a FrameChain) -> Self {
        FrameRobots {
            chain,
            built: chain.clone(),
            copies: FrameLanes::new(chain.joints.len()),
        }
    }

    fn set(&mut self, lane: usize, delta: &[f64]) {
        as_built_frame_lane(self.chain, delta, &mut self.built, lane, &mut self.copies);
    }
}

impl<const N: usize, V: Simd<N>> LaneRobots<N, V> for FrameRobots<'_, N> {
    #[inline(always)]
    fn set(&mut self, lane: usize, delta: &[f64]) {
        FrameRobots::set(self, lane, delta);
    }

    #[inline(always)]
    fn at(&self, block: &Block, k: usize) -> LanePose<V> {
        let j = self.chain.joints.len();
        frame_tool_pose::<N, V>(&self.copies, &block.motions[k * j..k * j + j])
    }
}

/// Simulates the robots of one chunk at the poses of one block.
pub(super) struct PieceKernel<'a> {
    pub sim: &'a Simulation<'a>,
    pub block: &'a Block,
    pub chunk: u64,
}

impl LaneKernel for PieceKernel<'_> {
    type Output = Piece;

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) -> Piece {
        match self.sim.chain {
            Robot::Dh(c) if c.convention == Convention::Modified => {
                self.run_with::<N, V, _>(DhRobots::<true, N>::new(c))
            }
            Robot::Dh(c) => self.run_with::<N, V, _>(DhRobots::<false, N>::new(c)),
            Robot::Frames(c) => self.run_with::<N, V, _>(FrameRobots::<N>::new(c)),
        }
    }
}

impl PieceKernel<'_> {
    /// [`LaneKernel::run`] for one kind of robots, fixed at compile time.
    #[inline(always)]
    fn run_with<const N: usize, V: Simd<N>, R: LaneRobots<N, V>>(self, mut robots: R) -> Piece {
        let (sim, block) = (self.sim, self.block);
        let mut rng = stream(sim, self.chunk);
        let slots = sim.pose_slots;
        let mut piece = Piece::empty(sim, self.chunk, block.len());
        let mut delta = vec![0.0; sim.chain.source_count()];
        let targets = Targets::of(sim);
        let (tpv, tov) = (V::splat(targets.position), V::splat(targets.orientation));
        let mut left = piece.robots;
        while left > 0 {
            // Robots are drawn one after another from the chunk's stream, whatever the lanes;
            // unused lanes of the last group hold the exact robot and are not counted.
            let live = left.min(N as u64) as usize;
            left -= live as u64;
            for lane in 0..N {
                if lane < live {
                    draw(sim, &mut rng, &mut delta);
                } else {
                    delta.fill(0.0);
                }
                robots.set(lane, &delta);
            }
            let (overall, per_pose) = piece.split(slots);
            for (k, mut here) in per_pose.enumerate() {
                let actual = robots.at(block, k);
                let (pos, ori) = pose_error(&actual, &block.nominal[k]);
                let bins = &block.bins[k];
                if live == N {
                    let (pos_counts, ori_counts) = here.counts.split_at_mut(slots);
                    sim.overall.0.push_lanes(&mut overall[0], pos);
                    sim.overall.1.push_lanes(&mut overall[1], ori);
                    bins.0.push_lanes(pos_counts, pos);
                    bins.1.push_lanes(ori_counts, ori);
                    // The moments are sums in robot order, as in the partial group below.
                    for (&pos, &ori) in pos.store().iter().zip(&ori.store()) {
                        here.moments[0].push(pos);
                        here.moments[1].push(ori);
                    }
                    if targets.any {
                        *here.within += (pos.le(tpv) & ori.le(tov)).count_ones();
                    }
                    continue;
                }
                for (&pos, &ori) in pos.store().iter().zip(&ori.store()).take(live) {
                    here.push(sim, overall, bins, targets, pos, ori);
                }
            }
        }
        piece
    }
}
