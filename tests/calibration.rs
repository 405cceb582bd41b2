//! `[calibration]`: every bad key an input error at its line, the calibrated workflows through
//! the library and the binary, and the nonlinear simulation against the linear model.

use crate::binary::{Folder, assert_refused, stderr, tolalloc};
use crate::problem_files::{self, line_of};
use std::path::Path;
use std::process::Output;
use tolalloc::calibrated::{self, CandidateSource};
use tolalloc::calibration::poses::Criterion;
use tolalloc::measures::{Distribution, Measure, Settings};
use tolalloc::verify::calibrated::{CalibratedOptions, calibrated_monte_carlo};
use tolalloc::verify::{Draws, Thresholds};
use tolalloc::{Error, Problem};

const THETA: &str = "problems/puma560_calibrated_theta.toml";
const FULL: &str = "problems/puma560_calibrated.toml";
const NONE: &str = "problems/puma560_uncalibrated.toml";

/// A 3R arm with a tool offset, every source toleranced.
const ARM: &str = include_str!("fixtures/arm_3r.toml");

const CALIBRATION: &str = include_str!("fixtures/arm_3r_calibration.toml");

fn problem(text: &str) -> Result<Problem, Error> {
    Problem::from_toml_str(text, "test.toml")
}

/// `ARM` + `CALIBRATION` with `from` replaced by `to` must fail at the line of `needle`, under
/// `key`, with every one of `words`, exit code 2.
fn assert_error(from: &str, to: &str, needle: &str, key: &str, words: &[&str]) {
    assert!(CALIBRATION.contains(from), "{from:?}");
    let text = format!("{ARM}{}", CALIBRATION.replacen(from, to, 1));
    problem_files::assert_error(&text, needle, key, words);
}

#[test]
fn the_calibrated_arm_is_valid() {
    let p = problem(&format!("{ARM}{CALIBRATION}")).unwrap();
    let c = p.calibration().unwrap();
    assert_eq!(c.poses().len(), 10);
    let names: Vec<&str> = c
        .linear()
        .calibrated
        .iter()
        .map(|&i| p.sources()[i].name())
        .collect();
    assert_eq!(names, ["theta1", "theta2", "theta3"]);
    assert_eq!(c.linear().noise.position, 1e-5);
    assert!(p.uncalibrated().calibration().is_none());
}

