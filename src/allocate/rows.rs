//! The sensitivity rows of each case, produced on the fly, and the measures over a whole case
//! set evaluated in parallel.
//!
//! A chain's rows come from its parameter Jacobian at the pose (a few hundred nanoseconds), so a
//! 100,000-pose set is never stored as Jacobians: each pass recomputes them, chunk by chunk, on
//! every core.

use super::{PerTarget, TargetKind, Targets};
use crate::calibration::{self, NoiseFigure};
use crate::error_model::Robot;
use crate::measures::{Measure, RowBuffer, Settings, linear_error};
use crate::problem::{Model, Problem};
use nalgebra::{DMatrix, Matrix6xX};
use rayon::prelude::*;
use std::ops::Range;

/// Cases per parallel work item: large enough to amortise the buffers, small enough to balance.
const CHUNK: usize = 1024;

/// The linear measures of one case at one tolerance vector (0 where not targeted).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct CaseValues {
    /// Position (m).
    pub position: f64,
    /// Orientation (rad), if targeted.
    pub orientation: f64,
    /// Repeatability (m, joint resolutions only), if targeted.
    pub repeatability: f64,
}

/// Per row of a 6 × S Jacobian (column-major) `Σₛ J_as tₛ` (`SIGNED`, the paper's measure) or
/// `Σₛ |J_as| tₛ` (worst case) for rows `0..R` (3: position; 6: orientation too), then the
/// position rows at `t_joint` over the sources `joint` (the joint resolutions; `t_joint` is 0
/// elsewhere, so the others add nothing): the sums of [`Evaluator::values`] before their norms,
/// for each of `K` pairs `(t, t_joint)`. Rows not summed stay 0. The measure and the rows are
/// constants of the loops.
#[inline]
fn box_sums<const SIGNED: bool, const K: usize, const R: usize>(
    j: &[f64],
    at: [(&[f64], &[f64]); K],
    joint: Option<&[usize]>,
) -> [[f64; 9]; K] {
    let mut sums = [[0.0f64; 9]; K];
    let entry = |v: f64| if SIGNED { v } else { v.abs() };
    for (s, col) in j.chunks_exact(6).enumerate() {
        let col: [f64; R] = std::array::from_fn(|a| entry(col[a]));
        for (acc, (t, _)) in sums.iter_mut().zip(at) {
            let ts = t[s];
            for a in 0..R {
                acc[a] += col[a] * ts;
            }
        }
    }
    for &s in joint.unwrap_or_default() {
        let col: [f64; 3] = std::array::from_fn(|a| entry(j[6 * s + a]));
        for (acc, (_, t_joint)) in sums.iter_mut().zip(at) {
            let tj = t_joint[s];
            for a in 0..3 {
                acc[6 + a] += col[a] * tj;
            }
        }
    }
    sums
}

/// Per-thread buffers (none for a linear model).
pub(crate) struct Buffer(Option<RowBuffer>);

impl Buffer {
    /// The Jacobian of a chain pose.
    fn jacobian(&mut self, chain: &Robot, q: &[f64]) -> &Matrix6xX<f64> {
        self.0
            .as_mut()
            .expect("a chain's buffer has rows")
            .jacobian(chain, q)
    }
}

/// The case set of a problem seen through the measure and the targets of an allocation.
///
/// A calibrated problem's error at a pose is its residual (the measure of the rows, the
/// residual Jacobian) and its noise combined ([`calibration::combine`]), and the stated targets
/// bound that combination. Each case's linear measure is therefore held to its own target: the
/// stated one less that case's noise ([`calibration::allowance`]), exactly the combined bound.
pub(crate) struct Evaluator<'a> {
    pub problem: &'a Problem,
    pub settings: Settings,
    /// The stated targets (of the combined error when calibrated).
    pub targets: Targets,
    /// Number of cases.
    pub count: usize,
    /// Per source: true for joint resolutions (the repeatability sources).
    pub joint: Vec<bool>,
    /// The indices of the joint resolutions among the sources.
    joint_sources: Vec<usize>,
    /// Per case, the calibration's noise figure; `None` without a noisy calibration.
    noise: Option<Vec<NoiseFigure>>,
}

