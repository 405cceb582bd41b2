//! `tolalloc analyze`.

use super::{DistributionArgs, Format, FormatArg, MeasureArg, TolerancesArgs, emit, load};
use clap::Args;
use std::path::PathBuf;
use tolalloc::Error;
use tolalloc::analysis::{PerCase, analyze};
use tolalloc::exchange;
use tolalloc::measures::Settings;
use tolalloc::report::analysis::{to_csv, to_json, to_text};
use tolalloc::report::calibration;
use tolalloc::report::workspace::survey_text;

/// The most poses `--format json` lists one by one without `--all-poses`.
const PER_POSE_LIMIT: usize = 100_000;

/// Arguments of `tolalloc analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The problem file (TOML).
    pub file: PathBuf,
    #[command(flatten)]
    pub measure: MeasureArg,
    #[command(flatten)]
    pub distribution: DistributionArgs,
    #[command(flatten)]
    pub format: FormatArg,
    #[command(flatten)]
    pub tolerances: TolerancesArgs,
    /// List every pose in --format json even beyond 100,000 poses (memory grows with the pose
    /// count; --format csv always lists every pose).
    #[arg(long)]
    pub all_poses: bool,
    /// Also the accuracy over the file's [workspace] region: the worst pose of each target, the
    /// statement from uniform poses, and the certified bound if [workspace.certify] asks for it.
    #[arg(long)]
    pub workspace: bool,
}

/// Run `analyze`; prints the report on standard output.
pub fn run(args: &AnalyzeArgs) -> Result<u8, Error> {
    let problem = load(&args.file, Some(&args.tolerances))?;
    let settings = Settings {
        measure: args.measure.measure.unwrap_or(problem.analysis().measure),
        distribution: args.distribution.resolve(problem.analysis().distribution)?,
    };
    // Every pose's figures cost memory in proportion to the pose count: kept only where they
    // are printed, and for JSON up to a size a person or script reads whole.
    let format = args.format.format;
    let per_case = match format {
        Format::Csv => PerCase::Keep,
        Format::Json if args.all_poses || problem.case_count() <= PER_POSE_LIMIT => PerCase::Keep,
        Format::Json | Format::Table => PerCase::Drop,
    };
    if args.workspace && format == Format::Csv {
        return Err(Error::argument(
            "--workspace",
            "the workspace survey has no CSV form: use --format table or json",
        ));
    }
    let survey = if args.workspace {
        Some(exchange::survey(&problem, settings)?)
    } else {
        None
    };
    let calibrated = match problem.calibration() {
        Some(_) => Some(tolalloc::calibrated::analyze(
            &problem, &settings, per_case,
        )?),
        None => None,
    };
    let analysis = match &calibrated {
        Some(c) => c.calibrated.clone(),
        None => analyze(&problem, &settings, per_case),
    };
    let text = match format {
        Format::Table => {
            let mut text = to_text(&problem, &analysis);
            if let Some(c) = &calibrated {
                calibration::analysis_text(&problem, c, &mut text);
            }
            if let Some(s) = &survey {
                text.push('\n');
                survey_text(&problem, s, &mut text);
            }
            text
        }
        Format::Json => {
            let doc = to_json(&problem, &analysis, survey.as_ref());
            match &calibrated {
                // Through a JSON value, so its keys are sorted; the plain analysis keeps the
                // order of its fields.
                Some(c) => tolalloc::report::json_text(&calibration::with_calibration(
                    &doc,
                    calibration::analysis_json(&problem, c),
                )),
                None => serde_json::to_string_pretty(&doc).expect("the analysis serialises") + "\n",
            }
        }
        Format::Csv => to_csv(&problem, &analysis),
    };
    emit(&text)?;
    Ok(0)
}
