use super::*;
use crate::kinematics::convert::frames_to_dh;
use crate::kinematics::frames::testing::chain_and_pose;
use crate::kinematics::frames::{self, FrameChain, Motion};
use crate::kinematics::{Chain, Convention, Frame, Link, fk};
use approx::assert_relative_eq;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::{FRAC_PI_2, PI};

fn bundled(name: &str) -> String {
    format!("{}/problems/urdf/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn random_poses(limits: &[Option<(f64, f64)>], count: usize) -> Vec<Vec<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    (0..count)
        .map(|_| {
            limits
                .iter()
                .map(|l| {
                    let (lo, hi) = l.unwrap_or((-PI, PI));
                    rng.random_range(lo..=hi)
                })
                .collect()
        })
        .collect()
}

fn assert_same_pose(a: &Frame, b: &Frame) {
    assert!(
        (a.p - b.p).norm() < 1e-12 && a.rotation_error(b).norm() < 1e-12,
        "{a:?} vs {b:?}"
    );
}

/// Universal Robots' published UR5e DH table (standard convention; see problems/urdf/ur5e.urdf).
fn ur5e_dh() -> Chain {
    Chain::new(
        Convention::Standard,
        vec![
            Link::revolute(FRAC_PI_2, 0.0, 0.1625, 0.0),
            Link::revolute(0.0, -0.425, 0.0, 0.0),
            Link::revolute(0.0, -0.3922, 0.0, 0.0),
            Link::revolute(FRAC_PI_2, 0.0, 0.1333, 0.0),
            Link::revolute(-FRAC_PI_2, 0.0, 0.0997, 0.0),
            Link::revolute(0.0, 0.0, 0.0996, 0.0),
        ],
    )
}

/// Franka's published Panda table (Craig's convention; see problems/urdf/panda.urdf), without
/// the flange row.
fn panda_dh() -> Chain {
    Chain::new(
        Convention::Modified,
        vec![
            Link::revolute(0.0, 0.0, 0.333, 0.0),
            Link::revolute(-FRAC_PI_2, 0.0, 0.0, 0.0),
            Link::revolute(FRAC_PI_2, 0.0, 0.316, 0.0),
            Link::revolute(FRAC_PI_2, 0.0825, 0.0, 0.0),
            Link::revolute(-FRAC_PI_2, -0.0825, 0.384, 0.0),
            Link::revolute(FRAC_PI_2, 0.0, 0.0, 0.0),
            Link::revolute(FRAC_PI_2, 0.088, 0.0, 0.0),
        ],
    )
}

fn rz_pi() -> Frame {
    Frame::from_xyz_rpy(Vector3::zeros(), Vector3::new(0.0, 0.0, PI))
}

/// The UR5e file laid out as ur_description does agrees with UR's DH table up to the constant
/// half turn about z between base_link and the controller's base (ur_description's
/// base_link-base_link_inertia joint); tool0 is DH frame 6.
#[test]
fn ur5e_matches_the_published_dh_table() {
    let chain = read_urdf(bundled("ur5e.urdf"), "base_link", "tool0").unwrap();
    assert_eq!(chain.dof(), 6);
    assert_eq!(
        chain.joints.len(),
        9,
        "one fixed joint before the arm, two after"
    );
    let names: Vec<_> = chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names[1], "shoulder_pan_joint");
    assert_eq!(chain.limits()[2], Some((-PI, PI)));
    let dh = ur5e_dh();
    for q in random_poses(&chain.limits(), 50) {
        assert_same_pose(&frames::fk(&chain, &q), &(rz_pi() * fk(&dh, &q)));
    }
}

/// Each link of `got` has the DH parameters of the link of `want` beside it, to 1e-12.
fn assert_same_dh_links(got: &Chain, want: &Chain, what: &str) {
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    for (i, (got, want)) in got.links.iter().zip(&want.links).enumerate() {
        assert!(
            close(got.alpha, want.alpha)
                && close(got.a, want.a)
                && close(got.d, want.d)
                && close(got.theta, want.theta),
            "{what} link {}: {got:?} vs {want:?}",
            i + 1
        );
    }
}

/// URDF to standard DH gives UR's table back, the half turn as the base and no tool.
#[test]
fn ur5e_converts_back_to_its_dh_table() {
    let chain = read_urdf(bundled("ur5e.urdf"), "base_link", "tool0").unwrap();
    let back = frames_to_dh(&chain, Convention::Standard).unwrap();
    assert_same_dh_links(&back.chain, &ur5e_dh(), "ur5e");
    assert_relative_eq!(back.chain.base.r, rz_pi().r, epsilon = 1e-12);
    assert_relative_eq!(back.chain.base.p, Vector3::zeros(), epsilon = 1e-12);
    assert_relative_eq!(back.chain.tool.r, Matrix3::identity(), epsilon = 1e-12);
    assert_relative_eq!(back.chain.tool.p, Vector3::zeros(), epsilon = 1e-12);
    assert_eq!(back.joints[5], "wrist_3_joint");
}

