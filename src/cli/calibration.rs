//! `tolalloc calibration-poses`: choose calibration poses that identify the calibrated sources
//! best ([`tolalloc::calibrated::select_poses`]).

use super::{Destination, Format, FormatArg, count, emit, load};
use clap::Args;
use std::path::PathBuf;
use tolalloc::Error;
use tolalloc::calibrated::{CandidateSource, select_poses};
use tolalloc::calibration::poses::Criterion;
use tolalloc::report::calibration as report;

/// Arguments of `tolalloc calibration-poses`.
#[derive(Debug, Args)]
pub struct CalibrationPosesArgs {
    /// The problem file (TOML) with a [calibration] section.
    pub file: PathBuf,
    /// Number of poses to choose.
    #[arg(long, value_name = "N", value_parser = count(100_000))]
    pub count: u64,
    /// Candidates: M random poses within the joint limits; without it, the file's pose set.
    #[arg(long, value_name = "M", value_parser = count(100_000))]
    pub candidates: Option<u64>,
    /// Seed of the random candidates and of the random subsets compared.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// What to maximise: d-optimal (log det of the information) or min-singular (the smallest
    /// singular value).
    #[arg(long, default_value = "d-optimal")]
    pub criterion: Criterion,
    #[command(flatten)]
    pub format: FormatArg,
    /// Also write the chosen poses as a [calibration.poses] TOML snippet to this path.
    #[arg(long, value_name = "PATH.toml")]
    pub toml: Option<PathBuf>,
}

/// Run `calibration-poses`.
pub fn run(args: &CalibrationPosesArgs) -> Result<u8, Error> {
    let snippet = Destination::prepare(args.toml.as_deref(), "--toml", &[&args.file])?;
    let problem = load(&args.file, None)?;
    let candidates = match args.candidates {
        Some(m) => CandidateSource::Random {
            count: m as usize,
            seed: args.seed,
        },
        None => CandidateSource::PoseSet,
    };
    let choice = select_poses(
        &problem,
        args.count as usize,
        candidates,
        args.criterion,
        args.seed,
    )?;
    let text = match args.format.format {
        Format::Table => report::poses_text(&problem, &choice),
        Format::Json => report::poses_json(&problem, &choice),
        Format::Csv => {
            return Err(Error::argument(
                "--format",
                "the pose choice is reported as table or json",
            ));
        }
    };
    emit(&text)?;
    snippet.commit_file(|| report::poses_toml(&problem, &choice))?;
    Ok(0)
}
