//! Workspace regions from the command line: an allocation over a joint box holds at poses it
//! never saw, where the same allocation on its pose set alone does not; `analyze --workspace`.

use crate::binary::{Folder, stderr, tolalloc};
use serde_json::Value;

/// A planar 2R arm (500 and 400 mm, joint limits ±90° and ±150°) with two sampled poses, a
/// worst-case target of 0.5 mm and a `[workspace]` over its joint limits.
const PLANAR: &str = include_str!("fixtures/planar_2r_workspace.toml");

/// The same robot judged at `count` random poses of its joint box, without a `[workspace]`.
fn dense(count: usize) -> String {
    let named = "[poses.named]\nstretched = [0, 0]\nelbow = [10, 90]\n";
    assert!(PLANAR.contains(named));
    PLANAR
        .replace(
            named,
            &format!("[poses.random]\ncount = {count}\nseed = 3\n"),
        )
        .replace("[workspace]\n", "")
}

fn json_of(out: &std::process::Output) -> Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// The worst-case position accuracy (mm) of `tolerances` at 20,000 random poses.
fn dense_accuracy(dir: &Folder, tolerances: &str) -> f64 {
    let file = dir.write("dense.toml", dense(20_000));
    let out = tolalloc(&[
        "analyze",
        file.to_str().unwrap(),
        "--tolerances",
        tolerances,
        "--measure",
        "worst-case",
        "--format",
        "json",
    ]);
    json_of(&out)["accuracy"]["position"].as_f64().unwrap()
}

