//! URDF chains in problem files: the bundled URDF problems, the file format's URDF keys, bad
//! URDF input, and a DH chain against its URDF conversion.

use crate::binary::tolalloc;
use tolalloc::analysis::{PerCase, SetSummary, analyze};
use tolalloc::kinematics::convert::{dh_to_frames, frames_to_dh};
use tolalloc::kinematics::{Convention, Frame, fk, frames};
use tolalloc::measures::{Distribution, Measure, Settings};
use tolalloc::urdf::{parse_urdf, to_urdf};
use tolalloc::verify::{MonteCarloOptions, monte_carlo};
use tolalloc::{Error, InputError, Problem};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// The three measures with uniform source errors: the settings a DH chain and its URDF
/// conversion are compared under.
pub fn uniform_settings() -> [Settings; 3] {
    [Measure::Paper, Measure::WorstCase, Measure::Rss].map(|measure| Settings {
        measure,
        distribution: Distribution::Uniform,
    })
}

/// `close` on the largest linear position and orientation errors of `x` and `y`, named `what`.
pub fn close_linear(close: impl Fn(f64, f64, &str), x: &SetSummary, y: &SetSummary, what: &str) {
    close(x.max_linear.position, y.max_linear.position, what);
    close(
        x.max_linear.orientation.unwrap(),
        y.max_linear.orientation.unwrap(),
        &format!("{what} orientation"),
    );
}

