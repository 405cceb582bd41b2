//! `tolalloc analyze`.

use super::{DistArg, FormatArg, MeasureArg, distribution};
use clap::Args;
use std::path::PathBuf;
use tolalloc::measures::{Settings, analyze};
use tolalloc::report::analysis::{to_json, to_text};
use tolalloc::{Error, Problem};

/// Arguments of `tolalloc analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The problem file (TOML).
    pub file: PathBuf,
    /// The accuracy measure; default: the file's `[analysis] measure`, else paper.
    #[arg(long, value_enum)]
    pub measure: Option<MeasureArg>,
    /// Distribution of source errors for `--measure rss`; default: the file's, else uniform.
    #[arg(long, value_enum)]
    pub dist: Option<DistArg>,
    /// Coverage factor of the normal distribution (t = k σ); implies `--dist normal`.
    #[arg(long)]
    pub k: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Tolerances to analyse instead of the file's: the JSON written by `tolalloc allocate`.
    #[arg(long)]
    pub tolerances: Option<PathBuf>,
}

/// Run `analyze`; prints the report on standard output.
pub fn run(args: &AnalyzeArgs) -> Result<u8, Error> {
    let mut problem = Problem::from_path(&args.file)?;
    if let Some(path) = &args.tolerances {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        tolalloc::problem::apply_tolerances_json(&mut problem, &text, &path.display().to_string())?;
    }
    let settings = Settings {
        measure: args.measure.map_or(problem.analysis.measure, Into::into),
        distribution: distribution(args.dist, args.k, problem.analysis.distribution),
    };
    let analysis = analyze(&problem, &settings);
    match args.format {
        FormatArg::Table => print!("{}", to_text(&problem, &analysis)),
        FormatArg::Json => {
            let json = serde_json::to_string_pretty(&to_json(&problem, &analysis))
                .expect("the analysis serialises");
            println!("{json}");
        }
    }
    Ok(0)
}
