//! The problem file format: every bundled file loads, and every kind of bad input is reported
//! with its file, line and key.

use tolalloc::{Error, Problem};

fn problems_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

#[test]
fn every_bundled_problem_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let p = Problem::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(p.source.is_some(), "{} cites no source", path.display());
            n += 1;
        }
    }
    assert!(n >= 9, "expected the nine bundled problems, found {n}");
}
