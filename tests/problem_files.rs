//! The problem file format: every bundled file loads, and every kind of bad input is reported
//! with its file, line and key.

use tolalloc::{Error, Problem};

fn problems_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

#[test]
fn every_bundled_problem_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let p = Problem::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(p.citation().is_some(), "{} cites no source", path.display());
            n += 1;
        }
    }
    assert!(n >= 12, "expected the twelve bundled problems, found {n}");
}

fn load(name: &str) -> Problem {
    Problem::from_path(problems_dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The paper's measure, eqs. (11)-(12), first order: every selected source shifted by +t; the
/// norm of the position error.
fn paper_accuracy(p: &Problem, include: impl Fn(&tolalloc::error_model::Source) -> bool) -> f64 {
    let tolalloc::problem::Model::Chain { robot, poses } = p.model() else {
        panic!("a chain")
    };
    let chain = robot.dh().expect("a DH chain");
    let t: Vec<f64> = p
        .sources()
        .iter()
        .map(|s| {
            if include(s.source()) {
                s.tolerance().unwrap_or(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let j = tolalloc::error_model::parameter_jacobian(chain, poses.q(0));
    let e = j * nalgebra::DVector::from_vec(t);
    e.rows(0, 3).norm()
}

/// Table 3 of Shiakolas, Conrad & Yih, row "Δd, Δa, Δα", and the repeatability of section 4.
#[test]
fn puma560_files_reproduce_the_papers_table_3() {
    use tolalloc::error_model::Group;
    let statics = |s: &tolalloc::error_model::Source| Group::DH_STATIC.contains(&s.group);
    let full = load("puma560.toml");
    assert!((paper_accuracy(&full, statics) * 1e3 - 0.934).abs() < 0.0005);
    let half = load("puma560_half.toml");
    assert!((paper_accuracy(&half, statics) * 1e3 - 0.512).abs() < 0.0005);
    let joints = |s: &tolalloc::error_model::Source| s.group == Group::Joint;
    assert!((paper_accuracy(&full, joints) * 1e3 - 0.1034).abs() < 0.00005);
    // Only d, a, alpha and the joint resolutions carry tolerances in the paper's model.
    for s in full.sources() {
        let toleranced = statics(s.source()) || joints(s.source());
        assert_eq!(s.tolerance().is_some(), toleranced, "{}", s.name());
    }
}

/// With every free source at its lower bound (and fixed ones at their tolerance) the worst-case
/// error is below the target at every pose: the bundled allocation problems are feasible.
#[test]
fn bundled_allocation_targets_are_reachable_at_the_lower_bounds() {
    use tolalloc::problem::Model;
    for name in ["puma560_alloc.toml", "ur5_alloc.toml", "stackup.toml"] {
        let p = load(name);
        let a = p.allocation().expect("an [allocation] section");
        let t: Vec<f64> = p
            .sources()
            .iter()
            .map(|s| match s.allocation() {
                Some(free) => free.bounds.0,
                None => s.tolerance().unwrap_or(0.0),
            })
            .collect();
        let worst = |rows: nalgebra::DMatrixView<f64>| -> f64 {
            rows.row_iter()
                .map(|r| {
                    r.iter()
                        .zip(&t)
                        .map(|(j, t)| j.abs() * t)
                        .sum::<f64>()
                        .powi(2)
                })
                .sum::<f64>()
                .sqrt()
        };
        match p.model() {
            Model::Chain { robot, poses } => {
                for i in 0..poses.len() {
                    let j = robot.parameter_jacobian(poses.q(i));
                    let j = nalgebra::DMatrix::from_column_slice(6, j.ncols(), j.as_slice());
                    let pose = poses.name(i);
                    assert!(worst(j.rows(0, 3)) < a.target_position, "{name} {pose}");
                    if let Some(o) = a.target_orientation {
                        assert!(worst(j.rows(3, 3)) < o, "{name} {pose}");
                    }
                }
            }
            Model::Linear { cases } => {
                for c in cases {
                    for r in 0..c.rows.nrows() {
                        assert!(
                            worst(c.rows.rows(r, 1)) < a.target_position,
                            "{name} {}",
                            c.name
                        );
                    }
                }
            }
        }
    }
}

/// A valid two-link chain; each test below breaks one thing in it.
const BASE: &str = r#"[chain]
convention = "standard"
[[chain.links]]
alpha = 0
a = "500 mm"
d = 0
theta = 0
limits = ["-90 deg", "90 deg"]
[[chain.links]]
alpha = 0
a = "500 mm"
d = 0
theta = 0
[tolerances]
length = "0.1 mm"
angle = "0.01 deg"
joint_resolution = "0.005 deg"
"#;

/// 1-based number of the first line of `text` that contains `needle`.
pub fn line_of(text: &str, needle: &str) -> usize {
    1 + text
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle:?} not in the text"))
}

/// The input error `text` gives; it must name the file in its message.
fn input_error(text: &str) -> tolalloc::InputError {
    match Problem::from_toml_str(text, "test.toml") {
        Err(Error::Input(e)) => {
            assert!(e.to_string().starts_with("test.toml:"), "{e}");
            e
        }
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

/// Asserts the error of `text` is at the line containing `needle`, under `key`, and that its
/// message contains every one of `words`.
pub fn assert_error(text: &str, needle: &str, key: &str, words: &[&str]) {
    let e = input_error(text);
    let line = line_of(text, needle);
    assert_eq!(e.line(), Some(line), "{key} at {needle:?}: {e}");
    assert_eq!(e.key.as_deref(), Some(key), "{e}");
    assert!(
        e.to_string().starts_with(&format!("test.toml:{line}:")),
        "{key} at {needle:?}: {e}"
    );
    for w in words {
        assert!(e.message.contains(w), "{key}: {w:?} not in: {e}");
    }
    assert_eq!(Error::Input(e).exit_code(), 2, "{key}");
}

/// `BASE` with the first occurrence of `from` replaced by `to`.
fn base_with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} not in BASE");
    BASE.replacen(from, to, 1)
}

/// `BASE` with `limits` as the limits of joint 1 (±90° in `BASE`).
fn with_limits(limits: &str) -> String {
    base_with("[\"-90 deg\", \"90 deg\"]", limits)
}

/// `BASE` with an `[allocation]` of target 1 mm, and `rest`.
fn allocation_with(rest: &str) -> String {
    format!("{BASE}[allocation]\ntarget = \"1 mm\"\n{rest}")
}

/// A linear problem of one requirement `c` with rows `rows` over `parameters`.
fn linear_with(parameters: &str, rows: &str) -> String {
    format!(
        "[linear]\nparameters = [{parameters}]\n[[linear.cases]]\nname = \"c\"\nrows = {rows}\n"
    )
}

/// The parameter of the linear problems below: a length `x`.
const X: &str = r#"{ name = "x", dimension = "length", tolerance = "0.1 mm" }"#;

/// `BASE` with `line` added to its `[chain]` table.
fn chain_with(line: &str) -> String {
    base_with(
        "convention = \"standard\"",
        &format!("convention = \"standard\"\n{line}"),
    )
}

#[test]
fn the_base_problem_is_valid() {
    let p = Problem::from_toml_str(BASE, "test.toml").unwrap();
    assert_eq!(p.name(), "test");
    assert_eq!(p.sources().len(), 13);
    // Bare numbers take the default units (mm, deg); the joint-1 limits are ±90°.
    let tolalloc::problem::Model::Chain { robot, poses } = p.model() else {
        panic!()
    };
    let chain = robot.dh().unwrap();
    assert_eq!(
        chain.links[0].limits,
        Some((-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2))
    );
    assert_eq!(poses.len(), 1);
    assert_eq!(poses.name(0), "zero");
}

#[test]
fn toml_syntax_error() {
    let text = format!("{BASE}[poses]\nlist = [[0, 0]\n");
    let e = input_error(&text);
    // The parser notices the unclosed array at the end of the text, after `list =`.
    assert!(e.message.contains("invalid TOML"), "{e}");
    assert!(
        e.line()
            .is_some_and(|l| l >= line_of(&text, "list = [[0, 0]")),
        "{e}"
    );
    assert_eq!(e.key.as_deref(), Some("poses.list"));

    let text = base_with("angle = \"0.01 deg\"", "angle = \"0.01 deg");
    assert_error(
        &text,
        "angle = \"0.01 deg",
        "tolerances.angle",
        &["invalid TOML"],
    );
}

#[test]
fn unknown_keys_at_every_level() {
    assert_error(
        &format!("colour = 1\n{BASE}"),
        "colour",
        "colour",
        &["unknown key `colour`"],
    );
    let text = base_with(
        "alpha = 0\na = \"500 mm\"\nd = 0\ntheta = 0\n[tolerances]",
        "alpha = 0\na = \"500 mm\"\nd = 0\ntheta = 0\nalhpa = 1\n[tolerances]",
    );
    assert_error(
        &text,
        "alhpa",
        "chain.links[1].alhpa",
        &["unknown key `alhpa`", "`alpha`"],
    );
    let text = format!("{BASE}lenght = \"0.1 mm\"\n");
    assert_error(
        &text,
        "lenght",
        "tolerances.lenght",
        &["unknown key `lenght`"],
    );
    let text =
        allocation_with("[allocation.cost]\nlength = { model = \"reciprocal\", b = 1, q = 2 }\n");
    assert_error(
        &text,
        "q = 2",
        "allocation.cost.length.q",
        &["unknown key `q`"],
    );
}

#[test]
fn missing_required_keys() {
    let text = base_with("convention = \"standard\"\n", "");
    assert_error(
        &text,
        "[chain]",
        "chain.convention",
        &["missing required key `convention`"],
    );
    let text = base_with("theta = 0\nlimits", "limits");
    let e = input_error(&text);
    assert_eq!(e.key.as_deref(), Some("chain.links[0].theta"), "{e}");
    assert!(e.message.contains("missing required key `theta`"), "{e}");
    assert!(e.line().is_some_and(|l| (3..=7).contains(&l)), "{e}");
    let text = base_with("length = \"0.1 mm\"\n", "");
    assert_error(
        &text,
        "[tolerances]",
        "tolerances.length",
        &["missing key `length`"],
    );
    let text = format!("{BASE}[allocation]\nmeasure = \"worst-case\"\n");
    assert_error(
        &text,
        "[allocation]",
        "allocation.target",
        &["missing required key `target`"],
    );
}

#[test]
fn wrong_types() {
    let text = base_with("d = 0", "d = true");
    assert_error(
        &text,
        "d = true",
        "chain.links[0].d",
        &["expected a number or a quantity string", "found boolean"],
    );
    let text = base_with("\"standard\"", "\"sideways\"");
    assert_error(
        &text,
        "sideways",
        "chain.convention",
        &["`modified`", "`standard`"],
    );
}

#[test]
fn unknown_unit() {
    let text = base_with("length = \"0.1 mm\"", "length = \"0.1 furlong\"");
    assert_error(
        &text,
        "furlong",
        "tolerances.length",
        &[
            "expected a length such as \"0.127 mm\"",
            "found \"0.1 furlong\"",
            "unknown unit \"furlong\"",
        ],
    );
    let text = format!("[units]\nlength = \"cubit\"\n{BASE}");
    assert_error(
        &text,
        "cubit",
        "units.length",
        &["m, mm, um, in", "\"cubit\""],
    );
}

#[test]
fn missing_number() {
    let text = base_with("length = \"0.1 mm\"", "length = \"mm\"");
    assert_error(
        &text,
        "length = \"mm\"",
        "tolerances.length",
        &["found \"mm\"", "a number must come first"],
    );
}

#[test]
fn a_bare_number_string_takes_the_default_unit() {
    let text = format!(
        "[units]\nlength = \"in\"\n{}",
        base_with("length = \"0.1 mm\"", "length = \"0.005\"")
    );
    let p = Problem::from_toml_str(&text, "test.toml").unwrap();
    let a1 = p.source_index("a1").unwrap();
    assert_eq!(p.tolerances()[a1], Some(0.005 * 0.0254));
}

#[test]
fn wrong_dimension() {
    let text = base_with("alpha = 0", "alpha = \"3 mm\"");
    assert_error(
        &text,
        "alpha = \"3 mm\"",
        "chain.links[0].alpha",
        &["expected an angle such as \"0.005 deg\", found \"3 mm\""],
    );
    let e = input_error(&text);
    let col = text
        .lines()
        .nth(e.line().unwrap() - 1)
        .unwrap()
        .find('"')
        .unwrap()
        + 1;
    assert_eq!(e.column(), Some(col), "the column points at the value");
}

#[test]
fn non_positive_and_nan_tolerances() {
    let text = base_with("length = \"0.1 mm\"", "length = \"-0.1 mm\"");
    assert_error(
        &text,
        "-0.1 mm",
        "tolerances.length",
        &["expected a positive length tolerance", "\"exact\""],
    );
    let text = base_with("angle = \"0.01 deg\"", "angle = 0");
    assert_error(
        &text,
        "angle = 0",
        "tolerances.angle",
        &["expected a positive angle tolerance", "found 0"],
    );
    let text = base_with("joint_resolution = \"0.005 deg\"", "joint_resolution = nan");
    assert_error(
        &text,
        "joint_resolution = nan",
        "tolerances.joint_resolution",
        &["not finite"],
    );
    let text = base_with("length = \"0.1 mm\"", "length = \"inf mm\"");
    assert_error(&text, "inf mm", "tolerances.length", &["not finite"]);
}

#[test]
fn pose_with_the_wrong_number_of_joints() {
    let text = format!("{BASE}[poses]\nlist = [[0, 0], [0, 0, 0]]\n");
    assert_error(
        &text,
        "list =",
        "poses.list[1]",
        &["expected 2 joint values", "found 3"],
    );
    let text = format!("{BASE}[poses.named]\nhome = [0]\n");
    assert_error(
        &text,
        "home",
        "poses.named.home",
        &["expected 2 joint values", "found 1"],
    );
}

#[test]
fn unknown_source_names() {
    let text = format!("{BASE}[tolerances.parameters]\na9 = \"0.05 mm\"\n");
    assert_error(
        &text,
        "a9",
        "tolerances.parameters.a9",
        &["unknown source \"a9\"", "a1", "q2"],
    );
    let alloc = "[allocation]\ntarget = \"1 mm\"\n";
    let bounds = "[allocation.bounds]\nlength = [\"0.01 mm\", \"1 mm\"]\nangle = [\"0.001 deg\", \"0.1 deg\"]\n";
    let cost = "[allocation.cost]\nlength = { model = \"reciprocal\", b = 1 }\nangle = { model = \"reciprocal\", b = 1 }\n";
    let text = format!("{BASE}{alloc}fixed = [\"theta7\"]\n{bounds}{cost}");
    assert_error(
        &text,
        "theta7",
        "allocation.fixed[0]",
        &["unknown source \"theta7\""],
    );
    let text = format!(
        "{BASE}{alloc}{bounds}[allocation.bounds.parameters]\nd9 = [\"0.01 mm\", \"1 mm\"]\n{cost}"
    );
    assert_error(
        &text,
        "d9",
        "allocation.bounds.parameters.d9",
        &["unknown source \"d9\""],
    );
    let text = format!(
        "{BASE}{alloc}{bounds}{cost}[allocation.cost.parameters]\nqq = {{ model = \"reciprocal\", b = 1 }}\n"
    );
    assert_error(
        &text,
        "qq",
        "allocation.cost.parameters.qq",
        &["unknown source \"qq\""],
    );
    // The same file without the bad names is valid.
    assert!(Problem::from_toml_str(&format!("{BASE}{alloc}{bounds}{cost}"), "test.toml").is_ok());
}

/// A bad value of a listed pose is placed at its own line and column, however the pose is
/// written: on one line, across lines with comments, in a named pose.
#[test]
fn bad_pose_values_are_placed_exactly() {
    let cases = [
        (
            "list = [[0, 0], [\"10 deg\", \"3 mm\"]]",
            "\"3 mm\"",
            "poses.list[1][1]",
        ),
        (
            "list = [\n  [0, 0],\n  [ # second\n    '5 deg', # first\n      \"x deg\" ],\n]",
            "\"x deg\"",
            "poses.list[1][1]",
        ),
        ("list = [[\"95 deg\", 0]]", "\"95 deg\"", "poses.list[0][0]"),
        (
            "named.home = [0, \"1e9 deg\"]",
            "\"1e9 deg\"",
            "poses.named.home[1]",
        ),
    ];
    for (poses, value, key) in cases {
        let text = format!("{BASE}[poses]\n{poses}\n");
        let e = input_error(&text);
        let line = line_of(&text, value);
        let column = 1 + text.lines().nth(line - 1).unwrap().find(value).unwrap();
        assert_eq!(
            (e.line(), e.column(), e.key.as_deref()),
            (Some(line), Some(column), Some(key)),
            "{poses}: {e}"
        );
    }
}

#[test]
fn joint_value_outside_its_limits() {
    let text = format!("{BASE}[poses]\nlist = [[\"120 deg\", 0]]\n");
    assert_error(
        &text,
        "120 deg",
        "poses.list[0][0]",
        &["joint 1 within its limits [-90 deg, 90 deg]", "\"120 deg\""],
    );
    // The default zero pose must be within the limits too.
    let text = with_limits("[\"10 deg\", \"90 deg\"]");
    assert_error(&text, "limits", "chain.links[0].limits", &["default pose"]);
}

#[test]
fn limits_with_min_not_below_max() {
    let text = with_limits("[\"90 deg\", \"90 deg\"]");
    assert_error(
        &text,
        "limits",
        "chain.links[0].limits",
        &["min < max", "[90 deg, 90 deg]"],
    );
}

#[test]
fn random_poses_need_prismatic_limits() {
    let text = base_with(
        "theta = 0\n[tolerances]",
        "theta = 0\njoint = \"prismatic\"\n[tolerances]",
    ) + "joint_resolution_linear = \"0.01 mm\"\n[poses.random]\ncount = 10\n";
    assert_error(
        &text,
        "[poses.random]",
        "poses.random",
        &["joint 2 is prismatic", "chain.links[1].limits"],
    );
    // A prismatic joint also needs a linear joint resolution.
    let text = base_with(
        "theta = 0\n[tolerances]",
        "theta = 0\njoint = \"prismatic\"\n[tolerances]",
    );
    assert_error(
        &text,
        "[tolerances]",
        "tolerances.joint_resolution_linear",
        &["missing key"],
    );
}

#[test]
fn random_pose_count_of_zero() {
    let text = format!("{BASE}[poses.random]\ncount = 0\nseed = 3\n");
    assert_error(
        &text,
        "count = 0",
        "poses.random.count",
        &["expected a count from 1", "found 0"],
    );
}

/// A million random poses of a 40-link chain would be 320 MB of joint values.
#[test]
fn random_poses_of_a_long_chain() {
    let link = "[[chain.links]]\nalpha = 0\na = \"10 mm\"\nd = 0\ntheta = 0\n";
    let text = format!(
        "[chain]\nconvention = \"standard\"\n{}[tolerances]\nlength = \"0.1 mm\"\nangle = \"0.01 deg\"\njoint_resolution = \"0.005 deg\"\n[poses.random]\ncount = 1000000\n",
        link.repeat(40)
    );
    assert_error(
        &text,
        "count = ",
        "poses.random.count",
        &[
            "expected at most 20000000 random joint values",
            "1000000 × 40 = 40000000",
        ],
    );
}

#[test]
fn random_poses_are_reproducible_and_within_limits() {
    let text = format!("{BASE}[poses.random]\ncount = 50\nseed = 42\n");
    let a = Problem::from_toml_str(&text, "test.toml").unwrap();
    let b = Problem::from_toml_str(&text, "test.toml").unwrap();
    let poses = |p: &Problem| match p.model() {
        tolalloc::problem::Model::Chain { poses, .. } => poses.clone(),
        _ => panic!(),
    };
    assert_eq!(poses(&a), poses(&b));
    assert_eq!(poses(&a).len(), 50);
    assert_eq!(poses(&a).name(49), "random 50");
    let set = poses(&a);
    for i in 0..set.len() {
        let q = set.q(i);
        assert!(q[0].abs() <= std::f64::consts::FRAC_PI_2);
        assert!(q[1].abs() <= std::f64::consts::PI);
    }
    let other =
        Problem::from_toml_str(&text.replace("seed = 42", "seed = 43"), "test.toml").unwrap();
    assert_ne!(poses(&a), poses(&other));
}

#[test]
fn allocation_target_must_be_positive() {
    let text = format!("{BASE}[allocation]\ntarget = \"0 mm\"\n");
    assert_error(
        &text,
        "target = ",
        "allocation.target",
        &["expected a positive length", "found \"0 mm\""],
    );
    let text = format!("{BASE}[allocation]\ntarget = \"-1 mm\"\n");
    assert_error(
        &text,
        "target = ",
        "allocation.target",
        &["expected a positive length"],
    );
}

#[test]
fn free_sources_need_bounds_and_costs() {
    let alloc =
        "[allocation]\ntarget = \"1 mm\"\n[allocation.bounds]\nlength = [\"0.01 mm\", \"1 mm\"]\n";
    let text = format!("{BASE}{alloc}");
    assert_error(
        &text,
        "[allocation.bounds]",
        "allocation.bounds.angle",
        &["missing key `angle`", "alpha1"],
    );
    let text = format!("{BASE}{alloc}angle = [\"0.1 deg\", \"0.01 deg\"]\n");
    assert_error(
        &text,
        "angle = [",
        "allocation.bounds.angle",
        &["t_min < t_max"],
    );
    let text = format!(
        "{BASE}{alloc}angle = [\"0.01 deg\", \"0.1 deg\"]\n[allocation.cost]\nlength = {{ model = \"reciprocal\", b = -1 }}\n"
    );
    assert_error(
        &text,
        "b = -1",
        "allocation.cost.length.b",
        &["expected a positive number"],
    );
    let text = allocation_with("");
    assert_error(
        &text,
        "[allocation]",
        "allocation.bounds",
        &["missing section [allocation.bounds]"],
    );
}

/// The cost model of source `name` of `p`, which must be free.
fn cost_model(p: &Problem, name: &str) -> tolalloc::cost::CostModel {
    p.sources()[p.source_index(name).unwrap()]
        .allocation()
        .unwrap()
        .cost
}

/// Whether source `name` of `p` is free.
fn is_free(p: &Problem, name: &str) -> bool {
    p.sources()[p.source_index(name).unwrap()].is_free()
}

#[test]
fn cost_coefficients_are_converted_to_si() {
    use tolalloc::cost::CostModel;
    let (puma, ur5, stackup) = (
        load("puma560_alloc.toml"),
        load("ur5_alloc.toml"),
        load("stackup.toml"),
    );
    // B = 0.0508 cost·mm is 0.0508e-3 cost·m; the cost of t = 0.127 mm is the same either way.
    assert_eq!(
        cost_model(&puma, "a2"),
        CostModel::Reciprocal {
            a: 1.0,
            b: 0.0508e-3
        }
    );
    // Exponential: M = 8 /mm is 8000 /m; cost at 0.1 mm = 0.5 + 10 e^-0.8.
    assert_eq!(
        cost_model(&ur5, "a2"),
        CostModel::Exponential {
            a: 0.5,
            b: 10.0,
            m: 8000.0
        }
    );
    // Michael–Siddall with t in mm: A t^-k e^(-B t); the SI model gives the same cost.
    let t_mm: f64 = 0.01;
    let spacer = 0.2 * t_mm.powf(-0.5) * (-2.0 * t_mm).exp();
    for (p, source, t, cost, within) in [
        (&puma, "a2", 0.127e-3, 1.4, 1e-12),
        (&puma, "alpha1", 0.005f64.to_radians(), 1.4, 1e-12),
        (&ur5, "alpha4", 0.01f64.to_radians(), 1.5, 1e-9),
        (&stackup, "spacer", t_mm * 1e-3, spacer, 1e-12),
    ] {
        let got = cost_model(p, source).cost(t);
        assert!((got - cost).abs() < within, "{source}: {got} vs {cost}");
    }
    // Joint resolutions are fixed (free_joint_resolution = false), theta offsets exact.
    assert!(!is_free(&puma, "q1"));
    assert!(!is_free(&puma, "theta1"));
    assert!(is_free(&puma, "tool_z"));
    assert!(!is_free(&stackup, "bearing"));
}

#[test]
fn linear_problems() {
    let p = load("stackup.toml");
    let tolalloc::problem::Model::Linear { cases } = p.model() else {
        panic!()
    };
    assert_eq!(cases.len(), 2);
    // "-40 mm/rad" is -0.04 m per radian; bare 1 for a length is 1 m/m.
    assert_eq!(cases[0].rows[(0, 0)], 1.0);
    assert!((cases[0].rows[(0, 4)] + 0.04).abs() < 1e-15);
    assert_eq!(
        p.sources()[4].source().group,
        tolalloc::error_model::Group::Parameter
    );
    assert_eq!(
        p.sources()[4].dimension(),
        tolalloc::units::Dimension::Angle
    );

    assert_error(
        &linear_with(X, "[[1, 2]]"),
        "rows",
        "linear.cases[0].rows[0]",
        &["expected 1 sensitivities", "found 2"],
    );
    assert_error(
        &linear_with(X, "[[\"1 mm/deg\"]]"),
        "rows",
        "linear.cases[0].rows[0][0]",
        &["sensitivity to x", "deg is an angle unit"],
    );
    let both = format!("{BASE}{}", linear_with(X, "[[1]]"));
    assert_error(&both, "[linear]", "linear", &["not both"]);
}

#[test]
fn analysis_settings() {
    let text = format!("{BASE}[analysis]\nmeasure = \"rss\"\ndistribution = \"normal\"\n");
    let p = Problem::from_toml_str(&text, "test.toml").unwrap();
    assert_eq!(
        p.analysis().distribution,
        tolalloc::measures::Distribution::Normal { k: 3.0 }
    );
    assert_eq!(p.analysis().measure, tolalloc::measures::Measure::Rss);
    let text = format!("{BASE}[analysis]\nk = 2\n");
    assert_error(&text, "k = 2", "analysis.k", &["normal"]);
    let text = format!("{BASE}[analysis]\nmeasure = \"best\"\n");
    assert_error(&text, "best", "analysis.measure", &["`worst-case`"]);
}

#[test]
fn tolerance_classes_and_overrides() {
    let text = format!(
        "{BASE}joint_offset = \"0.02 deg\"\n[tolerances.parameters]\na2 = \"exact\"\nq1 = \"10 arcsec\"\n"
    );
    let p = Problem::from_toml_str(&text, "test.toml").unwrap();
    let t = |n: &str| p.tolerances()[p.source_index(n).unwrap()];
    assert_eq!(t("a1"), Some(1e-4));
    assert_eq!(t("a2"), None);
    assert_eq!(t("theta1"), Some(0.02f64.to_radians()));
    assert!((t("q1").unwrap() - (10.0f64 / 3600.0).to_radians()).abs() < 1e-18);
    // No tool offset in the file: the tool point is the flange, so tool sources are exact.
    assert_eq!(t("tool_x"), None);
    let with_tool = text.replace(
        "convention = \"standard\"",
        "convention = \"standard\"\ntool = { xyz = [0, 0, 100] }",
    );
    let p = Problem::from_toml_str(&with_tool, "test.toml").unwrap();
    assert_eq!(
        p.tolerances()[p.source_index("tool_z").unwrap()],
        Some(1e-4)
    );
}

/// The input error of the tolerance document `json` (as `alloc.json`) applied to `p`.
fn json_error(p: &Problem, json: &str) -> tolalloc::InputError {
    match p.with_tolerances_json(json, "alloc.json", tolalloc::problem::Provenance::Solved) {
        Err(Error::Input(e)) => e,
        other => panic!("{other:?}"),
    }
}

#[test]
fn apply_tolerances_from_json() {
    use tolalloc::problem::Provenance;
    let p = Problem::from_toml_str(BASE, "test.toml").unwrap();
    let json = r#"{"status": "solved", "tolerances": [
        {"name": "a1", "value": 20, "unit": "um", "cost": 3.0},
        {"name": "alpha2", "value": 0.002},
        {"name": "theta1", "value": null}
    ]}"#;
    let p = p
        .with_tolerances_json(json, "alloc.json", Provenance::Solved)
        .unwrap();
    let t = |p: &Problem, n: &str| p.tolerances()[p.source_index(n).unwrap()];
    assert!((t(&p, "a1").unwrap() - 20e-6).abs() < 1e-20);
    assert!((t(&p, "alpha2").unwrap() - 0.002f64.to_radians()).abs() < 1e-18);
    assert_eq!(t(&p, "theta1"), None);

    let bad = json_error(
        &p,
        r#"{"tolerances": [{"name": "a1", "value": 1}, {"name": "a9", "value": 1}]}"#,
    );
    assert_eq!(bad.key.as_deref(), Some("tolerances[1].name"));
    assert!(
        bad.to_string()
            .starts_with("alloc.json: tolerances[1].name: unknown source \"a9\""),
        "{bad}"
    );
    let bad = json_error(
        &p,
        r#"{"tolerances": [{"name": "a1", "value": 1, "unit": "deg"}]}"#,
    );
    assert_eq!(bad.key.as_deref(), Some("tolerances[0].unit"));
    let bad = json_error(
        &p,
        "{\"tolerances\": [\n  {\"name\": \"a1\", \"value\": \"big\"}\n]}",
    );
    assert_eq!(bad.line(), Some(2), "{bad}");
    assert_eq!(bad.key.as_deref(), Some("tolerances[0].value"));
    let bad = json_error(&p, "{\"tolerances\": [}");
    assert_eq!(bad.line(), Some(1));
}

#[test]
fn io_errors_name_the_path() {
    let e = Problem::from_path("problems/no_such_file.toml").unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("no_such_file.toml"));
}

/// Every prefix of every bundled file, and the files with single characters changed, is a
/// problem or an error: never a panic.
#[test]
fn no_input_panics() {
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let cuts: Vec<usize> = (0..=text.len())
            .filter(|&i| text.is_char_boundary(i))
            .step_by(11)
            .collect();
        // Named beside the bundled files, so that a URDF problem finds its URDF file.
        let (cut, edit) = (
            path.with_file_name("cut.toml").display().to_string(),
            path.with_file_name("edit.toml").display().to_string(),
        );
        for &i in &cuts {
            let _ = Problem::from_toml_str(&text[..i], &cut);
            for c in ["0", "-", "\"", "]", "\n", "x"] {
                let mut s = text[..i].to_string();
                s.push_str(c);
                s.push_str(text[i..].get(1..).unwrap_or(""));
                let _ = Problem::from_toml_str(&s, &edit);
            }
        }
    }
}

#[test]
fn named_poses_keep_file_order_and_follow_the_list() {
    let text = format!(
        "{BASE}[poses]\nlist = [[\"10 deg\", 0]]\n[poses.named]\nzz = [0, 0]\naa = [0, \"0.5 rad\"]\n"
    );
    let p = Problem::from_toml_str(&text, "test.toml").unwrap();
    let tolalloc::problem::Model::Chain { poses, .. } = p.model() else {
        panic!()
    };
    let names: Vec<String> = (0..poses.len()).map(|i| poses.name(i)).collect();
    assert_eq!(names, ["pose 1", "zz", "aa"]);
    assert_eq!(poses.q(2)[1], 0.5);
    let names: Vec<String> = match load("puma560_standard.toml").model() {
        tolalloc::problem::Model::Chain { poses, .. } => (0..3).map(|i| poses.name(i)).collect(),
        _ => panic!(),
    };
    assert_eq!(names, ["qz", "qr", "qs"]);
}

/// serde's `[T; N]` stopped reading after N elements and toml did not check the rest, so longer
/// lists lost their extra elements without a word.
#[test]
fn fixed_length_lists_longer_than_their_length() {
    for (text, needle, key, says) in [
        (
            with_limits("[-90, 90, \"banana\", true]"),
            "banana",
            "chain.links[0].limits",
            "expected a list of 2 values [min, max], found 4 values",
        ),
        (
            chain_with("tool = { xyz = [0, 0, 100, 5000] }"),
            "5000",
            "chain.tool.xyz",
            "expected a list of 3 values [x, y, z], found 4 values",
        ),
        (
            chain_with("tool = { rpy = [0, 0, 0, 0, 0] }"),
            "rpy",
            "chain.tool.rpy",
            "expected a list of 3 values [roll, pitch, yaw], found 5 values",
        ),
        (
            chain_with("base = { xyz = [0, 0, 0, 0] }"),
            "base =",
            "chain.base.xyz",
            "found 4 values",
        ),
        (
            allocation_with("[allocation.bounds]\nlength = [\"0.01 mm\", \"1 mm\", \"5 mm\"]\n"),
            "5 mm",
            "allocation.bounds.length",
            "expected a list of 2 values [t_min, t_max], found 3 values",
        ),
    ] {
        assert_error(&text, needle, key, &[says]);
    }
}

/// The short lists were errors already; they read like the long ones.
#[test]
fn fixed_length_lists_shorter_than_their_length() {
    for (text, needle, key, says) in [
        (
            with_limits("[-90]"),
            "limits",
            "chain.links[0].limits",
            "expected a list of 2 values [min, max], found 1 value",
        ),
        (
            with_limits("[]"),
            "limits",
            "chain.links[0].limits",
            "found 0 values",
        ),
        (
            chain_with("tool = { xyz = [0, 100] }"),
            "tool =",
            "chain.tool.xyz",
            "found 2 values",
        ),
    ] {
        assert_error(&text, needle, key, &[says]);
    }
}

/// `from_path` read the file with `read_to_string`, whose error has no position.
#[test]
fn invalid_utf8_is_located_at_its_first_bad_byte() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("latin1.toml");
    // "µm" in Latin-1: 0xB5 alone is not UTF-8. Line 3, after `a = "5` (6 characters).
    let mut bytes = b"[chain]\nconvention = \"standard\"\na = \"5".to_vec();
    bytes.extend([0xB5, b'm', b'"', b'\n']);
    std::fs::write(&path, &bytes).unwrap();
    let e = match Problem::from_path(&path) {
        Err(Error::Input(e)) => e,
        other => panic!("{other:?}"),
    };
    assert_eq!((e.line(), e.column()), (Some(3), Some(7)), "{e}");
    assert_eq!(e.key.as_deref(), Some("chain.a"), "{e}");
    assert!(e.message.contains("invalid UTF-8 (byte 0xB5)"), "{e}");
    assert!(
        e.to_string().starts_with(&path.display().to_string()),
        "{e}"
    );
}

