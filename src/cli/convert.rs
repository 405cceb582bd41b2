//! `tolalloc convert`.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tolalloc::conversion::{Target, convert};
use tolalloc::kinematics::Convention;
use tolalloc::{Error, Problem};

/// What `--to` converts to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum To {
    /// A URDF file and a problem file that refers to it (from a DH problem).
    Urdf,
    /// A modified (Craig) DH problem.
    Modified,
    /// A standard DH problem.
    Standard,
}

/// Arguments of `tolalloc convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The problem file (TOML) whose robot to convert.
    pub file: PathBuf,
    /// The model to write.
    #[arg(long, value_enum)]
    pub to: To,
    /// The folder to write the files into (created if missing).
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub out: PathBuf,
}

/// Run `convert`: writes the files and says what it wrote.
pub fn run(args: &ConvertArgs) -> Result<u8, Error> {
    let text = tolalloc::error::read_text(&args.file, "a problem file")?;
    let problem = Problem::from_toml_str_at(&text, &args.file)?;
    let target = match args.to {
        To::Urdf => Target::Urdf,
        To::Modified => Target::Dh(Convention::Modified),
        To::Standard => Target::Dh(Convention::Standard),
    };
    let stem = args
        .file
        .file_stem()
        .map_or("robot".into(), |s| s.to_string_lossy().into_owned());
    let converted = convert(&problem, &text, target, &stem)?;
    std::fs::create_dir_all(&args.out).map_err(|reason| Error::Io {
        path: args.out.clone(),
        reason,
    })?;
    let mut report = String::new();
    for (name, text) in &converted.files {
        let path = args.out.join(name);
        std::fs::write(&path, text).map_err(|reason| Error::Io {
            path: path.clone(),
            reason,
        })?;
        report.push_str(&format!("wrote {}\n", path.display()));
    }
    report.push_str(&format!(
        "checked: the forward kinematics of the written problem and of {} agree at {} poses within the joint limits (largest difference {:.3e} m, {:.3e} rad)\n",
        args.file.display(),
        converted.poses,
        converted.check.0,
        converted.check.1
    ));
    for note in &converted.notes {
        report.push_str(&format!("note: {note}\n"));
    }
    super::emit(&report)?;
    Ok(0)
}
