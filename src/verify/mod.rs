//! Monte Carlo of the nonlinear model: how far the tool of as-built robots really lands.
//!
//! The [`crate::measures`] judge a tolerance box through the linearised model `δ = J(q) · δx`.
//! [`monte_carlo`] checks them against the kinematics themselves: it builds `N` robots, each with
//! every toleranced source drawn independently (uniform on `±t`, or normal with `t = kσ`), and
//! evaluates the exact forward kinematics of each at every pose of the pose set. The error of a
//! (robot, pose) pair is the tool position error `‖p − p₀‖` (m) and the orientation error, the
//! angle of `R R₀ᵀ` (rad), against the nominal robot at the same pose.
//!
//! Joint resolution is drawn once per robot, like the static sources. It varies from move to
//! move in a real robot, but every statistic reported here is over (robot, pose) pairs pose by
//! pose, whose distribution is the same either way.
//!
//! # Reproducibility
//! Robots are simulated in chunks of [`CHUNK`]; chunk `c` draws from its own
//! Xoshiro256++ generator, seeded through SplitMix64 from `mix(seed) ⊕ c` (`mix` the SplitMix64
//! output function, so that nearby seeds do not share chunk streams). The poses are taken in
//! blocks of up to 512; a *piece*, the unit of parallel work, is one chunk's robots at one
//! block's poses. Pieces run in parallel on the current rayon pool and their statistics are merged
//! in (block, chunk) order, so a report is bit-identical for a given seed whatever the number of
//! threads. The lane kernels (AVX-512, AVX or portable, chosen at run time, see
//! `kinematics::lanes`) perform the same operations lane by lane, and robots are drawn
//! and their moments summed in robot order whatever the lane width, so the processor does not
//! matter either.
//!
//! # Speed
//! Per robot its as-built links are made once per block (a DH chain's twist sines and cosines,
//! lengths and offsets; a frame chain's joint origins, its resolutions folded in); per pose the
//! nominal joint motions are shared by every robot (a DH chain's joint-angle sines and cosines;
//! a frame chain's rotation or translation of each joint); 8 robots (4 without AVX-512) are
//! evaluated side by side, one per lane of a vector register, so each operation of the link
//! products, the errors and the histogram binning serves all of them, for both chain models.
//!
//! # Memory
//! Independent of `N`, and of the number of poses but for the report's row per pose:
//! percentiles come from fixed fine histograms (see [`ErrorStats`] for the resolution), which
//! exist for one block of poses at a time, with a bounded batch of pieces alive at once.

pub mod calibrated;
mod robot;
mod stream;

#[cfg(test)]
mod tests;

use crate::error::Error;
use crate::error_model::{JacobianWorkspace, Robot};
use crate::kinematics::lanes::Isa;
use crate::kinematics::lanes::dh::{PoseLink, pose_links_into};
use crate::kinematics::lanes::frames::{PoseMotion, pose_motions_into};
use crate::measures::Distribution;
use crate::problem::{PoseSet, Problem};
use nalgebra::Matrix6xX;
use rayon::prelude::*;
use robot::{Block, FrameNominalKernel, NominalKernel, Piece, PieceKernel};
use serde::Serialize;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use stream::{Binning, Moments};

/// Robots per chunk: the unit of parallel work and of random streams. Part of the definition of a
/// seed's results, so changing it changes every report.
pub const CHUNK: u64 = 1024;

/// Histogram bins of the statistics over all poses.
const OVERALL_BINS: usize = 8192;
/// Histogram bins of the statistics of one pose.
const POSE_BINS: usize = 512;
/// Bars of [`MonteCarloReport::histogram`].
const PLOT_BINS: usize = 60;
/// Poses per block. Each robot is rebuilt (its link sines and cosines) once per block, so blocks
/// are large; the per-pose histograms of a block's pieces, 2 kB a pose, stay in the second-level
/// cache. Only memory and speed depend on it, never the results.
const BLOCK: usize = 512;
/// Upper bound on the memory of the pieces alive at once (bytes).
const BATCH_MEMORY: usize = 64 << 20;

/// How a caller follows and stops a long run: a progress callback (robots simulated so far,
/// from worker threads) and a flag another thread sets to stop it.
#[derive(Clone, Copy, Default)]
pub struct Watch<'a> {
    /// Called with the number of robots simulated so far, after each chunk.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Set to stop the run ([`Error::Interrupted`]).
    pub cancel: Option<&'a AtomicBool>,
}

