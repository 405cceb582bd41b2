//! Integration tests, one binary: the library on files in `problems/`, and the real `tolalloc`
//! binary on them.

mod allocate_reports;
mod binary;
mod calibration;
mod calibration_urdf;
mod cli;
mod cli_output;
mod finite;
mod hostile;
mod messages;
mod mutate;
mod problem_files;
mod urdf;
mod workspace;