#[test]
fn an_allocation_over_the_joint_box_holds_at_poses_it_never_saw() {
    let dir = Folder::new("workspace-joint-box");
    let problem = dir.write("planar.toml", PLANAR);
    let problem = problem.to_str().unwrap();
    let (region, alone) = (dir.file("region.json"), dir.file("alone.json"));
    let (region, alone) = (region.to_str().unwrap(), alone.to_str().unwrap());
    for (path, extra) in [(region, None), (alone, Some("--pose-set-only"))] {
        let mut args = vec!["allocate", problem, "--format", "json", "--out", path];
        args.extend(extra);
        let out = tolalloc(&args);
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let document: Value = serde_json::from_str(&std::fs::read_to_string(region).unwrap()).unwrap();
    assert_eq!(document["status"], "solved");
    let workspace = &document["workspace"];
    assert_eq!(workspace["converged"], true, "{workspace}");
    assert_eq!(workspace["tolerance"].as_f64(), Some(1e-6));
    let rounds = workspace["rounds"].as_array().unwrap();
    assert!(rounds.len() >= 2, "{workspace}");
    let last = rounds.last().unwrap();
    assert_eq!(last["added"], 0);
    assert!(
        last["worst_ratio"].as_f64().unwrap() <= 1.0 + 1e-6,
        "{last}"
    );
    let added: u64 = rounds.iter().map(|r| r["added"].as_u64().unwrap()).sum();
    assert_eq!(workspace["poses_added"].as_u64(), Some(added));
    assert_eq!(last["poses"].as_u64(), Some(2 + added));
    // More poses in the program can only raise the optimum.
    let pose_set_cost = workspace["pose_set_cost"].as_f64().unwrap();
    let cost = document["total_cost"].as_f64().unwrap();
    assert!(
        cost >= pose_set_cost * (1.0 - 1e-9),
        "{cost} < {pose_set_cost}"
    );
    let increase = workspace["cost_increase"].as_f64().unwrap();
    assert!((increase - (cost / pose_set_cost - 1.0)).abs() < 1e-12);

    // Judged independently at 20,000 random poses of the box: within the target with the
    // region's tolerances, beyond it with those of the two poses alone.
    let with_region = dense_accuracy(&dir, region);
    let pose_set_only = dense_accuracy(&dir, alone);
    assert!(with_region <= 0.5 * (1.0 + 1e-6), "{with_region} mm");
    assert!(pose_set_only > 0.5 * 1.01, "{pose_set_only} mm");
}

#[test]
fn analyze_workspace_reports_the_region_and_its_coverage() {
    let dir = Folder::new("workspace-analyze");
    let problem = dir.write("planar.toml", PLANAR);
    let problem = problem.to_str().unwrap();
    let out = tolalloc(&[
        "analyze",
        problem,
        "--workspace",
        "--measure",
        "worst-case",
        "--format",
        "json",
    ]);
    let survey = &json_of(&out)["workspace"];
    assert_eq!(survey["region"], "joints");
    assert_eq!(survey["measure"], "worst-case");
    let position = survey["targets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["target"] == "position")
        .expect("a position survey");
    // No uniform pose may beat the search, and the rule of three is 3/N.
    let worst = position["worst"]["value"].as_f64().unwrap();
    let coverage = &position["coverage"];
    let samples = coverage["samples"].as_f64().unwrap();
    assert!(samples >= 1.0);
    assert!(coverage["max_value"].as_f64().unwrap() <= worst * (1.0 + 1e-9));
    assert_eq!(coverage["above"], 0);
    assert!((coverage["rule_of_three"].as_f64().unwrap() - 3.0 / samples).abs() < 1e-15);
    // The worst pose is a pose of the box.
    let q = position["worst"]["q"].as_array().unwrap();
    let (q1, q2) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
    assert!(q1.abs() <= 90.0 + 1e-9 && q2.abs() <= 150.0 + 1e-9, "{q:?}");
    // At the worst pose the analysis of that one pose gives the same figure.
    let one = dense(1).replace(
        "[poses.random]\ncount = 1\nseed = 3\n",
        &format!("[poses.named]\nworst = [{q1}, {q2}]\n"),
    );
    let one_file = dir.write("one.toml", one);
    let out = tolalloc(&[
        "analyze",
        one_file.to_str().unwrap(),
        "--measure",
        "worst-case",
        "--format",
        "json",
    ]);
    let at_worst = json_of(&out)["accuracy"]["position"].as_f64().unwrap();
    assert!(
        (at_worst - worst).abs() <= 1e-9 * worst,
        "{at_worst} vs {worst}"
    );

    // The survey has no CSV form, and a file without a [workspace] has no region to survey.
    let out = tolalloc(&["analyze", problem, "--workspace", "--format", "csv"]);
    assert_eq!(out.status.code(), Some(64), "{}", stderr(&out));
    let out = tolalloc(&["analyze", "problems/planar2r.toml", "--workspace"]);
    assert_ne!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("workspace"), "{}", stderr(&out));
}

/// Rounds that end with poses of the region above target leave the allocation unverified: exit
/// code 1 with status `unverified` from `allocate`, and status `unverified` for the point of a
/// `pareto` sweep at the same target.
#[test]
fn a_region_left_above_target_is_unverified() {
    let dir = Folder::new("workspace-one-round");
    // The allocation above needs at least two rounds; one leaves poses above target.
    let one_round = PLANAR.replace("[workspace]\n", "[workspace]\nmax_rounds = 1\n");
    assert_ne!(one_round, PLANAR);
    let problem = dir.write("planar.toml", one_round);
    let problem = problem.to_str().unwrap();
    let out = tolalloc(&["allocate", problem, "--format", "json"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let document: Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    assert_eq!(document["status"], "unverified");
    let workspace = &document["workspace"];
    assert_eq!(workspace["converged"], false, "{workspace}");
    let last = workspace["rounds"].as_array().unwrap().last().unwrap();
    assert!(last["worst_ratio"].as_f64().unwrap() > 1.0 + 1e-6, "{last}");
    let sweep = tolalloc(&[
        "pareto", problem, "--start", "0.5 mm", "--stop", "0.5 mm", "--steps", "1", "--format",
        "json",
    ]);
    let sweep = json_of(&sweep);
    assert_eq!(sweep["points"][0]["status"], "unverified", "{sweep}");
}