impl fmt::Debug for Watch<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Watch")
            .field("progress", &self.progress.map(|_| "callback"))
            .field("cancel", &self.cancel)
            .finish()
    }
}

/// The robots a Monte Carlo simulates: how many, from which seed, with which distribution of
/// the source errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Draws {
    /// Number of simulated robots `N`; each is evaluated at every pose.
    pub samples: u64,
    /// Seed of the random streams.
    pub seed: u64,
    /// Distribution of every source error.
    pub distribution: Distribution,
}

/// The targets (SI) the within-target fractions count against: a (robot, pose) pair is within
/// when its position error is at most `position` and its orientation error at most
/// `orientation`, each where given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Thresholds {
    /// Position target (m).
    #[serde(rename = "target_position")]
    pub position: Option<f64>,
    /// Orientation target (rad).
    #[serde(rename = "target_orientation")]
    pub orientation: Option<f64>,
}

impl Thresholds {
    /// The targets of `problem`'s `[allocation]`, if it has one.
    pub fn of_allocation(problem: &Problem) -> Self {
        let spec = problem.allocation();
        Thresholds {
            position: spec.map(|s| s.target_position),
            orientation: spec.and_then(|s| s.target_orientation),
        }
    }

    /// Whether any target is given.
    pub fn any(&self) -> bool {
        self.position.is_some() || self.orientation.is_some()
    }
}

/// Settings of one Monte Carlo run.
#[derive(Clone, Copy, Debug)]
pub struct MonteCarloOptions<'a> {
    /// The robots simulated.
    pub draws: Draws,
    /// The targets of [`MonteCarloReport::within_target`].
    pub thresholds: Thresholds,
    /// The progress callback (called from worker threads after each chunk, calls from different
    /// threads possibly slightly out of order) and the flag that stops the run.
    pub watch: Watch<'a>,
}

impl MonteCarloOptions<'_> {
    /// `samples` robots from `seed` under `distribution`, with the targets of the problem's
    /// `[allocation]` section (if any) for the within-target fraction; no progress callback.
    pub fn for_problem(
        problem: &Problem,
        samples: u64,
        seed: u64,
        distribution: Distribution,
    ) -> Self {
        let mut options = MonteCarloOptions::new(samples, seed);
        options.draws.distribution = distribution;
        options.thresholds = Thresholds::of_allocation(problem);
        options
    }

    /// `samples` robots from `seed`, uniform distribution, no targets, no progress callback.
    ///
    /// ```
    /// use tolalloc::verify::MonteCarloOptions;
    /// let mut options = MonteCarloOptions::new(10_000, 7);
    /// options.thresholds.position = Some(1e-4);
    /// assert_eq!(options.draws.samples, 10_000);
    /// ```
    pub fn new(samples: u64, seed: u64) -> Self {
        MonteCarloOptions {
            draws: Draws {
                samples,
                seed,
                distribution: Distribution::Uniform,
            },
            thresholds: Thresholds::default(),
            watch: Watch::default(),
        }
    }
}

impl<'a> MonteCarloOptions<'a> {
    /// These options with source errors drawn from `distribution`.
    pub fn with_distribution(mut self, distribution: Distribution) -> Self {
        self.draws.distribution = distribution;
        self
    }

    /// These options with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.draws.seed = seed;
        self
    }

    /// These options with the within-target fractions counting the position target `target` (m).
    pub fn with_target_position(mut self, target: f64) -> Self {
        self.thresholds.position = Some(target);
        self
    }

    /// These options with the within-target fractions counting the orientation target `target`
    /// (rad).
    pub fn with_target_orientation(mut self, target: f64) -> Self {
        self.thresholds.orientation = Some(target);
        self
    }

    /// These options followed by `watch` (progress callback, stop flag).
    pub fn with_watch(mut self, watch: Watch<'a>) -> Self {
        self.watch = watch;
        self
    }
}

impl Default for MonteCarloOptions<'_> {
    /// 100 000 robots from seed 1, the CLI's defaults.
    fn default() -> Self {
        MonteCarloOptions::new(100_000, 1)
    }
}

