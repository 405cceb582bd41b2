//! The command line: argument parsing and dispatch. The only place clap is used; every result
//! and every rule comes from the library, and this layer only loads files, calls, and prints.

mod allocate;
mod analyze;
mod calibration;
mod convert;
mod output;
mod verify;

pub use output::{Destination, emit, emit_with, warn};

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use tolalloc::measures::{Distribution, DistributionKind, Measure};
use tolalloc::problem::Provenance;
use tolalloc::units::{Dimension, Quantity};
use tolalloc::{Error, Problem};

/// Exit code for usage errors (sysexits' EX_USAGE). Bad input is 2, an infeasible target 3, a
/// solver failure 4, an unverified allocation 1.
pub const EXIT_USAGE: u8 = tolalloc::EXIT_USAGE;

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
    /// A problem's robot in the other model: a DH problem as a URDF file and a problem file
    /// that refers to it, or a URDF problem as modified or standard DH; checked by forward
    /// kinematics at many poses
    Convert(convert::ConvertArgs),
    /// Choose calibration poses that identify the calibrated sources best.
    CalibrationPoses(calibration::CalibrationPosesArgs),
}

/// `--measure`, where a command takes it.
#[derive(Args, Debug, Clone)]
pub struct MeasureArg {
    /// The accuracy measure: paper (every source shifted together; the paper's Table 3),
    /// worst-case (independent signs: a first-order bound) or rss (RMS with independent errors).
    /// Default: the file's.
    #[arg(long, value_name = "MEASURE")]
    pub measure: Option<Measure>,
}

/// `--dist` and `--k`, where a command takes them.
#[derive(Args, Debug, Clone)]
pub struct DistributionArgs {
    /// Distribution of each source error: uniform (on ±t) or normal (t = k σ). Default: the
    /// file's, else uniform.
    #[arg(long, value_name = "DIST")]
    pub dist: Option<DistributionKind>,
    /// Coverage factor of the normal distribution (t = k σ); implies `--dist normal`.
    #[arg(long)]
    pub k: Option<f64>,
}

impl DistributionArgs {
    /// The distribution asked for over the file's ([`Distribution::resolve`]).
    pub fn resolve(&self, file: Distribution) -> Result<Distribution, Error> {
        Distribution::resolve(self.dist, self.k, file).map_err(|m| Error::argument("--k", m))
    }
}

/// `--tolerances` and `--force`, where a command reads an allocation back.
#[derive(Args, Debug, Clone)]
pub struct TolerancesArgs {
    /// Tolerances to use instead of the file's: the JSON written by `tolalloc allocate`.
    #[arg(long, value_name = "PATH")]
    pub tolerances: Option<PathBuf>,
    /// Accept --tolerances from an allocation that is not solved, or that was made for another
    /// problem.
    #[arg(long, requires = "tolerances")]
    pub force: bool,
}

/// `--format`.
#[derive(Args, Debug, Clone)]
pub struct FormatArg {
    /// Report format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

/// Report formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned text tables.
    Table,
    /// JSON (documented schema).
    Json,
    /// Comma-separated values: one row per pose (analyze, verify), tolerance (allocate) or
    /// target (pareto).
    Csv,
}

/// A count of at least one (`--samples`, `--verify`, `--steps`), at most `max`.
pub fn count(max: u64) -> impl Fn(&str) -> Result<u64, String> + Clone + Send + Sync + 'static {
    move |text: &str| match text.trim().parse::<u64>() {
        Ok(0) => Err("expected at least 1, found 0".into()),
        Ok(n) if n <= max => Ok(n),
        Ok(n) => Err(format!("expected at most {max}, found {n}")),
        Err(_) => Err(format!("expected a positive whole number, found {text:?}")),
    }
}

/// Run a parsed command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<u8, Error> {
    match cli.command {
        Command::Analyze(args) => analyze::run(&args),
        Command::Allocate(args) => allocate::run_allocate(&args),
        Command::Pareto(args) => allocate::run_pareto(&args),
        Command::Verify(args) => verify::run(&args),
        Command::Convert(args) => convert::run(&args),
        Command::CalibrationPoses(args) => calibration::run(&args),
    }
}

/// Load a problem file and, if given, replace its tolerances by those of an allocation's JSON
/// (a solved allocation of this problem, unless `--force`).
pub fn load(file: &Path, tolerances: Option<&TolerancesArgs>) -> Result<Problem, Error> {
    let problem = Problem::from_path(file)?;
    let Some(TolerancesArgs {
        tolerances: Some(path),
        force,
    }) = tolerances
    else {
        return Ok(problem);
    };
    let text = tolalloc::error::read_text(path, "a tolerance file")?;
    let provenance = if *force {
        Provenance::Any
    } else {
        Provenance::Solved
    };
    problem.with_tolerances_json(&text, &path.display().to_string(), provenance)
}

/// A length target given on the command line (`--start "0.2 mm"`; a bare number is in the
/// problem's length unit).
pub fn length_option(option: &str, text: &str, problem: &Problem) -> Result<f64, Error> {
    let value =
        tolalloc::units::parse_to_si(text, Quantity::Of(Dimension::Length), &problem.units())
            .map_err(|e| Error::argument(option, format!("{e} (found {text:?})")))?;
    let (lo, hi) = tolalloc::limits::LENGTH_TOLERANCE;
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(Error::argument(
            option,
            format!("expected a positive length target from {lo:e} m to {hi:e} m, found {text:?}"),
        ))
    }
}

/// The whole message of an error, causes included, on one line.
pub fn message(e: &Error) -> String {
    let mut message = match e {
        Error::Argument { .. } => format!("error: command line: {e}"),
        _ => format!("error: {e}"),
    };
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        message.push_str(&format!(": {c}"));
        cause = c.source();
    }
    message
}
