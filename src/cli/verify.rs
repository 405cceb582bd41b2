//! `tolalloc verify`: Monte Carlo of the nonlinear kinematics against the linear predictions.

use super::{
    Destination, DistributionArgs, Format, FormatArg, TolerancesArgs, count, emit_with, load,
};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use tolalloc::Error;
use tolalloc::report::histogram_svg::histogram_svg;
use tolalloc::report::monte_carlo as report;
use tolalloc::verify::{MonteCarloOptions, monte_carlo};

/// Arguments of `tolalloc verify`.
#[derive(Args, Debug, Clone)]
pub struct VerifyArgs {
    /// The problem file.
    pub file: PathBuf,
    #[command(flatten)]
    pub tolerances: TolerancesArgs,
    /// Number of simulated robots; each is evaluated at every pose.
    #[arg(long, default_value_t = 100_000, value_parser = count(tolalloc::limits::MAX_SAMPLES))]
    pub samples: u64,
    /// Seed of the random streams (the same seed gives the same report on any thread count).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub distribution: DistributionArgs,
    #[command(flatten)]
    pub format: FormatArg,
    /// Write an SVG histogram of the position error to this path.
    #[arg(long, value_name = "PATH.svg")]
    pub histogram: Option<PathBuf>,
    /// Gauss-Newton steps of each simulated calibration (problems with a [calibration]).
    #[arg(long, default_value_t = tolalloc::verify::calibrated::DEFAULT_ITERATIONS as u64, value_parser = count(50))]
    pub iterations: u64,
}

/// A progress bar only for a person watching: stderr a terminal and not under CI.
pub fn progress_bar(samples: u64) -> Option<ProgressBar> {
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

/// The Monte Carlo's progress callback for `bar`. Chunks finish slightly out of order across
/// threads; the bar never moves backwards.
pub fn progress(bar: &Option<ProgressBar>) -> impl Fn(u64) + Sync + '_ {
    move |n: u64| {
        if let Some(bar) = bar {
            bar.set_position(n.max(bar.position()));
        }
    }
}

/// `tolalloc verify`: print the report, write the histogram if asked.
pub fn run(args: &VerifyArgs) -> Result<u8, Error> {
    let histogram = Destination::prepare(args.histogram.as_deref(), "--histogram", &[&args.file])?;
    let problem = load(&args.file, Some(&args.tolerances))?;
    let distribution = args.distribution.resolve(problem.analysis().distribution)?;
    if problem.calibration().is_some() {
        return run_calibrated(args, &problem, distribution, histogram);
    }
    let bar = progress_bar(args.samples);
    let progress = progress(&bar);
    let mut options =
        MonteCarloOptions::for_problem(&problem, args.samples, args.seed, distribution);
    options.watch.progress = bar.as_ref().map(|_| &progress as _);
    let mc = monte_carlo(&problem, &options);
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let mc = mc?;
    let units = problem.units();
    emit_with(|out| match args.format.format {
        Format::Table => report::write_table(&mc, units, out),
        Format::Json => report::write_json(&mc, units, out),
        Format::Csv => report::write_csv(&mc, units, out),
    })?;
    let target = problem.allocation().map(|s| s.target_position);
    histogram.commit_file(|| histogram_svg(&mc, target, units.length))?;
    Ok(0)
}

/// `verify` of a problem with a `[calibration]`: the Monte Carlo of calibrated robots, its
/// summary (the nonlinear and the linear errors of the same robots, the identification's
/// settings) before the plain verify's report of the same errors (per pose, beside the linear
/// calibrated model's figures), in the plain verify's formats and with its histogram.
fn run_calibrated(
    args: &VerifyArgs,
    problem: &tolalloc::Problem,
    distribution: tolalloc::measures::Distribution,
    histogram: Destination,
) -> Result<u8, Error> {
    use tolalloc::report::calibration as cal;
    let r = tolalloc::calibrated::verify(
        problem,
        args.samples,
        args.seed,
        distribution,
        args.iterations as usize,
    )?;
    let units = problem.units();
    emit_with(|out| match args.format.format {
        Format::Table => {
            let mut text = String::new();
            cal::monte_carlo_text(problem, &r, &mut text);
            let _ = out.write_str(&text);
            let _ = out.write_str(
                "\nThe same robots pose by pose (linear columns: the calibrated model's residual and noise)\n",
            );
            report::write_table(&r.monte_carlo, units, out);
        }
        Format::Json => {
            let _ = out.write_str(&tolalloc::report::json_text(&cal::verify_json(problem, &r)));
        }
        Format::Csv => report::write_csv(&r.monte_carlo, units, out),
    })?;
    let target = problem.allocation().map(|s| s.target_position);
    histogram.commit_file(|| histogram_svg(&r.monte_carlo, target, units.length))?;
    Ok(0)
}
