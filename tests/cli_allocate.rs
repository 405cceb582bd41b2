//! The `allocate` and `pareto` command pieces on a stack-up built in code (the problem-file
//! parser lives elsewhere): reports in every format, exit codes, target parsing.

#[path = "../src/cli/allocate.rs"]
#[allow(dead_code)]
mod allocate_cli;

use allocate_cli::{
    AllocateArgs, Format, ParetoArgs, allocate_report, pareto_report, parse_length,
};
use nalgebra::DMatrix;
use tolalloc::Problem;
use tolalloc::error_model::{Dimension, Group, Source, SourceKind};
use tolalloc::measures::Measure;
use tolalloc::problem::{AllocationSpec, CostModel, LinearCase, Model};
use tolalloc::units::LengthUnit;

/// gap = x1 + 2·x2 (lengths) + 0.5 m/rad · x3 (an angle), worst case within `target` (m).
fn stackup(target: f64) -> Problem {
    let source = |name: &str, dimension| Source {
        kind: SourceKind::Tool { axis: 0 },
        name: name.into(),
        group: Group::Parameter,
        dimension,
    };
    Problem {
        name: "stackup".into(),
        description: None,
        source: None,
        path: None,
        units: Default::default(),
        model: Model::Linear {
            cases: vec![LinearCase {
                name: "gap".into(),
                rows: DMatrix::from_row_slice(1, 3, &[1.0, 2.0, 0.5]),
            }],
        },
        sources: vec![
            source("x1", Dimension::Length),
            source("x2", Dimension::Length),
            source("x3", Dimension::Angle),
        ],
        tolerances: vec![None; 3],
        analysis: Default::default(),
        allocation: Some(AllocationSpec {
            measure: Measure::WorstCase,
            target_position: target,
            target_orientation: None,
            target_repeatability: None,
            free: vec![true; 3],
            bounds: vec![(1e-6, 1e-3), (1e-6, 1e-3), (1e-6, 1e-3)],
            costs: vec![CostModel::Reciprocal { a: 1.0, b: 1e-3 }; 3],
        }),
    }
}

fn args(format: Format) -> AllocateArgs {
    AllocateArgs {
        file: "stackup.toml".into(),
        measure: None,
        format,
        out: None,
    }
}

#[test]
fn table_json_and_csv_reports() {
    let p = stackup(1e-4);
    let (table, code) = allocate_report(&args(Format::Table), &p).unwrap();
    assert_eq!(code, 0);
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
    let (json, _) = allocate_report(&args(Format::Json), &p).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["status"], "solved");
    assert_eq!(v["tolerances"].as_array().unwrap().len(), 3);
    assert_eq!(v["tolerances"][2]["unit"], "deg");
    assert!(v["total_cost"].as_f64().unwrap() > 3.0);
    // The achieved position is the target, 0.1 mm, in mm.
    assert!((v["achieved"]["position"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert!(v["marginal_cost"].as_f64().unwrap() < 0.0);
    assert_eq!(v["check"]["passed"], true);
    let (csv, _) = allocate_report(&args(Format::Csv), &p).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.starts_with("name,group,value,unit,free,cost,at_lower,at_upper,no_influence\n"));
}

#[test]
fn infeasible_target_exits_3() {
    // Lower bounds alone give 1 µm · (1 + 2 + 0.5) = 3.5 µm > 1 µm.
    let (table, code) = allocate_report(&args(Format::Table), &stackup(1e-6)).unwrap();
    assert_eq!(code, 3);
    assert!(
        table.contains("infeasible") && table.contains("0.003500 mm"),
        "{table}"
    );
}

#[test]
fn pareto_sweep_and_svg() {
    let p = stackup(1e-4);
    let a = ParetoArgs {
        file: "stackup.toml".into(),
        from: "0.002 mm".into(),
        to: "0.2".into(),
        steps: 4,
        measure: Some(allocate_cli::MeasureArg::WorstCase),
        format: Format::Csv,
        svg: None,
    };
    let (csv, svg, code) = pareto_report(&a, &p).unwrap();
    assert_eq!(code, 0);
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.lines().nth(1).unwrap().ends_with("infeasible"));
    assert!(svg.contains("<polyline") && svg.contains("position target (mm)"));
}

#[test]
fn lengths_from_the_command_line() {
    assert_eq!(parse_length("0.2 mm", LengthUnit::Mm), Ok(0.2e-3));
    assert_eq!(parse_length("0.2", LengthUnit::Mm), Ok(0.2e-3));
    assert_eq!(parse_length("0.01in", LengthUnit::Mm), Ok(0.01 * 0.0254));
    assert_eq!(parse_length("1e-3 m", LengthUnit::Mm), Ok(1e-3));
    assert!(parse_length("0.2 deg", LengthUnit::Mm).is_err());
    assert!(parse_length("-1 mm", LengthUnit::Mm).is_err());
    assert!(parse_length("mm", LengthUnit::Mm).is_err());
}

/// An exact source used to be written as `"value": 0`, which the tolerance reader rejects, so
/// `--tolerances alloc.json` failed on any problem with an exact source.
#[test]
fn json_with_an_exact_source_reads_back_as_tolerances() {
    let mut p = stackup(1e-4);
    if let Some(spec) = p.allocation.as_mut() {
        spec.free[2] = false;
    }
    let (json, code) = allocate_report(&args(Format::Json), &p).unwrap();
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["tolerances"][2]["value"], serde_json::Value::Null);
    let mut back = p.clone();
    tolalloc::problem::apply_tolerances_json(&mut back, &json, "alloc.json").unwrap();
    assert_eq!(back.tolerances[2], None);
    let x1 = v["tolerances"][0]["value"].as_f64().unwrap() * 1e-3;
    assert!((back.tolerances[0].unwrap() - x1).abs() < 1e-15);
}
