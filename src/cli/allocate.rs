//! `tolalloc allocate` and `tolalloc pareto`: arguments and printing around
//! [`tolalloc::workflow`] and [`tolalloc::allocate::pareto`]; the reports themselves are
//! [`tolalloc::report::allocation`].

use super::{Destination, Format, FormatArg, MeasureArg, count, length_option, load};
use clap::Args;
use std::path::PathBuf;
use tolalloc::Error;
use tolalloc::allocate::{AllocateOptions, TargetSweep};
use tolalloc::report::allocation as report;
use tolalloc::report::pareto_svg::pareto_svg;
use tolalloc::verify::Watch;
use tolalloc::workflow::{self, Request, Simulation};

/// Most targets of one sweep: each is a whole allocation.
const MAX_STEPS: u64 = 10_000;

/// Allocate the cheapest tolerances that meet the problem's accuracy targets.
#[derive(Args, Debug, Clone)]
pub struct AllocateArgs {
    /// The problem file (TOML) with an [allocation] section.
    pub file: PathBuf,
    #[command(flatten)]
    pub measure: MeasureArg,
    #[command(flatten)]
    pub format: FormatArg,
    /// Write the report to this file instead of standard output (only when the allocation is
    /// solved and checked; a file from an earlier run is otherwise left as it is).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// Also simulate N as-built robots with the allocated tolerances (Monte Carlo on the
    /// nonlinear kinematics, errors drawn as the file's [analysis] distribution says).
    #[arg(long, value_name = "N", value_parser = count(tolalloc::limits::MAX_SAMPLES))]
    pub verify: Option<u64>,
    /// Seed of the Monte Carlo of `--verify`.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Allocate over the pose set alone, ignoring the file's [workspace] region.
    #[arg(long)]
    pub pose_set_only: bool,
}

/// Sweep the position target and report the cost of accuracy.
#[derive(Args, Debug, Clone)]
pub struct ParetoArgs {
    /// The problem file (TOML) with an [allocation] section.
    pub file: PathBuf,
    /// First position target: a quantity ("0.2 mm") or a number in the file's length unit
    /// (also --from, the name of earlier versions).
    #[arg(long, value_name = "X", visible_alias = "from")]
    pub start: String,
    /// Last position target, as --start (also --to).
    #[arg(long, value_name = "Y", visible_alias = "to")]
    pub stop: String,
    /// Number of targets, both ends included (1 to 10000).
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = count(MAX_STEPS))]
    pub steps: u64,
    #[command(flatten)]
    pub measure: MeasureArg,
    #[command(flatten)]
    pub format: FormatArg,
    /// Also write the cost-of-accuracy curve as SVG to this file.
    #[arg(long, value_name = "PATH")]
    pub svg: Option<PathBuf>,
    /// Allocate over the pose set alone, ignoring the file's [workspace] region.
    #[arg(long)]
    pub pose_set_only: bool,
}

/// `tolalloc allocate`: print (or write) the report; returns the exit code of the outcome.
pub fn run_allocate(args: &AllocateArgs) -> Result<u8, Error> {
    let out = Destination::prepare(args.out.as_deref(), "--out", &[&args.file])?;
    let problem = load(&args.file, None)?;
    let request = Request {
        options: AllocateOptions {
            measure: args.measure.measure,
            ..AllocateOptions::default()
        },
        simulation: args.verify.map(|samples| Simulation {
            samples,
            seed: args.seed,
            distribution: None,
        }),
        pose_set_only: args.pose_set_only,
        ..Request::default()
    };
    if problem.calibration().is_some() {
        return run_calibrated(args, &problem, &request, out);
    }
    let bar = args.verify.and_then(super::verify::progress_bar);
    let progress = super::verify::progress(&bar);
    let watch = Watch {
        progress: bar.as_ref().map(|_| &progress as _),
        cancel: None,
    };
    let outcome = workflow::allocate(&problem, &request, watch)?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let text = match args.format.format {
        Format::Table => report::table(&problem, &outcome),
        Format::Json => report::json(&problem, &outcome),
        Format::Csv => report::csv(&problem, &outcome.allocation),
    };
    let code = outcome.exit_code();
    if code == 0 {
        out.commit(&text)?;
    } else {
        // An earlier good result in the file is worth more than this one.
        let status = outcome.allocation.status.name();
        out.withhold(&text, &format!("the allocation is {status}"))?;
    }
    Ok(code)
}

/// `allocate` of a problem with a `[calibration]`: the calibrated allocation, the uncalibrated
/// one beside it and, with `--verify`, the loop of the simulated check.
fn run_calibrated(
    args: &AllocateArgs,
    problem: &tolalloc::Problem,
    request: &Request,
    out: Destination,
) -> Result<u8, Error> {
    use tolalloc::report::calibration as cal;
    let o = tolalloc::calibrated::allocate(problem, request)?;
    let text = match args.format.format {
        Format::Table => {
            let mut text = report::table(problem, &o.outcome);
            cal::allocation_text(problem, &o, &mut text);
            text
        }
        Format::Json => tolalloc::report::json_text(&cal::with_calibration(
            &report::document(problem, &o.outcome),
            cal::allocation_json(problem, &o),
        )),
        Format::Csv => report::csv(problem, &o.outcome.allocation),
    };
    let code = o.exit_code();
    if code == 0 {
        out.commit(&text)?;
    } else {
        let status = o.outcome.allocation.status.name();
        out.withhold(&text, &format!("the allocation is {status}"))?;
    }
    Ok(code)
}

/// `tolalloc pareto`: print the sweep, write the SVG if asked; returns the exit code.
pub fn run_pareto(args: &ParetoArgs) -> Result<u8, Error> {
    let svg = Destination::prepare(args.svg.as_deref(), "--svg", &[&args.file])?;
    let problem = load(&args.file, None)?;
    let from = length_option("--start", &args.start, &problem)?;
    let to = length_option("--stop", &args.stop, &problem)?;
    let options = AllocateOptions {
        measure: args.measure.measure,
        ..AllocateOptions::default()
    };
    let targets = TargetSweep::new(from, to, args.steps as usize)?;
    let sweep = workflow::pareto(&problem, &options, &targets, args.pose_set_only)?;
    let text = match args.format.format {
        Format::Table => report::pareto_table(&problem, &sweep),
        Format::Json => report::pareto_json(&problem, &sweep),
        Format::Csv => report::pareto_csv(&problem, &sweep),
    };
    super::emit(&text)?;
    let title = format!(
        "Cost of accuracy: {} ({} measure)",
        problem.name(),
        sweep.measure().name()
    );
    svg.commit_file(|| pareto_svg(&sweep.costs(), problem.units().length, &title))?;
    Ok(sweep.exit_code())
}
