//! `[calibration]` of URDF (frame-chain) robots: a DH robot and its URDF conversion calibrate
//! alike, a full static calibration leaves no linear error and the simulated calibration
//! recovers it, and the bundled file allocates and passes its simulated check.

use crate::binary::{Folder, stderr, tolalloc};
use crate::calibration::calibration_poses_snippet;
use crate::urdf::{close_linear, uniform_settings};
use tolalloc::Problem;
use tolalloc::analysis::PerCase;
use tolalloc::calibrated;
use tolalloc::conversion::{Target, convert};
use tolalloc::error_model::JacobianWorkspace;
use tolalloc::measures::{Distribution, Measure, Settings};
use tolalloc::verify::calibrated::{CalibratedOptions, calibrated_monte_carlo};
use tolalloc::verify::{Draws, Thresholds};

const BUNDLED: &str = "problems/ur5e_urdf_calibrated.toml";
const UNCALIBRATED: &str = "problems/ur5e_urdf.toml";
const THETA: &str = "problems/puma560_calibrated_theta.toml";

fn close(x: f64, y: f64, what: &str) {
    assert!(
        (x - y).abs() <= 1e-6 * x.abs().max(y.abs()) + 1e-15,
        "{what}: DH {x:e}, URDF {y:e}"
    );
}

/// The text of `file` with `from` replaced by `to` (which must be there).
fn edited(file: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(file).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from:?} not in {file}");
        text = text.replacen(from, to, 1);
    }
    text
}

