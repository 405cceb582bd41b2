//! Allocation of the PUMA 560 with tool, end to end from a `Problem` (Jacobians, constraint
//! generation, solves, check), grouped by the number of poses.
//!
//! Run: `cargo bench --bench allocate`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;
use tolalloc::Problem;
use tolalloc::allocate::{AllocateOptions, Status, allocate};
use tolalloc::error_model::{Dimension, sources};
use tolalloc::kinematics::{Chain, Convention, Frame, Link};
use tolalloc::measures::Measure;
use tolalloc::problem::{AllocationSpec, CostModel, Model, Pose};

/// PUMA 560, modified DH (Craig): α = 0, −90, 0, −90, 90, −90 deg, a2 = 0.4318 m,
/// a3 = 0.02032 m, d3 = 0.12446 m, d4 = 0.4318 m, tool 0.1 m along flange z; `n` seeded random
/// poses; worst-case 0.5 mm; every source free in [1 µm, 1 mm] or [1 µrad, 1 mrad], cost 0.5 + B/t.
fn puma(n: usize) -> Problem {
    let d = PI / 180.0;
    let links = vec![
        Link::revolute(0.0, 0.0, 0.0, 0.0),
        Link::revolute(-90.0 * d, 0.0, 0.0, 0.0),
        Link::revolute(0.0, 0.4318, 0.12446, 0.0),
        Link::revolute(-90.0 * d, 0.02032, 0.4318, 0.0),
        Link::revolute(90.0 * d, 0.0, 0.0, 0.0),
        Link::revolute(-90.0 * d, 0.0, 0.0, 0.0),
    ];
    let mut chain = Chain::new(Convention::Modified, links);
    chain.tool = Frame::from_translation(Vector3::new(0.0, 0.0, 0.1));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let poses = (0..n)
        .map(|i| Pose {
            name: format!("random {}", i + 1),
            q: (0..6).map(|_| rng.random_range(-PI..PI)).collect(),
        })
        .collect();
    let sources = sources(&chain);
    let bounds: Vec<(f64, f64)> = sources
        .iter()
        .map(|s| match s.dimension {
            Dimension::Length => (1e-6, 1e-3),
            Dimension::Angle => (1e-6, 1e-3),
        })
        .collect();
    let costs = bounds
        .iter()
        .map(|&(lo, hi)| CostModel::Reciprocal {
            a: 0.5,
            b: (lo * hi).sqrt(),
        })
        .collect();
    Problem {
        name: "puma560".into(),
        description: None,
        source: None,
        path: None,
        units: Default::default(),
        model: Model::Chain { chain, poses },
        tolerances: vec![None; sources.len()],
        analysis: Default::default(),
        allocation: Some(AllocationSpec {
            measure: Measure::WorstCase,
            target_position: 5e-4,
            target_orientation: None,
            target_repeatability: None,
            free: vec![true; sources.len()],
            bounds,
            costs,
        }),
        sources,
    }
}

fn poses(c: &mut Criterion) {
    let mut group = c.benchmark_group("allocate/poses");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    let options = AllocateOptions::default();
    for n in [1_000, 10_000, 100_000] {
        let problem = puma(n);
        let first = allocate(&problem, &options).unwrap();
        assert_eq!(first.status, Status::Solved);
        assert!(first.check.as_ref().unwrap().passed);
        group.bench_with_input(BenchmarkId::from_parameter(n), &problem, |b, p| {
            b.iter(|| black_box(allocate(p, &options).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, poses);
criterion_main!(benches);