/// Statistics of one error quantity over a set of (robot, pose) pairs, SI (m or rad).
///
/// `max`, `mean` and `rms` are exact. Percentiles are read from a histogram of fixed bins on
/// `[0, hi)`, with `hi` the linear worst-case bound times [`range_factor`], and are within
/// `resolution` (one bin) of the sample percentile: 1/8192 of `hi` over all poses, 1/512 of it
/// for one pose. Values beyond `hi` are counted in `overflow`; a percentile that falls there is
/// reported as `max`, an upper bound.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Largest error seen.
    pub max: f64,
    /// 99.73th percentile (the 3σ coverage of a normal variable).
    pub p99_73: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Mean error.
    pub mean: f64,
    /// Root mean square error; the linear model's counterpart is the RSS prediction.
    pub rms: f64,
    /// Percentile resolution (histogram bin width).
    pub resolution: f64,
    /// Number of errors beyond the histogram range.
    pub overflow: u64,
}

/// The linearised model's figures for the same tolerances, SI (m or rad).
///
/// Worst case: per axis `Σₛ |Jₐₛ| tₛ`, then the Euclidean norm (a first-order bound over the box).
/// RSS: `sqrt(Σₛ σₛ² ‖J_pos,s‖²)`, the first-order RMS error, `σₛ` from the chosen distribution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LinearPrediction {
    /// Worst-case bound of the position error (m).
    pub position_worst_case: f64,
    /// RSS prediction of the position error (m).
    pub position_rss: f64,
    /// Worst-case bound of the orientation error (rad).
    pub orientation_worst_case: f64,
    /// RSS prediction of the orientation error (rad).
    pub orientation_rss: f64,
}

/// The result at one pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseReport {
    /// The pose's name (held inline up to 24 bytes: a report of 10⁶ poses allocates no name).
    pub name: compact_str::CompactString,
    /// Position error statistics (m).
    pub position: ErrorStats,
    /// Orientation error statistics (rad).
    pub orientation: ErrorStats,
    /// Fraction of robots meeting every given target at this pose; `None` without targets.
    pub within_target: Option<f64>,
    /// The linear model's predictions at this pose.
    pub linear: LinearPrediction,
}

/// Bar counts of the position error over all (robot, pose) pairs, for plotting.
///
/// Bar `i` counts errors in `[i · bin_width, (i + 1) · bin_width)`; the bars cover the observed
/// maximum unless it lies beyond the fine histogram's range, in which case `overflow` counts the
/// errors past the last bar.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Histogram {
    /// Width of each bar (m).
    pub bin_width: f64,
    /// Count of each bar.
    pub counts: Vec<u64>,
    /// Errors past the last bar.
    pub overflow: u64,
}

/// What [`monte_carlo`] found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MonteCarloReport {
    /// The robots simulated.
    #[serde(flatten)]
    pub draws: Draws,
    /// Number of (robot, pose) pairs evaluated.
    pub evaluations: u64,
    /// Position error over all (robot, pose) pairs (m).
    pub position: ErrorStats,
    /// Orientation error over all (robot, pose) pairs (rad).
    pub orientation: ErrorStats,
    /// The targets given.
    #[serde(flatten)]
    pub thresholds: Thresholds,
    /// Fraction of (robot, pose) pairs meeting every given target; `None` without targets.
    pub within_target: Option<f64>,
    /// The linear model's predictions, each the maximum over poses.
    pub linear: LinearPrediction,
    /// The same, pose by pose.
    pub poses: Vec<PoseReport>,
    /// Histogram of the position error over all pairs.
    pub histogram: Histogram,
}

/// The factor by which the linear worst-case bound is widened to give the histogram range.
///
/// 1.5 leaves room for the nonlinear excess of a tolerance box that is not infinitesimal. A normal
/// source can exceed `t = kσ`; with `k < 3` the range grows to keep at least `4.5σ` per source
/// (the per-axis error's σ is at most `Σ|J|σ = worst case / k`).
pub fn range_factor(distribution: Distribution) -> f64 {
    match distribution {
        Distribution::Uniform => 1.5,
        Distribution::Normal { k } => 1.5 * (3.0 / k).max(1.0),
    }
}

/// The chain and poses a Monte Carlo simulates; a linear model has none, which is an input
/// error of the problem file.
pub fn simulated_chain(problem: &Problem) -> Result<(&Robot, &PoseSet), Error> {
    match (problem.robot(), problem.poses()) {
        (Some(chain), Some(poses)) => Ok((chain, poses)),
        _ => {
            let name = problem.name();
            let message = format!(
                "problem {name:?} is a linear model; the Monte Carlo needs a kinematic chain ([chain])"
            );
            Err(problem.input_error("linear", message))
        }
    }
}

