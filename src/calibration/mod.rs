//! Calibration: the error a robot keeps after some of its parameters are identified from
//! measurements, as a linear model that replaces the parameter Jacobian in every measure.
//!
//! # The linear model
//! A robot with source errors `δ` (S values, source order) is measured at `K` calibration poses
//! `q₁ … q_K`: the tool position (3 rows a pose) or the full pose (6 rows, `[v; ω]` as in
//! [`crate::error_model::parameter_jacobian`]). To first order the measurements deviate from the
//! nominal robot's by
//!
//! ```text
//! y = A δ + ν,     A = [J_m(q₁); …; J_m(q_K)]   (m × S, m = 3K or 6K)
//! ```
//!
//! with `J_m` the measured rows of the parameter Jacobian and `ν` the measurement noise. The
//! calibration identifies the calibrated sources `c` (columns `A_c` of `A`) by least squares:
//! `δ̂_c = A_c⁺ y`. The controller then uses the identified model, so at a work pose `q` the tool
//! lands off by
//!
//! ```text
//! e(q) = J(q) δ − J_c(q) δ̂_c = (J(q) − J_c(q) A_c⁺ A) δ − J_c(q) A_c⁺ ν.
//! ```
//!
//! The first term is the *residual Jacobian* `J_r(q) = J(q) − J_c(q) G` with the gain
//! `G = A_c⁺ A` (c × S); it is linear in `δ` exactly as `J` is, so it replaces `J` in every
//! measure (paper, worst-case, rss; position and orientation rows) unchanged. A calibrated source
//! that the poses identify has `G`'s column equal to a unit vector and a zero residual column; a
//! source outside the calibration keeps the part of its effect that lies outside the span of the
//! calibrated columns at the calibration poses.
//!
//! Joint resolution varies from move to move: its value during calibration is not the value at
//! work, so it is not part of what calibration removes (`G`'s joint-resolution columns are zero)
//! and its effect during the measurements belongs in the measurement noise.
//!
//! The second term is the *noise term* `−N(q) ν` with `N(q) = J_c(q) A_c⁺` (6 × m). It does not
//! depend on the tolerances: it is a fixed contribution per measure ([`NoiseFigure`]). With
//! `s_i` the noise of measurement row `i`, per output axis `a`:
//!
//! * noise given as a bound (`|ν_i| ≤ s_i`): the worst case `Σ_i |N_ai| s_i` per axis, the norm
//!   over the axes for the paper and worst-case measures; for rss the noise is uniform on `±s_i`,
//!   `√(Σ_a Σ_i N_ai² s_i² / 3)`;
//! * noise given as σ (independent normal): for rss `√(Σ_a Σ_i N_ai² σ_i²)`; for the paper and
//!   worst-case measures [`NOISE_COVERAGE`] times that.
//!
//! The calibrated figure at a pose is the residual measure and the noise combined as the measure
//! combines independent parts: their sum for paper and worst-case (the triangle inequality, so a
//! bound), the root of the sum of squares for rss (exact).
//!
//! # Rank deficiency
//! The columns of `A_c` are scaled to unit norm (`D` = diag(1/‖A_c,k‖)) so that lengths and
//! angles compare (a column of norm at most `rank_tolerance` times the largest counts as zero,
//! `D_kk = 0`: the measurements do not see that source), and `A_c D = U Σ Vᵀ`. Singular values below `rank_tolerance · σ_max`
//! ([`DEFAULT_RANK_TOLERANCE`] unless the file says otherwise) count as zero, and
//! `A_c⁺ = D V Σ⁺ Uᵀ`. Each dropped direction `D v` is a combination of calibrated sources the
//! poses cannot tell apart ([`Identification::unidentifiable`]); the identification still
//! removes the part of the error that the identifiable combinations explain. The observability
//! is reported as the smallest kept singular value and the condition number `σ_max / σ_min` of
//! the scaled matrix.

pub mod poses;
pub mod simulate;
#[cfg(test)]
mod tests;

pub use simulate::PerturbedModel;

use crate::measures::Measure;
use crate::workspace::ChainModel;
use nalgebra::{DMatrix, Matrix6xX};

