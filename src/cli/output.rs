//! Where reports go: standard output, or files written atomically.

use std::path::{Path, PathBuf};
use tolalloc::Error;

/// Where a report goes: standard output, or a file written atomically.
///
/// A file is prepared before any work is done, so that a destination that cannot be written
/// fails at once rather than after a long solve: a temporary file is created beside it (the
/// same folder, so the final rename cannot cross file systems) and renamed over it only when
/// the result is committed. A result that is not committed leaves an earlier file as it was.
///
/// A symbolic link is followed (the file it points to is replaced, the link stays), a file
/// written over keeps its permissions, and a new file gets the permissions any new file gets
/// (the process' umask). A destination that is not a regular file (`/dev/stdout`, a named
/// pipe) is opened before the work and written directly.
pub struct Destination {
    target: Target,
    /// The permissions of the file written over, kept by the new one.
    permissions: Option<std::fs::Permissions>,
}

enum Target {
    Stdout,
    /// A regular file (or none yet): `(where it goes, the temporary file beside it)`.
    Replace(PathBuf, Temporary),
    /// A device or pipe, opened.
    Direct(PathBuf, std::fs::File),
}

/// A file removed when dropped, unless it was renamed into place.
struct Temporary {
    path: PathBuf,
    file: Option<std::fs::File>,
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

impl Temporary {
    /// A new file in `folder`, named after `name`, created with the process' default permissions.
    fn create(folder: &Path, name: &std::ffi::OsStr) -> std::io::Result<Self> {
        use std::sync::atomic::{AtomicU32, Ordering};
        static COUNT: AtomicU32 = AtomicU32::new(0);
        loop {
            let mut file_name = std::ffi::OsString::from(format!(
                ".tolalloc-{}-{}-",
                std::process::id(),
                COUNT.fetch_add(1, Ordering::Relaxed)
            ));
            file_name.push(name);
            let path = folder.join(file_name);
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(file) => {
                    return Ok(Temporary {
                        path,
                        file: Some(file),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// Write `bytes`, give the file `permissions`, and rename it to `path`.
    fn persist(
        mut self,
        bytes: &[u8],
        permissions: Option<std::fs::Permissions>,
        path: &Path,
    ) -> std::io::Result<()> {
        use std::io::Write;
        let mut file = self
            .file
            .take()
            .expect("a temporary file is persisted once");
        let written = (|| {
            file.write_all(bytes)?;
            file.sync_all()?;
            if let Some(p) = permissions {
                file.set_permissions(p)?;
            }
            std::fs::rename(&self.path, path)
        })();
        if written.is_err() {
            let _ = std::fs::remove_file(&self.path);
        }
        written
    }
}

impl Destination {
    /// Standard output, or `path`, which must not be one of `inputs` nor a folder.
    pub fn prepare(path: Option<&Path>, option: &str, inputs: &[&Path]) -> Result<Self, Error> {
        let Some(path) = path else {
            return Ok(Destination {
                target: Target::Stdout,
                permissions: None,
            });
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
        let io = |reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        };
        // Where the report really goes: the file a link points to, if it exists.
        let (real, existing) = match std::fs::metadata(path) {
            Ok(meta) if meta.is_dir() => {
                return Err(Error::argument(
                    option,
                    format!(
                        "{} is a folder; expected the name of a file to write",
                        path.display()
                    ),
                ));
            }
            Ok(meta) if !meta.is_file() => {
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(io)?;
                return Ok(Destination {
                    target: Target::Direct(path.to_path_buf(), file),
                    permissions: None,
                });
            }
            Ok(meta) => (path.canonicalize().map_err(io)?, Some(meta)),
            Err(_) => (path.to_path_buf(), None),
        };
        let name = real.file_name().ok_or_else(|| {
            Error::argument(
                option,
                format!(
                    "expected the name of a file to write, found {}",
                    path.display()
                ),
            )
        })?;
        let folder = match real.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let temp = Temporary::create(folder, name).map_err(|e| {
            // The temporary file's own name means nothing to the user; its folder does.
            let why = if !folder.is_dir() {
                "does not exist".to_string()
            } else {
                format!(
                    "does not take a new file ({})",
                    tolalloc::error::io_reason(&e)
                )
            };
            io(std::io::Error::new(
                e.kind(),
                format!("the folder {} {why}", folder.display()),
            ))
        })?;
        Ok(Destination {
            target: Target::Replace(real, temp),
            permissions: existing.map(|m| m.permissions()),
        })
    }

    /// Write `text` and, for a file, put it in place.
    pub fn commit(self, text: &str) -> Result<(), Error> {
        use std::io::Write;
        match self.target {
            Target::Stdout => emit(text),
            Target::Replace(path, temp) => temp
                .persist(text.as_bytes(), self.permissions, &path)
                .map_err(|reason| Error::Io { path, reason }),
            Target::Direct(path, mut file) => file
                .write_all(text.as_bytes())
                .and_then(|()| file.flush())
                .map_err(|reason| Error::Io { path, reason }),
        }
    }

    /// For a file destination only: write what `text` makes and put it in place; standard
    /// output gets nothing.
    pub fn commit_file(self, text: impl FnOnce() -> String) -> Result<(), Error> {
        if matches!(self.target, Target::Stdout) {
            Ok(())
        } else {
            self.commit(&text())
        }
    }

    /// Leave a file destination untouched; `why` is said on standard error, and the report
    /// goes to standard output instead so it is not lost.
    pub fn withhold(self, text: &str, why: &str) -> Result<(), Error> {
        match &self.target {
            Target::Replace(path, _) | Target::Direct(path, _) => {
                warn(&format!("{} was not written: {why}", path.display()));
            }
            Target::Stdout => {}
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
            reason: e,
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
