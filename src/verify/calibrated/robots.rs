//! The simulated robots: what they share ([`Setup`]), each robot's random draws ([`RobotDraws`]), the
//! linear prediction for the same draws, the chunks run in parallel, and the simulation of any
//! [`PerturbedModel`] one robot at a time (a DH chain's robots go through the lane kernel of
//! [`super::lanes`] instead).

use super::{CHUNK, CalibratedOptions};
use crate::calibration::simulate::{Identifier, PerturbedModel, frame_difference};
use crate::calibration::{LinearCalibration, NoiseKind};
use crate::measures::Distribution;
use crate::workspace::ChainModel;
use nalgebra::{DMatrix, Matrix6xX};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// Every (robot, pose) error, robot by robot.
pub(super) struct Errors {
    pub position: Vec<f64>,
    pub orientation: Vec<f64>,
    pub linear_position: Vec<f64>,
    pub linear_orientation: Vec<f64>,
}

impl Errors {
    fn with_capacity(cap: usize) -> Errors {
        Errors {
            position: Vec::with_capacity(cap),
            orientation: Vec::with_capacity(cap),
            linear_position: Vec::with_capacity(cap),
            linear_orientation: Vec::with_capacity(cap),
        }
    }

    /// Appends the nonlinear errors of one (robot, pose) pair: its `[dp; rotation vector]`.
    pub fn push(&mut self, e: &[f64; 6]) {
        self.position.push(norm3(&e[..3]));
        self.orientation.push(norm3(&e[3..]));
    }
}

fn norm3(v: &[f64]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// One robot's random draws, in the order they are drawn from its chunk's stream: its static
/// source errors; at each calibration pose the joint errors and the measurement noise; at each
/// work pose the joint errors.
#[derive(Clone, Debug)]
pub(super) struct RobotDraws {
    /// Static source errors (S values; zero at the joint-resolution columns).
    pub delta: Vec<f64>,
    /// Joint errors at the calibration poses, `dof` a pose.
    pub cal_dq: Vec<f64>,
    /// Measurement noise a calibration pose: position, then orientation (zero unless poses are
    /// measured).
    pub noise: Vec<[f64; 6]>,
    /// Joint errors at the work poses, `dof` a pose.
    pub work_dq: Vec<f64>,
}

/// What every simulated robot shares: the draws' settings, the Jacobians of the linear
/// prediction (row-major, so that every product runs along contiguous memory) and the
/// identification's pseudoinverse.
pub(super) struct Setup<'a> {
    pub linear: &'a LinearCalibration,
    pub options: &'a CalibratedOptions,
    /// Tolerances, source order (SI).
    t: &'a [f64],
    /// Sources S and joints.
    pub sources: usize,
    pub dof: usize,
    /// The joint-resolution column of each joint.
    joints: Vec<usize>,
    is_joint: Vec<bool>,
    /// Measured rows a calibration pose (3 or 6), calibration and work poses.
    pub rows: usize,
    pub cal_count: usize,
    pub work_count: usize,
    /// `A` (m × S), row-major.
    a_rows: Vec<f64>,
    /// Every work pose's `J` (6 × S), row-major.
    work_rows: Vec<Vec<f64>>,
}

