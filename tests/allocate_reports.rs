//! Allocation reports on a stack-up built in code, with closed-form numbers: every format, the
//! outcome's exit code, the Pareto sweep and its plot.

use tolalloc::Problem;
use tolalloc::allocate::{AllocateOptions, TargetSweep, pareto};
use tolalloc::measures::Measure;
use tolalloc::report::allocation as report;
use tolalloc::report::pareto_svg::pareto_svg;
use tolalloc::units::LengthUnit;
use tolalloc::workflow::{Outcome, Request};

/// gap = x1 + 2·x2 (lengths) + 0.5 m/rad · x3 (an angle), worst case within `target` (m);
/// bounds 1 µm to 1 mm (x3 in rad), costs 1 + 1e-3/t (t in m or rad).
fn stackup(target: f64) -> Problem {
    let text = format!(
        r#"
name = "stackup"
[linear]
parameters = [
  {{ name = "x1", dimension = "length", tolerance = "0.1 mm" }},
  {{ name = "x2", dimension = "length", tolerance = "0.1 mm" }},
  {{ name = "x3", dimension = "angle", tolerance = "1e-4 rad" }},
]
[[linear.cases]]
name = "gap"
rows = [["1 m/m", "2 m/m", "0.5 m/rad"]]
[allocation]
target = "{target:?} m"
[allocation.bounds]
length = ["1e-6 m", "1e-3 m"]
angle = ["1e-6 rad", "1e-3 rad"]
[allocation.cost]
length = {{ model = "reciprocal", a = 1, b = 1e-3, unit = "m" }}
angle = {{ model = "reciprocal", a = 1, b = 1e-3, unit = "rad" }}
"#
    );
    Problem::from_toml_str(&text, "stackup.toml").unwrap()
}

/// The allocation and its check, with the default options; it must end with `exit_code`.
fn allocate(problem: &Problem, exit_code: u8) -> Outcome {
    let a = tolalloc::workflow::allocate(problem, &Request::default(), Default::default()).unwrap();
    assert_eq!(a.exit_code(), exit_code);
    a
}

/// problems/puma560_alloc.toml with `from` replaced by `to`, named `name`.
fn puma560_alloc_with(from: &str, to: &str, name: &str) -> Problem {
    let text = include_str!("../problems/puma560_alloc.toml");
    assert!(text.contains(from), "{from:?} not in puma560_alloc.toml");
    Problem::from_toml_str(&text.replace(from, to), name).unwrap()
}