/// The Panda file agrees with Franka's DH table and its flange row (d = 0.107 m).
#[test]
fn panda_matches_the_published_dh_table() {
    let chain = read_urdf(bundled("panda.urdf"), "panda_link0", "panda_link8").unwrap();
    assert_eq!(chain.dof(), 7);
    assert_eq!(chain.limits()[3], Some((-3.0718, -0.0698)));
    let mut dh = panda_dh();
    dh.tool = Frame::from_translation(Vector3::new(0.0, 0.0, 0.107));
    for q in random_poses(&chain.limits(), 50) {
        assert_same_pose(&frames::fk(&chain, &q), &fk(&dh, &q));
    }
}

/// To modified DH: up to panda_link7 the table comes back exactly; up to the flange the last
/// frame moves to the tool point, so d₇ takes the flange's 0.107 m.
#[test]
fn panda_converts_back_to_its_dh_table() {
    for (tip, d7) in [("panda_link7", 0.0), ("panda_link8", 0.107)] {
        let chain = read_urdf(bundled("panda.urdf"), "panda_link0", tip).unwrap();
        let back = frames_to_dh(&chain, Convention::Modified).unwrap().chain;
        let mut want = panda_dh();
        want.links[6].d = d7;
        assert_same_dh_links(&back, &want, tip);
        assert_relative_eq!(back.tool.p, Vector3::zeros(), epsilon = 1e-12);
    }
}

fn assert_same_joints(a: &FrameChain, b: &FrameChain) {
    assert_eq!(a.base_link, b.base_link);
    assert_eq!(a.joints.len(), b.joints.len());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert_eq!((&x.name, &x.child, x.limits), (&y.name, &y.child, y.limits));
        assert_eq!(
            x.origin.p, y.origin.p,
            "{}: translations bit for bit",
            x.name
        );
        assert_relative_eq!(x.origin.r, y.origin.r, epsilon = 2e-15);
        match (x.motion, y.motion) {
            (Motion::Revolute(u), Motion::Revolute(v))
            | (Motion::Prismatic(u), Motion::Prismatic(v)) => {
                assert_relative_eq!(u.into_inner(), v.into_inner(), epsilon = 1e-15)
            }
            (Motion::Fixed, Motion::Fixed) => {}
            (m, n) => panic!("{}: {m:?} vs {n:?}", x.name),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Written and read back, a chain is the same: names, motions, axes, limits, origins; a base
    /// or tool transform comes back as a fixed joint at the end, with the same kinematics.
    #[test]
    fn chains_round_trip_through_urdf_text((mut chain, q) in chain_and_pose(), identity in any::<bool>(), limit in -3.0..-0.1f64) {
        for joint in chain.joints.iter_mut().filter(|j| j.motion.is_moving()).step_by(2) {
            joint.limits = Some((limit, -limit / 2.0));
        }
        if identity {
            chain.base = Frame::identity();
            chain.tool = Frame::identity();
        }
        let urdf = to_urdf(&chain, "random <&> robot");
        let back = parse_urdf(&urdf.text, "random.urdf", &urdf.base_link, &urdf.tip_link).unwrap();
        let t = frames::fk(&chain, &q);
        let b = frames::fk(&back, &q);
        prop_assert!((t.p - b.p).norm() < 1e-12 && t.rotation_error(&b).norm() < 1e-12);
        if identity {
            assert_same_joints(&chain, &back);
        } else {
            prop_assert_eq!(back.joints.len(), chain.joints.len() + 2);
            let middle = parse_urdf(&urdf.text, "random.urdf", &chain.base_link, chain.tip_link()).unwrap();
            assert_same_joints(&FrameChain { base: Frame::identity(), tool: Frame::identity(), ..chain.clone() }, &middle);
        }
    }

    /// Damaged files are errors, never panics.
    #[test]
    fn damaged_files_do_not_panic(cut in 0usize..4000, len in 0usize..40, junk in "[<>/\"= a-z0-9.]{0,8}") {
        let text = std::fs::read_to_string(bundled("ur5e.urdf")).unwrap();
        let start = cut.min(text.len());
        let end = (start + len).min(text.len());
        if text.is_char_boundary(start) && text.is_char_boundary(end) {
            let damaged = format!("{}{junk}{}", &text[..start], &text[end..]);
            let _ = parse_urdf(&damaged, "damaged.urdf", "base_link", "tool0");
        }
    }
}

/// A robot with links a to e and the given joints.
fn robot(joints: &str) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"b\"/>\n\
         <link name=\"c\"/>\n<link name=\"d\"/>\n<link name=\"e\"/>\n{joints}\n</robot>\n"
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, body: &str) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>{body}</joint>\n"
    )
}

