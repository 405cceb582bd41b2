//! Monte Carlo throughput in pose evaluations per second, grouped by samples × poses; the
//! `threads` and `per_core` groups run on a rayon pool of a given size (the widest lanes the
//! processor has, chosen at run time, as in the binary); `urdf` is a frame chain.
//!
//! Run: `cargo bench --bench monte_carlo`.

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tolalloc::Problem;
use tolalloc::verify::{MonteCarloOptions, monte_carlo};

/// The bundled PUMA 560 (`problems/puma560.toml`, the paper's tolerances) at `poses` random
/// poses instead of the zero pose.
fn puma560(poses: usize) -> Problem {
    let text = common::bundled_with(
        "puma560.toml",
        "[poses.named]\nzero = [0, 0, 0, 0, 0, 0]\n",
        &format!("[poses.random]\ncount = {poses}\nseed = 1\n"),
    );
    Problem::from_toml_str(&text, "bench.toml").expect("a valid problem")
}

fn bench(c: &mut Criterion) {
    let second = Duration::from_secs(1);
    let mut group = common::group(c, "monte_carlo", 10, second, 4 * second);
    let poses = 100;
    let problem = puma560(poses);
    for samples in [100u64, 1000, 10_000] {
        group.throughput(Throughput::Elements(samples * poses as u64));
        let options = MonteCarloOptions::new(samples, 1);
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("{samples}x{poses}")),
            &samples,
            |b, _| b.iter(|| monte_carlo(black_box(&problem), &options).unwrap()),
        );
    }
    group.finish();

    // 100 poses on 1 and 2 threads, and 10,000 poses on one thread: evaluations per second per
    // core where each robot serves many poses.
    let mut group = common::group(c, "monte_carlo/threads", 10, second, 4 * second);
    let samples = 100_000u64;
    group.throughput(Throughput::Elements(samples * poses as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let options = MonteCarloOptions::new(samples, 1);
        group.bench_with_input(
            BenchmarkId::new(format!("{samples}x{poses}"), threads),
            &threads,
            |b, _| b.iter(|| pool.install(|| monte_carlo(black_box(&problem), &options).unwrap())),
        );
    }
    group.finish();

    let mut group = common::group(c, "monte_carlo/per_core", 10, second, 4 * second);
    let (samples, poses) = (1_000u64, 10_000);
    let problem = puma560(poses);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    group.throughput(Throughput::Elements(samples * poses as u64));
    let options = MonteCarloOptions::new(samples, 1);
    group.bench_function(
        BenchmarkId::from_parameter(format!("{samples}x{poses}")),
        |b| b.iter(|| pool.install(|| monte_carlo(black_box(&problem), &options).unwrap())),
    );
    group.finish();

    // A frame chain: the UR5e read from URDF (`problems/ur5e_urdf.toml`, its 200 poses), whose
    // joint origins carry six errors each.
    let mut group = common::group(c, "monte_carlo/urdf", 10, second, 4 * second);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/ur5e_urdf.toml");
    let problem = Problem::from_path(path).expect("the bundled problem");
    let poses = problem.poses().map_or(0, |p| p.len()) as u64;
    let samples = 10_000u64;
    group.throughput(Throughput::Elements(samples * poses));
    let options = MonteCarloOptions::new(samples, 1);
    group.bench_function(
        BenchmarkId::from_parameter(format!("{samples}x{poses}")),
        |b| b.iter(|| monte_carlo(black_box(&problem), &options).unwrap()),
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
