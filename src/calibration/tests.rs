//! Closed forms of the linear calibration model, and the nonlinear identification against it.

use super::simulate::{Identifier, PerturbedModel, frame_difference};
use super::*;
use crate::error_model::{Group, parameter_jacobian, sources};
use crate::kinematics::{Chain, fk, puma560};
use crate::measures::Measure;
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn arm() -> Chain {
    let mut c = puma560();
    c.tool.p = Vector3::new(0.01, -0.02, 0.1);
    c
}

fn random_poses(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|_| (0..6).map(|_| rng.random_range(-3.0..3.0)).collect())
        .collect()
}

fn refs(p: &[Vec<f64>]) -> Vec<&[f64]> {
    p.iter().map(|q| q.as_slice()).collect()
}

fn statics(chain: &Chain) -> Vec<usize> {
    sources(chain)
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_joint_resolution())
        .map(|(i, _)| i)
        .collect()
}

/// The linear calibration of the `calibrated` sources of `chain` from exact tool positions at
/// `poses`.
fn from_positions(chain: &Chain, poses: &[Vec<f64>], calibrated: &[usize]) -> LinearCalibration {
    LinearCalibration::new(
        chain,
        &refs(poses),
        calibrated,
        Measured::Position,
        Noise::NONE,
        DEFAULT_RANK_TOLERANCE,
    )
}

fn group(chain: &Chain, g: Group) -> Vec<usize> {
    sources(chain)
        .iter()
        .enumerate()
        .filter(|(_, s)| s.group == g)
        .map(|(i, _)| i)
        .collect()
}

/// Every static source calibrated from the full pose at many poses, no noise: the static
/// columns of the residual Jacobian vanish at poses that were not measured, to rounding.
#[test]
fn calibrating_everything_leaves_no_linear_error() {
    let chain = arm();
    let cal_poses = random_poses(40, 1);
    for measured in [Measured::Pose, Measured::Position] {
        let cal = LinearCalibration::new(
            &chain,
            &refs(&cal_poses),
            &statics(&chain),
            measured,
            Noise::NONE,
            DEFAULT_RANK_TOLERANCE,
        );
        assert!(
            cal.identification.rank < cal.calibrated.len(),
            "DH has dependent parameters"
        );
        for q in random_poses(20, 2) {
            let j = parameter_jacobian(&chain, &q);
            let r = cal.residual(&j);
            let rows = measured.rows();
            for &s in &statics(&chain) {
                for a in 0..rows {
                    let scale = j.column(s).norm().max(1.0);
                    assert!(
                        r[(a, s)].abs() < 1e-9 * scale,
                        "{measured:?} row {a} source {s}: {}",
                        r[(a, s)]
                    );
                }
            }
            // Joint resolutions are not calibrated: their columns are untouched.
            for s in 4 * 6 + 3..j.ncols() {
                assert_eq!(r.column(s), j.column(s));
            }
            let noise = cal.noise_axes(&j);
            assert_eq!(noise, NoiseAxes::default());
        }
    }
}

/// Joint offsets only: the error left at a work pose is `J δ − J_θ x` with `x` the least-squares
/// fit of the offsets to the measured deviations `A δ`, solved here by the normal equations
/// (independently of the pseudoinverse); at the calibration poses the residual is orthogonal to
/// the offsets' columns.
#[test]
fn calibrating_offsets_leaves_the_part_outside_their_span() {
    let chain = arm();
    let cal_poses = random_poses(12, 3);
    let theta = group(&chain, Group::Theta);
    let cal = from_positions(&chain, &cal_poses, &theta);
    assert_eq!(cal.identification.rank, 6);
    let s = cal.gain().ncols();
    let m = 3 * cal_poses.len();
    let mut a = DMatrix::zeros(m, s);
    for (k, q) in cal_poses.iter().enumerate() {
        let j = parameter_jacobian(&chain, q);
        for c in 0..s {
            for r in 0..3 {
                a[(3 * k + r, c)] = j[(r, c)];
            }
        }
    }
    let a_theta = DMatrix::from_fn(m, theta.len(), |i, k| a[(i, theta[k])]);
    let normal = a_theta.transpose() * &a_theta;
    let chol = normal.cholesky().expect("offsets identifiable");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    for _ in 0..5 {
        let mut delta = DVector::from_fn(s, |_, _| rng.random_range(-1e-3..1e-3));
        // Joint resolution is not part of what calibration sees.
        for i in 4 * 6 + 3..s {
            delta[i] = 0.0;
        }
        let y = &a * &delta;
        let x = chol.solve(&(a_theta.transpose() * &y));
        for q in random_poses(5, 5) {
            let j = parameter_jacobian(&chain, &q);
            let mut expected = &j * &delta;
            for (k, &c) in theta.iter().enumerate() {
                expected -= j.column(c) * x[k];
            }
            let got = cal.residual(&j) * &delta;
            for r in 0..6 {
                assert!(
                    (got[r] - expected[r]).abs() < 1e-12 + 1e-9 * expected.norm(),
                    "row {r}: {} vs {}",
                    got[r],
                    expected[r]
                );
            }
        }
        // At the calibration poses: A_r δ = y − A_θ x, orthogonal to the offsets' columns.
        let mut stacked = DVector::zeros(m);
        for (k, q) in cal_poses.iter().enumerate() {
            let e = cal.residual(&parameter_jacobian(&chain, q)) * &delta;
            for r in 0..3 {
                stacked[3 * k + r] = e[r];
            }
        }
        let expected = &y - &a_theta * &x;
        assert!((&stacked - &expected).norm() < 1e-12 + 1e-9 * y.norm());
        assert!((a_theta.transpose() * &stacked).norm() < 1e-10 * y.norm() * a_theta.norm());
    }
}