/// The PUMA 560 with its joint zero offsets calibrated from the tool position, toleranced in its
/// offsets, resolutions and tool only, and its conversion to URDF by `tolalloc convert`'s
/// library call: the two models share exactly these sources (a zero offset is the joint's twist
/// in both, the tool offset is along the flange axes in both), so the identification, the
/// calibrated figures under every measure, the calibrated allocation and the simulated
/// calibration of the same robots agree.
#[test]
fn a_dh_chain_and_its_urdf_conversion_calibrate_alike() {
    let text = edited(
        THETA,
        &[
            (
                "length = \"0.127 mm\"",
                "length = \"exact\"\ntool = \"0.05 mm\"",
            ),
            (
                "angle = \"0.005 deg\"\njoint_offset",
                "angle = \"exact\"\njoint_offset",
            ),
        ],
    );
    let dir = Folder::new("calibrated-conversion");
    std::fs::write(dir.file("arm.toml"), &text).unwrap();
    let dh = Problem::from_path(dir.file("arm.toml")).unwrap();
    let converted = convert(&dh, &text, Target::Urdf, "arm").unwrap();
    for (name, body) in &converted.files {
        std::fs::write(dir.file(name), body).unwrap();
    }
    let urdf = Problem::from_path(dir.file(&converted.files[0].0)).unwrap();
    assert!(urdf.robot().unwrap().frames().is_some());

    // The same sources calibrated, by their names in each model, and the same identification.
    let calibrated = |p: &Problem| -> Vec<String> {
        let spec = p.calibration().unwrap();
        spec.linear()
            .calibrated
            .iter()
            .map(|&i| p.sources()[i].name().to_string())
            .collect()
    };
    let expected: Vec<String> = (1..=6).map(|k| format!("joint{k}.offset")).collect();
    assert_eq!(calibrated(&urdf), expected);
    assert_eq!(
        calibrated(&dh),
        (1..=6).map(|k| format!("theta{k}")).collect::<Vec<_>>()
    );
    let (ia, ib) = (
        &dh.calibration().unwrap().linear().identification,
        &urdf.calibration().unwrap().linear().identification,
    );
    assert_eq!((ia.rank, ib.rank), (5, 5));
    for (x, y) in ia.singular_values.iter().zip(&ib.singular_values).take(5) {
        close(*x, *y, "singular value");
    }

    for settings in uniform_settings() {
        let (a, b) = (
            calibrated::analyze(&dh, &settings, PerCase::Drop).unwrap(),
            calibrated::analyze(&urdf, &settings, PerCase::Drop).unwrap(),
        );
        let m = settings.measure.name();
        for (x, y, what) in [
            (
                &a.uncalibrated.accuracy,
                &b.uncalibrated.accuracy,
                "uncalibrated",
            ),
            (&a.calibrated.accuracy, &b.calibrated.accuracy, "calibrated"),
            (
                &a.calibrated.repeatability,
                &b.calibrated.repeatability,
                "repeatability",
            ),
        ] {
            close_linear(close, x, y, &format!("{m} {what}"));
        }
        close(
            a.noise.largest.position,
            b.noise.largest.position,
            &format!("{m} noise"),
        );
        close(
            a.noise.smallest.position,
            b.noise.smallest.position,
            &format!("{m} noise"),
        );
        close(
            a.combined.position,
            b.combined.position,
            &format!("{m} with noise"),
        );
        // Calibration does remove error here: the comparison is not of zeros.
        assert!(
            a.calibrated.accuracy.max_linear.position < a.uncalibrated.accuracy.max_linear.position
        );
    }

    let (a, b) = (
        calibrated::allocate(&dh, &Default::default()).unwrap(),
        calibrated::allocate(&urdf, &Default::default()).unwrap(),
    );
    assert_eq!((a.exit_code(), b.exit_code()), (0, 0));
    let (x, y) = (&a.outcome.allocation, &b.outcome.allocation);
    close(
        x.total_cost.unwrap(),
        y.total_cost.unwrap(),
        "calibrated cost",
    );
    close(
        a.uncalibrated.total_cost.unwrap(),
        b.uncalibrated.total_cost.unwrap(),
        "uncalibrated cost",
    );
    let value = |alloc: &tolalloc::allocate::Allocation, name: &str| {
        alloc
            .tolerances
            .iter()
            .find(|t| t.name == name)
            .unwrap_or_else(|| panic!("{name} not allocated"))
            .value
    };
    for k in 1..=6 {
        close(
            value(x, &format!("theta{k}")),
            value(y, &format!("joint{k}.offset")),
            &format!("offset {k}"),
        );
    }
    for axis in ["tool_x", "tool_y", "tool_z"] {
        close(value(x, axis), value(y, axis), axis);
    }

    // The sources drawn are the same, in the same order: the same robots, calibrated alike.
    let (a, b) = (
        calibrated::verify(&dh, 300, 3, Distribution::Uniform, 3).unwrap(),
        calibrated::verify(&urdf, 300, 3, Distribution::Uniform, 3).unwrap(),
    );
    close(
        a.nonlinear.position.max,
        b.nonlinear.position.max,
        "simulated max",
    );
    close(
        a.nonlinear.position.rms,
        b.nonlinear.position.rms,
        "simulated rms",
    );
    close(a.linear.position.max, b.linear.position.max, "linear max");
    close(
        a.nonlinear.orientation.p95,
        b.nonlinear.orientation.p95,
        "orientation p95",
    );
}

