//! # tolalloc
//!
//! Tolerance allocation for serial kinematic chains.
//!
//! A robot's tool point lands off target because every DH parameter is made to a tolerance. For
//! a chain with error sources `x` (link twists α, lengths a, offsets d, joint zero offsets θ, tool
//! offset, joint resolution) the linearised tool-pose error at pose `q` is `δ = J(q) · δx`, with
//! `J` the 6 × S parameter Jacobian ([`error_model::parameter_jacobian`]). Given tolerances
//! `|δxₛ| ≤ tₛ`, the [`measures`] turn `J` and `t` into repeatability and accuracy figures (the
//! paper's measure, a worst-case bound, an RSS estimate) and into the degree of influence of each
//! parameter group (Shiakolas, Conrad & Yih, section 3.5).
//!
//! Module map. Data flows up the picture; each layer imports only from the layers below it
//! (no module imports one above it, and there are no import circles):
//!
//! ```text
//!  cli/ · python        thin shells: arguments in, the reports of one library call out
//!  report/              tables, JSON, CSV and SVG of the typed results
//!  calibrated           a calibrated problem's workflows: analysis side by side, allocation
//!                       with the simulated check's rounds, calibration poses
//!  workflow · inspect · conversion
//!                       allocate → check → optional Monte Carlo: one Outcome, one exit code;
//!                       the robot probed at given joint values (frames, Jacobians, IK); a
//!                       problem's robot in the other model
//!  check · verify/      the check of an allocation (re-evaluation, certificate, degree of
//!                       influence); Monte Carlo of the nonlinear kinematics
//!  allocate/            presolve → rounds of constraint generation (build the conic program,
//!                       solve, certify, polish) → finish: the cheapest tolerances
//!  analysis/            the measures over a pose set, degree of influence
//!  problem/ · workspace/  the TOML file → raw structs → validation → Problem (SI, validated
//!                       once); workspace regions, inverse kinematics, worst-pose search, bounds
//!  calibration/         the linear model after calibration, identification, pose selection,
//!                       simulated calibration
//!  measures/ · cost/    paper, worst-case and RSS measures at one case; cost models and
//!                       their cone encodings
//!  conic/               the conic program as plain data, and its Clarabel adapter
//!  error_model/         error sources, influence matrices, parameter Jacobians, identifiability
//!  kinematics/ · urdf/  DH and frame chains, forward kinematics, conversion; URDF files
//!  units · limits · error · keyword
//!                       quantities and units at the edges; magnitude limits; the error type;
//!                       words from fixed lists (one table per enum: parsing, file keys, names)
//! ```
//!
//! | module | what it holds |
//! |---|---|
//! | [`units`] | quantity strings (`"0.005 in"`, `"0.005 deg"`) to SI, and SI back to display units |
//! | `keyword` | (inside the crate) one table of words per enum: its `FromStr`, its reading from a problem file, its name in reports |
//! | [`limits`] | the magnitudes a problem may hold, so that every figure stays finite |
//! | [`kinematics`] | DH conventions and chains, frame (URDF-style) chains, forward kinematics, DH ⇄ frame conversion |
//! | [`urdf`] | reading and writing URDF robot descriptions |
//! | [`error_model`] | error sources, influence matrices, the parameter Jacobian, identifiability |
//! | [`conic`] | the conic program of an allocation and its solution by Clarabel |
//! | [`measures`] | repeatability, accuracy and degree of influence at one case |
//! | [`cost`] | tolerance-cost models, their validation and cone encodings |
//! | [`problem`] | the TOML problem file: raw serde structs, then validation into [`Problem`]; bad input is an [`Error::Input`] that names file, line and key |
//! | [`workspace`] | regions of the workspace, inverse kinematics, worst-pose search and certified bounds |
//! | [`analysis`] | the measures over a problem's cases, streamed |
//! | [`allocate`] | the cheapest tolerances: presolve, constraint generation, certificate |
//! | [`check`] | the check of an allocation at every case, linear and nonlinear |
//! | [`verify`] | Monte Carlo of the nonlinear kinematics against the linear predictions |
//! | [`calibration`] | the error left after calibration: residual Jacobian, noise term, identification, pose selection, simulated identification |
//! | [`calibrated`] | the workflows of a problem with a `[calibration]` |
//! | [`workflow`] | allocation, check and Monte Carlo as one call with one typed outcome |
//! | [`inspect`] | a problem's robot at given joint values: tool frames, parameter Jacobians, error vectors, inverse kinematics, the worst pose |
//! | [`conversion`] | a problem's robot in the other model: DH as URDF, URDF as DH, checked |
//! | [`report`] | tables, JSON, CSV and SVG for people and scripts |
//!
//! With the `python` feature the crate also builds the native module of the Python package
//! `tolalloc` (see `python/` and `pyproject.toml`).
#![warn(missing_docs)]

pub mod allocate;
pub mod analysis;
pub mod calibrated;
pub mod calibration;
pub mod check;
pub mod conic;
pub mod conversion;
pub mod cost;
pub mod error;
pub mod error_model;
pub mod exchange;
pub mod inspect;
mod keyword;
pub mod kinematics;
pub mod limits;
pub mod measures;
pub mod problem;
#[cfg(feature = "python")]
mod python;
pub mod report;
#[cfg(test)]
mod test_support;
pub mod units;
pub mod urdf;
pub mod verify;
pub mod workflow;
pub mod workspace;

pub use error::{EXIT_USAGE, Error, InputError};
pub use problem::Problem;