fn err(text: &str, base: &str, tip: &str) -> UrdfError {
    parse_urdf(text, "t.urdf", base, tip).unwrap_err()
}

/// The error's display names the file, line and element, and says what is wrong.
fn assert_says(e: &UrdfError, parts: &[&str]) {
    let shown = e.to_string();
    assert!(shown.starts_with("t.urdf"), "{shown}");
    for part in parts {
        assert!(shown.contains(part), "{shown:?} lacks {part:?}");
    }
}

#[test]
fn a_good_file_reads_with_fixed_joints_and_limits() {
    let text = robot(&[
        joint("j1", "revolute", "a", "b", "<origin xyz=\"0 0 1\"/><axis xyz=\"0 0 2\"/><limit lower=\"-1\" upper=\"2\" effort=\"1\" velocity=\"1\"/>"),
        joint("f", "fixed", "b", "c", "<origin rpy=\"0 0 1.5\"/><axis xyz=\"0 0 0\"/>"),
        joint("j2", "continuous", "c", "d", "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>"),
        joint("j3", "prismatic", "d", "e", "<axis xyz=\"1 0 0\"/><limit upper=\"0.5\" effort=\"1\" velocity=\"1\"/>"),
    ].concat());
    let chain = parse_urdf(&text, "t.urdf", "a", "e").unwrap();
    assert_eq!(chain.joints.len(), 4);
    assert_eq!(chain.dof(), 3);
    // The axis is normalised; the fixed joint's zero axis is not read; a continuous joint has no
    // limits; an omitted lower limit is 0 in URDF 1.0; the default axis is x.
    assert_eq!(chain.joints[0].motion, Motion::Revolute(Vector3::z_axis()));
    assert_eq!(
        chain.limits(),
        vec![Some((-1.0, 2.0)), None, Some((0.0, 0.5))]
    );
    assert_eq!(chain.joints[2].motion, Motion::Revolute(Vector3::x_axis()));
    assert_eq!(chain.tip_link(), "e");
    // A sub-chain.
    let sub = parse_urdf(&text, "t.urdf", "b", "d").unwrap();
    assert_eq!(
        sub.joints
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>(),
        ["f", "j2"]
    );
}

#[test]
fn urdf_1_2_leaves_an_omitted_limit_unbounded() {
    let text = robot(&joint(
        "j",
        "revolute",
        "a",
        "b",
        "<limit upper=\"1\" effort=\"1\" velocity=\"1\"/>",
    ))
    .replace("<robot name=\"r\">", "<robot name=\"r\" version=\"1.2\">");
    assert_eq!(
        parse_urdf(&text, "t.urdf", "a", "b").unwrap().limits(),
        vec![None]
    );
}

#[test]
fn quat_xyzw_from_urdf_1_1() {
    let (s, c) = (0.25f64.sin(), 0.25f64.cos());
    let quat = format!("<origin quat_xyzw=\"{s} 0 0 {c}\"/>");
    let text = robot(&joint("j", "fixed", "a", "b", &quat));
    let e = err(&text, "a", "b");
    assert!(matches!(*e.kind, UrdfErrorKind::Orientation(_)));
    assert_says(&e, &["joint \"j\"", "quat_xyzw", "1.1"]);
    let text = text.replace("<robot name=\"r\">", "<robot name=\"r\" version=\"1.1\">");
    let chain = parse_urdf(&text, "t.urdf", "a", "b").unwrap();
    // A half-angle of 0.25 about x: a rotation of 0.5 rad about x.
    let want = frames::rotation_from_rpy(&Vector3::new(0.5, 0.0, 0.0));
    assert_relative_eq!(chain.joints[0].origin.r, want, epsilon = 1e-15);
    let both = text.replace("quat_xyzw=", "rpy=\"0 0 0\" quat_xyzw=");
    assert!(matches!(
        *err(&both, "a", "b").kind,
        UrdfErrorKind::Orientation(_)
    ));
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let e = read_urdf("/nonexistent/robot.urdf", "a", "b").unwrap_err();
    assert!(matches!(*e.kind, UrdfErrorKind::Io(_)));
    assert!(
        e.to_string()
            .starts_with("/nonexistent/robot.urdf: cannot read")
    );
    assert!(matches!(crate::Error::from(e), crate::Error::Io { .. }));
}