/// Runs the Monte Carlo of `problem`'s chain with its tolerances (an allocation's tolerances
/// are given to a copy of the problem first). Chunks run on the current rayon pool (see the
/// module docs on reproducibility).
///
/// ```
/// use tolalloc::verify::{monte_carlo, MonteCarloOptions};
/// use tolalloc::Problem;
/// // A planar 2R arm with unit links, its two joint zero offsets made to ±0.1 mrad.
/// let problem = Problem::from_toml_str(r#"
///     [units]
///     length = "m"
///     angle = "rad"
///     [chain]
///     convention = "standard"
///     [[chain.links]]
///     alpha = 0
///     a = 1
///     d = 0
///     theta = 0
///     [[chain.links]]
///     alpha = 0
///     a = 1
///     d = 0
///     theta = 0
///     [tolerances]
///     length = "exact"
///     angle = "exact"
///     joint_offset = "1e-4 rad"
///     joint_resolution = "exact"
/// "#, "2r.toml").unwrap();
/// let report = monte_carlo(&problem, &MonteCarloOptions::new(1000, 1)).unwrap();
/// // Stretched out, the tool moves by 2δθ₁ + δθ₂ ≤ 0.3 mm.
/// assert!(report.position.max <= report.linear.position_worst_case);
/// assert!((report.linear.position_worst_case - 3e-4).abs() < 1e-12);
/// ```
pub fn monte_carlo(
    problem: &Problem,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarloReport, Error> {
    let (chain, poses) = simulated_chain(problem)?;
    let sim = Simulation::new(problem, chain, poses, options)?;
    sim.run(Isa::detect(), options.watch.progress, options.watch.cancel)
}

/// Everything a piece needs, fixed before sampling.
struct Simulation<'p> {
    chain: &'p Robot,
    poses: &'p PoseSet,
    options: MonteCarloOptions<'p>,
    /// (source index, scale): t for uniform (δ = t(2u − 1)), σ for normal (δ = σz).
    drawn: Vec<(usize, f64)>,
    /// Tolerances and their standard deviations, per source.
    t: Vec<f64>,
    sigma: Vec<f64>,
    /// The linear predictions, each the maximum over poses.
    worst: LinearPrediction,
    /// Bins over all poses: position, orientation.
    overall: (Binning, Binning),
    /// Slots (bins and overflow) of one pose's histogram.
    pose_slots: usize,
}

/// The statistics of a block's poses, summed over the chunks merged so far.
struct OpenBlock {
    robots: u64,
    moments: Vec<[Moments; 2]>,
    counts: Vec<u64>,
    within: Vec<u64>,
}

/// The statistics of the blocks finished so far.
struct Totals {
    /// Per-pose moments merged in pose order: the moments over all poses.
    moments: [Moments; 2],
    counts: [Vec<u64>; 2],
    within: u64,
    poses: Vec<PoseReport>,
}

/// Histogram ranges must be positive; an exact chain (every tolerance zero) has a zero bound, and
/// its errors are rounding noise.
fn range(bound: f64, factor: f64) -> f64 {
    let hi = bound * factor;
    if hi.is_finite() && hi > 1e-15 {
        hi
    } else {
        1e-15
    }
}

