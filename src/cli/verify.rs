//! `tolalloc verify`: Monte Carlo of the nonlinear kinematics against the linear predictions.

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use tolalloc::Problem;
use tolalloc::measures::Distribution;
use tolalloc::verify::{MonteCarloOptions, VerifyError, format_table, histogram_svg, monte_carlo};

/// Arguments of `tolalloc verify`.
#[derive(Args, Debug, Clone)]
pub struct VerifyArgs {
    /// The problem file.
    pub file: PathBuf,
    /// Number of simulated robots; each is evaluated at every pose.
    #[arg(long, default_value_t = 100_000)]
    pub samples: u64,
    /// Seed of the random streams (the same seed gives the same report on any thread count).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Distribution of each source error.
    #[arg(long, value_enum, default_value_t = DistArg::Uniform)]
    pub dist: DistArg,
    /// Coverage factor of the normal distribution: t = k σ.
    #[arg(long, default_value_t = 3.0)]
    pub k: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Write an SVG histogram of the position error to this path.
    #[arg(long, value_name = "PATH.svg")]
    pub histogram: Option<PathBuf>,
}

/// `--dist`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DistArg {
    /// Uniform on ±t.
    Uniform,
    /// Normal with t = k σ.
    Normal,
}

/// `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Tables for people, in the problem's display units.
    Table,
    /// The whole report as JSON, SI units (m, rad).
    Json,
}

/// What can go wrong in `verify` after the problem is loaded.
#[derive(Debug, thiserror::Error)]
pub enum VerifyCommandError {
    /// The Monte Carlo rejected its inputs.
    #[error(transparent)]
    Verify(#[from] VerifyError),
    /// The report could not be serialised.
    #[error("cannot write the JSON report")]
    Json(#[from] serde_json::Error),
    /// Output could not be written.
    #[error("cannot write {path}")]
    Write {
        /// Where (`stdout` or the histogram's path).
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// A progress bar only for a person watching: stderr a terminal and not under CI.
fn progress_bar(samples: u64) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() || std::env::var_os("CI").is_some() {
        return None;
    }
    let bar = ProgressBar::new(samples);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} robots ({per_sec}, eta {eta})")
    {
        bar.set_style(style);
    }
    Some(bar)
}

/// Runs the Monte Carlo of `problem` (loaded from `args.file` by the caller) with its own
/// tolerances, and prints the report; the targets of its `[allocation]` section, if any, give the
/// within-target fraction.
pub fn run(args: &VerifyArgs, problem: &Problem) -> Result<(), VerifyCommandError> {
    let bar = progress_bar(args.samples);
    // Chunks finish slightly out of order across threads; never move the bar backwards.
    let progress = |n: u64| {
        if let Some(bar) = &bar {
            bar.set_position(n.max(bar.position()));
        }
    };
    let spec = problem.allocation.as_ref();
    let options = MonteCarloOptions {
        samples: args.samples,
        seed: args.seed,
        distribution: match args.dist {
            DistArg::Uniform => Distribution::Uniform,
            DistArg::Normal => Distribution::Normal { k: args.k },
        },
        target_position: spec.map(|s| s.target_position),
        target_orientation: spec.and_then(|s| s.target_orientation),
        progress: bar.as_ref().map(|_| &progress as &(dyn Fn(u64) + Sync)),
    };
    let report = monte_carlo(problem, &problem.tolerances, &options);
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let report = report?;

    let text = match args.format {
        Format::Table => format_table(&report, problem.units),
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|source| VerifyCommandError::Write {
            path: "stdout".into(),
            source,
        })?;
    if let Some(path) = &args.histogram {
        let svg = histogram_svg(&report, options.target_position, problem.units.length);
        std::fs::write(path, svg).map_err(|source| VerifyCommandError::Write {
            path: path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use tolalloc::kinematics::{Chain, Convention, Link};
    use tolalloc::problem::{AnalysisSettings, Model, Pose};

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        verify: VerifyArgs,
    }

    /// A planar 2R arm with both joint zero offsets toleranced at 0.1 mrad.
    fn two_link() -> Problem {
        let chain = Chain::new(
            Convention::Standard,
            vec![Link::revolute(0.0, 1.0, 0.0, 0.0); 2],
        );
        let sources = tolalloc::error_model::sources(&chain);
        let mut tolerances = vec![None; sources.len()];
        tolerances[3] = Some(1e-4);
        tolerances[7] = Some(1e-4);
        Problem {
            name: "2R".into(),
            description: None,
            source: None,
            path: None,
            units: Default::default(),
            model: Model::Chain {
                chain,
                poses: vec![Pose {
                    name: "bent".into(),
                    q: vec![0.3, 1.2],
                }],
            },
            sources,
            tolerances,
            analysis: AnalysisSettings::default(),
            allocation: None,
        }
    }

    #[test]
    fn defaults_match_the_documented_ones() {
        let args = Cli::parse_from(["verify", "p.toml"]).verify;
        assert_eq!((args.samples, args.seed, args.k), (100_000, 1, 3.0));
        assert_eq!((args.dist, args.format), (DistArg::Uniform, Format::Table));
    }

    #[test]
    fn writes_the_histogram() {
        let svg = std::env::temp_dir().join(format!("tolalloc-verify-{}.svg", std::process::id()));
        let svg_arg = svg.to_str().unwrap();
        let args = Cli::parse_from([
            "verify",
            "p.toml",
            "--samples",
            "500",
            "--dist",
            "normal",
            "--format",
            "json",
            "--histogram",
            svg_arg,
        ])
        .verify;
        run(&args, &two_link()).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        std::fs::remove_file(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.contains("linear RSS"));
    }
}