impl<'a> Evaluator<'a> {
    pub fn new(problem: &'a Problem, settings: Settings, targets: Targets) -> Self {
        let count = problem.case_count();
        let joint: Vec<bool> = problem
            .sources()
            .iter()
            .map(|s| s.source().is_joint_resolution())
            .collect();
        let joint_sources = (0..joint.len()).filter(|&s| joint[s]).collect();
        Evaluator {
            problem,
            settings,
            targets,
            count,
            joint,
            joint_sources,
            noise: None,
        }
    }

    /// The same evaluator with the calibration's noise figure of every case (in case order).
    pub fn with_noise(mut self, noise: Option<Vec<NoiseFigure>>) -> Self {
        debug_assert!(noise.as_ref().is_none_or(|n| n.len() == self.count));
        self.noise = noise;
        self
    }

    /// The noise figures of every case, if any.
    pub fn noise_figures(&self) -> Option<&[NoiseFigure]> {
        self.noise.as_deref()
    }

    /// The calibration's noise figure of `kind` at `case` (m or rad): 0 without a noisy
    /// calibration, and for repeatability (the joint resolutions' part, which calibration does
    /// not change).
    pub fn noise(&self, case: usize, kind: TargetKind) -> f64 {
        match (&self.noise, kind) {
            (Some(n), TargetKind::Position) => n[case].position,
            (Some(n), TargetKind::Orientation) => n[case].orientation,
            _ => 0.0,
        }
    }

    /// The stated target of `kind`, if targeted (orientation only where there are orientation
    /// rows).
    pub fn stated(&self, kind: TargetKind) -> Option<f64> {
        match kind {
            TargetKind::Position => Some(self.targets.position),
            TargetKind::Orientation => self
                .targets
                .orientation
                .filter(|_| self.orientation_targeted()),
            TargetKind::Repeatability => self.targets.repeatability,
        }
    }

    /// The target the linear measure of `kind` at `case` must meet: the stated target less the
    /// case's noise, 0 where the noise alone reaches it (no tolerance meets that), and the
    /// stated target itself without noise. `kind` must be targeted.
    pub fn target(&self, case: usize, kind: TargetKind) -> f64 {
        let stated = self.stated(kind).expect("a targeted measure");
        let noise = self.noise(case, kind);
        if noise == 0.0 {
            return stated;
        }
        calibration::allowance(self.settings.measure, stated, noise).unwrap_or(0.0)
    }

    /// `d target(case, kind) / d stated target`: how a multiplier per unit of the case's own
    /// target becomes one per unit of the stated target (1 without noise).
    pub fn target_slope(&self, case: usize, kind: TargetKind) -> f64 {
        let stated = self.stated(kind).expect("a targeted measure");
        let left = self.target(case, kind);
        if self.noise(case, kind) == 0.0 || left <= 0.0 {
            return 1.0;
        }
        calibration::allowance_slope(self.settings.measure, stated, left)
    }

    /// The figure of `kind` at `case` that the stated target bounds: the linear measure `value`
    /// combined with the case's noise ([`calibration::combine`]); `value` itself without noise.
    pub fn combined(&self, case: usize, kind: TargetKind, value: f64) -> f64 {
        let noise = self.noise(case, kind);
        if noise == 0.0 {
            return value;
        }
        calibration::combine(self.settings.measure, value, noise)
    }

