//! The real binary on the bundled problem files, compared with the paper's numbers.

use crate::binary::{
    PUMA560, PUMA560_ALLOC, STACKUP, assert_refused, infeasible_stackup, tolalloc,
};
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let out = tolalloc(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// `x` rounds to `printed` at the printed number of decimals.
fn rounds_to(x: f64, printed: &str) -> bool {
    let decimals = printed.split('.').nth(1).map_or(0, str::len) as i32;
    let scale = 10f64.powi(decimals);
    ((x * scale).round() - printed.parse::<f64>().unwrap() * scale).abs() < 1e-6
}

/// Table 3 of Shiakolas, Conrad & Yih: the rows in the paper's order, accuracy (mm) and degree of
/// influence for Δd, Δa = 0.127 mm (columns 2-3) and 0.0635 mm (columns 4-5), Δθ, Δα = 0.005°.
const TABLE_3: [(&[&str], [&str; 4]); 7] = [
    (&["d"], ["0.402", "0.430", "0.201", "0.392"]),
    (&["a"], ["0.762", "0.816", "0.381", "0.744"]),
    (&["alpha"], ["0.154", "0.165", "0.1542", "0.301"]),
    (&["d", "a"], ["0.861", "0.922", "0.4307", "0.841"]),
    (&["d", "alpha"], ["0.540", "0.578", "0.343", "0.669"]),
    (&["a", "alpha"], ["0.777", "0.832", "0.411", "0.802"]),
    (&["d", "a", "alpha"], ["0.934", "1.000", "0.512", "1.000"]),
];

#[test]
fn analyze_reproduces_table_3_and_repeatability() {
    for (file, column) in [(PUMA560, 0), ("problems/puma560_half.toml", 2)] {
        let doc = json(&["analyze", file, "--measure", "paper", "--format", "json"]);
        assert_eq!(doc["measure"], "paper");
        assert_eq!(doc["units"]["length"], "mm");
        let rep = doc["repeatability"]["position"].as_f64().unwrap();
        assert!(rounds_to(rep, "0.1034"), "{file}: repeatability {rep}");
        let rows = doc["degree_of_influence"].as_array().unwrap();
        for (row, (groups, printed)) in rows.iter().zip(TABLE_3) {
            let names: Vec<&str> = row["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .map(|g| g.as_str().unwrap())
                .collect();
            assert_eq!(names, groups, "{file}");
            let (acc, deg) = (
                row["accuracy"].as_f64().unwrap(),
                row["degree"].as_f64().unwrap(),
            );
            assert!(rounds_to(acc, printed[column]), "{file} {groups:?}: {acc}");
            assert!(
                rounds_to(deg, printed[column + 1]),
                "{file} {groups:?}: {deg}"
            );
        }
        for key in ["accuracy", "static_accuracy"] {
            assert!(doc[key]["position"].as_f64().is_some(), "{key}");
            assert!(doc[key]["orientation"].as_f64().is_some(), "{key}");
        }
        assert!(doc["worst_pose"]["name"].is_string());
    }
}

#[test]
fn table_output_prints_the_paper_rows() {
    let out = tolalloc(&["analyze", PUMA560, "--measure", "paper"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("0.1034"), "{text}");
    assert!(text.contains("d, a, alpha"), "{text}");
}

#[test]
fn worst_case_measure_is_larger_than_the_paper_measure() {
    let paper = json(&["analyze", PUMA560, "--measure", "paper", "--format", "json"]);
    let wc = json(&[
        "analyze",
        PUMA560,
        "--measure",
        "worst-case",
        "--format",
        "json",
    ]);
    assert_eq!(wc["measure"], "worst-case");
    let p = paper["static_accuracy"]["position"].as_f64().unwrap();
    let w = wc["static_accuracy"]["position"].as_f64().unwrap();
    assert!(w > p, "worst case {w} must exceed paper {p}");
}

#[test]
fn usage_errors_exit_64_and_missing_files_exit_2() {
    assert_eq!(tolalloc(&["analyze"]).status.code(), Some(64));
    assert_eq!(tolalloc(&["frobnicate"]).status.code(), Some(64));
    assert_eq!(
        tolalloc(&["analyze", PUMA560, "--measure", "best"])
            .status
            .code(),
        Some(64)
    );
    let out = tolalloc(&["analyze", "problems/no_such_file.toml"]);
    assert_refused(&out, "no_such_file.toml");
    assert_eq!(tolalloc(&["--help"]).status.code(), Some(0));
    // A coverage factor must be positive: a usage error, named.
    let out = tolalloc(&["analyze", PUMA560, "--measure", "rss", "--k=0"]);
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--k"));
}

/// A scratch file under the target directory, removed when dropped.
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new(name: &str, text: &str) -> Scratch {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
        let path = dir.join(format!("{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        Scratch(path)
    }
    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn allocate_meets_the_target_and_feeds_back_into_analyze() {
    let doc = json(&["allocate", PUMA560_ALLOC, "--format", "json"]);
    assert_eq!(doc["status"], "solved");
    assert_eq!(doc["check"]["passed"], true);
    // The file's target: 0.5 mm worst case.
    let achieved = doc["achieved"]["position"].as_f64().unwrap();
    assert!(achieved <= 0.5 * (1.0 + 1e-6), "{achieved}");
    assert!(doc["marginal_cost"].as_f64().unwrap() < 0.0);
    for t in doc["tolerances"].as_array().unwrap() {
        for key in ["name", "value", "unit", "cost", "at_bound"] {
            assert!(t.get(key).is_some(), "{key} missing in {t}");
        }
    }
    // Re-evaluated by the analysis code, the allocated design has the achieved accuracy.
    let alloc = Scratch::new("alloc.json", &doc.to_string());
    let analysis = json(&[
        "analyze",
        PUMA560_ALLOC,
        "--tolerances",
        alloc.path(),
        "--measure",
        "worst-case",
        "--format",
        "json",
    ]);
    let reevaluated = analysis["accuracy"]["position"].as_f64().unwrap();
    assert!(
        (reevaluated - achieved).abs() < 1e-6 * achieved,
        "{reevaluated} vs {achieved}"
    );
    // The simulated robots stay within the first-order worst-case bound.
    let mc = json(&[
        "verify",
        PUMA560_ALLOC,
        "--tolerances",
        alloc.path(),
        "--samples",
        "2000",
        "--format",
        "json",
    ]);
    assert_eq!(mc["units"]["length"], "mm");
    let max = mc["position"]["max"].as_f64().unwrap();
    let bound = mc["linear"]["position_worst_case"].as_f64().unwrap();
    assert!(
        max > 0.0 && max <= bound * (1.0 + 1e-3),
        "MC max {max} vs bound {bound}"
    );
}

#[test]
fn allocate_with_verify_adds_the_monte_carlo() {
    // A linear model has no kinematics to simulate: said before anything is solved.
    let out = tolalloc(&["allocate", STACKUP, "--verify", "1000"]);
    assert_refused(&out, "kinematic chain");
    let doc = json(&[
        "allocate",
        "problems/ur5_alloc.toml",
        "--format",
        "json",
        "--verify",
        "500",
    ]);
    assert!(doc["monte_carlo"]["position"]["max"].as_f64().unwrap() > 0.0);
}

#[test]
fn infeasible_target_exits_3_with_a_diagnosis() {
    let file = Scratch::new("tight.toml", &infeasible_stackup());
    let out = tolalloc(&["allocate", file.path()]);
    assert_eq!(out.status.code(), Some(3));
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(report.contains("infeasible"), "{report}");
}

#[test]
fn allocate_without_an_allocation_section_is_bad_input() {
    let out = tolalloc(&["allocate", PUMA560]);
    assert_refused(&out, "[allocation]");
}

#[test]
fn pareto_writes_table_and_svg() {
    let svg = Scratch::new("pareto.svg", "");
    let out = tolalloc(&[
        "pareto",
        STACKUP,
        "--from",
        "0.05 mm",
        "--to",
        "0.2",
        "--steps",
        "4",
        "--format",
        "csv",
        "--svg",
        svg.path(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 5);
    let plot = std::fs::read_to_string(svg.path()).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("<polyline"));
    let bad = tolalloc(&["pareto", STACKUP, "--from", "0.05 deg", "--to", "1"]);
    assert_eq!(bad.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--start"));
}
