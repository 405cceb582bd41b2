//! Monte Carlo of calibrated robots on the nonlinear model.
//!
//! Each simulated robot has its static sources drawn as in [`super::monte_carlo`] (uniform on
//! `±t`, or normal with `t = kσ`). It is measured at the calibration poses by its own forward
//! kinematics, with each joint off by a fresh joint-resolution draw at every pose and the
//! measurement noise added (uniform on `±bound`, or normal with σ); its calibrated sources are
//! identified by Gauss–Newton on the nonlinear model ([`crate::calibration::simulate`]); then at
//! every work pose the controller commands `q` through the identified model while the robot
//! moves by its true geometry (joint resolution drawn again), and the error is the difference of
//! the two tool frames: position `‖p − p̂‖` (m) and orientation, the angle of `R R̂ᵀ` (rad).
//!
//! Beside it, the linear prediction for the same robots and draws: `e = J(q) δ − J_c(q) δ̂_lin`
//! with `δ̂_lin = A_c⁺ (A δ + ν)` the linear identification
//! ([`crate::calibration::LinearCalibration`]); where the two differ, the tolerances are large
//! enough for second-order effects to matter.
//!
//! # Reproducibility
//! Robots are simulated in chunks of [`CHUNK`]; chunk `c` draws from its own Xoshiro256++
//! generator seeded with `seed ⊕ c · 0x9E3779B97F4A7C15` (expanded by SplitMix64), chunks run in
//! parallel and their errors are concatenated in chunk order, so a report is bit-identical for a
//! seed whatever the number of threads.

use crate::calibration::simulate::{Identifier, PerturbedModel, frame_difference};
use crate::calibration::{LinearCalibration, NoiseKind};
use crate::error::{Error, InputError};
use crate::kinematics::Chain;
use crate::measures::Distribution;
use crate::problem::Problem;
use nalgebra::{DMatrix, Matrix6xX};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Robots per chunk: the unit of parallel work and of random streams (part of a seed's results).
pub const CHUNK: u64 = 256;

/// Gauss–Newton steps of the identification unless asked otherwise.
pub const DEFAULT_ITERATIONS: usize = 3;

/// (robot, work pose) pairs at most: every error is kept for exact percentiles.
pub const MAX_EVALUATIONS: u64 = 50_000_000;

/// Work poses at most (their Jacobians are precomputed for the linear prediction).
pub const MAX_WORK_POSES: usize = 20_000;

/// Percentiles of one error over every (robot, work pose) pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// The largest.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

impl Percentiles {
    fn of(mut v: Vec<f64>) -> Percentiles {
        if v.is_empty() {
            return Percentiles {
                p50: 0.0,
                p95: 0.0,
                p99: 0.0,
                max: 0.0,
                rms: 0.0,
            };
        }
        let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Percentiles {
            p50: at(0.5),
            p95: at(0.95),
            p99: at(0.99),
            max: v[v.len() - 1],
            rms,
        }
    }
}

/// Settings of a calibrated Monte Carlo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibratedOptions {
    /// Number of robots.
    pub samples: u64,
    /// Seed.
    pub seed: u64,
    /// Distribution of the source errors.
    pub distribution: Distribution,
    /// Gauss–Newton steps of each identification.
    pub iterations: usize,
    /// Position target (m) for the within-target fractions.
    pub target_position: Option<f64>,
    /// Orientation target (rad).
    pub target_orientation: Option<f64>,
}

/// The Monte Carlo of calibrated robots.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibratedReport {
    /// Robots simulated.
    pub samples: u64,
    /// Seed.
    pub seed: u64,
    /// Gauss–Newton steps of each identification.
    pub iterations: usize,
    /// Work poses.
    pub poses: usize,
    /// Calibration poses.
    pub calibration_poses: usize,
    /// Position error after calibration, nonlinear model (m).
    pub position: Percentiles,
    /// Orientation error after calibration, nonlinear model (rad).
    pub orientation: Percentiles,
    /// Position error the linear model predicts for the same robots (m).
    pub linear_position: Percentiles,
    /// Orientation error the linear model predicts (rad).
    pub linear_orientation: Percentiles,
    /// Position target, if any (m).
    pub target_position: Option<f64>,
    /// Orientation target, if any (rad).
    pub target_orientation: Option<f64>,
    /// Fraction of (robot, pose) pairs within every target, nonlinear.
    pub within_target: Option<f64>,
    /// The same by the linear prediction.
    pub linear_within_target: Option<f64>,
    /// Wall-clock seconds.
    pub elapsed: f64,
    /// Robots per second.
    pub robots_per_second: f64,
    /// Threads of the pool it ran on.
    pub threads: usize,
}