impl<'p> Simulation<'p> {
    fn new(
        problem: &'p Problem,
        chain: &'p Robot,
        poses: &'p PoseSet,
        options: &MonteCarloOptions<'p>,
    ) -> Result<Self, Error> {
        let s = chain.source_count();
        let t: Vec<f64> = problem
            .tolerances()
            .iter()
            .map(|t| t.unwrap_or(0.0))
            .collect();
        check_samples(options.draws.samples)?;
        if let Distribution::Normal { k } = options.draws.distribution {
            let (lo, hi) = crate::limits::COVERAGE_FACTOR;
            if !(lo..=hi).contains(&k) {
                return Err(Error::argument(
                    "k",
                    format!(
                        "the coverage factor k must be a number from {lo:e} to {hi:e}, found {k}"
                    ),
                ));
            }
        }
        for (name, target) in [
            ("target_position", options.thresholds.position),
            ("target_orientation", options.thresholds.orientation),
        ] {
            if let Some(value) = target
                && !(value.is_finite() && value > 0.0)
            {
                return Err(Error::argument(
                    name,
                    format!("expected a positive target, found {value}"),
                ));
            }
        }

        let sigma: Vec<f64> = t
            .iter()
            .map(|&ti| options.draws.distribution.sigma(ti))
            .collect();
        let drawn = (0..s)
            .filter(|&i| t[i] > 0.0)
            .map(|i| match options.draws.distribution {
                Distribution::Uniform => (i, t[i]),
                Distribution::Normal { .. } => (i, sigma[i]),
            })
            .collect();

        // The largest predictions fix the range of the histograms over all poses, so they are
        // found before sampling; each block finds its poses' own again.
        let worst = (0..poses.len())
            .into_par_iter()
            .fold(
                || {
                    (
                        JacobianWorkspace::new(),
                        Matrix6xX::zeros(s),
                        max_prediction(&[]),
                    )
                },
                |(mut ws, mut j, worst), i| {
                    chain.parameter_jacobian_into(poses.q(i), &mut ws, &mut j);
                    let here = linear_prediction(&j, &t, &sigma);
                    (ws, j, max_prediction(&[worst, here]))
                },
            )
            .map(|(_, _, worst)| worst)
            .reduce(|| max_prediction(&[]), |a, b| max_prediction(&[a, b]));
        let factor = range_factor(options.draws.distribution);
        Ok(Simulation {
            chain,
            poses,
            // The callback's lifetime is not the problem's; pieces don't need it.
            options: MonteCarloOptions {
                watch: Watch {
                    progress: None,
                    ..options.watch
                },
                ..*options
            },
            drawn,
            t,
            sigma,
            worst,
            overall: (
                Binning::new(range(worst.position_worst_case, factor), OVERALL_BINS),
                Binning::new(range(worst.orientation_worst_case, factor), OVERALL_BINS),
            ),
            pose_slots: POSE_BINS + 1,
        })
    }

    /// The simulation with lanes `isa`: the pieces (block, chunk) in batches on the current
    /// rayon pool, merged in order.
    fn run(
        &self,
        isa: Isa,
        progress: Option<&(dyn Fn(u64) + Sync)>,
        cancel: Option<&AtomicBool>,
    ) -> Result<MonteCarloReport, Error> {
        let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        let count = self.poses.len();
        let samples = self.options.draws.samples;
        let chunks = samples.div_ceil(CHUNK);
        let pieces = count.div_ceil(BLOCK) as u64 * chunks;
        let threads = rayon::current_num_threads();
        // Only memory and load balance depend on the batch size, never the results.
        let per_batch = (BATCH_MEMORY / self.piece_bytes()).clamp(threads, 8 * threads) as u64;
        let evaluations = samples as u128 * count as u128;
        let done = AtomicU64::new(0);
        let mut totals = Totals {
            moments: [Moments::default(); 2],
            counts: [self.overall.0.zeros(), self.overall.1.zeros()],
            within: 0,
            poses: Vec::with_capacity(count),
        };
        let mut blocks: Vec<(u64, Block)> = Vec::new();
        let mut open: Option<OpenBlock> = None;
        let mut first = 0;
        while first < pieces {
            let last = (first + per_batch).min(pieces);
            let wanted = first / chunks..=(last - 1) / chunks;
            blocks.retain(|(b, _)| wanted.contains(b));
            let have = blocks.last().map_or(*wanted.start(), |(b, _)| b + 1);
            let made: Vec<(u64, Block)> = (have..=*wanted.end())
                .into_par_iter()
                .map(|b| (b, self.block(b as usize, isa)))
                .collect();
            blocks.extend(made);
            let block_of = |b: u64| &blocks[(b - blocks[0].0) as usize].1;
            let batch: Option<Vec<Piece>> = (first..last)
                .into_par_iter()
                .map(|i| {
                    if cancelled() {
                        return None;
                    }
                    let block = block_of(i / chunks);
                    let piece = isa.run(PieceKernel {
                        sim: self,
                        block,
                        chunk: i % chunks,
                    });
                    let pairs = piece.robots * block.len() as u64;
                    let n = done.fetch_add(pairs, Ordering::Relaxed) + pairs;
                    if let Some(progress) = progress {
                        // Robots' worth of evaluations, so the count ends at `samples`.
                        progress((n as u128 * samples as u128 / evaluations) as u64);
                    }
                    Some(piece)
                })
                .collect();
            let Some(batch) = batch else {
                return Err(Error::Interrupted);
            };
            for (i, piece) in (first..last).zip(batch) {
                let block = block_of(i / chunks);
                let acc = open.get_or_insert_with(|| OpenBlock {
                    robots: 0,
                    moments: vec![[Moments::default(); 2]; block.len()],
                    counts: vec![0; 2 * self.pose_slots * block.len()],
                    within: vec![0; block.len()],
                });
                self.merge(acc, &mut totals, &piece);
                if i % chunks == chunks - 1 {
                    self.finish(open.take().expect("an open block"), block, &mut totals);
                }
            }
            first = last;
        }
        Ok(self.report(totals))
    }