#[test]
fn table_json_and_csv_reports() {
    let p = stackup(1e-4);
    let a = allocate(&p, 0);
    let table = report::table(&p, &a);
    for needle in [
        "solved",
        "x1",
        "mm",
        "deg",
        "total",
        "marginal cost",
        "check: passed",
        "degree of influence",
    ] {
        assert!(table.contains(needle), "{needle} missing from\n{table}");
    }
    let v: serde_json::Value = serde_json::from_str(&report::json(&p, &a)).unwrap();
    assert_eq!(v["status"], "solved");
    assert_eq!(v["tolerances"].as_array().unwrap().len(), 3);
    assert_eq!(v["tolerances"][2]["unit"], "deg");
    assert!(v["total_cost"].as_f64().unwrap() > 3.0);
    // The achieved position is the target, 0.1 mm, in mm.
    assert!((v["achieved"]["position"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert!(v["marginal_cost"].as_f64().unwrap() < 0.0);
    assert_eq!(v["check"]["passed"], true);
    let csv = report::csv(&p, &a.allocation);
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.starts_with("name,group,value,unit,free,cost,at_lower,at_upper,no_influence\n"));
}

#[test]
fn infeasible_target_exits_3() {
    // Lower bounds alone give 1 µm · (1 + 2 + 0.5) = 3.5 µm > 1 µm.
    let p = stackup(1e-6);
    let a = allocate(&p, 3);
    let table = report::table(&p, &a);
    assert!(
        table.contains("infeasible") && table.contains("0.003500 mm"),
        "{table}"
    );
}

#[test]
fn pareto_sweep_and_svg() {
    let p = stackup(1e-4);
    let options = AllocateOptions {
        measure: Some(Measure::WorstCase),
        ..AllocateOptions::default()
    };
    let targets = TargetSweep::new(0.002e-3, 0.2e-3, 4).unwrap();
    let sweep = pareto(&p, &options, &targets).unwrap();
    let csv = report::pareto_csv(&p, &sweep);
    assert_eq!(csv.lines().count(), 5);
    // 0.002 mm is below the 3.5 µm the lower bounds alone give.
    assert!(csv.lines().nth(1).unwrap().ends_with("infeasible"));
    let svg = pareto_svg(&sweep.costs(), LengthUnit::Mm, "stack-up");
    assert!(svg.contains("<polyline") && svg.contains("position target (mm)"));
}

/// A repeatability target the fixed joint resolutions cannot meet: the diagnosis names the
/// joint resolutions, which repeatability depends on alone, not the free tolerances.
#[test]
fn repeatability_infeasible_names_the_joint_resolutions() {
    let problem = puma560_alloc_with(
        "target = \"0.5 mm\"",
        "target = \"0.5 mm\"\ntarget_repeatability = \"0.001 mm\"",
        "tight_repeatability.toml",
    );
    let a = allocate(&problem, 3);
    let table = report::table(&problem, &a);
    assert!(
        table.contains("best achievable repeatability")
            && table.contains("with the joint resolutions as given"),
        "{table}"
    );
    assert!(
        !table.contains("every free tolerance at its lower bound"),
        "{table}"
    );
}

/// Bounds over ten decades, 1e-6 to 1e4 mm: an optimum of 0.005 mm is far from both, though
/// within 1e-6 of the bound range of the lower one, as the old absolute test had it.
#[test]
fn at_bound_is_relative_to_the_bound() {
    let text = r#"
[linear]
parameters = [ { name = "x", dimension = "length", tolerance = "0.1 mm" } ]
[[linear.cases]]
name = "gap"
rows = [[1]]
[allocation]
target = "0.005 mm"
[allocation.bounds]
length = ["1e-6 mm", "1e4 mm"]
[allocation.cost]
length = { model = "reciprocal", b = 1, unit = "mm" }
"#;
    let problem = Problem::from_toml_str(text, "wide.toml").unwrap();
    let a = allocate(&problem, 0);
    // One source, one requirement x ≤ T: the optimum is x = T.
    let x = &a.allocation.tolerances[0];
    assert!((x.value - 5e-6).abs() < 5e-6 * 1e-6);
    assert!(!x.at_lower && !x.at_upper);
    assert!(!report::table(&problem, &a).contains("at lower"));
}

/// A target every design meets: nothing binds, so no pose is listed as binding (the solver's
/// multipliers are all near zero there, not exactly zero).
#[test]
fn a_loose_target_lists_no_binding_pose() {
    let problem = puma560_alloc_with("target = \"0.5 mm\"", "target = \"100 mm\"", "loose.toml");
    let a = allocate(&problem, 0);
    let a = &a.allocation;
    assert!(a.binding.is_empty(), "{:?}", a.binding);
    assert!(a.tolerances.iter().filter(|t| t.free).all(|t| t.at_upper));
    // Every tolerance at its upper bound: relaxing the target saves nothing.
    assert_eq!(a.marginal_cost, Some(0.0));
}

/// A failed check speaks the problem's units, not raw SI.
#[test]
fn check_failures_are_in_display_units() {
    let problem = stackup(1e-4);
    let mut a = allocate(&problem, 0);
    let check = a.check.as_mut().unwrap();
    check.failures.push(tolalloc::check::CheckFailure::Exceeds {
        kind: tolalloc::allocate::TargetKind::Position,
        value: 5.1e-4,
        target: 5e-4,
    });
    let table = report::table(&problem, &a);
    assert!(
        table.contains("position 0.5100 mm exceeds the target 0.5000 mm"),
        "{table}"
    );
    assert!(!table.contains("e-4 m"), "{table}");
}

/// A certificate that fails makes the check fail: exit code 1, and the report gives its numbers.
#[test]
fn a_failed_certificate_is_not_solved() {
    let problem = stackup(1e-4);
    let mut a = allocate(&problem, 0);
    let c = a.allocation.optimality.as_mut().unwrap();
    // The figures of a design 1 % dearer than its bound.
    c.lower_bound = c.cost / 1.01;
    c.gap = c.cost - c.lower_bound;
    c.relative_gap = 0.0099;
    c.passed = false;
    let check = tolalloc::check::run(&problem, &a.allocation, &Default::default());
    assert!(!check.passed());
    assert!(
        check
            .failures
            .iter()
            .any(|f| matches!(f, tolalloc::check::CheckFailure::NotOptimal(_)))
    );
    a.check = Some(check);
    assert_eq!(a.exit_code(), 1);
    let table = report::table(&problem, &a);
    assert!(table.contains("not proven optimal"), "{table}");
    assert!(table.contains("9.900e-3 of the variable cost"), "{table}");
}
