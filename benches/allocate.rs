//! Allocation of the PUMA 560 with tool (`problems/puma560_alloc.toml`), end to end: parse the
//! problem file (which samples the poses), Jacobians, constraint generation, solves, check;
//! grouped by the number of poses. `allocate/process` runs the binary on a file of 1,000
//! explicit poses, process start, parsing of the pose list and output included.
//!
//! Run: `cargo bench --bench allocate`.

mod common;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::process::Command;
use std::time::Duration;
use tolalloc::Problem;
use tolalloc::allocate::Status;
use tolalloc::workflow::{Request, allocate};

/// The bundled PUMA allocation problem with `n` random poses instead of 200.
fn problem_text(n: usize) -> String {
    common::bundled_with("puma560_alloc.toml", "count = 200", &format!("count = {n}"))
}

/// The bundled PUMA allocation problem with `n` explicit poses (degrees, six decimals) spread
/// over its joint limits, as a pose list.
fn explicit_text(n: usize) -> String {
    let limits = [
        (-160.0, 160.0),
        (-225.0, 45.0),
        (-45.0, 225.0),
        (-110.0, 170.0),
        (-100.0, 100.0),
        (-266.0, 266.0),
    ];
    let mut list = String::from("[poses]\nlist = [\n");
    for i in 0..n {
        let row: Vec<String> = limits
            .iter()
            .enumerate()
            .map(|(j, &(lo, hi))| {
                // A low-discrepancy walk: the fractional parts of multiples of irrationals.
                let u = ((i + 1) as f64 * (2f64.sqrt() + j as f64 * 3f64.sqrt())).fract();
                format!("{:.6}", lo + (hi - lo) * u)
            })
            .collect();
        list.push_str(&format!("  [{}],\n", row.join(", ")));
    }
    list.push_str("]\n");
    common::bundled_with(
        "puma560_alloc.toml",
        "[poses.random]\ncount = 200\nseed = 1\n",
        &list,
    )
}

fn solved(text: &str) {
    let first = allocate(
        &Problem::from_toml_str(text, "bench.toml").unwrap(),
        &Request::default(),
        Default::default(),
    )
    .unwrap();
    assert_eq!(first.allocation.status, Status::Solved);
    assert!(first.check.as_ref().unwrap().passed());
}

fn poses(c: &mut Criterion) {
    let second = Duration::from_secs(1);
    let mut group = common::group(c, "allocate/poses", 10, second, 5 * second);
    let request = Request::default();
    for n in [1_000, 10_000, 100_000, 1_000_000] {
        let text = problem_text(n);
        solved(&text);
        group.bench_with_input(BenchmarkId::from_parameter(n), &text, |b, text| {
            b.iter(|| {
                let problem = Problem::from_toml_str(text, "bench.toml").unwrap();
                black_box(allocate(&problem, &request, Default::default()).unwrap())
            })
        });
    }
    group.finish();

    let mut group = common::group(c, "allocate/process", 20, second, 5 * second);
    let text = explicit_text(1_000);
    solved(&text);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let file = dir.path().join("explicit_1000.toml");
    std::fs::write(&file, &text).expect("the problem file");
    group.bench_function(BenchmarkId::new("explicit", 1_000), |b| {
        b.iter(|| {
            let out = Command::new(env!("CARGO_BIN_EXE_tolalloc"))
                .arg("allocate")
                .arg(&file)
                .output()
                .expect("the binary runs");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            black_box(out.stdout.len())
        })
    });
    group.finish();
}

criterion_group!(benches, poses);
criterion_main!(benches);