/// The options of a calibrated Monte Carlo of `problem` with the targets of its `[allocation]`.
pub fn options_for(
    problem: &Problem,
    samples: u64,
    seed: u64,
    distribution: Distribution,
) -> CalibratedOptions {
    let spec = problem.allocation();
    CalibratedOptions {
        samples,
        seed,
        distribution,
        iterations: DEFAULT_ITERATIONS,
        target_position: spec.map(|s| s.target_position),
        target_orientation: spec.and_then(|s| s.target_orientation),
    }
}

/// Simulates calibrated robots of `problem` (which must have a `[calibration]`) with its
/// tolerances.
pub fn calibrated_monte_carlo(
    problem: &Problem,
    options: &CalibratedOptions,
) -> Result<CalibratedReport, Error> {
    let (robot, poses) = super::simulated_chain(problem)?;
    let Some(chain) = robot.dh() else {
        return Err(InputError::at_key(
            problem.file(),
            "calibration",
            "the calibrated Monte Carlo is modelled for DH chains; this chain is read from a URDF file",
        )
        .into());
    };
    let Some(spec) = problem.calibration() else {
        return Err(InputError::at_key(
            problem.file(),
            "calibration",
            "the calibrated Monte Carlo needs a [calibration] section",
        )
        .into());
    };
    super::check_samples(options.samples)?;
    if poses.len() > MAX_WORK_POSES {
        return Err(Error::argument(
            "poses",
            format!(
                "the calibrated Monte Carlo evaluates at most {MAX_WORK_POSES} work poses, the problem has {}",
                poses.len()
            ),
        ));
    }
    if options.samples.saturating_mul(poses.len() as u64) > MAX_EVALUATIONS {
        return Err(Error::argument(
            "samples",
            format!(
                "expected at most {MAX_EVALUATIONS} (robot, pose) pairs, found {} robots × {} poses",
                options.samples,
                poses.len()
            ),
        ));
    }
    if !(1..=50).contains(&options.iterations) {
        return Err(Error::argument(
            "iterations",
            format!(
                "expected 1 to 50 Gauss-Newton steps, found {}",
                options.iterations
            ),
        ));
    }
    let t: Vec<f64> = problem
        .sources()
        .iter()
        .map(|s| s.tolerance().unwrap_or(0.0))
        .collect();
    let work: Vec<&[f64]> = (0..poses.len()).map(|i| poses.q(i)).collect();
    let cal: Vec<&[f64]> = (0..spec.poses().len()).map(|i| spec.poses().q(i)).collect();
    let started = Instant::now();
    let errors = simulate(chain, spec.linear(), &cal, &work, &t, options);
    let elapsed = started.elapsed().as_secs_f64();
    let n = errors.position.len() as f64;
    let within = |p: &[f64], o: &[f64]| {
        let ok = p
            .iter()
            .zip(o)
            .filter(|&(&p, &o)| {
                options.target_position.is_none_or(|t| p <= t)
                    && options.target_orientation.is_none_or(|t| o <= t)
            })
            .count();
        ok as f64 / n
    };
    let has_target = options.target_position.is_some() || options.target_orientation.is_some();
    Ok(CalibratedReport {
        samples: options.samples,
        seed: options.seed,
        iterations: options.iterations,
        poses: work.len(),
        calibration_poses: cal.len(),
        within_target: has_target.then(|| within(&errors.position, &errors.orientation)),
        linear_within_target: has_target
            .then(|| within(&errors.linear_position, &errors.linear_orientation)),
        position: Percentiles::of(errors.position),
        orientation: Percentiles::of(errors.orientation),
        linear_position: Percentiles::of(errors.linear_position),
        linear_orientation: Percentiles::of(errors.linear_orientation),
        target_position: options.target_position,
        target_orientation: options.target_orientation,
        elapsed,
        robots_per_second: options.samples as f64 / elapsed.max(1e-9),
        threads: rayon::current_num_threads(),
    })
}