/// Singular values of the column-scaled `A_c` below this times the largest count as zero.
pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-9;

/// The factor that turns a σ of the noise into a bound for the paper and worst-case measures.
pub const NOISE_COVERAGE: f64 = 3.0;

/// Coefficients below this (of a unit-norm combination) are left out of a reported
/// unidentifiable combination.
const COMBINATION_CUTOFF: f64 = 1e-6;

/// What the calibration measures at each pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measured {
    /// The tool position: 3 rows a pose.
    Position,
    /// The tool position and orientation: 6 rows a pose.
    Pose,
}

crate::keyword::keywords!(Measured "measurement": Position "position", Pose "pose");

impl Measured {
    /// Rows of the parameter Jacobian measured at each pose.
    pub fn rows(self) -> usize {
        match self {
            Measured::Position => 3,
            Measured::Pose => 6,
        }
    }

    /// The name used in files and reports.
    pub fn name(self) -> &'static str {
        crate::keyword::Keyword::word(self)
    }
}

/// How the measurement noise is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseKind {
    /// `|ν| ≤ value` on every axis (uniform in the simulation).
    Bound,
    /// Independent normal with this σ on every axis.
    Sigma,
}

crate::keyword::keywords!(NoiseKind "noise": Bound "bound", Sigma "sigma");

/// The measurement noise per axis (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Bound or σ.
    pub kind: NoiseKind,
    /// Each position axis (m).
    pub position: f64,
    /// Each orientation axis (rad; measured poses only).
    pub orientation: f64,
}

impl Noise {
    /// No noise.
    pub const NONE: Noise = Noise {
        kind: NoiseKind::Bound,
        position: 0.0,
        orientation: 0.0,
    };

    /// True when every axis is noise free.
    pub fn is_zero(&self) -> bool {
        self.position == 0.0 && self.orientation == 0.0
    }
}

/// A combination of calibrated sources the calibration poses cannot identify: `Σ coefficient ·
/// δ_source` is invisible in the measurements (to the rank tolerance).
#[derive(Clone, Debug, PartialEq)]
pub struct Combination {
    /// `(source index, coefficient)`, unit norm over the coefficients in column-scaled units,
    /// largest first.
    pub terms: Vec<(usize, f64)>,
    /// The singular value of this direction relative to the largest.
    pub relative_singular_value: f64,
}

/// How well the calibration poses identify the calibrated sources.
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// Calibrated sources.
    pub calibrated: usize,
    /// Rows of `A` (measured values).
    pub measurements: usize,
    /// Rank of the column-scaled `A_c` at the rank tolerance.
    pub rank: usize,
    /// Its singular values, largest first.
    pub singular_values: Vec<f64>,
    /// The smallest singular value kept (the observability).
    pub smallest_singular_value: f64,
    /// `σ_max / σ_min` over the kept singular values.
    pub condition_number: f64,
    /// The rank tolerance used.
    pub rank_tolerance: f64,
    /// Combinations the poses cannot identify (one per dropped singular value).
    pub unidentifiable: Vec<Combination>,
}

/// The calibration's noise at one pose: per axis `[v; ω]`, `Σ_i |N_ai| s_i` and `Σ_i N_ai² s_i²`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseAxes {
    /// `Σ_i |N_ai| s_i` per axis.
    pub abs: [f64; 6],
    /// `Σ_i N_ai² s_i²` per axis.
    pub squares: [f64; 6],
}

/// The noise term as one figure of a measure: position (m) and orientation (rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseFigure {
    /// Position (m).
    pub position: f64,
    /// Orientation (rad).
    pub orientation: f64,
}

/// The noise figures over a pose set: the largest and the smallest of each component (position
/// and orientation separately, so each may come from another pose).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseRange {
    /// The largest figure of each component.
    pub largest: NoiseFigure,
    /// The smallest figure of each component.
    pub smallest: NoiseFigure,
}

