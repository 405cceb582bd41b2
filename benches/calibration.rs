//! Throughput of the Monte Carlo with simulated calibration: calibrated robots per second for
//! the PUMA 560 (6 joints) with every static source calibrated from the tool position at 50
//! calibration poses, 3 Gauss–Newton steps per robot, each robot then evaluated at 10 work
//! poses; on 1 and 2 threads. Prints one line per thread count.
//!
//! Run: `cargo bench --bench calibration`.

use std::time::Instant;
use tolalloc::Problem;
use tolalloc::measures::Distribution;
use tolalloc::verify::calibrated::{calibrated_monte_carlo, options_for};

fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/puma560_calibrated.toml"
    );
    let text = std::fs::read_to_string(path).expect("the bundled file");
    let text = text.replace(
        "[poses.random]\ncount = 200\nseed = 1",
        "[poses.random]\ncount = 10\nseed = 1",
    );
    let problem = Problem::from_toml_str(&text, "bench.toml").expect("a valid problem");
    let spec = problem.calibration().expect("calibrated");
    assert_eq!(spec.poses().len(), 50);
    assert_eq!(problem.poses().map(|p| p.len()), Some(10));
    // The file's target (0.5 mm), 3 Gauss–Newton steps.
    let options = options_for(&problem, 50_000, 1, Distribution::Uniform);
    assert_eq!(options.iterations, 3);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool");
        // Warm-up, then the best of three.
        pool.install(|| calibrated_monte_carlo(&problem, &options))
            .expect("runs");
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let started = Instant::now();
            let r = pool
                .install(|| calibrated_monte_carlo(&problem, &options))
                .expect("runs");
            best = best.min(started.elapsed().as_secs_f64());
            std::hint::black_box(r.nonlinear.position.max);
        }
        println!(
            "calibration/throughput threads={threads}: {:.0} calibrated robots/s ({} robots, {} calibration poses, {} sources calibrated, 3 steps, 10 work poses, best of 3: {:.3} s)",
            options.draws.samples as f64 / best,
            options.draws.samples,
            spec.poses().len(),
            spec.linear().calibrated.len(),
            best
        );
    }
}
