//! The calibrated robots of a DH chain, as many at a time as the processor has
//! [`lanes`](crate::kinematics::lanes): the lane kernel of the plain Monte Carlo
//! ([`crate::kinematics::lanes::dh`]) evaluates each group's true robots at the calibration and
//! work poses, its identified models at every Gauss–Newton step and its commanded poses.
//!
//! Each robot's draws come from its chunk's stream in the order of the one-robot simulation
//! ([`super::robots::simulate`]), robot after robot, so both give the same robots; their errors
//! agree to rounding (the lane kernel multiplies the link factors in another order). Unused
//! lanes of a chunk's last group are evaluated but not reported. Every lane type gives the
//! portable lanes' bits, so the report does not depend on the processor.

use super::robots::{Errors, RobotDraws, Setup};
use crate::calibration::simulate::gauss_newton_step;
use crate::error_model::lanes::{joint_errors_lane, static_lane};
use crate::kinematics::lanes::dh::{
    LaneLink, LanePose, LaneTool, PoseLink, ToolPose, pose_deviation, pose_links_into, tool_pose,
};
use crate::kinematics::lanes::{Isa, LaneKernel, Simd};
use crate::kinematics::{Chain, Convention};
use crate::verify::robot::NominalKernel;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The simulation of `chain`'s robots with the lanes of `isa`.
pub(super) fn simulate(
    chain: &Chain,
    setup: &Setup<'_>,
    cal: &[&[f64]],
    work: &[&[f64]],
    isa: Isa,
) -> Errors {
    let n = chain.dof();
    let links_at = |poses: &[&[f64]]| {
        let mut out = vec![PoseLink::default(); poses.len() * n];
        for (q, slot) in poses.iter().zip(out.chunks_exact_mut(n)) {
            pose_links_into(chain, q, slot);
        }
        out
    };
    let (cal_links, work_links) = (links_at(cal), links_at(work));
    let nominal = isa.run(NominalKernel {
        chain,
        pose_links: &cal_links,
    });
    setup.run_chunks(|rng, robots, out| {
        isa.run(Group {
            chain,
            setup,
            cal_links: &cal_links,
            work_links: &work_links,
            nominal: &nominal,
            rng,
            robots,
            out,
        })
    })
}

/// One chunk's robots, a lane group at a time.
struct Group<'a> {
    chain: &'a Chain,
    setup: &'a Setup<'a>,
    /// The nominal link data at the calibration and the work poses, `dof` a pose.
    cal_links: &'a [PoseLink],
    work_links: &'a [PoseLink],
    /// The nominal tool poses at the calibration poses (base left out).
    nominal: &'a [ToolPose],
    rng: &'a mut Xoshiro256PlusPlus,
    robots: usize,
    out: &'a mut Errors,
}

impl LaneKernel for Group<'_> {
    type Output = ();

    #[inline(always)]
    fn run<const N: usize, V: Simd<N>>(self) {
        match self.chain.convention {
            Convention::Modified => self.run_with::<true, N, V>(),
            Convention::Standard => self.run_with::<false, N, V>(),
        }
    }
}

/// `N` robots in lanes: their links and tool offsets.
struct Lanes<const N: usize> {
    links: Vec<LaneLink<N>>,
    tool: LaneTool<N>,
}

impl<const N: usize> Lanes<N> {
    fn new(dof: usize) -> Self {
        Lanes {
            links: vec![LaneLink::default(); dof],
            tool: [[0.0; N]; 3],
        }
    }

    /// Every lane's robot with static errors `delta(lane)`.
    #[inline(always)]
    fn set<'d>(&mut self, chain: &Chain, delta: impl Fn(usize) -> &'d [f64]) {
        for lane in 0..N {
            static_lane(chain, delta(lane), lane, &mut self.links, &mut self.tool);
        }
    }

    /// The tool poses at the pose whose link data is `pose`.
    #[inline(always)]
    fn at<const MODIFIED: bool, V: Simd<N>>(&self, pose: &[PoseLink]) -> LanePose<V> {
        tool_pose::<MODIFIED, N, V>(&self.links, &self.tool, pose)
    }
}