impl<'a> Setup<'a> {
    /// The setup of simulating `model` calibrated as `linear` at `cal`, evaluated at `work`,
    /// with tolerances `t`.
    pub fn new<M: ChainModel>(
        model: &M,
        linear: &'a LinearCalibration,
        cal: &[&[f64]],
        work: &[&[f64]],
        t: &'a [f64],
        options: &'a CalibratedOptions,
    ) -> Setup<'a> {
        let s = model.source_count();
        let joints: Vec<usize> = model.motions().joints.iter().map(|j| j.column).collect();
        let is_joint = (0..s).map(|i| joints.contains(&i)).collect();
        let rows = linear.measured.rows();
        let mut buffers = M::Buffers::default();
        let mut j = Matrix6xX::zeros(s);
        let mut a_rows = Vec::with_capacity(rows * cal.len() * s);
        for q in cal {
            model.parameter_jacobian_into(q, &mut buffers, &mut j);
            for r in 0..rows {
                a_rows.extend((0..s).map(|c| j[(r, c)]));
            }
        }
        let work_rows = work
            .iter()
            .map(|q| {
                model.parameter_jacobian_into(q, &mut buffers, &mut j);
                (0..6)
                    .flat_map(|r| (0..s).map(move |c| (r, c)))
                    .map(|(r, c)| j[(r, c)])
                    .collect()
            })
            .collect();
        Setup {
            linear,
            options,
            t,
            sources: s,
            dof: model.dof(),
            joints,
            is_joint,
            rows,
            cal_count: cal.len(),
            work_count: work.len(),
            a_rows,
            work_rows,
        }
    }

    /// `A_c⁺` (c × m, column-major).
    pub fn pinv(&self) -> &DMatrix<f64> {
        self.linear.pseudoinverse()
    }

    /// RobotDraws of the right sizes, all zero (the exact robot).
    pub fn zero_draws(&self) -> RobotDraws {
        RobotDraws {
            delta: vec![0.0; self.sources],
            cal_dq: vec![0.0; self.cal_count * self.dof],
            noise: vec![[0.0; 6]; self.cal_count],
            work_dq: vec![0.0; self.work_count * self.dof],
        }
    }

    /// One robot's draws from `rng`, in the order [`RobotDraws`] gives. A zero tolerance or noise
    /// draws nothing.
    pub fn draw(&self, rng: &mut Xoshiro256PlusPlus, d: &mut RobotDraws) {
        let distribution = self.options.draws.distribution;
        let draw = |rng: &mut Xoshiro256PlusPlus, t: f64| -> f64 {
            if t == 0.0 {
                return 0.0;
            }
            match distribution {
                Distribution::Uniform => t * (2.0 * rng.random::<f64>() - 1.0),
                Distribution::Normal { k } => t / k * rng.sample::<f64, _>(StandardNormal),
            }
        };
        let noise = self.linear.noise;
        let draw_noise = |rng: &mut Xoshiro256PlusPlus, s: f64| -> f64 {
            if s == 0.0 {
                return 0.0;
            }
            match noise.kind {
                NoiseKind::Bound => s * (2.0 * rng.random::<f64>() - 1.0),
                NoiseKind::Sigma => s * rng.sample::<f64, _>(StandardNormal),
            }
        };
        for (i, x) in d.delta.iter_mut().enumerate() {
            *x = if self.is_joint[i] {
                0.0
            } else {
                draw(rng, self.t[i])
            };
        }
        for (dq, nu) in d.cal_dq.chunks_exact_mut(self.dof).zip(&mut d.noise) {
            for (x, &col) in dq.iter_mut().zip(&self.joints) {
                *x = draw(rng, self.t[col]);
            }
            for n in nu.iter_mut().take(3) {
                *n = draw_noise(rng, noise.position);
            }
            if self.rows == 6 {
                for n in nu.iter_mut().skip(3) {
                    *n = draw_noise(rng, noise.orientation);
                }
            }
        }
        for dq in d.work_dq.chunks_exact_mut(self.dof) {
            for (x, &col) in dq.iter_mut().zip(&self.joints) {
                *x = draw(rng, self.t[col]);
            }
        }
    }

    /// `v + row · δ + Σⱼ row[joint j] dqⱼ`: a Jacobian row applied to the static errors and the
    /// joint errors of one pose, added to `v` term by term.
    fn apply(&self, mut v: f64, row: &[f64], delta: &[f64], dq: &[f64]) -> f64 {
        for (&x, &d) in row.iter().zip(delta) {
            v += x * d;
        }
        for (&e, &col) in dq.iter().zip(&self.joints) {
            v += row[col] * e;
        }
        v
    }

    /// Appends the linear prediction of one robot's errors at every work pose to `out`:
    /// `J δ + J dq − J_c δ̂_lin` with `δ̂_lin = A_c⁺ (A δ + A dq + ν)`. `y` (m values) and
    /// `hat` (c values) are scratch.
    pub fn push_linear(&self, d: &RobotDraws, y: &mut [f64], hat: &mut [f64], out: &mut Errors) {
        let (s, rows, dof) = (self.sources, self.rows, self.dof);
        for (k, (dq, nu)) in d.cal_dq.chunks_exact(dof).zip(&d.noise).enumerate() {
            for (r, &n) in nu.iter().take(rows).enumerate() {
                let i = rows * k + r;
                y[i] = self.apply(n, &self.a_rows[s * i..s * (i + 1)], &d.delta, dq);
            }
        }
        // δ̂_lin = A_c⁺ y, column by column of A_c⁺ (column-major, c × m).
        hat.fill(0.0);
        let c = self.linear.calibrated.len();
        for (col, &yi) in self.pinv().as_slice().chunks_exact(c).zip(y.iter()) {
            for (h, &p) in hat.iter_mut().zip(col) {
                *h += p * yi;
            }
        }
        for (jw, dq) in self.work_rows.iter().zip(d.work_dq.chunks_exact(dof)) {
            let mut lin = [0.0; 6];
            for (l, row) in lin.iter_mut().zip(jw.chunks_exact(s)) {
                let mut v = self.apply(0.0, row, &d.delta, dq);
                for (&col, &h) in self.linear.calibrated.iter().zip(hat.iter()) {
                    v -= row[col] * h;
                }
                *l = v;
            }
            out.linear_position.push(norm3(&lin[..3]));
            out.linear_orientation.push(norm3(&lin[3..]));
        }
    }

    /// Scratch for [`Self::push_linear`]: `y` and `δ̂_lin`.
    pub fn linear_scratch(&self) -> (Vec<f64>, Vec<f64>) {
        (
            vec![0.0; self.rows * self.cal_count],
            vec![0.0; self.linear.calibrated.len()],
        )
    }

    /// Every robot's errors: chunk `c` of [`CHUNK`] robots simulated by `chunk(rng, robots,
    /// out)` from its own stream (seeded with `seed ⊕ c · 0x9E3779B97F4A7C15`), chunks in
    /// parallel, their errors concatenated in chunk order.
    pub fn run_chunks<F>(&self, chunk: F) -> Errors
    where
        F: Fn(&mut Xoshiro256PlusPlus, usize, &mut Errors) + Sync,
    {
        let samples = self.options.draws.samples;
        let parts: Vec<Errors> = (0..samples.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                    self.options.draws.seed ^ c.wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                let robots = CHUNK.min(samples - c * CHUNK) as usize;
                let mut out = Errors::with_capacity(robots * self.work_count);
                chunk(&mut rng, robots, &mut out);
                out
            })
            .collect();
        let mut all = Errors::with_capacity(0);
        for p in parts {
            all.position.extend(p.position);
            all.orientation.extend(p.orientation);
            all.linear_position.extend(p.linear_position);
            all.linear_orientation.extend(p.linear_orientation);
        }
        all
    }
}