#[test]
fn xacro_is_recognised_by_name_and_by_content() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("arm.urdf.xacro");
    std::fs::write(&path, robot("")).unwrap();
    let e = read_urdf(&path, "a", "b").unwrap_err();
    assert!(matches!(&*e.kind, UrdfErrorKind::Xacro { .. }));
    assert!(
        e.to_string().contains("xacro") && e.to_string().contains("arm.urdf.xacro > robot.urdf")
    );

    let text = "<?xml version=\"1.0\"?>\n<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n<xacro:property name=\"l\" value=\"1\"/>\n</robot>";
    let e = err(text, "a", "b");
    assert!(matches!(&*e.kind, UrdfErrorKind::Xacro { .. }));
    assert_eq!((e.line(), e.column()), (Some(2), Some(17)));
    let bare = "<robot name=\"r\">\n  <xacro:macro name=\"m\"/>\n</robot>";
    assert_eq!(err(bare, "a", "b").line(), Some(2));
}

#[test]
fn malformed_xml_names_the_line() {
    let e = err("<robot name=\"r\">\n<link name=\"a\">\n</robot>", "a", "b");
    assert!(matches!(*e.kind, UrdfErrorKind::Xml(_)));
    assert_eq!(e.line(), Some(3));
    assert_says(&e, &["t.urdf:3:", "not well-formed XML"]);
}

#[test]
fn the_root_must_be_a_robot() {
    let e = err("<model name=\"r\"><link name=\"a\"/></model>", "a", "a");
    assert!(matches!(*e.kind, UrdfErrorKind::NotARobot(ref r) if r == "model"));
    let e = err(
        &robot("").replace("name=\"r\"", "name=\"r\" version=\"2.0\""),
        "a",
        "b",
    );
    assert!(matches!(*e.kind, UrdfErrorKind::Version(_)));
}

#[test]
fn unknown_links_are_named_with_the_known_ones() {
    let e = err(&robot(""), "a", "tool0");
    assert!(matches!(*e.kind, UrdfErrorKind::UnknownLink { .. }));
    assert_says(&e, &["no link named \"tool0\"", "a, b, c, d, e"]);
    let e = err(&robot(&joint("j", "fixed", "a", "zz", "")), "a", "b");
    assert_says(
        &e,
        &[
            "t.urdf:8:",
            "joint \"j\": <child link=\"zz\">",
            "no link named \"zz\"",
        ],
    );
}

#[test]
fn the_tip_must_be_below_the_base() {
    let tree = robot(
        &[
            joint("j1", "fixed", "a", "b", ""),
            joint("j2", "fixed", "a", "c", ""),
            joint("j3", "fixed", "c", "d", ""),
        ]
        .concat(),
    );
    let e = err(&tree, "b", "d");
    assert!(matches!(*e.kind, UrdfErrorKind::NoPath(_)));
    assert_says(
        &e,
        &["\"d\" is not below base_link \"b\"", "root link \"a\""],
    );
    let e = err(&tree, "d", "a");
    assert_says(&e, &["above base_link \"d\"", "swap"]);
    let e = err(&tree, "a", "a");
    assert!(matches!(*e.kind, UrdfErrorKind::EmptyChain(_)));
}

#[test]
fn links_must_form_a_tree() {
    let two_parents = robot(
        &[
            joint("j1", "fixed", "a", "c", ""),
            joint("j2", "fixed", "b", "c", ""),
        ]
        .concat(),
    );
    let e = err(&two_parents, "a", "c");
    assert!(matches!(*e.kind, UrdfErrorKind::NotATree { .. }));
    assert_says(
        &e,
        &["link \"c\" is the child of both joint \"j1\" and joint \"j2\""],
    );
    let cycle = robot(
        &[
            joint("j1", "fixed", "a", "b", ""),
            joint("j2", "fixed", "b", "a", ""),
        ]
        .concat(),
    );
    assert!(matches!(
        *err(&cycle, "c", "b").kind,
        UrdfErrorKind::Cycle(_)
    ));
}