    /// Bytes of one piece's counters, for the batch size.
    fn piece_bytes(&self) -> usize {
        let poses = self.poses.len().min(BLOCK);
        2 * (2 * self.pose_slots * poses) + 4 * (2 * self.overall.0.slots()) + 1
    }

    /// Block `b`: its poses' nominal data and, from their linear predictions, their bins.
    fn block(&self, b: usize, isa: Isa) -> Block {
        let n = self.chain.dof();
        let first = b * BLOCK;
        let poses = first..(first + BLOCK).min(self.poses.len());
        let (pose_links, nominal, motions) = match self.chain {
            Robot::Dh(chain) => {
                let mut pose_links = vec![PoseLink::default(); poses.len() * n];
                for (i, slot) in poses.clone().zip(pose_links.chunks_exact_mut(n)) {
                    pose_links_into(chain, self.poses.q(i), slot);
                }
                let nominal = isa.run(NominalKernel {
                    chain,
                    pose_links: &pose_links,
                });
                (pose_links, nominal, Vec::new())
            }
            Robot::Frames(chain) => {
                let j = chain.joints.len();
                let mut motions = vec![PoseMotion::Fixed; poses.len() * j];
                for (i, slot) in poses.clone().zip(motions.chunks_exact_mut(j.max(1))) {
                    pose_motions_into(chain, self.poses.q(i), slot);
                }
                let nominal = isa.run(FrameNominalKernel {
                    chain,
                    motions: &motions,
                    poses: poses.len(),
                });
                (Vec::new(), nominal, motions)
            }
        };
        let mut ws = JacobianWorkspace::new();
        let mut j = Matrix6xX::zeros(self.t.len());
        let linear: Vec<LinearPrediction> = poses
            .map(|i| {
                self.chain
                    .parameter_jacobian_into(self.poses.q(i), &mut ws, &mut j);
                linear_prediction(&j, &self.t, &self.sigma)
            })
            .collect();
        let factor = range_factor(self.options.draws.distribution);
        let bins = linear
            .iter()
            .map(|l| {
                (
                    Binning::new(range(l.position_worst_case, factor), POSE_BINS),
                    Binning::new(range(l.orientation_worst_case, factor), POSE_BINS),
                )
            })
            .collect();
        Block {
            first,
            pose_links,
            nominal,
            motions,
            bins,
            linear,
        }
    }

    /// Adds a piece to its block's statistics and to the histograms over all poses. Moments are
    /// merged chunk after chunk; counts are integers.
    fn merge(&self, acc: &mut OpenBlock, totals: &mut Totals, piece: &Piece) {
        acc.robots += piece.robots;
        for (a, b) in acc.moments.iter_mut().zip(&piece.moments) {
            a[0].merge(&b[0]);
            a[1].merge(&b[1]);
        }
        stream::add_counts(&mut acc.counts, &piece.counts);
        for (a, &b) in acc.within.iter_mut().zip(&piece.within) {
            *a += u64::from(b);
        }
        for (total, counts) in totals.counts.iter_mut().zip(&piece.overall) {
            stream::add_counts(total, counts);
        }
    }