#[test]
fn bad_calibration_keys_are_input_errors_at_their_line() {
    assert_error(
        "sources = \"theta\"",
        "sources = \"thetas\"",
        "sources =",
        "calibration.sources",
        &["\"thetas\"", "static"],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = 3",
        "sources =",
        "calibration.sources",
        &["integer"],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = []",
        "sources =",
        "calibration.sources",
        &["empty list"],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = [\"a9\"]",
        "sources =",
        "calibration.sources[0]",
        &["unknown source", "\"a9\""],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = [\"theta\", \"a2\", \"theta\"]",
        "sources =",
        "calibration.sources[2]",
        &["\"theta\" is listed twice", "entries 0 and 2"],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = [\"q1\"]",
        "sources =",
        "calibration.sources[0]",
        &["joint resolution"],
    );
    assert_error(
        "sources = \"theta\"",
        "sources = [\"theta\", 2]",
        "sources =",
        "calibration.sources[1]",
        &["source or group name"],
    );
    assert_error(
        "measure = \"position\"",
        "measure = \"orientation\"",
        "measure =",
        "calibration.measure",
        &["`position` or `pose`"],
    );
    assert_error(
        "rank_tolerance = 1e-9",
        "rank_tolerance = 0",
        "rank_tolerance",
        "calibration.rank_tolerance",
        &["between 0 and 1"],
    );
    assert_error(
        "rank_tolerance = 1e-9",
        "rank_tolerance = 1.5",
        "rank_tolerance",
        "calibration.rank_tolerance",
        &["between 0 and 1"],
    );
    assert_error(
        "count = 10",
        "count = 0",
        "count = 0",
        "calibration.poses.random.count",
        &["count from 1"],
    );
    assert_error(
        "kind = \"bound\"",
        "kind = \"range\"",
        "kind =",
        "calibration.noise.kind",
        &["`bound` or `sigma`"],
    );
    assert_error(
        "position = \"0.01 mm\"",
        "position = \"-0.01 mm\"",
        "position = \"-",
        "calibration.noise.position",
        &["non-negative"],
    );
    assert_error(
        "position = \"0.01 mm\"",
        "position = \"0.01 deg\"",
        "position = \"0.01 deg",
        "calibration.noise.position",
        &["length"],
    );
    assert_error(
        "position = \"0.01 mm\"",
        "orientation = \"0.01 deg\"",
        "orientation =",
        "calibration.noise.orientation",
        &["measure = \"pose\""],
    );
    assert_error(
        "measure = \"position\"",
        "measure = \"position\"\nspeed = 1",
        "speed",
        "calibration.speed",
        &["unknown key"],
    );
}

#[test]
fn calibration_with_list_poses_out_of_limits_and_other_conflicts() {
    let listed = CALIBRATION.replace(
        "[calibration.poses.random]\ncount = 10\nseed = 5",
        "[calibration.poses]\nlist = [[0, 0, 0], [10, 20, 200]]",
    );
    let text = format!("{ARM}{listed}");
    let e = problem(&text).unwrap_err();
    let Error::Input(e) = e else { panic!() };
    assert_eq!(
        e.key.as_deref(),
        Some("calibration.poses.list[1][2]"),
        "{e}"
    );
    assert_eq!(e.line(), Some(line_of(&text, "list = [[0")));
    // A missing poses table.
    let text = format!("{ARM}[calibration]\nsources = \"static\"\n");
    let Err(Error::Input(e)) = problem(&text) else {
        panic!()
    };
    assert_eq!(e.key.as_deref(), Some("calibration.poses"), "{e}");
    // With a workspace region.
    let text =
        format!("{ARM}{CALIBRATION}[workspace]\njoints = {{ q1 = [\"-10 deg\", \"10 deg\"] }}\n");
    let Err(Error::Input(e)) = problem(&text) else {
        panic!()
    };
    assert_eq!(e.key.as_deref(), Some("calibration"), "{e}");
    assert_eq!(e.line(), Some(line_of(&text, "[calibration]")));
}

/// The linear model through the problem: theta calibration from enough poses leaves the offsets
/// without effect at every pose, and the calibrated accuracy is at most the uncalibrated one
/// (the residual is a projection at the calibration poses, not at the work poses, so this is
/// checked as the offsets' own figure).
#[test]
fn calibrated_analysis_removes_the_calibrated_sources() {
    let p = problem(&format!("{ARM}{CALIBRATION}")).unwrap();
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: Distribution::Uniform,
    };
    let a = calibrated::analyze(&p, &settings, tolalloc::analysis::PerCase::Drop).unwrap();
    let theta_row = |an: &tolalloc::analysis::Analysis| {
        an.degree_of_influence
            .iter()
            .find(|r| r.groups == [tolalloc::error_model::Group::Theta])
            .map(|r| r.accuracy)
            .unwrap()
    };
    assert!(theta_row(&a.uncalibrated) > 1e-5);
    assert!(theta_row(&a.calibrated) < 1e-15);
    // The noise figure of a bound, worst-case, is positive and below the bound times the
    // number of measurements times the largest gain; residual ⊕ noise is their sum at some pose.
    assert!(a.noise.largest.position > 0.0);
    assert!(a.noise.smallest.position <= a.noise.largest.position);
    assert!(
        a.combined.position
            <= a.calibrated.accuracy.max_linear.position + a.noise.largest.position + 1e-15
    );
    assert!(a.combined.position >= a.calibrated.accuracy.max_linear.position);
}

/// Small tolerances: the simulated calibration's errors agree with the linear prediction for the
/// same robots (second order is 10⁻⁵ of first order), and the report is the same on 1 and 2
/// threads.
#[test]
fn simulated_calibration_agrees_with_the_linear_model_at_small_tolerances() {
    let text = format!(
        "{ARM}{}",
        CALIBRATION.replace("sources = \"theta\"", "sources = \"static\"")
    );
    let p = problem(&text).unwrap();
    let options = CalibratedOptions {
        draws: Draws {
            samples: 600,
            seed: 9,
            distribution: Distribution::Uniform,
        },
        iterations: 3,
        thresholds: Thresholds {
            position: Some(1e-4),
            orientation: None,
        },
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| calibrated_monte_carlo(&p, &options).unwrap())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.nonlinear.position, two.nonlinear.position);
    assert_eq!(one.nonlinear.orientation, two.nonlinear.orientation);
    assert_eq!(one.nonlinear.within_target, two.nonlinear.within_target);
    let (n, l) = (one.nonlinear.position, one.linear.position);
    for (a, b) in [
        (n.p50, l.p50),
        (n.p95, l.p95),
        (n.max, l.max),
        (n.rms, l.rms),
    ] {
        assert!((a - b).abs() <= 1e-3 * b + 1e-12, "{a} vs {b}");
    }
    // With the noise bound of 0.01 mm the error is not zero; without noise and every static
    // source calibrated, the position error left is the second-order part alone.
    let quiet = problem(&text.replace("position = \"0.01 mm\"", "position = 0")).unwrap();
    let r = calibrated_monte_carlo(&quiet, &options).unwrap();
    assert!(
        r.linear.position.max < 1e-2 * one.linear.position.max,
        "{}",
        r.linear.position.max
    );
    // What is left is second order: for a chain of small rotations Σθ (rad) and translations
    // Σl (m) over a reach R, the first-order model is off by at most ½(Σθ)² R + (Σθ)(Σl), for
    // the true robot and for the identified model alike (whose errors are as large).
    let (sum_theta, sum_l, reach) = (6.0 * 0.01f64.to_radians(), 9.0 * 0.05e-3, 0.45);
    let second_order = 2.0 * (0.5 * sum_theta * sum_theta * reach + sum_theta * sum_l);
    assert!(
        r.nonlinear.position.max <= second_order,
        "{} vs {second_order}",
        r.nonlinear.position.max
    );
    assert!(r.nonlinear.position.max < 1e-2 * one.nonlinear.position.max);
}

/// Runs `tolalloc calibration-poses file --count count --candidates candidates --toml` into
/// `dir` (exit 0) and reads `file` back with the snippet written in place of its
/// `[calibration.poses.random]`: the run and that problem.
pub fn calibration_poses_snippet(
    dir: &Folder,
    file: &str,
    count: &str,
    candidates: &str,
) -> (Output, Problem) {
    let snippet = dir.file("poses.toml");
    let out = tolalloc(&[
        "calibration-poses",
        file,
        "--count",
        count,
        "--candidates",
        candidates,
        "--toml",
        snippet.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let original = std::fs::read_to_string(file).unwrap();
    let start = original.find("[calibration.poses.random]").unwrap();
    let end = original[start..].find("[calibration.noise]").unwrap() + start;
    let replaced = format!(
        "{}{}\n{}",
        &original[..start],
        std::fs::read_to_string(&snippet).unwrap(),
        &original[end..]
    );
    // Beside `file`, so that what it names relative to itself is found.
    let name = Path::new(file).with_file_name("snippet.toml");
    let p =
        Problem::from_toml_str(&replaced, name.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    (out, p)
}

/// A request to allocate and confirm the design by a simulation of `samples` robots (seed
/// `seed`, the problem's distribution).
fn simulated(samples: u64, seed: u64) -> tolalloc::workflow::Request {
    tolalloc::workflow::Request {
        simulation: Some(tolalloc::workflow::Simulation {
            samples,
            seed,
            distribution: None,
        }),
        ..Default::default()
    }
}

/// The bundled files: the same target, cheaper with each calibration, each confirmed by the
/// simulated calibration within its target.
#[test]
fn bundled_calibrations_save_cost_and_pass_their_simulation() {
    let request = simulated(300, 1);
    let none = Problem::from_path(NONE).unwrap();
    let reference =
        tolalloc::workflow::allocate(&none, &Default::default(), Default::default()).unwrap();
    let mut last = reference.allocation.total_cost.unwrap();
    for file in [THETA, FULL] {
        let p = Problem::from_path(file).unwrap();
        let o = calibrated::allocate(&p, &request).unwrap();
        assert_eq!(o.exit_code(), 0, "{file}");
        // The uncalibrated allocation of a calibrated file is the uncalibrated file's.
        let un = o.uncalibrated.total_cost.unwrap();
        assert!((un - reference.allocation.total_cost.unwrap()).abs() < 1e-6 * un);
        let cost = o.outcome.allocation.total_cost.unwrap();
        assert!(cost < last, "{file}: {cost} not below {last}");
        assert!((o.saving().unwrap() - (un - cost)).abs() < 1e-9);
        last = cost;
        let mc = o.monte_carlo.as_ref().unwrap();
        assert_eq!(mc.nonlinear.within_target, Some(1.0), "{file}");
        assert!(o.rounds.last().unwrap().simulation.unwrap().passed);
        assert!(!o.relaxed().is_empty());
        for r in o.relaxed() {
            assert!(r.calibrated > r.uncalibrated);
        }
    }
}

/// A tolerance large enough for second-order effects: the loop tightens the target until the
/// simulation passes, or the status is unverified; either way no round that missed is the
/// answer.
#[test]
fn the_simulated_check_never_passes_a_design_that_misses() {
    // Wide bounds let calibration relax the geometry far; a tight target makes the second-order
    // part count.
    let text = std::fs::read_to_string(FULL)
        .unwrap()
        .replace(
            "length = [\"0.005 mm\", \"1 mm\"]",
            "length = [\"0.005 mm\", \"20 mm\"]",
        )
        .replace(
            "angle = [\"0.0005 deg\", \"0.1 deg\"]",
            "angle = [\"0.0005 deg\", \"3 deg\"]",
        )
        .replace("target = \"0.5 mm\"", "target = \"0.35 mm\"");
    let wide = Problem::from_toml_str(&text, "wide.toml").unwrap();
    let request = simulated(200, 2);
    let o = calibrated::allocate(&wide, &request).unwrap();
    let last = o.rounds.last().unwrap();
    match o.exit_code() {
        0 => assert_eq!(last.simulation.map(|s| s.passed), Some(true)),
        1 => assert_eq!(last.simulation.map(|s| s.passed), Some(false)),
        c => panic!("exit {c}"),
    }
    assert!(
        o.rounds.len() > 1,
        "the first design misses: {:?}",
        o.rounds
    );
    for pair in o.rounds.windows(2) {
        assert_eq!(pair[0].simulation.map(|s| s.passed), Some(false));
        assert!(pair[0].capped > 0);
    }
    // What the last round says is what its simulation says.
    let mc = o.monte_carlo.as_ref().unwrap();
    assert_eq!(
        last.simulation.map(|s| s.figure),
        Some(mc.nonlinear.position.max)
    );
    assert_eq!(
        last.simulation.map(|s| s.passed),
        Some(mc.nonlinear.position.max <= 0.35e-3)
    );
}

/// The chosen poses observe the calibrated sources at least as well as the median of random
/// choices of the same size (the greedy start is itself a good choice, and exchanges only
/// improve it).
#[test]
fn chosen_calibration_poses_beat_random_ones() {
    let p = Problem::from_path(THETA).unwrap();
    for criterion in [Criterion::DOptimal, Criterion::MinSingular] {
        let c = calibrated::select_poses(
            &p,
            8,
            CandidateSource::Random {
                count: 120,
                seed: 3,
            },
            criterion,
            4,
        )
        .unwrap();
        assert_eq!(c.selection.chosen.len(), 8);
        let mut random: Vec<f64> = c
            .random
            .iter()
            .map(|o| match criterion {
                Criterion::DOptimal => o.log_det,
                Criterion::MinSingular => o.smallest_singular_value,
            })
            .collect();
        random.sort_by(f64::total_cmp);
        let chosen = match criterion {
            Criterion::DOptimal => c.selection.observability.log_det,
            Criterion::MinSingular => c.selection.observability.smallest_singular_value,
        };
        assert!(
            chosen >= *random.last().unwrap(),
            "{criterion:?}: {chosen} vs {random:?}"
        );
    }
    assert!(
        calibrated::select_poses(&p, 0, CandidateSource::PoseSet, Criterion::DOptimal, 1).is_err()
    );
    assert!(
        calibrated::select_poses(&p, 201, CandidateSource::PoseSet, Criterion::DOptimal, 1)
            .is_err()
    );
}

#[test]
fn binary_exit_codes_and_outputs() {
    let out = tolalloc(&["analyze", THETA]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("uncalibrated") && text.contains("rank 5 of 6"),
        "{text}"
    );
    let out = tolalloc(&["analyze", THETA, "--format", "json"]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["calibration"]["identification"]["rank"], 5);
    assert!(
        doc["calibration"]["uncalibrated"]["accuracy"]["position"]
            .as_f64()
            .unwrap()
            > 0.0
    );

    let out = tolalloc(&["allocate", THETA, "--format", "json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cal = &doc["calibration"];
    let saving = cal["saving"].as_f64().unwrap();
    let un = cal["uncalibrated_cost"].as_f64().unwrap();
    let cost = doc["total_cost"]
        .as_f64()
        .unwrap_or_else(|| panic!("{doc}"));
    assert!((un - cost - saving).abs() < 1e-9 * un);
    assert!(!cal["relaxed"].as_array().unwrap().is_empty());

    let out = tolalloc(&["verify", THETA, "--samples", "200", "--format", "json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["calibration_poses"], 50);

    // The snippet is a valid [calibration.poses] of the file.
    let dir = Folder::new("calibration-poses");
    let (_, p) = calibration_poses_snippet(&dir, THETA, "6", "60");
    assert_eq!(p.calibration().unwrap().poses().len(), 6);

    // Too many poses asked: usage error; no [calibration]: input error.
    let out = tolalloc(&["calibration-poses", THETA, "--count", "500"]);
    assert_eq!(out.status.code(), Some(64), "{}", stderr(&out));
    let out = tolalloc(&["calibration-poses", NONE, "--count", "5"]);
    assert_refused(&out, "calibration");

    // Noise that alone exceeds the target: the target is infeasible (exit 3), and the report
    // names the pose, its index and the figures in display units.
    let original = std::fs::read_to_string(THETA).unwrap();
    let loud = original.replace("position = \"0.01 mm\"", "position = \"1 mm\"");
    let file = dir.write("loud.toml", loud);
    let out = tolalloc(&["allocate", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("measurement noise alone gives a position error of")
            && text.contains(" mm at pose random ")
            && text.contains(" of 200 poses), not below the target 0.5000 mm"),
        "{text}"
    );
    let out = tolalloc(&["allocate", file.to_str().unwrap(), "--format", "json"]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let inf = &doc["infeasibility"];
    assert_eq!(doc["status"], "infeasible");
    assert_eq!(inf["kind"], "position");
    let case = inf["case"].as_u64().unwrap();
    assert_eq!(inf["pose"], format!("random {}", case + 1));
    assert!(text.contains(&format!("at pose random {} (index {case} of", case + 1)));
    assert_eq!(inf["target"].as_f64(), Some(0.5));
    let noise = inf["noise"].as_f64().unwrap();
    assert!(noise >= 0.5, "{inf}");
    assert!(inf["best"].as_f64().unwrap() >= noise, "{inf}");
}

/// A pareto sweep of a calibrated problem goes through the calibrated allocation: its point at
/// the file's own target (0.5 mm) costs what `allocate` of the file does, and a looser target
/// never costs more.
#[test]
fn pareto_of_a_calibrated_problem_is_its_allocation_at_each_target() {
    let json = |args: &[&str]| -> serde_json::Value {
        let out = tolalloc(args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let sweep = json(&[
        "pareto", THETA, "--start", "0.5mm", "--stop", "0.6mm", "--steps", "2", "--format", "json",
    ]);
    let alone = json(&["allocate", THETA, "--format", "json"]);
    let cost = |v: &serde_json::Value| v["total_cost"].as_f64().unwrap();
    let points = sweep["points"].as_array().unwrap();
    assert_eq!(points[0]["target"].as_f64(), Some(0.5));
    let (at, whole) = (cost(&points[0]), cost(&alone));
    assert!((at - whole).abs() <= 1e-6 * whole, "{at} against {whole}");
    assert!(cost(&points[1]) <= at * (1.0 + 1e-9));
}

/// An `[allocation]` for `ARM`: every static source free, reciprocal costs.
const ARM_ALLOCATION: &str = include_str!("fixtures/arm_3r_allocation.toml");

/// The calibrated arm with an allocation; `poses` replaces the 20 random work poses.
fn calibrated_arm(poses: Option<&str>, noise: &str) -> Problem {
    let arm = match poses {
        Some(p) => ARM.replace("[poses.random]\ncount = 20\nseed = 3", p),
        None => ARM.to_string(),
    };
    let calibration = CALIBRATION.replace("position = \"0.01 mm\"", noise);
    problem(&format!("{arm}{ARM_ALLOCATION}{calibration}")).unwrap()
}

/// Per work pose, computed here from the parameter Jacobian: the noise figure of the
/// calibration and the residual's linear measure of the position at tolerances `t`.
fn noise_and_residual(p: &Problem, settings: &Settings, t: &[f64]) -> Vec<(f64, f64)> {
    let (chain, poses) = (p.chain().unwrap(), p.poses().unwrap());
    let linear = p.calibration().unwrap().linear();
    (0..poses.len())
        .map(|i| {
            let j = tolalloc::error_model::parameter_jacobian(chain, poses.q(i));
            let noise = linear
                .noise_figure(&linear.noise_axes(&j), settings.measure)
                .position;
            let r = linear.residual(&j);
            let rows = nalgebra::DMatrix::from_fn(3, r.ncols(), |a, s| r[(a, s)]);
            (noise, tolalloc::measures::linear_error(settings, &rows, t))
        })
        .collect()
}

/// Per work pose, the noise figure of the calibration's position (the residual's part left out).
fn noise_alone(p: &Problem, settings: &Settings) -> Vec<f64> {
    let t0 = vec![0.0; p.sources().len()];
    noise_and_residual(p, settings, &t0)
        .iter()
        .map(|x| x.0)
        .collect()
}

fn allocate_with(p: &Problem, measure: Measure) -> tolalloc::allocate::Allocation {
    let options = tolalloc::allocate::AllocateOptions {
        measure: Some(measure),
        ..Default::default()
    };
    tolalloc::allocate::solve(p, &options).unwrap()
}

fn combine(measure: Measure, residual: f64, noise: f64) -> f64 {
    match measure {
        Measure::Rss => (residual * residual + noise * noise).sqrt(),
        Measure::Paper | Measure::WorstCase => residual + noise,
    }
}

fn allowance(measure: Measure, target: f64, noise: f64) -> f64 {
    match measure {
        Measure::Rss => (target * target - noise * noise).sqrt(),
        Measure::Paper | Measure::WorstCase => target - noise,
    }
}

/// One work pose: its own target T less its noise is the single allowance, so the allocation is
/// the noise-free calibrated allocation at that lowered target, tolerance by tolerance.
#[test]
fn a_calibrated_single_pose_is_allocated_against_its_own_allowance() {
    let pose = "[poses]\nlist = [[\"20 deg\", \"-40 deg\", \"70 deg\"]]";
    let noisy = calibrated_arm(Some(pose), "position = \"0.01 mm\"");
    let quiet = calibrated_arm(Some(pose), "position = 0");
    for measure in [Measure::WorstCase, Measure::Rss, Measure::Paper] {
        let settings = Settings {
            measure,
            distribution: noisy.analysis().distribution,
        };
        let noise = noise_alone(&noisy, &settings)[0];
        assert!(noise > 1e-6, "{noise}");
        let lowered = allowance(measure, 3e-4, noise);
        let a = allocate_with(&noisy, measure);
        let b = tolalloc::allocate::solve(
            &quiet,
            &tolalloc::allocate::AllocateOptions {
                measure: Some(measure),
                target_position: Some(lowered),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(a.status, tolalloc::allocate::Status::Solved, "{measure:?}");
        assert_eq!(b.status, tolalloc::allocate::Status::Solved, "{measure:?}");
        let (ca, cb) = (a.total_cost.unwrap(), b.total_cost.unwrap());
        assert!(
            (ca - cb).abs() <= 1e-7 * cb,
            "{measure:?}: {ca} against {cb}"
        );
        for (x, y) in a.tolerances.iter().zip(&b.tolerances) {
            assert!(
                (x.value - y.value).abs() <= 1e-5 * y.value,
                "{measure:?} {}: {} against {}",
                x.name,
                x.value,
                y.value
            );
        }
        // The document states the target as written, and the achieved figure is the residual
        // and the noise combined: the target itself, where it binds.
        assert_eq!(a.targets.position, 3e-4);
        let achieved = a.achieved.as_ref().unwrap().position.value;
        assert!((achieved - 3e-4).abs() <= 1e-6 * 3e-4, "{achieved}");
    }
}

/// Many work poses with noise that varies from pose to pose: each pose held to its own
/// allowance costs no more than every pose held to the smallest one (the largest noise off the
/// target), every pose meets the target with its own noise, some pose binds, and the
/// certificate holds.
#[test]
fn per_pose_noise_allowances_cost_no_more_and_hold_at_every_pose() {
    let noisy = calibrated_arm(None, "position = \"0.02 mm\"");
    let quiet = calibrated_arm(None, "position = 0");
    let target = 3e-4;
    for measure in [Measure::WorstCase, Measure::Rss, Measure::Paper] {
        let settings = Settings {
            measure,
            distribution: noisy.analysis().distribution,
        };
        let noise = noise_alone(&noisy, &settings);
        let (smallest, largest) = noise
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &n| (a.min(n), b.max(n)));
        assert!(largest > 1.2 * smallest, "{smallest} .. {largest}");
        let exact = allocate_with(&noisy, measure);
        assert_eq!(
            exact.status,
            tolalloc::allocate::Status::Solved,
            "{measure:?}"
        );
        assert!(exact.optimality.as_ref().unwrap().passed, "{measure:?}");
        let range = exact.calibration_noise.unwrap();
        assert!((range.largest.position - largest).abs() <= 1e-12 * largest);
        assert!((range.smallest.position - smallest).abs() <= 1e-12 * smallest);
        // The old model: the largest noise off the target at every pose.
        let old = tolalloc::allocate::solve(
            &quiet,
            &tolalloc::allocate::AllocateOptions {
                measure: Some(measure),
                target_position: Some(allowance(measure, target, largest)),
                ..Default::default()
            },
        )
        .unwrap();
        let (new_cost, old_cost) = (exact.total_cost.unwrap(), old.total_cost.unwrap());
        assert!(
            new_cost <= old_cost * (1.0 + 1e-9),
            "{measure:?}: {new_cost} above {old_cost}"
        );
        // Every pose, from its own Jacobian: residual and noise combined within the target.
        let t: Vec<f64> = exact.tolerances.iter().map(|r| r.value).collect();
        let combined: Vec<f64> = noise_and_residual(&noisy, &settings, &t)
            .iter()
            .map(|&(n, r)| combine(measure, r, n))
            .collect();
        for (i, c) in combined.iter().enumerate() {
            assert!(*c <= target * (1.0 + 1e-6), "{measure:?} pose {i}: {c}");
        }
        let worst = combined.iter().copied().fold(0.0, f64::max);
        assert!(
            worst >= target * (1.0 - 1e-5),
            "{measure:?}: nothing binds ({worst})"
        );
        let achieved = exact.achieved.as_ref().unwrap().position.value;
        assert!(
            (achieved - worst).abs() <= 1e-9 * worst,
            "{achieved} {worst}"
        );
        // The binding report: combined figures at the target, with the pose's own noise.
        assert!(!exact.binding.is_empty());
        for b in &exact.binding {
            assert!((b.value - target).abs() <= 1e-5 * target, "{b:?}");
            let n = b.noise.unwrap();
            assert!((n - noise[b.case]).abs() <= 1e-12 * n, "{b:?}");
        }
        // And the check of the workflow holds every pose to the stated target the same way.
        let outcome = tolalloc::workflow::allocate(
            &noisy,
            &tolalloc::workflow::Request {
                options: tolalloc::allocate::AllocateOptions {
                    measure: Some(measure),
                    ..Default::default()
                },
                ..Default::default()
            },
            Default::default(),
        )
        .unwrap();
        let check = outcome.check.as_ref().unwrap();
        assert!(check.passed(), "{measure:?}: {:?}", check.failures);
        assert!((check.linear.max.position - worst).abs() <= 1e-6 * worst);
        assert_eq!(outcome.exit_code(), 0);
    }
}

/// Noise that alone reaches the target at one pose only: the allocation is infeasible there,
/// and says at which pose and by how much (in SI here; the reports convert).
#[test]
fn noise_alone_over_the_target_is_an_infeasible_target_at_a_named_pose() {
    let noisy = calibrated_arm(None, "position = \"0.02 mm\"");
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: noisy.analysis().distribution,
    };
    let noise = noise_alone(&noisy, &settings);
    let (worst, largest) = noise
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |b, (i, &n)| if n > b.1 { (i, n) } else { b });
    // A target between the second largest noise and the largest: only one pose is out of reach.
    let second = noise
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != worst)
        .map(|(_, &n)| n)
        .fold(0.0f64, f64::max);
    let target = 0.5 * (second + largest);
    let a = tolalloc::allocate::solve(
        &noisy,
        &tolalloc::allocate::AllocateOptions {
            target_position: Some(target),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(a.status, tolalloc::allocate::Status::Infeasible);
    let inf = a.infeasibility.unwrap();
    assert_eq!(inf.case, worst);
    assert_eq!(inf.pose, format!("random {}", worst + 1));
    assert_eq!(inf.target, target);
    assert!((inf.noise.unwrap() - largest).abs() <= 1e-12 * largest);
    assert!(inf.best >= largest);
}

/// `verify` of a calibrated problem writes what plain `verify` writes, for the same robots: the
/// tables pose by pose beside the linear (calibrated) figures, the CSV with plain verify's
/// columns, plain verify's JSON document under `monte_carlo`, and the histogram.
#[test]
fn calibrated_verify_has_the_outputs_of_plain_verify() {
    let dir = Folder::new("calibrated-verify");
    let svg = dir.file("histogram.svg");
    let run = |args: &[&str]| -> String {
        let out = tolalloc(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        String::from_utf8(out.stdout).unwrap()
    };
    let common = ["verify", THETA, "--samples", "200", "--seed", "3"];
    let call = |extra: &[&str]| -> String {
        let mut all: Vec<&str> = common.to_vec();
        all.extend(extra.iter().copied());
        run(&all)
    };

    let table = call(&["--histogram", svg.to_str().unwrap()]);
    assert!(
        table.starts_with("Monte Carlo with simulated calibration"),
        "{table}"
    );
    assert!(
        table.contains("lin. worst") && table.contains("all poses"),
        "{table}"
    );
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("<rect"), "{plot}");

    let doc: serde_json::Value = serde_json::from_str(&call(&["--format", "json"])).unwrap();
    // The summary as before, and the plain document of the same errors beside it.
    assert_eq!(doc["calibration_poses"], 50);
    let mc = &doc["monte_carlo"];
    let poses = mc["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 200);
    assert_eq!(mc["samples"], 200);
    assert_eq!(mc["evaluations"], 200 * 200);
    assert_eq!(mc["position"]["max"], doc["position"]["max"]);
    assert_eq!(mc["within_target"], doc["within_target"]);
    assert_eq!(mc["units"]["length"], "mm");
    let bars: u64 = mc["histogram"]["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(
        bars + mc["histogram"]["overflow"].as_u64().unwrap(),
        200 * 200
    );
    for p in poses {
        let name = p["name"].as_str().unwrap();
        assert!(
            table.contains(&format!("\n{name} ")),
            "{name} not in the table"
        );
        let linear = p["linear"]["position_worst_case"].as_f64().unwrap();
        assert!(linear > 0.0 && p["position"]["max"].as_f64().unwrap() > 0.0);
    }

    let csv = call(&["--format", "csv"]);
    let plain = run(&["verify", NONE, "--samples", "10", "--format", "csv"]);
    let header = |text: &str| text.lines().next().unwrap().to_string();
    assert_eq!(header(&csv), header(&plain));
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 200);
    // The CSV's numbers are the JSON's, pose by pose.
    let first: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(first[0], poses[0]["name"].as_str().unwrap());
    assert_eq!(
        first[1].parse::<f64>().unwrap(),
        poses[0]["position"]["max"].as_f64().unwrap()
    );
    assert_eq!(
        first[7].parse::<f64>().unwrap(),
        poses[0]["linear"]["position_worst_case"].as_f64().unwrap()
    );
}
