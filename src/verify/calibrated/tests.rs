//! The lane simulation of DH robots against the one-robot simulation of the same chains and
//! draws, and every lane type against the portable lanes.

use super::robots::{Errors, Setup};
use super::{CalibratedOptions, lanes, robots};
use crate::calibration::{LinearCalibration, Measured, Noise, NoiseKind};
use crate::kinematics::lanes::Isa;
use crate::kinematics::{Chain, Convention, JointKind};
use crate::measures::Distribution;
use crate::test_support::random_chain;
use crate::verify::{Draws, Thresholds};
use crate::workspace::ChainModel;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// `count` random joint values of `chain`: angles over a turn, prismatic travel of ±0.5 m.
fn random_poses(rng: &mut Xoshiro256PlusPlus, chain: &Chain, count: usize) -> Vec<Vec<f64>> {
    (0..count)
        .map(|_| {
            chain
                .links
                .iter()
                .map(|l| match l.joint {
                    JointKind::Revolute => rng.random_range(-3.2..3.2),
                    JointKind::Prismatic => rng.random_range(-0.5..0.5),
                })
                .collect()
        })
        .collect()
}

/// One random case: the chain, its calibration and work poses, the calibration model and the
/// tolerances; `case` picks the convention, what is measured, the noise and the distribution.
struct Case {
    chain: Chain,
    cal: Vec<Vec<f64>>,
    work: Vec<Vec<f64>>,
    linear: LinearCalibration,
    t: Vec<f64>,
    options: CalibratedOptions,
}

impl Case {
    fn new(rng: &mut Xoshiro256PlusPlus, case: usize) -> Case {
        let convention = [Convention::Modified, Convention::Standard][case % 2];
        let chain = random_chain(rng, convention);
        let s = ChainModel::source_count(&chain);
        let joints: Vec<usize> = chain.motions().joints.iter().map(|j| j.column).collect();
        let cal = random_poses(rng, &chain, 3 * chain.dof() + 4);
        let work = random_poses(rng, &chain, 5);
        // Every static source calibrated with probability 0.7.
        let calibrated: Vec<usize> = (0..s)
            .filter(|i| !joints.contains(i) && rng.random_bool(0.7))
            .collect();
        let measured = [Measured::Position, Measured::Pose][(case / 2) % 2];
        let kind = [NoiseKind::Bound, NoiseKind::Sigma][case % 3 % 2];
        let noise = Noise {
            kind,
            position: 2e-5,
            orientation: 3e-5,
        };
        let refs: Vec<&[f64]> = cal.iter().map(Vec::as_slice).collect();
        let linear = LinearCalibration::new(&chain, &refs, &calibrated, measured, noise, 1e-9);
        // Small tolerances, some sources exact, and every fourth case large ones (angles of a
        // few degrees), where the models part by more than rounding.
        let scale = if case % 4 == 3 { 0.05 } else { 1e-4 };
        let t = (0..s)
            .map(|_| {
                if rng.random_bool(0.15) {
                    0.0
                } else {
                    scale * rng.random_range(0.2..1.0)
                }
            })
            .collect();
        let distribution = [Distribution::Uniform, Distribution::Normal { k: 3.0 }][case % 2];
        let options = CalibratedOptions {
            draws: Draws {
                // Not a multiple of any lane count: the last group is partial.
                samples: 300 + case as u64,
                seed: 17 + case as u64,
                distribution,
            },
            iterations: 1 + case % 4,
            thresholds: Thresholds {
                position: None,
                orientation: None,
            },
        };
        Case {
            chain,
            cal,
            work,
            linear,
            t,
            options,
        }
    }

    fn run(&self, isa: Option<Isa>) -> Errors {
        let cal: Vec<&[f64]> = self.cal.iter().map(Vec::as_slice).collect();
        let work: Vec<&[f64]> = self.work.iter().map(Vec::as_slice).collect();
        let setup = Setup::new(
            &self.chain,
            &self.linear,
            &cal,
            &work,
            &self.t,
            &self.options,
        );
        match isa {
            Some(isa) => lanes::simulate(&self.chain, &setup, &cal, &work, isa),
            None => robots::simulate(&self.chain, &setup, &cal, &work),
        }
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// For random chains of both conventions, both kinds of joint, position or pose measurements,
/// bounded or normal noise, 1 to 4 Gauss–Newton steps and a partial last lane group: the lane
/// simulation gives the one-robot simulation's robots (the linear predictions, made from the
/// same draws by the same code, bit for bit) and their nonlinear errors to rounding; every lane
/// type gives the portable lanes' bits.
#[test]
fn lane_simulation_matches_the_one_robot_simulation() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
    for case in 0..12 {
        let c = Case::new(&mut rng, case);
        let one = c.run(None);
        let portable = c.run(Some(Isa::Portable));
        let pairs = c.options.draws.samples as usize * c.work.len();
        assert_eq!(one.position.len(), pairs);
        assert_eq!(portable.position.len(), pairs);
        assert_eq!(bits(&one.linear_position), bits(&portable.linear_position));
        assert_eq!(
            bits(&one.linear_orientation),
            bits(&portable.linear_orientation)
        );
        for (name, a, b) in [
            ("position", &one.position, &portable.position),
            ("orientation", &one.orientation, &portable.orientation),
        ] {
            // Rounding of the forward kinematics (reach of a few metres) carried through the
            // identification's steps.
            let largest = a.iter().copied().fold(0.0, f64::max);
            for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-9 * largest + 1e-13,
                    "case {case}, {name} {i}: {x:e} vs {y:e} (largest {largest:e})"
                );
            }
        }
        for isa in Isa::vector_or_skip() {
            let other = c.run(Some(isa));
            assert_eq!(bits(&other.position), bits(&portable.position), "{isa:?}");
            assert_eq!(bits(&other.orientation), bits(&portable.orientation));
            assert_eq!(
                bits(&other.linear_position),
                bits(&portable.linear_position)
            );
        }
    }
}