/// The simulation one robot at a time, for any model with perturbed forward kinematics.
pub(super) fn simulate<M: PerturbedModel>(
    model: &M,
    setup: &Setup<'_>,
    cal: &[&[f64]],
    work: &[&[f64]],
) -> Errors {
    let ident = Identifier::new(model, setup.linear, cal);
    let work_prepared: Vec<M::Pose> = work.iter().map(|q| model.prepare(q)).collect();
    let (rows, dof) = (setup.rows, setup.dof);
    let iterations = setup.options.iterations;
    setup.run_chunks(|rng, robots, out| {
        let mut d = setup.zero_draws();
        let mut hat = vec![0.0; setup.sources];
        let mut robot = model.nominal_robot();
        let mut identified = model.nominal_robot();
        let mut ib = ident.buffers();
        let mut measured = Vec::with_capacity(cal.len());
        let mut orientation_noise = vec![0.0; 3 * cal.len()];
        let mut q = vec![0.0; dof];
        let (mut y, mut hat_lin) = setup.linear_scratch();
        for _ in 0..robots {
            setup.draw(rng, &mut d);
            model.robot_into(&d.delta, &mut robot);
            measured.clear();
            for (k, (qk, (dq, nu))) in cal
                .iter()
                .zip(d.cal_dq.chunks_exact(dof).zip(&d.noise))
                .enumerate()
            {
                for ((x, &q0), &e) in q.iter_mut().zip(qk.iter()).zip(dq) {
                    *x = q0 + e;
                }
                let mut f = model.fk_at(&robot, ident.prepared(k), &q, dq);
                for (p, n) in f.p.iter_mut().zip(nu) {
                    *p += n;
                }
                orientation_noise[3 * k..3 * k + 3].copy_from_slice(&nu[3..]);
                measured.push(f);
            }
            let on = if rows == 6 {
                &orientation_noise[..]
            } else {
                &[][..]
            };
            ident.identify(&measured, on, iterations, &mut ib, &mut hat);
            model.robot_into(&hat, &mut identified);
            for ((qw, pw), dq) in work
                .iter()
                .zip(&work_prepared)
                .zip(d.work_dq.chunks_exact(dof))
            {
                for ((x, &q0), &e) in q.iter_mut().zip(qw.iter()).zip(dq) {
                    *x = q0 + e;
                }
                let truth = model.fk_at(&robot, pw, &q, dq);
                let commanded = model.fk_at(&identified, pw, qw, &[]);
                out.push(&frame_difference(&truth, &commanded));
            }
            setup.push_linear(&d, &mut y, &mut hat_lin, out);
        }
    })
}
