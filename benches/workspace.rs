//! The workspace searches, grouped by the size that grows: the worst-pose search of the PUMA 560
//! by number of starts, the inverse kinematics by number of joints, the certified bound of a
//! 3-joint arm by measure; and the allocation over a region end to end, by bundled problem.
//!
//! Run: `cargo bench --bench workspace`.

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;
use std::time::Duration;
use tolalloc::error_model::source_count;
use tolalloc::kinematics::{Chain, Convention, Frame, Link, fk, puma560};
use tolalloc::measures::{Distribution, Measure, Settings};
use tolalloc::workspace::{
    BoundOptions, BoundStop, IkOptions, JointBox, Objective, OrientationTarget, PoseTarget,
    SearchOptions, Target, Tolerances, certify, solve_ik, worst_pose,
};

/// The unit of the groups' warm-up and measurement times.
const SECOND: Duration = Duration::from_secs(1);

fn settings(measure: Measure) -> Settings {
    Settings {
        measure,
        distribution: Distribution::Uniform,
    }
}

/// The PUMA 560 with every source at 0.02 mm or 0.02 mrad-ish (2e-5 SI), worst-case position.
fn puma_objective(chain: &Chain) -> Objective {
    let t = Tolerances::from_values(chain, &vec![2e-5; source_count(chain.dof())]).unwrap();
    Objective::new(chain, settings(Measure::WorstCase), Target::Position, &t).unwrap()
}

fn worst_pose_starts(c: &mut Criterion) {
    let chain = puma560();
    let objective = puma_objective(&chain);
    let region = JointBox::full(&chain).unwrap();
    let mut group = common::group(c, "worst_pose/starts", 10, SECOND, 5 * SECOND);
    for starts in [250, 1_000, 4_000] {
        let options = SearchOptions {
            starts,
            ..SearchOptions::default()
        };
        group.bench_with_input(BenchmarkId::from_parameter(starts), &options, |b, o| {
            b.iter(|| black_box(worst_pose(&chain, &region, &objective, o).unwrap()))
        });
    }
    group.finish();
}

/// A 2R planar arm, the PUMA's first three joints with a 0.4 m tool, and the PUMA 560.
fn chains() -> Vec<Chain> {
    let planar = Chain::new(
        Convention::Standard,
        vec![
            Link::revolute(0.0, 0.4, 0.0, 0.0),
            Link::revolute(0.0, 0.3, 0.0, 0.0),
        ],
    );
    vec![planar, three_joint_arm(), puma560()]
}

fn three_joint_arm() -> Chain {
    let mut arm = Chain::new(
        Convention::Modified,
        vec![
            Link::revolute(0.0, 0.0, 0.0, 0.0),
            Link::revolute(-FRAC_PI_2, 0.0, 0.0, 0.0),
            Link::revolute(0.0, 0.4318, 0.12446, 0.0),
        ],
    );
    arm.tool = Frame::from_translation(nalgebra::Vector3::new(0.4, 0.0, 0.0));
    arm
}

/// One target per chain (position only below 6 joints, full pose for the PUMA), solved from 32
/// space-filling starts: every solution is found and de-duplicated.
fn ik_joints(c: &mut Criterion) {
    let mut group = common::group(c, "ik/joints", 20, SECOND / 2, 3 * SECOND);
    group.throughput(Throughput::Elements(1));
    for chain in chains() {
        let n = chain.dof();
        let q: Vec<f64> = (0..n).map(|j| 0.3 + 0.4 * (j as f64).sin()).collect();
        let goal = fk(&chain, &q);
        let target = PoseTarget {
            point: goal.p,
            orientation: if n == 6 {
                OrientationTarget::Fixed(goal.r)
            } else {
                OrientationTarget::Free
            },
        };
        let options = IkOptions::default();
        assert!(solve_ik(&chain, &target, &options).unwrap().reachable());
        group.bench_with_input(BenchmarkId::from_parameter(n), &target, |b, t| {
            b.iter(|| black_box(solve_ik(&chain, t, &options).unwrap()))
        });
    }
    group.finish();
}

/// The certified bound of the 3-joint arm to a 1 % gap, every source but the joint zeros at
/// 2e-5, position, by measure.
fn bound_three_joints(c: &mut Criterion) {
    let arm = three_joint_arm();
    let t: Vec<f64> = (0..source_count(3))
        .map(|s| if s % 4 == 3 { 0.0 } else { 2e-5 })
        .collect();
    let tol = Tolerances::from_values(&arm, &t).unwrap();
    let region = JointBox::full(&arm).unwrap();
    let options = BoundOptions {
        max_time: Duration::from_secs(60),
        ..BoundOptions::default()
    };
    let mut group = common::group(c, "bound/3 joints", 10, SECOND, 10 * SECOND);
    for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
        let objective = Objective::new(&arm, settings(measure), Target::Position, &tol).unwrap();
        let first = certify(&arm, &region, &objective, &options).unwrap();
        assert_eq!(first.stop, BoundStop::GapReached);
        eprintln!(
            "bound/3 joints/{}: {} boxes, gap {:.4}, bound {:.6e}, best {:.6e}",
            measure.name(),
            first.boxes,
            first.gap,
            first.upper_bound,
            first.best_value
        );
        group.bench_with_input(
            BenchmarkId::from_parameter(measure.name()),
            &objective,
            |b, o| b.iter(|| black_box(certify(&arm, &region, o, &options).unwrap())),
        );
    }
    group.finish();
}

/// `tolalloc allocate` over a region without the process: the bundled file read and validated,
/// the exchange rounds (allocation, worst-pose search, coverage sample), the check; the PUMA 560
/// over its joint limits and over a task box with the tool pointing down.
fn region_allocation(c: &mut Criterion) {
    let mut group = common::group(c, "allocate over a region", 10, SECOND, 20 * SECOND);
    for name in ["puma560_workspace.toml", "puma560_task.toml"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(name);
        let run = || {
            let problem = tolalloc::Problem::from_path(&path).unwrap();
            let outcome = tolalloc::workflow::allocate(
                &problem,
                &tolalloc::workflow::Request::default(),
                Default::default(),
            )
            .unwrap();
            assert_eq!(outcome.exit_code(), 0, "{name}");
            outcome
        };
        let first = run();
        let region = first.region.as_ref().expect("a region");
        eprintln!(
            "allocate over a region/{name}: {} rounds, {} poses added, cost {:?} against {:?} on the pose set",
            region.rounds.len(),
            region.rounds.iter().map(|r| r.added).sum::<usize>(),
            first.allocation.total_cost,
            region.pose_set_cost(),
        );
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| black_box(run()))
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    worst_pose_starts,
    ik_joints,
    bound_three_joints,
    region_allocation
);
criterion_main!(benches);