/// The UR5e's URDF with tiny tolerances, every static source calibrated from the full pose at
/// 30 poses without noise. Closed form: the static columns of the residual Jacobian vanish at
/// every work pose (the frame model is redundant, but the combinations the poses cannot tell
/// apart move the tool at no pose). Simulated: the calibrated robots land where their
/// identified models say to second order of the tolerances, far below the error uncalibrated.
#[test]
fn a_full_static_calibration_of_a_urdf_robot_leaves_no_linear_error() {
    let text = edited(
        UNCALIBRATED,
        &[(
            "[tolerances]\nlength = \"0.05 mm\"\nangle = \"0.005 deg\"\njoint_offset = \"0.005 deg\"\njoint_resolution = \"0.005 deg\"",
            "[tolerances]\nlength = \"0.0001 mm\"\nangle = \"0.00001 deg\"\njoint_offset = \"0.00001 deg\"\njoint_resolution = \"exact\"",
        )],
    ) + "\n[calibration]\nsources = \"static\"\nmeasure = \"pose\"\n[calibration.poses.random]\ncount = 30\nseed = 3\n";
    // Beside the bundled files, so that the URDF file is found.
    let p = Problem::from_toml_str(&text, "problems/full_static.toml").unwrap();
    let robot = p.robot().unwrap();
    assert!(robot.frames().is_some());
    let spec = p.calibration().unwrap();
    let linear = spec.linear();
    let srcs = p.sources();
    let statics: Vec<usize> = (0..srcs.len())
        .filter(|&i| !srcs[i].source().is_joint_resolution())
        .collect();
    assert_eq!(linear.calibrated, statics);
    let id = &linear.identification;
    assert!(
        id.rank < id.calibrated && !id.unidentifiable.is_empty(),
        "the frame model is redundant: rank {} of {}",
        id.rank,
        id.calibrated
    );
    let poses = p.poses().unwrap();
    let mut ws = JacobianWorkspace::new();
    for i in 0..poses.len() {
        let mut j = nalgebra::Matrix6xX::zeros(robot.source_count());
        robot.parameter_jacobian_into(poses.q(i), &mut ws, &mut j);
        let r = linear.residual(&j);
        for &s in &statics {
            let scale = j.column(s).norm().max(1.0);
            assert!(
                r.column(s).amax() < 1e-9 * scale,
                "pose {i}, {}: {:e}",
                srcs[s].name(),
                r.column(s).amax()
            );
        }
        for s in (0..srcs.len()).filter(|s| !statics.contains(s)) {
            assert_eq!(r.column(s), j.column(s), "resolutions are not calibrated");
        }
    }
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: Distribution::Uniform,
    };
    let a = calibrated::analyze(&p, &settings, PerCase::Drop).unwrap();
    let before = a.uncalibrated.accuracy.max_linear;
    let after = a.calibrated.accuracy.max_linear;
    assert!(before.position > 1e-6, "{}", before.position);
    assert!(
        after.position < 1e-9 * before.position,
        "{}",
        after.position
    );
    assert!(after.orientation.unwrap() < 1e-9 * before.orientation.unwrap());

    let options = CalibratedOptions {
        draws: Draws {
            samples: 200,
            seed: 5,
            distribution: Distribution::Uniform,
        },
        iterations: 3,
        thresholds: Thresholds {
            position: None,
            orientation: None,
        },
    };
    let r = calibrated_monte_carlo(&p, &options).unwrap();
    assert!(
        r.linear.position.max < 1e-9 * before.position,
        "{}",
        r.linear.position.max
    );
    // Second order: with every rotation error summed, Σθ (rad), every translation Σl (m) and a
    // reach R, the first-order model is off by at most ½(Σθ)² R + Σθ Σl, for the true robot and
    // for the identified model alike.
    let n = robot.dof() as f64 + 4.0;
    let (sum_theta, sum_l, reach) = (7.0 * n * 1e-5f64.to_radians(), 3.0 * n * 1e-7, 1.5);
    let second_order = 2.0 * (0.5 * sum_theta * sum_theta * reach + sum_theta * sum_l);
    assert!(
        r.nonlinear.position.max <= second_order
            && r.nonlinear.position.max < 1e-3 * before.position,
        "{} vs {second_order}",
        r.nonlinear.position.max
    );
    assert!(r.nonlinear.orientation.max < 1e-3 * before.orientation.unwrap());
}