/// One calibrated offset with column `a` (stacked over the poses): `A_c⁺ = aᵀ / ‖a‖²`, so the
/// noise at a work pose is `N = J_θ(q) aᵀ / ‖a‖²` and, with the same noise `s` on every row,
/// worst-case position noise `‖J_θ,p(q)‖ s Σ|aᵢ| / ‖a‖²`, rss (σ) `‖J_θ,p(q)‖ s / ‖a‖`.
#[test]
fn noise_of_one_offset_has_its_closed_form() {
    let chain = arm();
    let cal_poses = random_poses(7, 6);
    let theta1 = group(&chain, Group::Theta)[0];
    let s_noise = 2e-5;
    let column: Vec<f64> = cal_poses
        .iter()
        .flat_map(|q| {
            let j = parameter_jacobian(&chain, q);
            (0..3).map(move |r| j[(r, theta1)])
        })
        .collect();
    let norm2: f64 = column.iter().map(|x| x * x).sum();
    let abs_sum: f64 = column.iter().map(|x| x.abs()).sum();
    for kind in [NoiseKind::Bound, NoiseKind::Sigma] {
        let noise = Noise {
            kind,
            position: s_noise,
            orientation: 0.0,
        };
        let cal = LinearCalibration::new(
            &chain,
            &refs(&cal_poses),
            &[theta1],
            Measured::Position,
            noise,
            DEFAULT_RANK_TOLERANCE,
        );
        for q in random_poses(4, 7) {
            let j = parameter_jacobian(&chain, &q);
            let jp = Vector3::new(j[(0, theta1)], j[(1, theta1)], j[(2, theta1)]);
            let axes = cal.noise_axes(&j);
            let worst = cal.noise_figure(&axes, Measure::WorstCase).position;
            let rss = cal.noise_figure(&axes, Measure::Rss).position;
            let (worst_expected, rss_expected) = match kind {
                NoiseKind::Bound => (
                    jp.norm() * s_noise * abs_sum / norm2,
                    jp.norm() * s_noise / norm2.sqrt() / 3f64.sqrt(),
                ),
                NoiseKind::Sigma => (
                    NOISE_COVERAGE * jp.norm() * s_noise / norm2.sqrt(),
                    jp.norm() * s_noise / norm2.sqrt(),
                ),
            };
            assert!(
                (worst - worst_expected).abs() <= 1e-12 * worst_expected,
                "{kind:?}"
            );
            assert!(
                (rss - rss_expected).abs() <= 1e-12 * rss_expected,
                "{kind:?}"
            );
        }
    }
}

/// `d6` and `tool_z` move the tool along the same axis at every pose: calibrating both, only
/// their sum is identified, and the report names the difference.
#[test]
fn dependent_calibrated_sources_are_reported() {
    let chain = arm();
    let names: Vec<String> = sources(&chain).into_iter().map(|s| s.name).collect();
    let d6 = names.iter().position(|n| n == "d6").unwrap();
    let tz = names.iter().position(|n| n == "tool_z").unwrap();
    let cal = from_positions(&chain, &random_poses(10, 8), &[d6, tz]);
    let id = &cal.identification;
    assert_eq!((id.rank, id.calibrated), (1, 2));
    assert_eq!(id.unidentifiable.len(), 1);
    let terms = &id.unidentifiable[0].terms;
    assert_eq!(terms.len(), 2);
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!((terms[0].1 - h).abs() < 1e-9 && (terms[1].1 + h).abs() < 1e-9);
    // σ of the scaled matrix: ‖[a/‖a‖, a/‖a‖]‖ has σ_max = √2 exactly.
    assert!((id.singular_values[0] - 2f64.sqrt()).abs() < 1e-12);
    assert!((id.condition_number - 1.0).abs() < 1e-15);
    // The sum is identified: a shift of both by the same amount leaves no error.
    let j = parameter_jacobian(&chain, &random_poses(1, 9)[0]);
    let r = cal.residual(&j);
    assert!(r.column(d6).norm() < 1e-12 && r.column(tz).norm() < 1e-12);
}

