//! The real `tolalloc` binary, run from the package folder, and the bundled files its tests
//! run it on.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The linear stack-up (a target of 0.1 mm).
pub const STACKUP: &str = "problems/stackup.toml";
/// The PUMA 560 of the paper, without an allocation.
pub const PUMA560: &str = "problems/puma560.toml";
/// The PUMA 560 with an `[allocation]`.
pub const PUMA560_ALLOC: &str = "problems/puma560_alloc.toml";

/// Runs the binary with `args`.
pub fn tolalloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tolalloc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// What a run wrote to standard error.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts the run was refused with exit code 2 (bad input or I/O) and said `words` on standard
/// error.
pub fn assert_refused(out: &Output, words: &str) {
    assert_eq!(out.status.code(), Some(2), "{}", stderr(out));
    assert!(stderr(out).contains(words), "{}", stderr(out));
}

/// The text of [`STACKUP`] with a target of 0.001 mm, which the fixed bearing tolerance alone
/// (0.012 mm, sensitivity 1) exceeds: infeasible.
pub fn infeasible_stackup() -> String {
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(STACKUP))
            .unwrap();
    let target = "target = \"0.1 mm\"";
    assert!(text.contains(target), "{STACKUP} has no {target}");
    text.replace(target, "target = \"0.001 mm\"")
}

/// A folder of this test's own under the target directory, removed at the end.
pub struct Folder(PathBuf);

impl Folder {
    pub fn new(name: &str) -> Folder {
        let path =
            Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{}-{name}", std::process::id()));
        std::fs::create_dir_all(&path).unwrap();
        Folder(path)
    }
    pub fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    /// The file `name` written with `contents`.
    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.file(name);
        std::fs::write(&path, contents).unwrap();
        path
    }
    /// Every file in the folder, sorted.
    pub fn listing(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for Folder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
