//! Where reports go: standard output, or files written atomically.

use std::path::{Path, PathBuf};
use tolalloc::Error;

/// Where a report goes: standard output, or a file written atomically.
///
/// A file is prepared before any work is done, so that a destination that cannot be written
/// fails at once rather than after a long solve: a temporary file is created beside it (the
/// same folder, so the final rename cannot cross file systems) and renamed over it only when
/// the result is committed. A result that is not committed leaves an earlier file as it was.
pub struct Destination {
    file: Option<(PathBuf, tempfile::NamedTempFile)>,
}

impl Destination {
    /// Standard output, or `path`, which must not be one of `inputs`.
    pub fn prepare(path: Option<&Path>, option: &str, inputs: &[&Path]) -> Result<Self, Error> {
        let Some(path) = path else {
            return Ok(Destination { file: None });
        };
        let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => a == b,
        };
        if let Some(input) = inputs.iter().find(|i| same(path, i)) {
            return Err(Error::argument(
                option,
                format!(
                    "{} is an input of this command; it would be overwritten by the report",
                    input.display()
                ),
            ));
        }
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let temp = tempfile::Builder::new()
            .prefix(".tolalloc-")
            .tempfile_in(folder)
            .map_err(|e| {
                // The temporary file's own name means nothing to the user; its folder does.
                let why = match e.kind() {
                    std::io::ErrorKind::NotFound => "does not exist".to_string(),
                    std::io::ErrorKind::PermissionDenied => "is not writable".to_string(),
                    kind => format!("cannot take a new file ({kind})"),
                };
                Error::Io {
                    path: path.to_path_buf(),
                    source: std::io::Error::new(
                        e.kind(),
                        format!("the folder {} {why}", folder.display()),
                    ),
                }
            })?;
        Ok(Destination {
            file: Some((path.to_path_buf(), temp)),
        })
    }

    /// Write `text` and, for a file, put it in place.
    pub fn commit(self, text: &str) -> Result<(), Error> {
        use std::io::Write;
        match self.file {
            None => emit(text),
            Some((path, mut temp)) => {
                let io = |source| Error::Io {
                    path: path.clone(),
                    source,
                };
                temp.write_all(text.as_bytes()).map_err(io)?;
                temp.as_file().sync_all().map_err(io)?;
                temp.persist(&path).map_err(|e| io(e.error))?;
                Ok(())
            }
        }
    }

    /// For a file destination only: write what `text` makes and put it in place; standard
    /// output gets nothing.
    pub fn commit_file(self, text: impl FnOnce() -> String) -> Result<(), Error> {
        if self.file.is_some() {
            self.commit(&text())
        } else {
            Ok(())
        }
    }

    /// Leave a file destination untouched; `why` is said on standard error, and the report
    /// goes to standard output instead so it is not lost.
    pub fn withhold(self, text: &str, why: &str) -> Result<(), Error> {
        if let Some((path, _)) = &self.file {
            warn(&format!("{} was not written: {why}", path.display()));
        }
        emit(text)
    }
}

/// A line on standard error that cannot fail: a closed or full stderr is not worth a panic.
pub fn warn(message: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{message}");
}

/// Write `text` to standard output. A closed pipe (`tolalloc ... | head`) is not an error: the
/// reader has what it wanted.
pub fn emit(text: &str) -> Result<(), Error> {
    emit_with(|out| {
        let _ = out.write_str(text);
    })
}

/// Write to standard output piece by piece through `write`, buffered, so that a long report is
/// never held whole as text; errors as for [`emit`].
pub fn emit_with(write: impl FnOnce(&mut dyn std::fmt::Write)) -> Result<(), Error> {
    use std::io::Write;
    let mut out = Stdout {
        inner: std::io::BufWriter::new(std::io::stdout().lock()),
        error: None,
    };
    write(&mut out);
    let flushed = out.inner.flush();
    match out.error.map_or(flushed, Err) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::Io {
            path: "standard output".into(),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// Standard output as a [`std::fmt::Write`]: the first I/O error is kept and ends the writing.
struct Stdout<W: std::io::Write> {
    inner: W,
    error: Option<std::io::Error>,
}

impl<W: std::io::Write> std::fmt::Write for Stdout<W> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        if self.error.is_some() {
            return Err(std::fmt::Error);
        }
        self.inner.write_all(s.as_bytes()).map_err(|e| {
            self.error = Some(e);
            std::fmt::Error
        })
    }
}