/// The perturbed forward kinematics are the as-built chain's (`error_model::perturb`).
#[test]
fn perturbed_fk_is_the_perturbed_chain() {
    let chain = arm();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(10);
    let s = crate::error_model::source_count(6);
    for q in random_poses(5, 11) {
        let delta: Vec<f64> = (0..s).map(|_| rng.random_range(-1e-2..1e-2)).collect();
        let (c2, q2) = crate::error_model::perturb(&chain, &q, &delta);
        let expected = fk(&c2, &q2);
        let mut b = Default::default();
        let got = chain.fk_perturbed(&q, &delta, &mut b);
        assert!((got.p - expected.p).norm() < 1e-14);
        assert!((got.r - expected.r).norm() < 1e-14);
    }
}

/// Small errors: the Gauss–Newton identification on the nonlinear model leaves the error the
/// linear model predicts, to second order.
#[test]
fn nonlinear_identification_matches_the_linear_model_for_small_errors() {
    let chain = arm();
    let cal_poses = random_poses(30, 12);
    let calibrated = statics(&chain);
    let cal = from_positions(&chain, &cal_poses, &calibrated);
    let ident = Identifier::new(&chain, &cal, &refs(&cal_poses));
    let s = crate::error_model::source_count(6);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    let theta = group(&chain, Group::Theta);
    let only_theta = from_positions(&chain, &cal_poses, &theta);
    let ident_theta = Identifier::new(&chain, &only_theta, &refs(&cal_poses));
    for (c, id) in [(&cal, &ident), (&only_theta, &ident_theta)] {
        for _ in 0..3 {
            let mut delta: Vec<f64> = (0..s).map(|_| rng.random_range(-1e-5..1e-5)).collect();
            for d in &mut delta[4 * 6 + 3..] {
                *d = 0.0;
            }
            let mut robot = chain.nominal_robot();
            chain.robot_into(&delta, &mut robot);
            let measured: Vec<_> = cal_poses
                .iter()
                .map(|q| chain.fk_robot(&robot, q))
                .collect();
            let mut buffers = id.buffers();
            let mut hat = vec![0.0; s];
            id.identify(&measured, &[], 3, &mut buffers, &mut hat);
            let mut model = chain.nominal_robot();
            chain.robot_into(&hat, &mut model);
            for q in random_poses(5, 14) {
                let e = frame_difference(&chain.fk_robot(&robot, &q), &chain.fk_robot(&model, &q));
                let lin =
                    c.residual(&parameter_jacobian(&chain, &q)) * DVector::from_vec(delta.clone());
                let full = parameter_jacobian(&chain, &q) * DVector::from_vec(delta.clone());
                for r in 0..3 {
                    // Second order: |δ|² × reach-scale terms, far below the first-order error.
                    assert!(
                        (e[r] - lin[r]).abs() < 1e-3 * full.norm() + 1e-13,
                        "{} vs {} (uncalibrated {})",
                        e[r],
                        lin[r],
                        full.norm()
                    );
                }
            }
        }
    }
}

/// A tool on the last joint's axis: its zero offset does not move the measured point, so from
/// positions it is unidentifiable (its column is zero to rounding) and the pseudoinverse stays
/// bounded instead of amplifying the rounding noise.
#[test]
fn a_source_the_measurements_cannot_see_is_unidentifiable() {
    let mut chain = puma560();
    chain.tool.p = Vector3::new(0.0, 0.0, 0.1);
    let theta = group(&chain, Group::Theta);
    let cal = from_positions(&chain, &random_poses(20, 15), &theta);
    let id = &cal.identification;
    assert_eq!(id.rank, 5);
    assert_eq!(id.unidentifiable.len(), 1);
    assert_eq!(id.unidentifiable[0].terms, vec![(theta[5], 1.0)]);
    // ‖A_c⁺‖ is at most 1/(σ_min ‖column‖_min) of the kept columns: far from 1/rounding.
    assert!(cal.pseudoinverse().amax() < 1e3);
    assert!(cal.gain().row(5).amax() == 0.0);
}