/// A folder with `files` written into it, removed when dropped.
fn folder(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

/// A two-joint URDF: a fixed riser, a revolute joint with an oblique axis, a prismatic one.
const ARM: &str = include_str!("fixtures/arm_oblique.urdf");

/// A problem on [`ARM`], with `extra` appended.
fn arm_problem(extra: &str) -> String {
    format!(
        r#"[units]
length = "mm"
angle = "deg"

[chain]
urdf = "arm.urdf"
base_link = "base"
tip_link = "slider"
tool = {{ xyz = [0, 0, 50] }}

[tolerances]
length = "0.01 mm"
angle = "0.01 deg"
joint_resolution = "0.001 deg"
joint_resolution_linear = "0.001 mm"
{extra}"#
    )
}

/// Loads `problem` beside `urdf` (named `arm.urdf`).
fn load_with(urdf: &str, problem: &str) -> Result<Problem, Error> {
    let dir = folder(&[("arm.urdf", urdf), ("p.toml", problem)]);
    Problem::from_path(dir.path().join("p.toml"))
}

fn input_error(urdf: &str, problem: &str) -> InputError {
    match load_with(urdf, problem) {
        Err(Error::Input(e)) => e,
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("loaded"),
    }
}

#[test]
fn the_bundled_urdf_problems_load_with_their_joints() {
    for (file, dof, joints, tip) in [
        ("problems/ur5e_urdf.toml", 6, 9, "tool0"),
        ("problems/panda_urdf.toml", 7, 8, "panda_link8"),
    ] {
        let p = Problem::from_path(root().join(file)).unwrap();
        let robot = p.robot().unwrap();
        let chain = robot.frames().expect("a frame chain");
        assert_eq!(robot.dof(), dof, "{file}");
        assert_eq!(chain.joints.len(), joints, "{file}");
        assert_eq!(chain.tip_link(), tip, "{file}");
        // 6 per joint, 2 per moving joint, 3 for the tool.
        assert_eq!(p.sources().len(), 6 * joints + 2 * dof + 3, "{file}");
        assert!(p.allocation().is_some());
    }
}

/// The UR5e URDF's forward kinematics is the maker's standard DH table (cited in
/// problems/urdf/ur5e.urdf), with base_link a half turn about z from the DH base frame: two
/// independent descriptions of the same robot.
#[test]
fn the_ur5e_urdf_agrees_with_the_makers_dh_table() {
    let p = Problem::from_path(root().join("problems/ur5e_urdf.toml")).unwrap();
    let mut chain = p.robot().unwrap().frames().unwrap().clone();
    chain.tool = Frame::identity();
    let dh = tolalloc::kinematics::Chain::new(
        Convention::Standard,
        [
            (std::f64::consts::FRAC_PI_2, 0.0, 0.1625),
            (0.0, -0.425, 0.0),
            (0.0, -0.3922, 0.0),
            (std::f64::consts::FRAC_PI_2, 0.0, 0.1333),
            (-std::f64::consts::FRAC_PI_2, 0.0, 0.0997),
            (0.0, 0.0, 0.0996),
        ]
        .into_iter()
        .map(|(alpha, a, d)| tolalloc::kinematics::Link::revolute(alpha, a, d, 0.0))
        .collect(),
    );
    // base_link is the DH base frame turned by π about z.
    let half_turn = Frame::from_xyz_rpy(
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::new(0.0, 0.0, std::f64::consts::PI),
    );
    for q in [
        [0.0; 6],
        [0.3, -1.2, 0.8, 0.4, -0.9, 2.0],
        [-2.0, 0.5, -1.5, 2.5, 1.0, -0.3],
    ] {
        let urdf = frames::fk(&chain, &q);
        let table = half_turn * fk(&dh, &q);
        assert!((urdf.p - table.p).norm() < 1e-12, "{q:?}");
        assert!(urdf.rotation_error(&table).norm() < 1e-12, "{q:?}");
    }
}

/// Poses as tables by joint name are the same poses as lists; limits are overridden by joint
/// name; a per-joint table sets the same tolerances as `parameters."joint.x"`.
#[test]
fn poses_limits_and_joint_tables_by_urdf_names() {
    let by_list = load_with(
        ARM,
        &arm_problem("[poses]\nlist = [[10, 100]]\n[tolerances.parameters]\n\"turn.x\" = \"0.2 mm\"\n\"turn.rz\" = \"exact\"\n"),
    )
    .unwrap();
    let by_table = load_with(
        ARM,
        &arm_problem("[poses]\nlist = [{ slide = 100, turn = 10 }]\n[tolerances.joints.turn]\nx = \"0.2 mm\"\nrz = \"exact\"\n"),
    )
    .unwrap();
    let (a, b) = (by_list.poses().unwrap(), by_table.poses().unwrap());
    assert_eq!(a.q(0), b.q(0));
    assert_eq!(a.q(0), &[10f64.to_radians(), 0.1]);
    assert_eq!(by_list.tolerances(), by_table.tolerances());
    let x = by_table.source_index("turn.x").unwrap();
    assert_eq!(by_table.tolerances()[x], Some(2e-4));
    assert_eq!(by_table.tolerances()[x + 5], None);
    let y = by_table.source_index("turn.y").unwrap();
    assert_eq!(by_table.tolerances()[y], Some(1e-5));

    // The URDF limit of `turn` is ±2 rad; the file narrows it.
    let narrowed = arm_problem("[chain.limits]\nturn = [-10, 10]\n[poses]\nlist = [[20, 0]]\n");
    let narrowed = narrowed.replace("[chain.limits]\nturn = [-10, 10]\n", "");
    let text = narrowed.replace(
        "tool = { xyz = [0, 0, 50] }\n",
        "tool = { xyz = [0, 0, 50] }\nlimits = { turn = [-10, 10] }\n",
    );
    let e = input_error(ARM, &text);
    assert_eq!(e.key.as_deref(), Some("poses.list[0][0]"), "{e}");
    assert!(
        e.message
            .contains("\"turn\" within its limits [-10 deg, 10 deg]"),
        "{e}"
    );
    let e = input_error(ARM, &arm_problem("[poses]\nlist = [{ turn = 10 }]\n"));
    assert!(e.message.contains("missing joint `slide`"), "{e}");
    let e = input_error(
        ARM,
        &arm_problem("[poses]\nlist = [{ turn = 10, slide = 0, elbow = 1 }]\n"),
    );
    assert_eq!(e.key.as_deref(), Some("poses.list[0].elbow"), "{e}");
    assert!(e.message.contains("turn, slide"), "{e}");
    let e = input_error(
        ARM,
        &arm_problem("[poses]\nlist = [[0, 0]]\n[tolerances.joints.turn]\nxx = \"1 mm\"\n"),
    );
    assert!(e.message.contains("unknown key `xx`"), "{e}");
}

/// Each kind of bad URDF input is an input error (exit code 2) that names the problem file and
/// its key, the URDF file and the element.
#[test]
fn bad_urdf_input_is_an_input_error_naming_both_files() {
    let problem = arm_problem("[poses]\nlist = [[0, 0]]\n");
    // Each case: the edit of ARM, the key the error names and words of its message.
    let cases = [
        ("</robot>", "<joint", "chain.urdf", "not well-formed XML"),
        (
            "type=\"revolute\"",
            "type=\"floating\"",
            "chain.urdf",
            "joint type \"floating\"",
        ),
        (
            "type=\"revolute\"",
            "type=\"planar\"",
            "chain.urdf",
            "joint type \"planar\"",
        ),
        (
            "<axis xyz=\"1 0 0\"/>",
            "<axis xyz=\"1 0 0\"/><mimic joint=\"turn\"/>",
            "chain.urdf",
            "mimics joint \"turn\"",
        ),
        ("0 0.6 0.8", "0 0 0", "chain.urdf", "the axis is zero"),
        (
            "0 0.6 0.8",
            "0 nan 0.8",
            "chain.urdf",
            "not a finite number",
        ),
        (
            "<link name=\"slider\"/>",
            "",
            "chain.tip_link",
            "no link named \"slider\"",
        ),
        (
            "<robot name=\"arm\">",
            "<robot name=\"arm\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
            "chain.urdf",
            "xacro",
        ),
    ];
    for (from, to, key, words) in cases {
        let e = input_error(&ARM.replace(from, to), &problem);
        let shown = e.to_string();
        assert_eq!(e.key.as_deref(), Some(key), "{shown}");
        assert!(e.file.ends_with("p.toml"), "{shown}");
        assert!(e.line().is_some(), "{shown}");
        assert!(shown.contains("arm.urdf"), "{shown}");
        assert!(shown.contains(words), "{words}: {shown}");
        assert_eq!(Error::Input(e).exit_code(), 2);
    }
    // The element: the joint with the bad axis.
    let e = input_error(&ARM.replace("0 0.6 0.8", "0 0 0"), &problem);
    assert!(e.message.contains("joint \"turn\""), "{e}");
    // A link the file does not have, and a chain that is not a path down from base_link.
    let e = input_error(
        ARM,
        &problem.replace("tip_link = \"slider\"", "tip_link = \"hand\""),
    );
    assert_eq!(e.key.as_deref(), Some("chain.tip_link"), "{e}");
    assert!(e.message.contains("no link named \"hand\""), "{e}");
    let e = input_error(
        ARM,
        &problem
            .replace("base_link = \"base\"", "base_link = \"upper\"")
            .replace("tip_link = \"slider\"", "tip_link = \"riser\""),
    );
    assert!(e.message.contains("riser"), "{e}");
    // A missing URDF file names the problem file, the key and the path tried.
    let dir = folder(&[("p.toml", &problem)]);
    let Err(Error::Input(e)) = Problem::from_path(dir.path().join("p.toml")) else {
        panic!("a missing URDF file is an input error")
    };
    assert_eq!(e.key.as_deref(), Some("chain.urdf"), "{e}");
    assert!(e.message.contains("cannot read URDF file"), "{e}");
    assert!(e.message.contains("arm.urdf"), "{e}");
    // A URDF file that is not UTF-8: the URDF file's line and column of the bad byte.
    let dir = folder(&[("p.toml", &problem)]);
    let mut bytes = ARM.as_bytes().to_vec();
    let second_line = ARM.find('\n').expect("the URDF has several lines") + 1;
    bytes.insert(second_line, 0xFF);
    std::fs::write(dir.path().join("arm.urdf"), bytes).unwrap();
    let Err(Error::Input(e)) = Problem::from_path(dir.path().join("p.toml")) else {
        panic!("a URDF file that is not UTF-8 is an input error")
    };
    assert_eq!(e.key.as_deref(), Some("chain.urdf"), "{e}");
    assert!(
        e.message
            .contains("arm.urdf:2:1: invalid UTF-8 (byte 0xFF)"),
        "{e}"
    );
    // A .xacro file.
    let xacro = problem.replace("arm.urdf", "arm.urdf.xacro");
    let dir = folder(&[("arm.urdf.xacro", ARM), ("p.toml", &xacro)]);
    let Err(Error::Input(e)) = Problem::from_path(dir.path().join("p.toml")) else {
        panic!("a xacro file is an input error")
    };
    assert!(e.message.contains("xacro"), "{e}");
    // DH keys in a URDF chain, URDF keys in a DH chain.
    let e = input_error(
        ARM,
        &problem.replace("[chain]\n", "[chain]\nconvention = \"standard\"\n"),
    );
    assert_eq!(e.key.as_deref(), Some("chain.convention"), "{e}");
    let e = input_error(ARM, &problem.replace("base_link = \"base\"\n", ""));
    assert_eq!(e.key.as_deref(), Some("chain.base_link"), "{e}");

    // The binary: exit code 2, the problem file first.
    let dir = folder(&[
        ("arm.urdf", &ARM.replace("</robot>", "<joint")),
        ("p.toml", &problem),
    ]);
    let path = dir.path().join("p.toml");
    let out = tolalloc(&["analyze", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("p.toml:") && stderr.contains("arm.urdf"),
        "{stderr}"
    );
}

/// A joint's name in `fixed` fixes every toleranced source of that joint.
#[test]
fn fixed_by_joint_name() {
    let text = arm_problem(
        "[poses]\nlist = [[0, 0], [30, 100]]\n[allocation]\ntarget = \"1 mm\"\nfixed = [\"mount\"]\n[allocation.bounds]\nlength = [\"0.001 mm\", \"1 mm\"]\nangle = [\"0.001 deg\", \"1 deg\"]\n[allocation.cost]\nlength = { model = \"reciprocal\", b = 1 }\nangle = { model = \"reciprocal\", b = 1 }\n",
    );
    let p = load_with(ARM, &text).unwrap();
    for s in p.sources() {
        assert_eq!(
            s.is_free(),
            s.tolerance().is_some()
                && !s.name().starts_with("mount.")
                && !s.source().is_joint_resolution(),
            "{}",
            s.name()
        );
    }
}

/// A DH problem's robot written as URDF (the library's conversion), with joint offsets, joint
/// resolutions and the tool toleranced and nothing else: the two models share exactly these
/// sources, so every figure of the analysis under every measure, linear and nonlinear, and the
/// Monte Carlo agree. Two independent computations: the DH Jacobian and lane kernels against the
/// frame model's Jacobian and its one-robot-at-a-time kinematics.
#[test]
fn a_dh_chain_and_its_urdf_conversion_give_the_same_accuracy() {
    for (file, convention) in [
        ("problems/ur5_alloc.toml", "standard"),
        ("problems/puma560_alloc.toml", "modified"),
    ] {
        let dh = Problem::from_path(root().join(file)).unwrap();
        let chain = dh.chain().unwrap();
        assert_eq!(format!("{:?}", chain.convention).to_lowercase(), convention);
        let mut robot = dh_to_frames(chain).unwrap();
        let (base, tool) = (robot.base, robot.tool);
        robot.base = Frame::identity();
        robot.tool = Frame::identity();
        let urdf = to_urdf(&robot, "robot");
        let rpy = |f: &Frame| frames::rpy_from_rotation(&f.r);
        let frame_toml = |f: &Frame| {
            let (p, r) = (f.p, rpy(f));
            format!(
                "{{ xyz = [\"{:e} m\", \"{:e} m\", \"{:e} m\"], rpy = [\"{:e} rad\", \"{:e} rad\", \"{:e} rad\"] }}",
                p.x, p.y, p.z, r.x, r.y, r.z
            )
        };
        let tail = "[tolerances]\nlength = \"exact\"\nangle = \"exact\"\njoint_offset = \"0.01 deg\"\ntool = \"0.05 mm\"\njoint_resolution = \"0.005 deg\"\n[poses.random]\ncount = 40\nseed = 5\n";
        let limits: String = chain
            .links
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                l.limits
                    .map(|(lo, hi)| format!("joint{} = [\"{lo:e} rad\", \"{hi:e} rad\"]\n", i + 1))
            })
            .collect();
        let dh_text = std::fs::read_to_string(root().join(file)).unwrap();
        let dh_text = format!(
            "{}{tail}",
            &dh_text[..dh_text.find("[tolerances]").unwrap()]
        );
        let urdf_text = format!(
            "[chain]\nurdf = \"robot.urdf\"\nbase_link = \"{}\"\ntip_link = \"{}\"\nbase = {}\ntool = {}\n[chain.limits]\n{limits}{tail}",
            urdf.base_link,
            urdf.tip_link,
            frame_toml(&base),
            frame_toml(&tool)
        );
        let dir = folder(&[
            ("robot.urdf", &urdf.text),
            ("dh.toml", &dh_text),
            ("urdf.toml", &urdf_text),
        ]);
        let a = Problem::from_path(dir.path().join("dh.toml")).unwrap();
        let b = Problem::from_path(dir.path().join("urdf.toml")).unwrap();
        assert!(b.robot().unwrap().frames().is_some());
        let (pa, pb) = (a.poses().unwrap(), b.poses().unwrap());
        assert_eq!(pa.len(), pb.len());
        for i in 0..pa.len() {
            for (x, y) in pa.q(i).iter().zip(pb.q(i)) {
                assert!((x - y).abs() < 1e-12, "{file}: pose {i}");
            }
        }
        let close = |x: f64, y: f64, what: &str| {
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(1e-9),
                "{file}: {what}: DH {x:e}, URDF {y:e}"
            );
        };
        for settings in uniform_settings() {
            let (x, y) = (
                analyze(&a, &settings, PerCase::Keep),
                analyze(&b, &settings, PerCase::Keep),
            );
            for (sx, sy, what) in [
                (&x.accuracy, &y.accuracy, "accuracy"),
                (&x.repeatability, &y.repeatability, "repeatability"),
            ] {
                let m = settings.measure.name();
                close_linear(close, sx, sy, &format!("{m} {what}"));
                let (nx, ny) = (sx.max_nonlinear.unwrap(), sy.max_nonlinear.unwrap());
                close(nx.position, ny.position, &format!("{m} {what} nonlinear"));
            }
            for (rx, ry) in x.per_case.unwrap().iter().zip(y.per_case.unwrap().iter()) {
                close(
                    rx.accuracy.linear.position,
                    ry.accuracy.linear.position,
                    "per pose",
                );
            }
        }
        // The sources drawn are the same, in the same order: the same robots.
        let options = MonteCarloOptions::new(3000, 9);
        let (x, y) = (
            monte_carlo(&a, &options).unwrap(),
            monte_carlo(&b, &options).unwrap(),
        );
        close(x.position.max, y.position.max, "Monte Carlo max");
        close(x.position.mean, y.position.mean, "Monte Carlo mean");
        close(x.orientation.rms, y.orientation.rms, "orientation rms");
    }
}