    /// The case and target where the calibration's noise alone reaches the stated target, by
    /// the most (noise / target; the first of equals), if anywhere.
    pub fn unreachable(&self) -> Option<(usize, TargetKind)> {
        let noise = self.noise.as_ref()?;
        let mut worst: Option<(f64, usize, TargetKind)> = None;
        for (c, n) in noise.iter().enumerate() {
            for (kind, value) in [
                (TargetKind::Position, n.position),
                (TargetKind::Orientation, n.orientation),
            ] {
                let Some(stated) = self.stated(kind) else {
                    continue;
                };
                let ratio = value / stated;
                if self.target(c, kind) <= 0.0 && worst.is_none_or(|w| ratio > w.0) {
                    worst = Some((ratio, c, kind));
                }
            }
        }
        worst.map(|(_, c, kind)| (c, kind))
    }

    /// `figure(kind)` of every targeted measure.
    pub fn per_target<T>(&self, figure: impl Fn(TargetKind) -> T) -> PerTarget<T> {
        PerTarget {
            position: figure(TargetKind::Position),
            orientation: self
                .orientation_targeted()
                .then(|| figure(TargetKind::Orientation)),
            repeatability: (self.targets.repeatability).map(|_| figure(TargetKind::Repeatability)),
        }
    }

    /// Whether orientation rows exist and are targeted.
    pub fn orientation_targeted(&self) -> bool {
        self.targets.orientation.is_some() && self.problem.robot().is_some()
    }

    pub fn buffer(&self) -> Buffer {
        Buffer(
            self.problem
                .robot()
                .map(|r| RowBuffer::new(r).with_transform(self.problem.jacobian_transform())),
        )
    }

    /// Call `f` with the position rows (m × S) and orientation rows (3 × S, chains only) of case `i`.
    pub fn with_rows<R>(
        &self,
        i: usize,
        buf: &mut Buffer,
        f: impl FnOnce(&DMatrix<f64>, Option<&DMatrix<f64>>) -> R,
    ) -> R {
        match (self.problem.model(), &mut buf.0) {
            (
                Model::Chain {
                    robot: chain,
                    poses,
                },
                Some(rows),
            ) => {
                let (p, o) = rows.rows(chain, poses.q(i));
                f(p, Some(o))
            }
            (Model::Linear { cases }, _) => f(&cases[i].rows, None),
            (Model::Chain { .. }, None) => unreachable!("a chain's buffer has rows"),
        }
    }

    /// The targeted linear measures of case `i` at tolerances `t` (S, SI). `t_joint` is `t` with
    /// every source but the joint resolutions at 0.
    pub fn values(&self, i: usize, buf: &mut Buffer, t: &[f64], t_joint: &[f64]) -> CaseValues {
        match self.problem.model() {
            Model::Chain {
                robot: chain,
                poses,
            } => {
                let j = buf.jacobian(chain, poses.q(i));
                self.values_of_jacobian(j.as_slice(), t, t_joint)
            }
            Model::Linear { cases } => self.values_of(&cases[i].rows, None, t, t_joint),
        }
    }

    /// [`Self::values`] of a chain pose straight from its 6 × S Jacobian (column-major): one pass
    /// over the columns for position, orientation and repeatability together. The same sums as
    /// [`linear_error`] (which the check uses), without copying rows out: this is the inner loop
    /// of every constraint-generation round.
    fn values_of_jacobian(&self, j: &[f64], t: &[f64], t_joint: &[f64]) -> CaseValues {
        let [v] = self.values_of_jacobian_at(j, [(t, t_joint)]);
        v
    }

