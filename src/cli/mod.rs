//! The command line: argument parsing and dispatch. The only place clap is used; every result
//! comes from the library, and this layer only loads files, calls, and prints.

mod analyze;

use clap::{Parser, Subcommand, ValueEnum};
use tolalloc::measures::{Distribution, Measure};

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

/// The distribution from `--dist` and `--k`, else the file's.
pub fn distribution(dist: Option<DistArg>, k: Option<f64>, file: Distribution) -> Distribution {
    match (dist, k) {
        (Some(DistArg::Uniform), _) => Distribution::Uniform,
        (Some(DistArg::Normal), k) => Distribution::Normal {
            k: k.or(match file {
                Distribution::Normal { k } => Some(k),
                Distribution::Uniform => None,
            })
            .unwrap_or(3.0),
        },
        (None, Some(k)) => Distribution::Normal { k },
        (None, None) => file,
    }
}

/// `--format` values of reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Aligned text tables.
    Table,
    /// JSON (documented schema).
    Json,
}

/// Run a parsed command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<u8, tolalloc::Error> {
    match cli.command {
        Command::Analyze(args) => analyze::run(&args),
    }
}