impl Group<'_> {
    /// [`LaneKernel::run`] for one convention (`MODIFIED`), fixed at compile time.
    #[inline(always)]
    fn run_with<const MODIFIED: bool, const N: usize, V: Simd<N>>(self) {
        let (chain, setup) = (self.chain, self.setup);
        let (n, rows) = (chain.dof(), setup.rows);
        let base = &chain.base.r;
        let iterations = setup.options.iterations;
        let mut draws: Vec<RobotDraws> = vec![setup.zero_draws(); N];
        let mut truth = Lanes::<N>::new(n);
        let mut model = Lanes::<N>::new(n);
        let mut measured: Vec<LanePose<V>> = Vec::with_capacity(setup.cal_count);
        let mut hat = vec![vec![0.0; setup.sources]; N];
        let mut residual = vec![vec![0.0; rows * setup.cal_count]; N];
        let mut step = vec![0.0; setup.linear.calibrated.len()];
        let mut errors = vec![[0.0; 6]; N * setup.work_count];
        let (mut y, mut hat_lin) = setup.linear_scratch();
        let mut left = self.robots;
        while left > 0 {
            // Robots are drawn one after another, whatever the lanes; unused lanes of the last
            // group keep the draws they had.
            let live = left.min(N);
            left -= live;
            for d in &mut draws[..live] {
                setup.draw(self.rng, d);
            }
            truth.set(chain, |lane| &draws[lane].delta);
            // The measurements: each robot at each calibration pose, its joints off by that
            // pose's draws, noise added below to the residuals.
            measured.clear();
            for k in 0..setup.cal_count {
                for (lane, d) in draws.iter().enumerate() {
                    let dq = &d.cal_dq[k * n..(k + 1) * n];
                    joint_errors_lane(chain, &d.delta, dq, lane, &mut truth.links);
                }
                measured.push(truth.at::<MODIFIED, V>(&self.cal_links[k * n..(k + 1) * n]));
            }
            // Gauss–Newton from δ̂ = 0, whose model is the nominal robot.
            for h in &mut hat {
                h.fill(0.0);
            }
            for it in 0..iterations {
                if it > 0 {
                    model.set(chain, |lane| &hat[lane]);
                }
                for (k, m) in measured.iter().enumerate() {
                    let dev = if it == 0 {
                        pose_deviation(m, &self.nominal[k], base)
                    } else {
                        let at_model = model.at::<MODIFIED, V>(&self.cal_links[k * n..(k + 1) * n]);
                        pose_deviation(m, &at_model, base)
                    };
                    for (lane, (r, d)) in residual.iter_mut().zip(&draws).enumerate() {
                        for i in 0..rows {
                            r[rows * k + i] = dev[i][lane] + d.noise[k][i];
                        }
                    }
                }
                for (r, h) in residual.iter().zip(&mut hat).take(live) {
                    gauss_newton_step(setup.linear, r, &mut step, h);
                }
            }
            // At the work poses: the true robot (joints off by fresh draws) against the
            // identified model at the commanded joint values.
            model.set(chain, |lane| &hat[lane]);
            for k in 0..setup.work_count {
                for (lane, d) in draws.iter().enumerate() {
                    let dq = &d.work_dq[k * n..(k + 1) * n];
                    joint_errors_lane(chain, &d.delta, dq, lane, &mut truth.links);
                }
                let pose = &self.work_links[k * n..(k + 1) * n];
                let actual = truth.at::<MODIFIED, V>(pose);
                let commanded = model.at::<MODIFIED, V>(pose);
                let dev = pose_deviation(&actual, &commanded, base);
                for lane in 0..live {
                    errors[lane * setup.work_count + k] = [0, 1, 2, 3, 4, 5].map(|i| dev[i][lane]);
                }
            }
            for (lane, d) in draws.iter().enumerate().take(live) {
                for e in &errors[lane * setup.work_count..(lane + 1) * setup.work_count] {
                    self.out.push(e);
                }
                setup.push_linear(d, &mut y, &mut hat_lin, self.out);
            }
        }
    }
}