impl NoiseRange {
    /// The range of `figures`; zero for none.
    pub fn of(figures: &[NoiseFigure]) -> NoiseRange {
        let Some(first) = figures.first() else {
            return NoiseRange::default();
        };
        figures.iter().fold(
            NoiseRange {
                largest: *first,
                smallest: *first,
            },
            |r, f| NoiseRange {
                largest: NoiseFigure {
                    position: r.largest.position.max(f.position),
                    orientation: r.largest.orientation.max(f.orientation),
                },
                smallest: NoiseFigure {
                    position: r.smallest.position.min(f.position),
                    orientation: r.smallest.orientation.min(f.orientation),
                },
            },
        )
    }
}

/// The linear calibration model of a chain: which sources are identified, from which
/// measurements, and what error is left (see the module documentation).
#[derive(Clone, Debug)]
pub struct LinearCalibration {
    /// Calibrated source indices, ascending.
    pub calibrated: Vec<usize>,
    /// What is measured.
    pub measured: Measured,
    /// The measurement noise.
    pub noise: Noise,
    /// Calibration poses.
    pub poses: usize,
    /// Number of sources S.
    sources: usize,
    /// `A_c⁺` (c × m).
    pinv: DMatrix<f64>,
    /// `G = A_c⁺ A` (c × S), joint-resolution columns zero.
    gain: DMatrix<f64>,
    /// `s_i` of every measurement row (m).
    row_noise: Vec<f64>,
    /// The identification report.
    pub identification: Identification,
}

impl LinearCalibration {
    /// The model of calibrating `calibrated` (source indices) from measurements of `measured`
    /// at `poses` (joint values, one slice a pose) of `model`, with `noise` and the rank tolerance
    /// `rank_tolerance` (relative, in (0, 1)).
    ///
    /// # Panics
    /// If `poses` is empty, a source index is out of range or a pose has the wrong length.
    pub fn new<M: ChainModel>(
        model: &M,
        poses: &[&[f64]],
        calibrated: &[usize],
        measured: Measured,
        noise: Noise,
        rank_tolerance: f64,
    ) -> LinearCalibration {
        assert!(!poses.is_empty(), "calibration needs poses");
        let s = model.source_count();
        let rows = measured.rows();
        let m = rows * poses.len();
        let mut calibrated = calibrated.to_vec();
        calibrated.sort_unstable();
        calibrated.dedup();
        assert!(
            calibrated.iter().all(|&c| c < s),
            "a calibrated source is out of range"
        );
        let joint_columns: Vec<usize> = model.motions().joints.iter().map(|j| j.column).collect();
        let mut a = DMatrix::zeros(m, s);
        let mut buffers = M::Buffers::default();
        let mut j = Matrix6xX::zeros(s);
        for (k, q) in poses.iter().enumerate() {
            model.parameter_jacobian_into(q, &mut buffers, &mut j);
            for col in 0..s {
                for r in 0..rows {
                    a[(rows * k + r, col)] = j[(r, col)];
                }
            }
        }
        let (pinv, identification) = pseudoinverse(&a, &calibrated, rank_tolerance);
        let mut gain = &pinv * &a;
        for &c in &joint_columns {
            gain.column_mut(c).fill(0.0);
        }
        let row_noise = (0..m)
            .map(|i| {
                if i % rows < 3 {
                    noise.position
                } else {
                    noise.orientation
                }
            })
            .collect();
        LinearCalibration {
            calibrated,
            measured,
            noise,
            poses: poses.len(),
            sources: s,
            pinv,
            gain,
            row_noise,
            identification,
        }
    }

    /// `A_c⁺` (c × m), rows in the order of [`Self::calibrated`], columns pose by pose.
    pub fn pseudoinverse(&self) -> &DMatrix<f64> {
        &self.pinv
    }

    /// `G = A_c⁺ A` (c × S).
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// The noise `s_i` of every measurement row.
    pub fn row_noise(&self) -> &[f64] {
        &self.row_noise
    }