    /// The reports of a block whose every chunk is merged.
    fn finish(&self, acc: OpenBlock, block: &Block, totals: &mut Totals) {
        let has_target = self.options.thresholds.any();
        let slots = self.pose_slots;
        for (k, counts) in acc.counts.chunks_exact(2 * slots).enumerate() {
            let [position, orientation] = &acc.moments[k];
            let (bins_position, bins_orientation) = &block.bins[k];
            totals.poses.push(PoseReport {
                name: self.poses.name(block.first + k).into(),
                position: stream::stats(position, &counts[..slots], bins_position, acc.robots),
                orientation: stream::stats(
                    orientation,
                    &counts[slots..],
                    bins_orientation,
                    acc.robots,
                ),
                within_target: has_target.then(|| acc.within[k] as f64 / acc.robots as f64),
                linear: block.linear[k],
            });
            totals.moments[0].merge(position);
            totals.moments[1].merge(orientation);
            totals.within += acc.within[k];
        }
    }

    fn report(&self, totals: Totals) -> MonteCarloReport {
        let has_target = self.options.thresholds.any();
        let evaluations = self.options.draws.samples * self.poses.len() as u64;
        let [position, orientation] = &totals.moments;
        MonteCarloReport {
            draws: self.options.draws,
            evaluations,
            position: stream::stats(position, &totals.counts[0], &self.overall.0, evaluations),
            orientation: stream::stats(
                orientation,
                &totals.counts[1],
                &self.overall.1,
                evaluations,
            ),
            thresholds: self.options.thresholds,
            within_target: has_target.then(|| totals.within as f64 / evaluations.max(1) as f64),
            linear: self.worst,
            histogram: plot_histogram(&totals.counts[0], &self.overall.0),
            poses: totals.poses,
        }
    }
}

/// SplitMix64's output function: a bijection of u64 that scatters nearby seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Worst-case bounds and RSS predictions of one pose from its parameter Jacobian (rows `[v; ω]`).
fn linear_prediction(j: &Matrix6xX<f64>, t: &[f64], sigma: &[f64]) -> LinearPrediction {
    let worst_case = |rows: std::ops::Range<usize>| {
        rows.map(|a| {
            let axis: f64 = (0..t.len()).map(|s| j[(a, s)].abs() * t[s]).sum();
            axis * axis
        })
        .sum::<f64>()
        .sqrt()
    };
    let rss = |rows: std::ops::Range<usize>| {
        (0..t.len())
            .map(|s| sigma[s] * sigma[s] * rows.clone().map(|a| j[(a, s)] * j[(a, s)]).sum::<f64>())
            .sum::<f64>()
            .sqrt()
    };
    LinearPrediction {
        position_worst_case: worst_case(0..3),
        position_rss: rss(0..3),
        orientation_worst_case: worst_case(3..6),
        orientation_rss: rss(3..6),
    }
}

/// The element-wise maximum over poses.
fn max_prediction(per_pose: &[LinearPrediction]) -> LinearPrediction {
    per_pose.iter().fold(
        LinearPrediction {
            position_worst_case: 0.0,
            position_rss: 0.0,
            orientation_worst_case: 0.0,
            orientation_rss: 0.0,
        },
        |m, l| LinearPrediction {
            position_worst_case: m.position_worst_case.max(l.position_worst_case),
            position_rss: m.position_rss.max(l.position_rss),
            orientation_worst_case: m.orientation_worst_case.max(l.orientation_worst_case),
            orientation_rss: m.orientation_rss.max(l.orientation_rss),
        },
    )
}

/// [`PLOT_BINS`] bars covering the observed maximum, each an exact sum of whole fine bins.
fn plot_histogram(counts: &[u64], binning: &Binning) -> Histogram {
    let (fine, overflow) = stream::split_overflow(counts);
    let used = fine.iter().rposition(|&c| c > 0).map_or(1, |i| i + 1);
    let group = used.div_ceil(PLOT_BINS);
    let counts = fine
        .chunks(group)
        .take(PLOT_BINS)
        .map(|c| c.iter().sum())
        .collect();
    // Fine bins past the last bar are empty unless they are the overflow.
    let past: u64 = fine.iter().skip(group * PLOT_BINS).sum();
    Histogram {
        bin_width: binning.width() * group as f64,
        counts,
        overflow: overflow + past,
    }
}

/// A robot count a Monte Carlo can run: from 1 to [`crate::limits::MAX_SAMPLES`].
pub(crate) fn check_samples(samples: u64) -> Result<(), Error> {
    let max = crate::limits::MAX_SAMPLES;
    if (1..=max).contains(&samples) {
        Ok(())
    } else {
        Err(Error::argument(
            "samples",
            format!("the Monte Carlo simulates from 1 to {max} robots, found {samples}"),
        ))
    }
}