#[test]
fn joints_that_are_not_one_axis_are_refused_on_the_chain_only() {
    for kind in ["floating", "planar"] {
        let text = robot(
            &[
                joint("j1", kind, "a", "b", ""),
                joint("j2", "revolute", "b", "c", ""),
            ]
            .concat(),
        );
        let e = err(&text, "a", "c");
        assert!(matches!(*e.kind, UrdfErrorKind::UnsupportedJoint(ref k) if k == kind));
        assert_says(&e, &["joint \"j1\"", kind]);
        // Off the chain it does not matter.
        assert_eq!(parse_urdf(&text, "t.urdf", "b", "c").unwrap().dof(), 1);
    }
    let e = err(&robot(&joint("j", "ball", "a", "b", "")), "c", "d");
    assert_says(&e, &["joint \"j\"", "\"ball\""]);
    let mimic = robot(&joint(
        "j",
        "revolute",
        "a",
        "b",
        "<mimic joint=\"k\" multiplier=\"2\"/>",
    ));
    let e = err(&mimic, "a", "b");
    assert!(matches!(*e.kind, UrdfErrorKind::Mimic(ref k) if k == "k"));
    assert_says(&e, &["joint \"j\"", "mimics joint \"k\""]);
}

#[test]
fn bad_axes_and_numbers_name_the_attribute() {
    let case = |body: &str| err(&robot(&joint("j", "revolute", "a", "b", body)), "a", "b");
    let e = case("<axis xyz=\"0 0 0\"/>");
    assert!(matches!(*e.kind, UrdfErrorKind::ZeroAxis));
    assert_says(
        &e,
        &[
            "t.urdf:8:",
            "joint \"j\": <axis xyz=\"0 0 0\">",
            "axis is zero",
        ],
    );
    let e = case("<axis xyz=\"nan 0 1\"/>");
    assert!(matches!(*e.kind, UrdfErrorKind::NonFinite(ref t) if t == "nan"));
    let e = case("<origin xyz=\"inf 0 0\"/>");
    assert_says(&e, &["<origin xyz=\"inf 0 0\">", "not a finite number"]);
    let e = case("<origin rpy=\"1 2\"/>");
    assert_says(&e, &["<origin rpy=\"1 2\">", "expected three numbers"]);
    let e = case("<origin xyz=\"1 2 x\"/>");
    assert!(matches!(*e.kind, UrdfErrorKind::BadNumber { .. }));
    let e = case("<origin xyz=\"1 2 3 4\"/>");
    assert!(matches!(*e.kind, UrdfErrorKind::BadNumber { .. }));
    let e = case("<origin xyz=\"0 0 ${l}\"/>");
    assert_says(&e, &["unexpanded xacro expression"]);
    let e = case("<limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/>");
    assert!(matches!(
        *e.kind,
        UrdfErrorKind::Limits {
            lower: 1.0,
            upper: -1.0
        }
    ));
    let e = case("<limit lower=\"NaN\" upper=\"1\" effort=\"1\" velocity=\"1\"/>");
    assert!(matches!(*e.kind, UrdfErrorKind::NonFinite(_)));
    let e = case("<axis/>");
    assert_says(&e, &["<axis>", "missing the xyz attribute"]);
}

#[test]
fn missing_and_duplicate_parts_are_named() {
    let e = err(
        &robot("<joint name=\"j\"><parent link=\"a\"/><child link=\"b\"/></joint>"),
        "a",
        "b",
    );
    assert_says(&e, &["joint \"j\"", "missing the type attribute"]);
    let e = err(
        &robot("<joint name=\"j\" type=\"fixed\"><child link=\"b\"/></joint>"),
        "a",
        "b",
    );
    assert_says(&e, &["joint \"j\"", "missing <parent"]);
    let e = err(&robot("<link name=\"a\"/>"), "a", "b");
    assert!(matches!(
        *e.kind,
        UrdfErrorKind::Duplicate { what: "link", .. }
    ));
    let twice = robot(
        &[
            joint("j", "fixed", "a", "b", ""),
            joint("j", "fixed", "b", "c", ""),
        ]
        .concat(),
    );
    assert!(matches!(
        *err(&twice, "a", "c").kind,
        UrdfErrorKind::Duplicate { what: "joint", .. }
    ));
}

/// A URDF mistake is bad input for the command line: exit code 2, with line and element.
#[test]
fn urdf_errors_become_input_errors() {
    let e = err(
        &robot(&joint("j", "revolute", "a", "b", "<axis xyz=\"0 0 0\"/>")),
        "a",
        "b",
    );
    let e = crate::Error::from(e);
    assert_eq!(e.exit_code(), 2);
    let crate::Error::Input(input) = e else {
        panic!()
    };
    assert_eq!(
        (input.line(), input.key.as_deref()),
        (Some(8), Some("joint \"j\": <axis xyz=\"0 0 0\">"))
    );
}