    /// Replaces the parameter Jacobian `j` (6 × S) at a work pose by the residual Jacobian
    /// `J − J_c G`. `scratch` holds `J_c`.
    pub fn residual_into(&self, j: &mut Matrix6xX<f64>, scratch: &mut Vec<f64>) {
        debug_assert_eq!(j.ncols(), self.sources);
        let c = self.calibrated.len();
        scratch.clear();
        for &k in &self.calibrated {
            scratch.extend_from_slice(j.column(k).as_slice());
        }
        let data = j.as_mut_slice();
        for (s, col) in data.chunks_exact_mut(6).enumerate() {
            for k in 0..c {
                let g = self.gain[(k, s)];
                if g != 0.0 {
                    let jc = &scratch[6 * k..6 * k + 6];
                    for (x, &y) in col.iter_mut().zip(jc) {
                        *x -= y * g;
                    }
                }
            }
        }
    }

    /// The residual Jacobian at a work pose from the parameter Jacobian `j`.
    pub fn residual(&self, j: &Matrix6xX<f64>) -> Matrix6xX<f64> {
        let mut r = j.clone();
        self.residual_into(&mut r, &mut Vec::new());
        r
    }

    /// The noise sums at a work pose whose parameter Jacobian (before the residual) is `j`.
    pub fn noise_axes(&self, j: &Matrix6xX<f64>) -> NoiseAxes {
        let mut out = NoiseAxes::default();
        if self.noise.is_zero() {
            return out;
        }
        let c = self.calibrated.len();
        for (i, &s) in self.row_noise.iter().enumerate() {
            if s == 0.0 {
                continue;
            }
            for a in 0..6 {
                let mut n = 0.0;
                for k in 0..c {
                    n += j[(a, self.calibrated[k])] * self.pinv[(k, i)];
                }
                out.abs[a] += n.abs() * s;
                out.squares[a] += n * n * s * s;
            }
        }
        out
    }

    /// The noise term as a figure of `measure` (see the module documentation).
    pub fn noise_figure(&self, axes: &NoiseAxes, measure: Measure) -> NoiseFigure {
        let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
        let sum = |x: &[f64]| x.iter().sum::<f64>();
        let (p, o) = match (self.noise.kind, measure) {
            (NoiseKind::Bound, Measure::Paper | Measure::WorstCase) => {
                (norm(&axes.abs[..3]), norm(&axes.abs[3..]))
            }
            (NoiseKind::Bound, Measure::Rss) => (
                (sum(&axes.squares[..3]) / 3.0).sqrt(),
                (sum(&axes.squares[3..]) / 3.0).sqrt(),
            ),
            (NoiseKind::Sigma, Measure::Rss) => (
                sum(&axes.squares[..3]).sqrt(),
                sum(&axes.squares[3..]).sqrt(),
            ),
            (NoiseKind::Sigma, Measure::Paper | Measure::WorstCase) => (
                NOISE_COVERAGE * sum(&axes.squares[..3]).sqrt(),
                NOISE_COVERAGE * sum(&axes.squares[3..]).sqrt(),
            ),
        };
        NoiseFigure {
            position: p,
            orientation: o,
        }
    }
}

impl crate::measures::JacobianTransform for LinearCalibration {
    fn apply(&self, j: &mut Matrix6xX<f64>, scratch: &mut Vec<f64>) {
        self.residual_into(j, scratch);
    }
}

/// A residual figure and the noise figure combined as `measure` combines independent parts.
pub fn combine(measure: Measure, residual: f64, noise: f64) -> f64 {
    match measure {
        Measure::Paper | Measure::WorstCase => residual + noise,
        Measure::Rss => residual.hypot(noise),
    }
}

/// The most a residual figure may be so that combined with `noise` it stays within `target`:
/// `target − noise` (paper, worst-case) or `√(target² − noise²)` (rss); `None` when the noise
/// alone reaches the target.
pub fn allowance(measure: Measure, target: f64, noise: f64) -> Option<f64> {
    let left = match measure {
        Measure::Paper | Measure::WorstCase => target - noise,
        Measure::Rss => ((target - noise) * (target + noise)).max(0.0).sqrt(),
    };
    (left > 0.0).then_some(left)
}

