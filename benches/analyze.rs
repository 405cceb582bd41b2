//! `analyze` with the nonlinear check, per pose, for the 6-joint PUMA 560 with tool
//! (`problems/puma560_alloc.toml`) at random poses: every pose's Jacobian, the three tolerance
//! sets linear and nonlinear, the worst cases and the degree of influence; grouped by measure;
//! `analyze/urdf` the same for the UR5e read from URDF (`problems/ur5e_urdf.toml`).
//!
//! Run: `cargo bench --bench analyze`.

mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tolalloc::Problem;
use tolalloc::analysis::{PerCase, analyze};
use tolalloc::measures::{Distribution, Measure, Settings};

/// Poses per analysis: enough that the per-problem work is a small part of the time.
const POSES: usize = 100_000;

fn bench(c: &mut Criterion) {
    let text = common::bundled_with(
        "puma560_alloc.toml",
        "count = 200",
        &format!("count = {POSES}"),
    );
    let problem = Problem::from_toml_str(&text, "bench.toml").expect("a valid problem");
    measures(c, "analyze", &problem);
    // A frame chain: the UR5e read from URDF (`problems/ur5e_urdf.toml`), six origin errors per
    // joint, at as many random poses.
    let text = common::bundled_with("ur5e_urdf.toml", "count = 200", &format!("count = {POSES}"));
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/bench.toml");
    let problem = Problem::from_toml_str_at(&text, path).expect("a valid problem");
    measures(c, "analyze/urdf", &problem);
}

/// The three measures on `problem`, as group `name`.
fn measures(c: &mut Criterion, name: &str, problem: &Problem) {
    let second = Duration::from_secs(1);
    let mut group = common::group(c, name, 10, second, 4 * second);
    group.throughput(Throughput::Elements(POSES as u64));
    for (name, measure) in [
        ("paper", Measure::Paper),
        ("worst-case", Measure::WorstCase),
        ("rss", Measure::Rss),
    ] {
        let settings = Settings {
            measure,
            distribution: Distribution::Uniform,
        };
        group.bench_with_input(BenchmarkId::new(name, POSES), &settings, |b, settings| {
            b.iter(|| analyze(black_box(problem), settings, PerCase::Drop))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
