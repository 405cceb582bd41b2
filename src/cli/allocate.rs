//! `tolalloc allocate` and `tolalloc pareto`: argument parsing and printing around
//! [`tolalloc::allocate`]; the reports themselves are [`tolalloc::report::allocation`].
//!
//! Exit codes: 0 allocated and checked, 1 the check failed, 3 infeasible, 4 solver failure (2,
//! bad input, comes from the caller's error path via `AllocateError::exit_code`).

use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use tolalloc::Problem;
use tolalloc::allocate::{
    AllocateError, AllocateOptions, Allocation, ParetoPoint, Status, allocate, pareto,
};
use tolalloc::measures::Measure;
use tolalloc::report::allocation as report;
use tolalloc::report::pareto_svg::pareto_svg;
use tolalloc::units::LengthUnit;

/// The measure a target is stated in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeasureArg {
    /// Independent signs per source: a guaranteed first-order bound.
    WorstCase,
    /// Root-sum-square with independent source errors.
    Rss,
    /// The paper's measure: every source at +t together.
    Paper,
}

impl From<MeasureArg> for Measure {
    fn from(m: MeasureArg) -> Measure {
        match m {
            MeasureArg::WorstCase => Measure::WorstCase,
            MeasureArg::Rss => Measure::Rss,
            MeasureArg::Paper => Measure::Paper,
        }
    }
}

/// Output format of a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, ValueEnum)]
pub enum Format {
    /// Aligned text for people.
    #[default]
    Table,
    /// JSON for scripts (schema in `tolalloc::report::allocation`).
    Json,
    /// One row per tolerance (per target for `pareto`).
    Csv,
}

/// Allocate the cheapest tolerances that meet the problem's accuracy targets.
#[derive(Args, Debug, Clone)]
pub struct AllocateArgs {
    /// The problem file (TOML) with an [allocation] section.
    pub file: PathBuf,
    /// The measure the targets are stated in (default: the file's).
    #[arg(long, value_enum)]
    pub measure: Option<MeasureArg>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Write the report to this file instead of standard output.
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
}

/// Sweep the position target and report the cost of accuracy.
#[derive(Args, Debug, Clone)]
pub struct ParetoArgs {
    /// The problem file (TOML) with an [allocation] section.
    pub file: PathBuf,
    /// First position target: a quantity ("0.2 mm") or a number in the file's length unit.
    #[arg(long, value_name = "X")]
    pub from: String,
    /// Last position target, as --from.
    #[arg(long, value_name = "Y")]
    pub to: String,
    /// Number of targets, both ends included.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub steps: usize,
    /// The measure the targets are stated in (default: the file's).
    #[arg(long, value_enum)]
    pub measure: Option<MeasureArg>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Also write the cost-of-accuracy curve as SVG to this file.
    #[arg(long, value_name = "PATH")]
    pub svg: Option<PathBuf>,
}

/// The exit code of an allocation outcome.
pub fn exit_code(a: &Allocation) -> u8 {
    match &a.status {
        Status::Solved | Status::AlmostSolved => {
            if a.check.as_ref().is_some_and(|c| c.passed) {
                0
            } else {
                1
            }
        }
        Status::Infeasible => 3,
        Status::SolverFailure(_) => 4,
    }
}

/// Allocate and render the report; returns (report, exit code).
pub fn allocate_report(
    args: &AllocateArgs,
    problem: &Problem,
) -> Result<(String, u8), AllocateError> {
    let options = AllocateOptions {
        measure: args.measure.map(Measure::from),
        ..AllocateOptions::default()
    };
    let a = allocate(problem, &options)?;
    let text = match args.format {
        Format::Table => report::table(problem, &a),
        Format::Json => report::json(problem, &a),
        Format::Csv => report::csv(problem, &a),
    };
    Ok((text, exit_code(&a)))
}

/// `tolalloc allocate`: print (or write) the report; returns the exit code.
pub fn run_allocate(args: &AllocateArgs, problem: &Problem) -> Result<u8, AllocateError> {
    let (text, code) = allocate_report(args, problem)?;
    emit(&text, args.out.as_deref())?;
    Ok(code)
}

/// A length from the command line: a quantity such as "0.2 mm" or "0.008 in", or a bare number
/// in the problem's display length unit. Unit symbols are read with [`LengthUnit`]'s own names.
pub fn parse_length(text: &str, default: LengthUnit) -> Result<f64, String> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(text.len());
    // "1e-3mm" splits after the exponent; "5em" would not parse as a number and is rejected.
    let (number, unit) = text.split_at(split);
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a length such as \"0.2 mm\""))?;
    let unit = unit.trim();
    let unit = if unit.is_empty() {
        default
    } else {
        serde_json::from_value::<LengthUnit>(serde_json::Value::String(unit.to_string()))
            .map_err(|_| format!("{unit:?} in {text:?} is not a length unit (m, mm, um, in)"))?
    };
    let si = value * unit.metres();
    if si.is_finite() && si > 0.0 {
        Ok(si)
    } else {
        Err(format!("{text:?} must be a positive length"))
    }
}

/// Sweep and render the report; returns (report, SVG, exit code).
pub fn pareto_report(
    args: &ParetoArgs,
    problem: &Problem,
) -> Result<(String, String, u8), AllocateError> {
    let unit = problem.units.length;
    let parse = |text: &str| {
        parse_length(text, unit).map_err(|reason| AllocateError::Source {
            name: "pareto target".into(),
            reason,
        })
    };
    let (from, to) = (parse(&args.from)?, parse(&args.to)?);
    let options = AllocateOptions {
        measure: args.measure.map(Measure::from),
        ..AllocateOptions::default()
    };
    let points = pareto(problem, &options, from, to, args.steps)?;
    let measure = options
        .measure
        .or(problem.allocation.as_ref().map(|s| s.measure))
        .unwrap_or(Measure::WorstCase);
    let text = match args.format {
        Format::Table => report::pareto_table(problem, measure, &points),
        Format::Json => report::pareto_json(problem, measure, &points),
        Format::Csv => report::pareto_csv(problem, &points),
    };
    let title = format!(
        "Cost of accuracy: {} ({} measure)",
        problem.name,
        measure.name()
    );
    let svg = pareto_svg(&points, unit, &title);
    Ok((text, svg, pareto_exit_code(&points)))
}

/// 0 when every target was solved or proven infeasible and at least one solved; 3 when none is
/// feasible; 4 when the solver failed at any target.
pub fn pareto_exit_code(points: &[ParetoPoint]) -> u8 {
    if points
        .iter()
        .any(|p| matches!(p.status, Status::SolverFailure(_)))
    {
        4
    } else if points.iter().any(|p| p.status.has_solution()) {
        0
    } else {
        3
    }
}

/// `tolalloc pareto`: print the sweep, write the SVG if asked; returns the exit code.
pub fn run_pareto(args: &ParetoArgs, problem: &Problem) -> Result<u8, AllocateError> {
    let (text, svg, code) = pareto_report(args, problem)?;
    emit(&text, None)?;
    if let Some(path) = &args.svg {
        write(path, &svg)?;
    }
    Ok(code)
}

fn emit(text: &str, out: Option<&Path>) -> Result<(), AllocateError> {
    match out {
        Some(path) => write(path, text),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

fn write(path: &Path, text: &str) -> Result<(), AllocateError> {
    std::fs::write(path, text).map_err(|source| AllocateError::Io {
        path: path.to_path_buf(),
        source,
    })
}