/// The bundled UR5e URDF calibration from the binary: allocated `solved`, cheaper than the same
/// robot without calibration (`ur5e_urdf.toml`, which is also its uncalibrated allocation), its
/// simulated calibration within the targets in `allocate --verify` and in `verify` of the
/// allocated tolerances.
#[test]
fn the_bundled_urdf_calibration_allocates_and_passes_its_simulation() {
    let json = |args: &[&str]| -> (serde_json::Value, Vec<u8>) {
        let out = tolalloc(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        (serde_json::from_slice(&out.stdout).unwrap(), out.stdout)
    };
    let (plain, _) = json(&["allocate", UNCALIBRATED, "--format", "json"]);
    let (doc, text) = json(&["allocate", BUNDLED, "--verify", "300", "--format", "json"]);
    assert_eq!(doc["status"], "solved");
    let cal = &doc["calibration"];
    let (cost, un) = (
        doc["total_cost"].as_f64().unwrap(),
        cal["uncalibrated_cost"].as_f64().unwrap(),
    );
    let reference = plain["total_cost"].as_f64().unwrap();
    assert!(
        (un - reference).abs() <= 1e-6 * reference,
        "{un} vs {reference}"
    );
    assert!(cost < 0.8 * un, "{cost} vs {un}");
    let rounds = cal["rounds"].as_array().unwrap();
    assert_eq!(rounds.last().unwrap()["passed"], true, "{rounds:?}");
    assert_eq!(cal["monte_carlo"]["within_target"], 1.0);

    let dir = Folder::new("ur5e-calibrated");
    let allocation = dir.write("allocation.json", text);
    let (mc, _) = json(&[
        "verify",
        BUNDLED,
        "--tolerances",
        allocation.to_str().unwrap(),
        "--samples",
        "300",
        "--seed",
        "7",
        "--format",
        "json",
    ]);
    assert_eq!(mc["within_target"], 1.0, "{mc}");
    // Millimetres and degrees, the file's units.
    assert!(mc["position"]["max"].as_f64().unwrap() <= 1.0);
    assert!(mc["orientation"]["max"].as_f64().unwrap() <= 0.05);
    assert_eq!(mc["monte_carlo"]["poses"].as_array().unwrap().len(), 200);
}

/// `[calibration] sources` of a URDF chain: `theta` is the moving joints' zero offsets, names
/// are written as in the tolerance tables (`joints.<joint>.<component>`) or as reported
/// (`<joint>.<component>`), `joints.<joint>` is every static source of a joint, and a joint's
/// resolution or an unknown name is an input error at the key that names it.
#[test]
fn calibrated_sources_of_a_urdf_chain_by_group_joint_and_name() {
    let base = std::fs::read_to_string(UNCALIBRATED).unwrap();
    let with = |sources: &str| {
        let text = format!(
            "{base}\n[calibration]\nsources = {sources}\n[calibration.poses.random]\ncount = 20\nseed = 1\n"
        );
        Problem::from_toml_str(&text, "problems/sources.toml")
    };
    let names = |sources: &str| -> Vec<String> {
        let p = with(sources).unwrap_or_else(|e| panic!("{sources}: {e}"));
        p.calibration()
            .unwrap()
            .linear()
            .calibrated
            .iter()
            .map(|&i| p.sources()[i].name().to_string())
            .collect()
    };
    let offsets = names("\"theta\"");
    assert_eq!(offsets.len(), 6);
    assert!(
        offsets.iter().all(|n| n.ends_with(".offset")),
        "{offsets:?}"
    );
    assert_eq!(names("[\"offset\"]"), offsets);
    assert_eq!(
        names("[\"joints.elbow_joint.x\", \"shoulder_lift_joint.rz\", \"tool\"]"),
        [
            "shoulder_lift_joint.rz",
            "elbow_joint.x",
            "tool_x",
            "tool_y",
            "tool_z"
        ]
    );
    let elbow = names("[\"joints.elbow_joint\"]");
    assert_eq!(elbow.len(), 7);
    assert!(elbow.iter().all(|n| n.starts_with("elbow_joint.")));
    let all = names("\"static\"");
    let groups = names("[\"translation\", \"rotation\", \"offset\", \"tool\"]");
    assert_eq!(all, groups);
    for (sources, words) in [
        ("[\"joints.elbow_joint.resolution\"]", "joint resolution"),
        ("[\"elbow_joint.resolution\"]", "joint resolution"),
        ("[\"a2\"]", "joints.<joint>"),
        ("[\"joints.no_such_joint\"]", "elbow_joint"),
    ] {
        let e = match with(sources) {
            Err(tolalloc::Error::Input(e)) => e,
            other => panic!("{sources}: {other:?}"),
        };
        assert_eq!(e.key.as_deref(), Some("calibration.sources[0]"), "{e}");
        assert!(e.message.contains(words), "{sources}: {e}");
    }
}

/// `tolalloc calibration-poses` on a URDF problem: poses within the joint limits, a snippet the
/// file reads back.
#[test]
fn calibration_poses_of_a_urdf_problem() {
    let dir = Folder::new("urdf-calibration-poses");
    let (out, p) = calibration_poses_snippet(&dir, BUNDLED, "12", "80");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("12 calibration poses chosen from 80 candidates"),
        "{text}"
    );
    assert_eq!(p.calibration().unwrap().poses().len(), 12);
}
