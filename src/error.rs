//! The crate's error type and the exit code of each kind of failure.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong in the library.
///
/// Bad input and unusable data are errors. An infeasible target, a solver that stops without an
/// answer and a failed check are *outcomes*, reported in an allocation's status; the command line
/// gives each its own exit code (1 check failed, 3 infeasible, 4 solver failure).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem file or tolerance file that is not valid, or a problem that cannot be used for
    /// what it is asked (no `[allocation]` to allocate, a linear model to simulate).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A file that could not be read or written.
    #[error("cannot access {}: {}", path.display(), io_reason(reason))]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason (displayed in words, see [`io_reason`]).
        reason: std::io::Error,
    },
    /// An argument of a library call (or a command-line option) that cannot be used.
    #[error("{name}: {message}")]
    Argument {
        /// The argument, as the caller named it (`--k`, `samples`).
        name: String,
        /// What is wrong with it.
        message: String,
    },
    /// The solver refused the program's data (a bug in the program builder: the data is
    /// checked before it is handed over).
    #[error("the solver rejected the program: {0}")]
    Solver(String),
    /// A long run stopped on request (Ctrl-C in the Python package, a cancel flag in the library).
    #[error("interrupted")]
    Interrupted,
}

/// Exit code of a usage error (sysexits' EX_USAGE).
pub const EXIT_USAGE: u8 = 64;

/// Exit code of an interrupted run (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

impl Error {
    /// An [`Error::Argument`].
    pub fn argument(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Argument {
            name: name.into(),
            message: message.into(),
        }
    }

    /// The process exit code for this error: 2 for bad input or I/O, 64 for an argument that
    /// cannot be used, 4 for data the solver refused, 130 for an interrupted run.
    ///
    /// ```
    /// use tolalloc::{Error, Problem};
    /// let e = Problem::from_toml_str("[chain]\nconvention = \"sideways\"", "p.toml").unwrap_err();
    /// assert_eq!(e.exit_code(), 2);
    /// ```
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) | Error::Io { .. } => 2,
            Error::Argument { .. } => EXIT_USAGE,
            Error::Solver(_) => 4,
            Error::Interrupted => EXIT_INTERRUPTED,
        }
    }
}

/// The reason of an I/O error in words: the operating system's reason without its error number
/// (`no such file or folder`, not `No such file or directory (os error 2)`), or the message of an
/// error made here.
pub fn io_reason(e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    if e.raw_os_error().is_none() {
        return e.to_string();
    }
    match e.kind() {
        ErrorKind::NotFound => "no such file or folder".into(),
        ErrorKind::PermissionDenied => "permission denied".into(),
        ErrorKind::IsADirectory => "it is a folder, not a file".into(),
        ErrorKind::NotADirectory => "a part of the path is a file, not a folder".into(),
        ErrorKind::ReadOnlyFilesystem => "the file system is read-only".into(),
        ErrorKind::StorageFull => "the disk is full".into(),
        ErrorKind::AlreadyExists => "it exists already".into(),
        kind => kind.to_string(),
    }
}

/// The contents of the text file at `path`, described as `what` in messages ("a JSON
/// document"): a file that cannot be read is an [`Error::Io`]; bytes that are not UTF-8 are an
/// [`InputError`] at the line and column of the first of them.
pub fn read_text(path: &std::path::Path, what: &str) -> Result<String, Error> {
    let bytes = std::fs::read(path).map_err(|reason| Error::Io {
        path: path.to_path_buf(),
        reason,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        Error::Input(InputError {
            file: path.display().to_string(),
            location: Some(utf8_location(e.as_bytes(), at)),
            key: None,
            message: invalid_utf8_message(e.as_bytes()[at], what),
        })
    })
}

/// `invalid UTF-8 (byte 0xFF): <what> must be UTF-8 text`.
pub(crate) fn invalid_utf8_message(byte: u8, what: &str) -> String {
    format!("invalid UTF-8 (byte 0x{byte:02X}): {what} must be UTF-8 text")
}

/// The 1-based line and column (in characters) of byte `at` of `bytes`, all valid UTF-8 before it.
pub(crate) fn utf8_location(bytes: &[u8], at: usize) -> Location {
    let before = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
    line_col(before, at)
}

/// A place in a text file: its 1-based line and column (in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
}

/// The place of byte `offset` of `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> Location {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    Location {
        line: before.matches('\n').count() + 1,
        column: before[line_start..].chars().count() + 1,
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
    /// Where in the file, if known.
    pub location: Option<Location>,
    /// The key path (`chain.links[2].alpha`, array indices 0-based), if known.
    pub key: Option<String>,
    /// What was expected and what was found.
    pub message: String,
}

impl InputError {
    /// An error about a whole section or key of `file`, with no line.
    pub fn at_key(file: &str, key: &str, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_string(),
            location: None,
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    /// The 1-based line, if known.
    pub fn line(&self) -> Option<usize> {
        self.location.map(|l| l.line)
    }

    /// The 1-based column (in characters), if known.
    pub fn column(&self) -> Option<usize> {
        self.location.map(|l| l.column)
    }
}

/// Writes `file:line:column: key: ` leaving out the parts that are unknown: the start of every
/// located message (problem files, URDF files).
pub(crate) fn write_location(
    f: &mut fmt::Formatter<'_>,
    file: &str,
    location: Option<Location>,
    key: Option<&str>,
) -> fmt::Result {
    f.write_str(file)?;
    if let Some(Location { line, column }) = location {
        write!(f, ":{line}:{column}")?;
    }
    f.write_str(": ")?;
    if let Some(key) = key {
        write!(f, "{key}: ")?;
    }
    Ok(())
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_location(f, &self.file, self.location, self.key.as_deref())?;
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
            location: Some(Location {
                line: 14,
                column: 9,
            }),
            key: Some("chain.links[2].alpha".into()),
            message: "expected an angle such as \"0.005 deg\", found \"3 mm\"".into(),
        };
        assert_eq!(
            e.to_string(),
            "problems/puma560.toml:14:9: chain.links[2].alpha: expected an angle such as \
             \"0.005 deg\", found \"3 mm\""
        );
        let bare = InputError {
            location: None,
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
            reason: std::io::Error::from(std::io::ErrorKind::NotFound),
        };
        assert_eq!(io.exit_code(), 2);
        assert_eq!(Error::Solver("refused".into()).exit_code(), 4);
        assert_eq!(Error::argument("--k", "must be positive").exit_code(), 64);
    }
}