/// serde_json reports an empty document at column 0, and its type errors in Rust's words.
#[test]
fn json_tolerance_file_errors_are_one_based_and_in_words() {
    let p = Problem::from_toml_str(BASE, "test.toml").unwrap();
    for empty in ["", "  \n\n"] {
        let bad = json_error(&p, empty);
        assert_eq!((bad.line(), bad.column()), (Some(1), Some(1)), "{bad}");
        assert_eq!(
            bad.message,
            "empty file: expected a JSON document with a `tolerances` list"
        );
    }
    // Cut off after a newline: serde_json's column is 0 there.
    let bad = json_error(&p, "{\"tolerances\": [\n");
    assert_eq!((bad.line(), bad.column()), (Some(2), Some(1)), "{bad}");
    let bad = json_error(&p, "[1, 2]");
    assert_eq!(
        bad.message, "expected a JSON object with a `tolerances` list, found an array",
        "{bad}"
    );
    let bad = json_error(&p, "{\"status\": \"solved\"}");
    assert_eq!(bad.key.as_deref(), Some("tolerances"), "{bad}");
    assert_eq!(bad.message, "missing required key `tolerances`", "{bad}");
    let bad = json_error(&p, "{\"tolerances\": [{\"name\": \"a1\", \"value\": {}}]}");
    assert_eq!(bad.key.as_deref(), Some("tolerances[0].value"), "{bad}");
    assert_eq!(bad.message, "expected a number, found an object", "{bad}");
    let bad = json_error(&p, "{\"tolerances\": [[\"a1\", 0.1]]}");
    assert!(
        bad.message.starts_with("expected an object such as"),
        "{bad}"
    );
}