/// `d allowance / d target` at `target` with the allowance `left` (> 0): 1 for paper and
/// worst-case, `target / left` for rss. A multiplier per unit of the residual's target times
/// this is per unit of the stated target.
pub fn allowance_slope(measure: Measure, target: f64, left: f64) -> f64 {
    match measure {
        Measure::Paper | Measure::WorstCase => 1.0,
        Measure::Rss => target / left,
    }
}

/// `A_c⁺` of the calibrated columns of `a`, and the identification report (see the module
/// documentation).
fn pseudoinverse(
    a: &DMatrix<f64>,
    calibrated: &[usize],
    rank_tolerance: f64,
) -> (DMatrix<f64>, Identification) {
    let (m, c) = (a.nrows(), calibrated.len());
    // A column that is zero to rounding (a source the measurements cannot see, such as a
    // rotation about an axis through the measured point) is left out (scale 0), not scaled up
    // to unit norm from rounding noise.
    let norms: Vec<f64> = calibrated.iter().map(|&k| a.column(k).norm()).collect();
    let largest = norms.iter().copied().fold(0.0, f64::max);
    let scale: Vec<f64> = norms
        .iter()
        .map(|&n| {
            if n > rank_tolerance * largest && n > 0.0 {
                1.0 / n
            } else {
                0.0
            }
        })
        .collect();
    // Padded with zero rows to at least c rows, so that the thin SVD has c singular values and
    // V is square: directions past the number of measurements come out with σ = 0.
    let rows = m.max(c);
    let ac = DMatrix::from_fn(rows, c, |i, k| {
        if i < m {
            a[(i, calibrated[k])] * scale[k]
        } else {
            0.0
        }
    });
    let svd = ac.svd(true, true);
    let (u, vt) = (svd.u.expect("asked for"), svd.v_t.expect("asked for"));
    let (sv, v) = (svd.singular_values, vt.transpose());
    let mut order: Vec<usize> = (0..sv.len()).collect();
    order.sort_by(|&x, &y| sv[y].total_cmp(&sv[x]));
    let singular_values: Vec<f64> = order.iter().map(|&i| sv[i]).collect();
    let max = singular_values.first().copied().unwrap_or(0.0);
    let cut = rank_tolerance * max;
    let mut pinv = DMatrix::zeros(c, m);
    let mut rank = 0;
    let mut smallest = 0.0;
    let mut unidentifiable = Vec::new();
    for &i in &order {
        let sigma = sv[i];
        if sigma > cut && sigma > 0.0 {
            rank += 1;
            smallest = sigma;
            // pinv += D v uᵀ / σ
            for k in 0..c {
                let f = scale[k] * v[(k, i)] / sigma;
                if f != 0.0 {
                    for r in 0..m {
                        pinv[(k, r)] += f * u[(r, i)];
                    }
                }
            }
        } else {
            unidentifiable.push(combination(
                &v,
                i,
                calibrated,
                sigma / max.max(f64::MIN_POSITIVE),
            ));
        }
    }
    let condition = if smallest > 0.0 {
        max / smallest
    } else {
        f64::INFINITY
    };
    (
        pinv,
        Identification {
            calibrated: c,
            measurements: m,
            rank,
            singular_values,
            smallest_singular_value: smallest,
            condition_number: condition,
            rank_tolerance,
            unidentifiable,
        },
    )
}

fn combination(v: &DMatrix<f64>, i: usize, calibrated: &[usize], rel: f64) -> Combination {
    let z: Vec<f64> = v.column(i).iter().copied().collect();
    combination_of(&z, calibrated, rel)
}

fn combination_of(z: &[f64], calibrated: &[usize], rel: f64) -> Combination {
    let mut terms: Vec<(usize, f64)> = z
        .iter()
        .zip(calibrated)
        .filter(|(x, _)| x.abs() > COMBINATION_CUTOFF)
        .map(|(&x, &k)| (k, x))
        .collect();
    terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
    // A sign convention: the largest coefficient positive.
    if terms.first().is_some_and(|t| t.1 < 0.0) {
        for t in &mut terms {
            t.1 = -t.1;
        }
    }
    Combination {
        terms,
        relative_singular_value: rel,
    }
}
