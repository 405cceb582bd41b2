//! Where reports go and how the command line refuses what it cannot do: atomic `--out`, a
//! failed run that keeps an earlier result, counts that must be positive, a closed stderr.

use crate::binary::{
    Folder, PUMA560, PUMA560_ALLOC, STACKUP, assert_refused, infeasible_stackup, stderr, tolalloc,
};
use std::process::{Command, Stdio};

#[test]
fn out_is_written_whole_and_leaves_no_temporary_file() {
    let dir = Folder::new("out-whole");
    let out_path = dir.file("alloc.json");
    let o = out_path.to_str().unwrap();
    let run = tolalloc(&["allocate", STACKUP, "--format", "json", "--out", o]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    assert!(
        run.stdout.is_empty(),
        "the report went to the file, not stdout"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(doc["status"], "solved");
    assert_eq!(dir.listing(), ["alloc.json"]);
}

#[test]
fn an_infeasible_run_keeps_the_earlier_result() {
    let dir = Folder::new("out-keep");
    let out_path = dir.file("alloc.json");
    let o = out_path.to_str().unwrap();
    std::fs::write(&out_path, "earlier good result\n").unwrap();
    let tight = dir.write("tight.toml", infeasible_stackup());
    let run = tolalloc(&["allocate", tight.to_str().unwrap(), "--out", o]);
    assert_eq!(run.status.code(), Some(3));
    assert_eq!(
        std::fs::read_to_string(&out_path).unwrap(),
        "earlier good result\n"
    );
    assert!(stderr(&run).contains("was not written"), "{}", stderr(&run));
    // The report is not lost: it is on standard output.
    assert!(String::from_utf8_lossy(&run.stdout).contains("infeasible"));
    assert_eq!(dir.listing(), ["alloc.json", "tight.toml"]);
}

#[test]
fn out_refuses_the_input_file() {
    let dir = Folder::new("out-input");
    let problem = dir.file("p.toml");
    std::fs::copy(STACKUP, &problem).unwrap();
    let before = std::fs::read_to_string(&problem).unwrap();
    let p = problem.to_str().unwrap();
    let run = tolalloc(&["allocate", p, "--out", p]);
    assert_eq!(run.status.code(), Some(64));
    assert!(stderr(&run).contains("--out"), "{}", stderr(&run));
    assert_eq!(std::fs::read_to_string(&problem).unwrap(), before);
}

#[test]
fn an_unwritable_destination_fails_before_the_solve() {
    // A destination in a folder that does not exist: refused at once, with exit 2 (I/O).
    let run = tolalloc(&[
        "allocate",
        PUMA560_ALLOC,
        "--out",
        "no/such/folder/alloc.json",
    ]);
    assert_refused(&run, "no/such/folder");
    assert!(run.stdout.is_empty(), "nothing was solved");
}

#[cfg(unix)]
#[test]
fn out_keeps_the_permissions_of_the_file_and_follows_a_link() {
    use std::os::unix::fs::{PermissionsExt, symlink};
    let dir = Folder::new("out-mode");
    let real = dir.write("real.txt", "earlier\n");
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.file("link.txt");
    symlink("real.txt", &link).unwrap();
    let run = tolalloc(&["allocate", STACKUP, "--out", link.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    // The link still points to the file, which holds the report with its permissions.
    assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    let text = std::fs::read_to_string(&real).unwrap();
    assert!(text.contains("solved"), "{text}");
    let mode = std::fs::metadata(&real).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
    assert_eq!(dir.listing(), ["link.txt", "real.txt"]);

    // A new file gets what any new file gets from the process (umask 022 makes it 0644), not
    // the private mode of a temporary file.
    let fresh = dir.file("fresh.txt");
    let run = tolalloc(&["allocate", STACKUP, "--out", fresh.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let mode = std::fs::metadata(&fresh).unwrap().permissions().mode() & 0o777;
    assert_ne!(mode & 0o044, 0, "mode {mode:o}: readable only by its owner");
}

#[test]
fn a_folder_is_refused_as_a_destination_before_the_solve() {
    let dir = Folder::new("out-folder");
    let folder = dir.file("reports");
    std::fs::create_dir(&folder).unwrap();
    let f = folder.to_str().unwrap();
    for args in [
        &["allocate", PUMA560_ALLOC, "--out", f][..],
        &[
            "pareto", STACKUP, "--from", "0.1", "--to", "0.2", "--steps", "2", "--svg", f,
        ],
    ] {
        let run = tolalloc(args);
        assert_eq!(run.status.code(), Some(64), "{args:?}: {}", stderr(&run));
        assert!(stderr(&run).contains("is a folder"), "{}", stderr(&run));
        assert!(run.stdout.is_empty(), "nothing was solved");
    }
}

#[cfg(target_os = "linux")]
#[test]
fn a_device_as_destination_is_written_directly() {
    let run = tolalloc(&["allocate", STACKUP, "--out", "/dev/stdout"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    assert!(String::from_utf8_lossy(&run.stdout).contains("solved"));
}

#[test]
fn unreadable_files_are_named_in_words() {
    let dir = Folder::new("unreadable");
    let missing = dir.file("missing.toml");
    let run = tolalloc(&["analyze", missing.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    let e = stderr(&run);
    assert!(e.contains("missing.toml: no such file or folder"), "{e}");
    assert!(!e.contains("os error"), "{e}");
    let run = tolalloc(&["analyze", dir.file("").to_str().unwrap()]);
    assert_refused(&run, "it is a folder, not a file");
}

#[test]
fn a_tolerance_file_that_is_not_json_is_named_with_its_position() {
    let dir = Folder::new("bad-json");
    let cases: [(&str, &[u8], &str); 4] = [
        (
            "table.txt",
            b"allocation of PUMA 560 allocation: solved\n",
            "table.txt:1:1: not a JSON document",
        ),
        (
            "utf8.json",
            b"{\"tolerances\": [\n  {\"name\": \"a2\", \xff}]}",
            "utf8.json:2:18: invalid UTF-8 (byte 0xFF)",
        ),
        (
            "nan.json",
            b"{\"tolerances\": [{\"name\": \"a2\", \"value\": NaN}]}",
            "found NaN, which is not a JSON number",
        ),
        (
            "cut.json",
            b"{\"tolerances\": [{\"name\": \"a2\", \"value\": 1}",
            "invalid JSON: EOF while parsing",
        ),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.write(name, bytes);
        let run = tolalloc(&[
            "analyze",
            PUMA560_ALLOC,
            "--tolerances",
            path.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(2), "{name}");
        let e = stderr(&run);
        assert!(e.contains(expected), "{name}: {e}");
        assert!(!e.contains("expected value") && !e.contains("ident"), "{e}");
    }
}

#[test]
fn counts_must_be_positive_and_bounded() {
    for args in [
        &["allocate", STACKUP, "--verify", "0"][..],
        &["allocate", STACKUP, "--verify", "18446744073709551615"],
        &[
            "verify",
            "problems/planar2r.toml",
            "--samples",
            "18446744073709551615",
        ],
        &["verify", "problems/planar2r.toml", "--samples", "0"],
        &["verify", "problems/planar2r.toml", "--samples", "-5"],
        &[
            "pareto", STACKUP, "--from", "0.1", "--to", "0.2", "--steps", "0",
        ],
        &[
            "pareto",
            STACKUP,
            "--from",
            "0.1",
            "--to",
            "0.2",
            "--steps",
            "18446744073709551615",
        ],
    ] {
        let run = tolalloc(args);
        assert_eq!(run.status.code(), Some(64), "{args:?}: {}", stderr(&run));
        assert!(run.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn a_long_message_to_a_closed_stderr_does_not_panic() {
    // An unknown key 70,000 characters long: the message quotes it, more than a pipe holds, so
    // writing it to a pipe whose reader has gone fails (EPIPE) whatever the timing.
    let dir = Folder::new("closed-stderr");
    let problem = dir.write("long.toml", format!("{} = 1\n", "k".repeat(70_000)));
    let mut child = Command::new(env!("CARGO_BIN_EXE_tolalloc"))
        .arg("analyze")
        .arg(&problem)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(2), "bad input, not a panic (101)");
}

#[test]
fn pareto_targets_within_the_computable_range() {
    let run = tolalloc(&["pareto", STACKUP, "--from", "0.1", "--to", "1e300 mm"]);
    assert_eq!(run.status.code(), Some(64), "{}", stderr(&run));
    assert!(stderr(&run).contains("--stop"));
}

#[test]
fn tolerances_of_an_unsolved_or_foreign_allocation_are_refused() {
    let dir = Folder::new("readback");
    // An infeasible allocation of the stack-up: its tolerances are the lower bounds, no design.
    let tight = dir.write("tight.toml", infeasible_stackup());
    let run = tolalloc(&["allocate", tight.to_str().unwrap(), "--format", "json"]);
    assert_eq!(run.status.code(), Some(3));
    let infeasible = dir.write("infeasible.json", &run.stdout);
    let inf = infeasible.to_str().unwrap();
    let tight = tight.to_str().unwrap();
    let refused = tolalloc(&["analyze", tight, "--tolerances", inf]);
    assert_refused(&refused, "infeasible, not solved");
    let forced = tolalloc(&["analyze", tight, "--tolerances", inf, "--force"]);
    assert_eq!(forced.status.code(), Some(0), "{}", stderr(&forced));

    // A solved allocation of the PUMA given to another robot's file with the same sources.
    let run = tolalloc(&["allocate", PUMA560_ALLOC, "--format", "json"]);
    assert_eq!(run.status.code(), Some(0));
    let puma = dir.write("puma.json", &run.stdout);
    let other = dir.file("other.toml");
    let text = std::fs::read_to_string(PUMA560_ALLOC)
        .unwrap()
        .replace("name = \"PUMA 560 allocation\"", "name = \"another arm\"");
    std::fs::write(&other, text).unwrap();
    let refused = tolalloc(&[
        "verify",
        other.to_str().unwrap(),
        "--tolerances",
        puma.to_str().unwrap(),
        "--samples",
        "10",
    ]);
    assert_refused(&refused, "made for problem");
}

#[test]
fn messages_about_the_wrong_kind_of_problem_name_the_file() {
    let run = tolalloc(&["allocate", PUMA560]);
    assert_refused(&run, "problems/puma560.toml: allocation: ");
    for args in [
        &["verify", STACKUP, "--samples", "10"][..],
        &["allocate", STACKUP, "--verify", "10"],
    ] {
        let run = tolalloc(args);
        assert_refused(&run, "problems/stackup.toml: linear: ");
    }
}