/// Every (robot, pose) error, robot by robot.
struct Errors {
    position: Vec<f64>,
    orientation: Vec<f64>,
    linear_position: Vec<f64>,
    linear_orientation: Vec<f64>,
}

/// The simulation proper, for any model with perturbed forward kinematics.
fn simulate<M: PerturbedModel>(
    model: &M,
    linear: &LinearCalibration,
    cal: &[&[f64]],
    work: &[&[f64]],
    t: &[f64],
    options: &CalibratedOptions,
) -> Errors {
    let s = model.source_count();
    let joints: Vec<usize> = model.motions().joints.iter().map(|j| j.column).collect();
    let is_joint: Vec<bool> = (0..s).map(|i| joints.contains(&i)).collect();
    let ident = Identifier::new(model, linear, cal);
    let rows = linear.measured.rows();
    let m = rows * cal.len();
    // A (m × S) and every work pose's J (6 × S), for the linear prediction.
    let jacobian = |q: &[f64], buffers: &mut M::Buffers| {
        let mut j = Matrix6xX::zeros(s);
        model.parameter_jacobian_into(q, buffers, &mut j);
        j
    };
    let mut buffers = M::Buffers::default();
    let mut a = DMatrix::zeros(m, s);
    for (k, q) in cal.iter().enumerate() {
        let j = jacobian(q, &mut buffers);
        for c in 0..s {
            for r in 0..rows {
                a[(rows * k + r, c)] = j[(r, c)];
            }
        }
    }
    let work_j: Vec<Matrix6xX<f64>> = work.iter().map(|q| jacobian(q, &mut buffers)).collect();
    let pinv = linear.pseudoinverse();
    let noise = linear.noise;
    let chunks = options.samples.div_ceil(CHUNK);
    let parts: Vec<Errors> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                options.seed ^ c.wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let robots = CHUNK.min(options.samples - c * CHUNK) as usize;
            let cap = robots * work.len();
            let mut out = Errors {
                position: Vec::with_capacity(cap),
                orientation: Vec::with_capacity(cap),
                linear_position: Vec::with_capacity(cap),
                linear_orientation: Vec::with_capacity(cap),
            };
            let draw = |rng: &mut Xoshiro256PlusPlus, t: f64| -> f64 {
                if t == 0.0 {
                    return 0.0;
                }
                match options.distribution {
                    Distribution::Uniform => t * (2.0 * rng.random::<f64>() - 1.0),
                    Distribution::Normal { k } => t / k * rng.sample::<f64, _>(StandardNormal),
                }
            };
            let draw_noise = |rng: &mut Xoshiro256PlusPlus, s: f64| -> f64 {
                if s == 0.0 {
                    return 0.0;
                }
                match noise.kind {
                    NoiseKind::Bound => s * (2.0 * rng.random::<f64>() - 1.0),
                    NoiseKind::Sigma => s * rng.sample::<f64, _>(StandardNormal),
                }
            };
            let mut delta = vec![0.0; s];
            let mut hat = vec![0.0; s];
            let mut robot = model.nominal_robot();
            let mut identified = model.nominal_robot();
            let mut ib = ident.buffers();
            let mut measured = Vec::with_capacity(cal.len());
            let mut orientation_noise = vec![0.0; 3 * cal.len()];
            let mut y = vec![0.0; m];
            let mut q = vec![0.0; model.dof()];
            let mut dq = vec![0.0; model.dof()];
            let mut hat_lin = vec![0.0; linear.calibrated.len()];
            for _ in 0..robots {
                for i in 0..s {
                    delta[i] = if is_joint[i] {
                        0.0
                    } else {
                        draw(&mut rng, t[i])
                    };
                }
                model.robot_into(&delta, &mut robot);
                measured.clear();
                for (k, qk) in cal.iter().enumerate() {
                    for (j, &col) in joints.iter().enumerate() {
                        dq[j] = draw(&mut rng, t[col]);
                        q[j] = qk[j] + dq[j];
                    }
                    let mut f = model.fk_robot(&robot, &q);
                    let mut nu = [0.0; 6];
                    for (a, n) in nu.iter_mut().take(3).enumerate() {
                        *n = draw_noise(&mut rng, noise.position);
                        f.p[a] += *n;
                    }
                    if rows == 6 {
                        for a in 0..3 {
                            nu[3 + a] = draw_noise(&mut rng, noise.orientation);
                            orientation_noise[3 * k + a] = nu[3 + a];
                        }
                    }
                    measured.push(f);
                    // The linear measurement: A δ + the joint errors' columns + ν.
                    for (r, &n) in nu.iter().take(rows).enumerate() {
                        let i = rows * k + r;
                        let mut v = n;
                        for (col, &d) in delta.iter().enumerate() {
                            v += a[(i, col)] * d;
                        }
                        for (j, &col) in joints.iter().enumerate() {
                            v += a[(i, col)] * dq[j];
                        }
                        y[i] = v;
                    }
                }
                let on = if rows == 6 {
                    &orientation_noise[..]
                } else {
                    &[][..]
                };
                ident.identify(&measured, on, options.iterations, &mut ib, &mut hat);
                model.robot_into(&hat, &mut identified);
                // δ̂_lin = A_c⁺ y.
                for (k, h) in hat_lin.iter_mut().enumerate() {
                    *h = (0..m).map(|i| pinv[(k, i)] * y[i]).sum();
                }
                for (qw, jw) in work.iter().zip(&work_j) {
                    for (j, &col) in joints.iter().enumerate() {
                        dq[j] = draw(&mut rng, t[col]);
                        q[j] = qw[j] + dq[j];
                    }
                    let truth = model.fk_robot(&robot, &q);
                    let commanded = model.fk_robot(&identified, qw);
                    let e = frame_difference(&truth, &commanded);
                    out.position
                        .push((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());
                    out.orientation
                        .push((e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt());
                    let mut lin = [0.0; 6];
                    for (a, l) in lin.iter_mut().enumerate() {
                        let mut v = 0.0;
                        for (col, &d) in delta.iter().enumerate() {
                            v += jw[(a, col)] * d;
                        }
                        for (j, &col) in joints.iter().enumerate() {
                            v += jw[(a, col)] * dq[j];
                        }
                        for (k, &col) in linear.calibrated.iter().enumerate() {
                            v -= jw[(a, col)] * hat_lin[k];
                        }
                        *l = v;
                    }
                    out.linear_position
                        .push((lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2]).sqrt());
                    out.linear_orientation
                        .push((lin[3] * lin[3] + lin[4] * lin[4] + lin[5] * lin[5]).sqrt());
                }
            }
            out
        })
        .collect();
    let mut all = Errors {
        position: Vec::new(),
        orientation: Vec::new(),
        linear_position: Vec::new(),
        linear_orientation: Vec::new(),
    };
    for p in parts {
        all.position.extend(p.position);
        all.orientation.extend(p.orientation);
        all.linear_position.extend(p.linear_position);
        all.linear_orientation.extend(p.linear_orientation);
    }
    all
}

/// The throughput figure of the benchmark: `robots` calibrated robots of `chain` (every source
/// at tolerance `t`, uniform), identified from `cal` with `iterations` steps and evaluated at
/// `work`; returns robots per second and the largest position error (m).
#[doc(hidden)]
pub fn bench_throughput(
    chain: &Chain,
    linear: &LinearCalibration,
    cal: &[&[f64]],
    work: &[&[f64]],
    t: &[f64],
    robots: u64,
    iterations: usize,
) -> (f64, f64) {
    let options = CalibratedOptions {
        samples: robots,
        seed: 1,
        distribution: Distribution::Uniform,
        iterations,
        target_position: None,
        target_orientation: None,
    };
    let started = Instant::now();
    let e = simulate(chain, linear, cal, work, t, &options);
    let rate = robots as f64 / started.elapsed().as_secs_f64();
    (rate, e.position.iter().copied().fold(0.0, f64::max))
}