    /// [`Self::values_of_jacobian`] at `K` tolerance vectors (each with its joint part) in one
    /// pass over the columns: each vector's sums in the same order as alone, so the same bits,
    /// and the `K` sums independent of each other, so the processor overlaps them.
    fn values_of_jacobian_at<const K: usize>(
        &self,
        j: &[f64],
        at: [(&[f64], &[f64]); K],
    ) -> [CaseValues; K] {
        let k = self.settings.distribution.sigma(1.0);
        match self.settings.measure {
            Measure::WorstCase | Measure::Paper => {
                let joint = self
                    .targets
                    .repeatability
                    .map(|_| self.joint_sources.as_slice());
                let sums = match (
                    self.settings.measure == Measure::Paper,
                    self.orientation_targeted(),
                ) {
                    (true, true) => box_sums::<true, K, 6>(j, at, joint),
                    (true, false) => box_sums::<true, K, 3>(j, at, joint),
                    (false, true) => box_sums::<false, K, 6>(j, at, joint),
                    (false, false) => box_sums::<false, K, 3>(j, at, joint),
                };
                let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
                sums.map(|acc| CaseValues {
                    position: norm(&acc[0..3]),
                    orientation: norm(&acc[3..6]),
                    repeatability: norm(&acc[6..9]),
                })
            }
            Measure::Rss => {
                // Σ_s ‖J_s‖² σ_s² with σ = k t.
                let mut sums = [[0.0f64; 3]; K];
                for (s, col) in j.chunks_exact(6).enumerate() {
                    let p2 = col[0] * col[0] + col[1] * col[1] + col[2] * col[2];
                    let o2 = col[3] * col[3] + col[4] * col[4] + col[5] * col[5];
                    for (acc, (t, t_joint)) in sums.iter_mut().zip(at) {
                        acc[0] += p2 * t[s] * t[s];
                        acc[1] += o2 * t[s] * t[s];
                        acc[2] += p2 * t_joint[s] * t_joint[s];
                    }
                }
                sums.map(|acc| CaseValues {
                    position: k * acc[0].sqrt(),
                    orientation: k * acc[1].sqrt(),
                    repeatability: k * acc[2].sqrt(),
                })
            }
        }
    }

    /// [`Self::values`] from rows already at hand.
    fn values_of(
        &self,
        pos: &DMatrix<f64>,
        ori: Option<&DMatrix<f64>>,
        t: &[f64],
        t_joint: &[f64],
    ) -> CaseValues {
        CaseValues {
            position: linear_error(&self.settings, pos, t),
            orientation: match ori {
                Some(o) if self.orientation_targeted() => linear_error(&self.settings, o, t),
                _ => 0.0,
            },
            repeatability: if self.targets.repeatability.is_some() {
                linear_error(&self.settings, pos, t_joint)
            } else {
                0.0
            },
        }
    }

    /// `value / target(case, kind)`: > 1 is a violation (infinite where the noise alone reaches
    /// the target).
    pub fn over(&self, case: usize, kind: TargetKind, value: f64) -> f64 {
        let target = self.target(case, kind);
        if target > 0.0 {
            value / target
        } else {
            f64::INFINITY
        }
    }

    /// The largest ratio value / target over the targeted measures of case `case` with values
    /// `v`: > 1 is a violation (infinite where the noise alone reaches a target).
    pub fn ratio(&self, case: usize, v: &CaseValues) -> f64 {
        let over = |value: f64, kind: TargetKind| self.over(case, kind, value);
        let mut r = over(v.position, TargetKind::Position);
        if self.stated(TargetKind::Orientation).is_some() {
            r = r.max(over(v.orientation, TargetKind::Orientation));
        }
        if self.targets.repeatability.is_some() {
            r = r.max(over(v.repeatability, TargetKind::Repeatability));
        }
        r
    }

    /// The largest measure / target over every case (`values` in case order).
    pub fn worst_ratio(&self, values: &[CaseValues]) -> f64 {
        values
            .iter()
            .enumerate()
            .map(|(c, v)| self.ratio(c, v))
            .fold(0.0, f64::max)
    }