mod frame_chains {
    //! The frame model's perturbed robot: its forward kinematics are the Monte Carlo's as-built
    //! chain's, so the frame Jacobian, checked against that chain's forward kinematics
    //! (`error_model::robot`), is their derivative too.
    use super::super::simulate::PerturbedModel;
    use crate::error_model::frames::perturb;
    use crate::kinematics::frames::fk;
    use crate::kinematics::frames::testing::chain_and_pose;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A robot prepared once and evaluated at another pose, a robot reused for another
        /// error, and the perturbed forward kinematics with the joint resolutions, are the
        /// as-built chain of the frame-chain Monte Carlo
        /// ([`crate::error_model::frames::perturb`]) exactly.
        #[test]
        fn perturbed_robot_is_the_monte_carlos_as_built_chain(
            (chain, q) in chain_and_pose(),
            scale in 1e-4..1e-1f64,
            seed in 0u64..1000,
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            let s = crate::workspace::ChainModel::source_count(&chain);
            let mut robot = chain.nominal_robot();
            for _ in 0..2 {
                let mut delta: Vec<f64> = (0..s).map(|_| scale * rng.random_range(-1.0..1.0)).collect();
                let (built, qb) = perturb(&chain, &q, &delta);
                let got = chain.fk_perturbed(&q, &delta, &mut Default::default());
                let expected = fk(&built, &qb);
                prop_assert_eq!(got.p, expected.p);
                prop_assert_eq!(got.r, expected.r);
                // Resolutions belong to the joint values, not to the robot.
                let first_resolution = s - chain.dof();
                delta[first_resolution..].fill(0.0);
                chain.robot_into(&delta, &mut robot);
                let (built, qb) = perturb(&chain, &q, &delta);
                prop_assert_eq!(&qb, &q);
                let (got, expected) = (chain.fk_robot(&robot, &q), fk(&built, &q));
                prop_assert_eq!(got.p, expected.p);
                prop_assert_eq!(got.r, expected.r);
            }
        }
    }
}

/// The small-angle sine and cosine agree with the library's to two ulps over the range the series
/// covers, and are the library's beyond it.
#[test]
fn small_angle_sin_cos_is_the_library_one_to_rounding() {
    use crate::kinematics::trig::sin_cos_small;
    let ulps = |a: f64, b: f64| (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE));
    for i in -20_000..=20_000 {
        let x = 0.1 * f64::from(i) / 20_000.0 * (1.0 + 1e-9 * f64::from(i % 7));
        let (s, c) = sin_cos_small(x);
        let (s0, c0) = x.sin_cos();
        assert!(ulps(s, s0) <= 2.0, "sin {x}: {s} against {s0}");
        assert!(ulps(c, c0) <= 2.0, "cos {x}: {c} against {c0}");
    }
    for x in [0.100_000_1, -0.3, 1.0, 3.0, -100.0] {
        assert_eq!(sin_cos_small(x), x.sin_cos());
    }
    assert_eq!(sin_cos_small(0.0), (0.0, 1.0));
}

/// A prepared pose gives the frame of the plain forward kinematics of the perturbed robot, with
/// and without extra joint errors, for both conventions and a prismatic joint.
#[test]
fn prepared_poses_give_the_perturbed_forward_kinematics() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut prismatic = arm();
    prismatic.links[2].joint = crate::kinematics::JointKind::Prismatic;
    let mut chains = vec![arm(), prismatic];
    let mut modified = arm();
    modified.convention = crate::kinematics::Convention::Modified;
    chains.push(modified);
    for chain in &chains {
        let s = crate::workspace::ChainModel::source_count(chain);
        let dof = chain.dof();
        for scale in [1e-6, 1e-3, 0.05] {
            let delta: Vec<f64> = (0..s)
                .map(|_| scale * rng.random_range(-1.0..1.0))
                .collect();
            let mut robot = chain.nominal_robot();
            chain.robot_into(&delta, &mut robot);
            for q0 in random_poses(20, 5) {
                let q0 = &q0[..dof];
                let pose = chain.prepare(q0);
                let dq: Vec<f64> = (0..dof)
                    .map(|_| scale * rng.random_range(-1.0..1.0))
                    .collect();
                let q: Vec<f64> = q0.iter().zip(&dq).map(|(a, b)| a + b).collect();
                for (got, expected) in [
                    (
                        chain.fk_at(&robot, &pose, q0, &[]),
                        chain.fk_robot(&robot, q0),
                    ),
                    (
                        chain.fk_at(&robot, &pose, &q, &dq),
                        chain.fk_robot(&robot, &q),
                    ),
                ] {
                    assert!(
                        (got.p - expected.p).norm() <= 1e-14,
                        "{:?}",
                        got.p - expected.p
                    );
                    assert!(
                        (got.r - expected.r).norm() <= 1e-14,
                        "{:?}",
                        got.r - expected.r
                    );
                }
            }
        }
    }
}
