//! The command line: argument parsing and dispatch. The only place clap is used; every result
//! comes from the library, and this layer only loads files, calls, and prints.

mod allocate;
mod analyze;
mod verify;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use tolalloc::error_model::Dimension;
use tolalloc::measures::{Distribution, Measure};
use tolalloc::{Error, InputError, Problem};

/// Exit code for usage errors (sysexits' EX_USAGE). Bad input is 2, an infeasible target 3, a
/// solver failure 4, a failed check 1.
pub const EXIT_USAGE: u8 = 64;

/// Tolerance allocation for serial kinematic chains.
#[derive(Debug, Parser)]
#[command(name = "tolalloc", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Repeatability, accuracy (linear and nonlinear), worst pose and degree of influence.
    Analyze(analyze::AnalyzeArgs),
    /// The cheapest tolerances that meet the file's accuracy targets, and their check.
    Allocate(allocate::AllocateArgs),
    /// Optimal cost against the position target: table, JSON or CSV, and an SVG plot.
    Pareto(allocate::ParetoArgs),
    /// Monte Carlo of as-built robots on the nonlinear kinematics.
    Verify(verify::VerifyArgs),
}

/// `--measure` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeasureArg {
    /// All sources shifted together; per-axis max, then norm (the paper's Table 3).
    Paper,
    /// Independent signs: a guaranteed first-order bound.
    WorstCase,
    /// RMS radial error with independent errors.
    Rss,
}

impl From<MeasureArg> for Measure {
    fn from(m: MeasureArg) -> Measure {
        match m {
            MeasureArg::Paper => Measure::Paper,
            MeasureArg::WorstCase => Measure::WorstCase,
            MeasureArg::Rss => Measure::Rss,
        }
    }
}

/// `--dist` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DistArg {
    /// Uniform on ±t.
    Uniform,
    /// Normal with t = k σ (see `--k`).
    Normal,
}

/// The distribution from `--dist` and `--k`, else the file's ([`Distribution::resolve`]); a bad
/// `--k` is bad input.
pub fn distribution(
    dist: Option<DistArg>,
    k: Option<f64>,
    file: Distribution,
) -> Result<Distribution, Error> {
    Distribution::resolve(dist.map(|d| d == DistArg::Normal), k, file).map_err(|message| {
        InputError {
            file: "command line".into(),
            line: None,
            column: None,
            key: Some("--k".into()),
            message,
        }
        .into()
    })
}

/// `--format` values of reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Aligned text tables.
    Table,
    /// JSON (documented schema).
    Json,
    /// Comma-separated values: one row per pose (analyze, verify), tolerance (allocate) or
    /// target (pareto).
    Csv,
}

/// Run a parsed command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<u8, Error> {
    match cli.command {
        Command::Analyze(args) => analyze::run(&args),
        Command::Allocate(args) => allocate::run_allocate(&args),
        Command::Pareto(args) => allocate::run_pareto(&args),
        Command::Verify(args) => verify::run(&args),
    }
}

/// Load a problem file and, if given, replace its tolerances by those of an allocation's JSON.
pub fn load(file: &Path, tolerances: Option<&PathBuf>) -> Result<Problem, Error> {
    let mut problem = Problem::from_path(file)?;
    if let Some(path) = tolerances {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        tolalloc::problem::apply_tolerances_json(&mut problem, &text, &path.display().to_string())?;
    }
    Ok(problem)
}

/// A length given on the command line (`--from "0.2 mm"`; a bare number is in the problem's
/// length unit), as a bad-input error naming the option when it is not one.
pub fn length_option(option: &str, text: &str, problem: &Problem) -> Result<f64, Error> {
    let value =
        tolalloc::units::parse_quantity(text, Dimension::Length, &problem.units).map_err(|e| {
            InputError {
                file: "command line".into(),
                line: None,
                column: None,
                key: Some(option.into()),
                message: format!("{e} (found {text:?})"),
            }
        })?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(InputError {
            file: "command line".into(),
            line: None,
            column: None,
            key: Some(option.into()),
            message: format!("expected a positive length, found {text:?}"),
        }
        .into())
    }
}

/// Write `text` to `out`, or to standard output. A closed pipe (`tolalloc ... | head`) is not an
/// error: the reader has what it wanted.
pub fn emit(text: &str, out: Option<&Path>) -> Result<(), Error> {
    use std::io::Write;
    match out {
        Some(path) => write(path, text),
        None => match std::io::stdout().lock().write_all(text.as_bytes()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::Io {
                path: "standard output".into(),
                source: e,
            }),
            _ => Ok(()),
        },
    }
}

/// Write a file, as an I/O error naming it.
pub fn write(path: &Path, text: &str) -> Result<(), Error> {
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}