    /// The `count` cases with the largest value / target not excluded, worst first.
    pub fn worst_cases(&self, values: &[CaseValues], count: usize, exclude: &[bool]) -> Vec<usize> {
        let mut idx: Vec<(f64, usize)> = (0..values.len())
            .filter(|&c| !exclude[c])
            .map(|c| (self.ratio(c, &values[c]), c))
            .collect();
        let by_ratio = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
        if idx.len() > count {
            idx.select_nth_unstable_by(count - 1, by_ratio);
            idx.truncate(count);
        }
        idx.sort_unstable_by(by_ratio);
        idx.into_iter().map(|(_, c)| c).collect()
    }

    /// `t` with everything but the joint resolutions zeroed.
    pub fn joint_only(&self, t: &[f64]) -> Vec<f64> {
        t.iter()
            .zip(&self.joint)
            .map(|(&t, &j)| if j { t } else { 0.0 })
            .collect()
    }

    /// Run `f` over the case set in parallel chunks; results in case order.
    pub fn par_chunks<R: Send>(&self, f: impl Fn(Range<usize>, &mut Buffer) -> R + Sync) -> Vec<R> {
        let chunks = self.count.div_ceil(CHUNK);
        (0..chunks)
            .into_par_iter()
            .map(|k| {
                let mut buf = self.buffer();
                f(k * CHUNK..((k + 1) * CHUNK).min(self.count), &mut buf)
            })
            .collect()
    }

    /// The targeted measures of every case at `t`.
    pub fn evaluate_all(&self, t: &[f64]) -> Vec<CaseValues> {
        let t_joint = self.joint_only(t);
        self.par_chunks(|range, buf| {
            range
                .map(|i| self.values(i, buf, t, &t_joint))
                .collect::<Vec<_>>()
        })
        .concat()
    }

    /// [`Self::evaluate_all`] at two tolerance vectors `t` and `u` in one pass, and per source the
    /// largest norm of its column over the targeted rows of every case (how far one unit of that
    /// source can move the tool anywhere).
    pub fn evaluate_two_with_influence(
        &self,
        t: &[f64],
        u: &[f64],
    ) -> (Vec<CaseValues>, Vec<CaseValues>, Vec<f64>) {
        let (t_joint, u_joint) = (self.joint_only(t), self.joint_only(u));
        let orientation = self.orientation_targeted();
        let s = self.problem.sources().len();
        let parts = self.par_chunks(|range, buf| {
            let mut influence = vec![0.0f64; s];
            let (tv, uv): (Vec<CaseValues>, Vec<CaseValues>) = range
                .map(|i| match self.problem.model() {
                    Model::Chain {
                        robot: chain,
                        poses,
                    } => {
                        let j = buf.jacobian(chain, poses.q(i)).as_slice();
                        let rows = if orientation { 6 } else { 3 };
                        // Squared norms here, their roots once at the end (the same
                        // maxima: the square root is monotonic and correctly rounded).
                        for (col, m) in j.chunks_exact(6).zip(influence.iter_mut()) {
                            *m = m.max(col[..rows].iter().map(|v| v * v).sum::<f64>());
                        }
                        let [tv, uv] =
                            self.values_of_jacobian_at(j, [(t, &t_joint), (u, &u_joint)]);
                        (tv, uv)
                    }
                    Model::Linear { cases } => {
                        let rows = &cases[i].rows;
                        for (c, m) in influence.iter_mut().enumerate() {
                            *m = m.max(rows.column(c).norm_squared());
                        }
                        (
                            self.values_of(rows, None, t, &t_joint),
                            self.values_of(rows, None, u, &u_joint),
                        )
                    }
                })
                .unzip();
            (tv, uv, influence)
        });
        let mut influence = vec![0.0f64; s];
        let (mut tv, mut uv) = (
            Vec::with_capacity(self.count),
            Vec::with_capacity(self.count),
        );
        for (a, b, inf) in parts {
            tv.extend(a);
            uv.extend(b);
            for (m, x) in influence.iter_mut().zip(inf) {
                *m = m.max(x);
            }
        }
        (tv, uv, influence.into_iter().map(f64::sqrt).collect())
    }
}