/// Every bundled DH robot written as URDF text, read back, and converted back to DH in its own
/// convention: the forward kinematics of all three agree at many poses.
#[test]
fn bundled_dh_robots_round_trip_through_urdf() {
    let mut checked = 0;
    for entry in std::fs::read_dir(root().join("problems")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let p = Problem::from_path(&path).unwrap();
        let Some(chain) = p.chain() else { continue };
        let robot = dh_to_frames(chain).unwrap();
        let urdf = to_urdf(&robot, "robot");
        let read = parse_urdf(&urdf.text, "robot.urdf", &urdf.base_link, &urdf.tip_link).unwrap();
        let back = frames_to_dh(&read, chain.convention).unwrap();
        let reach = robot.reach();
        for k in 0..50 {
            let q: Vec<f64> = (0..chain.dof())
                .map(|j| {
                    let x = ((k * 7 + j * 3) as f64 * 0.731).sin() * 2.0;
                    match chain.links[j].limits {
                        Some((lo, hi)) => lo + (hi - lo) * (0.5 + 0.5 * x / 2.0),
                        None => x,
                    }
                })
                .collect();
            let t0 = fk(chain, &q);
            for (t, what) in [
                (frames::fk(&read, &q), "URDF"),
                (fk(&back.chain, &q), "back to DH"),
            ] {
                assert!(
                    (t.p - t0.p).norm() <= 1e-9 * reach,
                    "{}: {what} at {q:?}",
                    path.display()
                );
                assert!(
                    t.rotation_error(&t0).norm() <= 1e-9,
                    "{}: {what}",
                    path.display()
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 9, "{checked} DH problems");
}

/// Allocation, its check and the Monte Carlo on the bundled URDF problems, from the binary.
#[test]
fn allocate_verify_and_pareto_on_urdf_problems() {
    for file in ["problems/ur5e_urdf.toml", "problems/panda_urdf.toml"] {
        let out = tolalloc(&["allocate", file, "--verify", "2000", "--format", "json"]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["status"], "solved", "{file}");
        let within = v["monte_carlo"]["within_target"].as_f64().unwrap();
        assert!(within > 0.99, "{file}: {within}");
        let out = tolalloc(&[
            "pareto", file, "--start", "0.5 mm", "--stop", "2 mm", "--steps", "3",
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `analyze` reports the nominal tool pose, here against the closed form of [`ARM`] at q = 0,
/// and the identifiability of its sources: a joint's resolution does what its offset does, so
/// the two always share a dependent group.
#[test]
fn analyze_reports_the_nominal_pose_and_identifiability() {
    let p = load_with(
        ARM,
        &arm_problem(
            "joint_offset = \"0.01 deg\"\njoint_offset_linear = \"0.01 mm\"\n[poses]\nlist = [[0, 0], [40, 120], [-70, 250]]\n",
        ),
    )
    .unwrap();
    let settings = Settings {
        measure: Measure::WorstCase,
        distribution: Distribution::Uniform,
    };
    let a = analyze(&p, &settings, PerCase::Keep);
    let json = serde_json::to_value(tolalloc::report::analysis::to_json(&p, &a, None)).unwrap();
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let rz = |v: [f64; 3]| [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
    let (cr, sr) = (0.2f64.cos(), 0.2f64.sin());
    let rx = |v: [f64; 3]| [v[0], cr * v[1] - sr * v[2], sr * v[1] + cr * v[2]];
    let origin = rz([0.1, 0.0, 0.2]);
    let reach = rz(rx([0.5, 0.0, 0.05]));
    let expected = [0, 1, 2].map(|k| 1e3 * (origin[k] + reach[k] + if k == 2 { 0.4 } else { 0.0 }));
    let nominal = &json["poses"][0]["nominal"];
    let position = numbers(&nominal["position"]);
    for k in 0..3 {
        assert!(
            (position[k] - expected[k]).abs() < 1e-9,
            "{nominal:?} {expected:?}"
        );
    }
    // The tool frame's rotation is Rz(0.3) Rx(0.2): roll 0.2 rad, pitch 0, yaw 0.3 rad, in deg.
    let rpy = [0.2f64.to_degrees(), 0.0, 0.3f64.to_degrees()];
    for (got, want) in numbers(&nominal["rpy"]).into_iter().zip(rpy) {
        assert!((got - want).abs() < 1e-9, "{nominal:?}");
    }
    let id = &json["identifiability"];
    let rank = id["rank"].as_u64().expect("a chain has identifiability");
    assert_eq!(id["independent"].as_array().unwrap().len() as u64, rank);
    assert!(rank < id["sources"].as_u64().unwrap());
    for joint in ["turn", "slide"] {
        let (o, r) = (format!("{joint}.offset"), format!("{joint}.resolution"));
        let groups = id["groups"].as_array().unwrap();
        assert!(
            groups.iter().any(|g| {
                let sources = g["sources"].as_array().unwrap();
                sources.contains(&o.as_str().into()) && sources.contains(&r.as_str().into())
            }),
            "{joint}: {groups:?}"
        );
    }
}

/// `tolalloc convert` from a clean checkout: a DH problem written as URDF, that problem read and
/// analysed, and converted back to DH; every step's robot has the same tool frames as the first.
#[test]
fn convert_through_the_command_line_and_back() {
    let dir = tempfile::tempdir().unwrap();
    // Runs `tolalloc convert file --to model --out dir/folder`, expects exit 0, and lists the
    // files written.
    let convert = |file: &std::path::Path, model: &str, folder: &str| -> Vec<std::path::PathBuf> {
        let out = dir.path().join(folder);
        let (from, to) = (file.to_str().unwrap(), out.to_str().unwrap());
        let run = tolalloc(&["convert", from, "--to", model, "--out", to]);
        assert_eq!(
            run.status.code(),
            Some(0),
            "{}",
            crate::binary::stderr(&run)
        );
        std::fs::read_dir(out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect()
    };
    let with_extension = |files: &[std::path::PathBuf], ext: &str| {
        files
            .iter()
            .find(|p| p.extension().is_some_and(|e| e == ext))
            .cloned()
            .unwrap_or_else(|| panic!("a .{ext} file among {files:?}"))
    };
    let source = root().join("problems/ur5.toml");
    let written = convert(&source, "urdf", "urdf");
    let problem_file = with_extension(&written, "toml");
    with_extension(&written, "urdf");
    let analysed = tolalloc(&["analyze", problem_file.to_str().unwrap()]);
    assert_eq!(
        analysed.status.code(),
        Some(0),
        "{}",
        crate::binary::stderr(&analysed)
    );
    let dh_file = with_extension(&convert(&problem_file, "standard", "dh"), "toml");
    let (a, b, c) = (
        Problem::from_path(&source).unwrap(),
        Problem::from_path(&problem_file).unwrap(),
        Problem::from_path(&dh_file).unwrap(),
    );
    let reach = a.robot().unwrap().reach();
    for i in 0..a.case_count() {
        let q = a.poses().unwrap().q(i);
        let t = a.robot().unwrap().fk(q);
        for other in [&b, &c] {
            let u = other.robot().unwrap().fk(q);
            assert!((t.p - u.p).norm() < 1e-9 * reach, "pose {i}");
            assert!(t.rotation_error(&u).norm() < 1e-9, "pose {i}");
        }
    }
}

/// A URDF problem over a workspace region: the region's worst pose is at least the pose set's
/// worst, and the allocation over the region meets the target there.
#[test]
fn a_urdf_problem_over_a_workspace_region() {
    let text = std::fs::read_to_string(root().join("problems/ur5e_urdf.toml")).unwrap();
    let text = text.replace("count = 200", "count = 20")
        + "\n[workspace]\nmax_rounds = 10\n[workspace.search]\nstarts = 200\nlocal_searches = 4\n[workspace.coverage]\nsamples = 2000\n";
    let dir = folder(&[("region.toml", &text)]);
    std::fs::create_dir(dir.path().join("urdf")).unwrap();
    std::fs::copy(
        root().join("problems/urdf/ur5e.urdf"),
        dir.path().join("urdf/ur5e.urdf"),
    )
    .unwrap();
    let file = dir.path().join("region.toml");
    let file = file.to_str().unwrap();
    let analysed = tolalloc(&["analyze", file, "--workspace", "--format", "json"]);
    assert_eq!(
        analysed.status.code(),
        Some(0),
        "{}",
        crate::binary::stderr(&analysed)
    );
    let doc: serde_json::Value = serde_json::from_slice(&analysed.stdout).unwrap();
    let worst_set = doc["accuracy"]["position"].as_f64().unwrap();
    let region = doc["workspace"]["targets"][0]["worst"]["value"]
        .as_f64()
        .unwrap();
    assert_eq!(doc["workspace"]["targets"][0]["target"], "position");
    assert!(region >= worst_set * (1.0 - 1e-9), "{region} < {worst_set}");
    let allocated = tolalloc(&["allocate", file, "--format", "json"]);
    let doc: serde_json::Value = serde_json::from_slice(&allocated.stdout).unwrap();
    assert_eq!(allocated.status.code(), Some(0), "{doc}");
    assert_eq!(doc["workspace"]["converged"], true);
}

/// A missing bound of a URDF chain's class says what the class holds in the frame model and
/// names the joint table that would give the one source its bound (which it then does).
#[test]
fn a_missing_bound_speaks_of_the_frame_model() {
    let allocation = r#"
[allocation]
target = "1 mm"
[allocation.bounds]
length = ["0.001 mm", "1 mm"]
{rx}
[allocation.cost]
length = { model = "reciprocal", b = 1, unit = "mm" }
angle = { model = "reciprocal", b = 1, unit = "deg" }
"#;
    let e = input_error(ARM, &arm_problem(&allocation.replace("{rx}", "")));
    assert_eq!(e.key.as_deref(), Some("allocation.bounds.angle"));
    assert!(
        e.message
            .contains("the origin rotations rx, ry, rz of the joints (free source mount.rx)")
            && e.message.contains("`joints.mount.rx`"),
        "{e}"
    );
    let given = allocation.replace("{rx}", r#"joints.mount.rx = ["0.001 deg", "0.1 deg"]"#);
    let e = input_error(ARM, &arm_problem(&given));
    assert!(e.message.contains("(free source mount.ry)"), "{e}");
}