/// A derived struct also read a list of its fields in order, dropping elements past the last:
/// `tool = [[0, 0, 100], [0, 0, 0], "junk"]` was a tool offset.
#[test]
fn tables_written_as_lists() {
    let text = chain_with("tool = [[0, 0, 100], [0, 0, 0], \"junk\"]");
    assert_error(
        &text,
        "junk",
        "chain.tool",
        &["expected a table such as { xyz = [0, 0, 100], rpy = [0, 0, 0] }, found a list"],
    );
    assert_error(
        &linear_with(r#"["x", "length", "0.1 mm", "junk"]"#, "[[1]]"),
        "junk",
        "linear.parameters[0]",
        &["expected a parameter such as { name = ", "found a list"],
    );
}

/// A keyword is a string; toml's enum support also took a table and answered in serde's words
/// ("wanted string or table").
#[test]
fn keywords_are_strings() {
    let text = base_with("\"standard\"", "5");
    assert_error(
        &text,
        "convention = 5",
        "chain.convention",
        &["expected `modified` or `standard`, found integer `5`"],
    );
    let text = base_with("\"standard\"", "{ standard = {} }");
    assert_error(
        &text,
        "convention =",
        "chain.convention",
        &["expected `modified` or `standard`, found a table"],
    );
    let text = format!("{BASE}[analysis]\nmeasure = [\"rss\"]\n");
    assert_error(
        &text,
        "measure",
        "analysis.measure",
        &["expected `paper`, `worst-case` or `rss`, found a list"],
    );
}

/// Finite numbers whose results are not: a 1e300 mm link squares to infinity.
#[test]
fn geometry_beyond_what_floating_point_computes() {
    let text = base_with("a = \"500 mm\"", "a = \"1e300 mm\"");
    assert_error(
        &text,
        "1e300",
        "chain.links[0].a",
        &[
            "expected a length of at most 1e6 m in magnitude",
            "\"1e300 mm\"",
        ],
    );
    // The limits are 1e6 m and 1e6 rad (src/problem/limits.rs); just inside is fine.
    let ok = base_with("a = \"500 mm\"", "a = \"-1e6 m\"");
    assert!(Problem::from_toml_str(&ok, "test.toml").is_ok());
    let text = base_with("theta = 0\nlimits", "theta = \"2e6 rad\"\nlimits");
    assert_error(
        &text,
        "2e6 rad",
        "chain.links[0].theta",
        &["at most 1e6 rad in magnitude"],
    );
    let text = with_limits("[\"-1e307 rad\", \"1e307 rad\"]");
    assert_error(&text, "limits", "chain.links[0].limits[0]", &["1e6 rad"]);
    let text = chain_with("tool = { xyz = [0, 0, 1e300] }");
    assert_error(&text, "tool", "chain.tool.xyz[2]", &["1e6 m"]);
    let text = format!("{BASE}[poses]\nlist = [[0, 1e300]]\n");
    assert_error(&text, "list", "poses.list[0][1]", &["1e6 rad"]);
}

#[test]
fn tolerances_beyond_what_floating_point_computes() {
    let text = base_with("length = \"0.1 mm\"", "length = \"1e300 mm\"");
    assert_error(
        &text,
        "1e300",
        "tolerances.length",
        &[
            "expected a length tolerance from 1e-12 m to 1e6 m",
            "\"exact\"",
        ],
    );
    let text = base_with("length = \"0.1 mm\"", "length = \"1e-20 mm\"");
    assert_error(&text, "1e-20", "tolerances.length", &["1e-12 m to 1e6 m"]);
    let text = base_with(
        "joint_resolution = \"0.005 deg\"",
        "joint_resolution = \"0.001e300\"",
    );
    assert_error(
        &text,
        "0.001e300",
        "tolerances.joint_resolution",
        &["expected an angle tolerance from 1e-15 rad to pi rad"],
    );
    let text = format!("{BASE}[allocation]\ntarget = \"2e9 mm\"\n");
    assert_error(&text, "2e9", "allocation.target", &["1e-12 m to 1e6 m"]);
    let text = allocation_with("[allocation.bounds]\nlength = [\"1e-30 mm\", \"1 mm\"]\n");
    assert_error(
        &text,
        "1e-30",
        "allocation.bounds.length[0]",
        &["1e-12 m to 1e6 m"],
    );
    let text = allocation_with("target_orientation = \"200 deg\"\n");
    assert_error(
        &text,
        "200 deg",
        "allocation.target_orientation",
        &["1e-15 rad to pi rad"],
    );
    // The angle limit is π: 180° itself is allowed.
    let ok = base_with("angle = \"0.01 deg\"", "angle = \"180 deg\"");
    assert!(Problem::from_toml_str(&ok, "test.toml").is_ok());
}

#[test]
fn json_tolerances_beyond_what_floating_point_computes() {
    let p = Problem::from_toml_str(BASE, "test.toml").unwrap();
    let json = r#"{"tolerances": [{"name": "a1", "value": 1e300, "unit": "m"}]}"#;
    let e = json_error(&p, json);
    assert_eq!(e.key.as_deref(), Some("tolerances[0].value"), "{e}");
    assert!(e.message.contains("from 1e-12 m to 1e6 m"), "{e}");
    assert!(e.message.contains("1e300 m"), "{e}");
}

#[test]
fn sensitivities_and_coverage_beyond_what_floating_point_computes() {
    assert_error(
        &linear_with(X, "[[1e300]]"),
        "rows",
        "linear.cases[0].rows[0][0]",
        &["sensitivity to x of at most 1e6 m/m in magnitude"],
    );
    let text = format!("{BASE}[analysis]\ndistribution = \"normal\"\nk = 1e-300\n");
    assert_error(
        &text,
        "k = ",
        "analysis.k",
        &["from 1e-3 to 1e3", "found 1e-300"],
    );
}

/// A valid allocation on `BASE`, with `length_cost` as the length classes' cost model.
fn with_length_cost(length_cost: &str, bounds: &str) -> String {
    allocation_with(&format!(
        "[allocation.bounds]\nlength = {bounds}\nangle = [\"0.001 deg\", \"0.1 deg\"]\n[allocation.cost]\nlength = {length_cost}\nangle = {{ model = \"reciprocal\", b = 1 }}\n"
    ))
}

#[test]
fn cost_models_beyond_what_floating_point_computes() {
    let b = "[\"0.01 mm\", \"1 mm\"]";
    let ok = with_length_cost("{ model = \"reciprocal-power\", b = 1, k = 20 }", b);
    assert!(Problem::from_toml_str(&ok, "test.toml").is_ok());
    // The exponent's limit is 100 (src/problem/limits.rs).
    let text = with_length_cost("{ model = \"reciprocal-power\", b = 1, k = 400 }", b);
    assert_error(
        &text,
        "k = 400",
        "allocation.cost.length.k",
        &["expected an exponent k from 0.01 to 100", "found 400"],
    );
    // Found by fuzzing: the power cone of A + B/tᵏ has α = 1/(1 + k), exactly 1 for this k, and
    // the solver refused the program.
    let text = with_length_cost("{ model = \"reciprocal-power\", b = 1, k = 1.265e-320 }", b);
    assert_error(
        &text,
        "k = 1.265e-320",
        "allocation.cost.length.k",
        &[
            "expected an exponent k from 0.01 to 100",
            "found 1.265e-320",
        ],
    );
    // 1 × (4.8e-6 rad)^100 is far below the smallest float: B·unitᵏ underflows.
    let text = allocation_with(&format!(
        "[allocation.bounds]\nlength = {b}\nangle = [\"1 arcsec\", \"100 arcsec\"]\n[allocation.cost]\nlength = {{ model = \"reciprocal\", b = 1 }}\nangle = {{ model = \"reciprocal-power\", b = 1, k = 100, unit = \"arcsec\" }}\n"
    ));
    assert_error(
        &text,
        "unit = \"arcsec\"",
        "allocation.cost.angle.b",
        &["b = 1 for t in arcsec", "underflows"],
    );
    let text = with_length_cost(
        "{ model = \"michael-siddall\", a = 1, k = 100, unit = \"um\" }",
        b,
    );
    assert_error(
        &text,
        "michael-siddall",
        "allocation.cost.length.a",
        &["michael-siddall model's a = 1 for t in um", "underflows"],
    );
    let text = with_length_cost(
        "{ model = \"exponential\", b = 1, m = 1e306, unit = \"um\" }",
        b,
    );
    assert_error(
        &text,
        "exponential",
        "allocation.cost.length.m",
        &["overflows"],
    );
    // Finite coefficients whose cost is not: 1 / (1e-5 m)^100 is infinite at t_min.
    let text = with_length_cost(
        "{ model = \"reciprocal-power\", b = 1, k = 100, unit = \"m\" }",
        b,
    );
    assert_error(
        &text,
        "reciprocal-power",
        "allocation.cost.length",
        &[
            "cost of a1 is inf at its lower bound t_min 0.01 mm",
            "up to 1e100",
        ],
    );
    // e^(-1e4 × 1 mm/mm) is 0 at t_max: no cost left to trade.
    let text = with_length_cost(
        "{ model = \"exponential\", b = 1, m = 1e4, unit = \"mm\" }",
        b,
    );
    assert_error(
        &text,
        "exponential",
        "allocation.cost.length",
        &["cost of a1 is 0 at its upper bound t_max 1 mm"],
    );
    // The given tolerance (0.1 mm) is outside the bounds; its cost counts too.
    let text = with_length_cost(
        "{ model = \"exponential\", b = 1, m = 1e4, unit = \"mm\" }",
        "[\"0.001 mm\", \"0.01 mm\"]",
    );
    assert_error(
        &text,
        "exponential",
        "allocation.cost.length",
        &["is 0 at its given tolerance 0.1 mm"],
    );
    // Finite, but a marginal cost (about k · cost / t) would overflow: costs are at most 1e100.
    let text = with_length_cost("{ model = \"reciprocal\", a = 1e300, b = 1 }", b);
    assert_error(
        &text,
        "a = 1e300",
        "allocation.cost.length",
        &["cost of a1 is 1e300 at its lower bound", "up to 1e100"],
    );
    let ok = with_length_cost("{ model = \"reciprocal\", a = 1e99, b = 1 }", b);
    assert!(Problem::from_toml_str(&ok, "test.toml").is_ok());
}

/// `BASE` (joint 1 within ±90°, joint 2 without limits) with `section` appended.
fn workspace_with(section: &str) -> String {
    format!("{BASE}{section}")
}

#[test]
fn workspace_regions() {
    // Valid: a joint box within the limits, and a task region with a configuration.
    for ok in [
        "[workspace]\njoints = { q1 = [\"-10 deg\", \"10 deg\"] }\n",
        "[workspace.task]\nshape = \"sphere\"\ncentre = [\"500 mm\", 0, 0]\nradius = \"100 mm\"\n",
        "[workspace.task]\nshape = \"box\"\nmin = [0, 0, 0]\nmax = [\"100 mm\", \"100 mm\", 0]\n\
         configuration = { signs = { q2 = \"+\" } }\n",
    ] {
        let text = workspace_with(ok);
        assert!(Problem::from_toml_str(&text, "test.toml").is_ok(), "{text}");
    }
    // (section, needle for the line, key, words of the message)
    let cases: [(&str, &str, &str, &[&str]); 12] = [
        (
            "[workspace]\njoints = { q3 = [0, 1] }\n",
            "q3",
            "workspace.joints.q3",
            &["unknown joint \"q3\"", "q1 to q2"],
        ),
        (
            "[workspace]\njoints = { q1 = [\"-100 deg\", \"10 deg\"] }\n",
            "q1 =",
            "workspace.joints.q1",
            &["within joint q1's limits"],
        ),
        (
            "[workspace]\njoints = { q1 = [\"10 deg\", \"-10 deg\"] }\n",
            "q1 =",
            "workspace.joints.q1",
            &["min ≤ max"],
        ),
        (
            "[workspace]\ntolerance = 0.5\n",
            "tolerance = 0.5",
            "workspace.tolerance",
            &["from 0 to 0.1", "0.5"],
        ),
        (
            "[workspace]\nrounds = 3\n",
            "rounds",
            "workspace.rounds",
            &["unknown key `rounds`"],
        ),
        (
            "[workspace]\njoints = { q1 = [0, 1] }\n[workspace.task]\nshape = \"sphere\"\n\
             centre = [0, 0, 0]\nradius = 1\n",
            "[workspace.task]",
            "workspace.task",
            &["not both"],
        ),
        (
            "[workspace.task]\nshape = \"cube\"\n",
            "cube",
            "workspace.task.shape",
            &["cube"],
        ),
        (
            "[workspace.task]\nshape = \"box\"\nmin = [0, 0, 0]\n",
            "[workspace.task]",
            "workspace.task",
            &["a box needs `max`"],
        ),
        (
            "[workspace.task]\nshape = \"box\"\nmin = [0, 0, 1]\nmax = [1, 1, 0]\n",
            "max =",
            "workspace.task.max",
            &["min ≤ max on every axis"],
        ),
        (
            "[workspace.task]\nshape = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n\
             orientation = \"cone\"\ndirection = [0, 0, 1]\nhalf_angle = \"200 deg\"\n",
            "half_angle",
            "workspace.task.half_angle",
            &["from 0 to 180 deg"],
        ),
        (
            "[workspace.task]\nshape = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n\
             orientation = \"cone\"\ndirection = [0, 0, 0]\nhalf_angle = \"10 deg\"\n",
            "direction",
            "workspace.task.direction",
            &["not all zero"],
        ),
        (
            "[workspace.task]\nshape = \"sphere\"\ncentre = [0, 0, 0]\nradius = 1\n\
             [workspace.certify]\ngap = 0.01\n",
            "[workspace.certify]",
            "workspace.certify",
            &["joint-space boxes only"],
        ),
    ];
    for (section, needle, key, words) in cases {
        assert_error(&workspace_with(section), needle, key, words);
    }
}
