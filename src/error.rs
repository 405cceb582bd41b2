//! The crate's error type and the exit code of each kind of failure.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong in the library.
///
/// Bad input is an error; so, for the command line, are an infeasible target, a failed solve and
/// a failed check, each with its own exit code ([`Error::exit_code`]).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem file or tolerance file that is not valid.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A file that could not be read or written.
    #[error("cannot access {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The solver stopped without an answer (iteration limit, numerical trouble).
    #[error("solver failed: {0}")]
    Solver(String),
    /// The targets cannot be met within the bounds.
    #[error("infeasible: {0}")]
    Infeasible(String),
    /// A check of an allocation (re-evaluation, Monte Carlo) did not pass.
    #[error("check failed: {0}")]
    CheckFailed(String),
}

impl Error {
    /// The process exit code for this error: 1 check failed, 2 bad input or I/O, 3 infeasible,
    /// 4 solver failure (0 is success).
    ///
    /// ```
    /// use tolalloc::Error;
    /// assert_eq!(Error::Infeasible("target 0.01 mm".into()).exit_code(), 3);
    /// ```
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::CheckFailed(_) => 1,
            Error::Input(_) | Error::Io { .. } => 2,
            Error::Infeasible(_) => 3,
            Error::Solver(_) => 4,
        }
    }
}

/// A mistake in an input file, located by file, line, column and key.
///
/// Displays as `file:line:column: key: message`, leaving out the parts that are unknown:
/// `problems/puma560.toml:14:9: chain.links[2].alpha: expected an angle such as "0.005 deg",
/// found "3 mm"`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputError {
    /// The file name as given by the caller.
    pub file: String,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// 1-based column (in characters), if known.
    pub column: Option<usize>,
    /// The key path (`chain.links[2].alpha`, array indices 0-based), if known.
    pub key: Option<String>,
    /// What was expected and what was found.
    pub message: String,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        f.write_str(": ")?;
        if let Some(key) = &self.key {
            write!(f, "{key}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for InputError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_error_reads_file_line_column_key_message() {
        let e = InputError {
            file: "problems/puma560.toml".into(),
            line: Some(14),
            column: Some(9),
            key: Some("chain.links[2].alpha".into()),
            message: "expected an angle such as \"0.005 deg\", found \"3 mm\"".into(),
        };
        assert_eq!(
            e.to_string(),
            "problems/puma560.toml:14:9: chain.links[2].alpha: expected an angle such as \
             \"0.005 deg\", found \"3 mm\""
        );
        let bare = InputError {
            line: None,
            column: None,
            key: None,
            ..e
        };
        assert_eq!(
            Error::from(bare).to_string(),
            "problems/puma560.toml: expected an angle such as \"0.005 deg\", found \"3 mm\""
        );
    }

    #[test]
    fn exit_codes_are_distinct_by_kind() {
        let io = Error::Io {
            path: "x".into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        };
        assert_eq!(io.exit_code(), 2);
        assert_eq!(Error::CheckFailed(String::new()).exit_code(), 1);
        assert_eq!(Error::Solver(String::new()).exit_code(), 4);
    }
}
