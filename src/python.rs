//! Python bindings: the native module `tolalloc._native` behind the `python` feature.
//!
//! A thin shell like the CLI: it reads problems with [`Problem::from_toml_str`], calls the
//! library ([`analysis::analyze`], [`workflow::allocate`], [`allocate::pareto`],
//! [`verify::monte_carlo`]), and hands back the JSON documents the CLI prints with `--format
//! json` (as text; the Python package `tolalloc` parses them). Python data for a problem is written out as the TOML
//! of the file format and parsed like a file, so validation and messages are the same.
//!
//! Errors become the Python exceptions of `tolalloc._errors`, carrying the CLI's message; no
//! panic crosses into Python (library calls run under [`catch_unwind`]).

use crate::allocate::AllocateOptions;
use crate::analysis::{self, PerCase};
use crate::error::Error;
use crate::exchange;
use crate::measures::{Distribution, DistributionKind, Measure, Settings};
use crate::problem::{Model, Problem, Provenance};
use crate::report;
use crate::units;
use crate::units::Dimension;
use crate::verify::{self, MonteCarloOptions};
use crate::workflow::{self, Request, Simulation};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

/// The Python module of the exception classes (plain Python, so they can have two bases).
const ERRORS_MODULE: &str = "tolalloc._errors";

/// The exception of a library error: the class by kind, the message as the CLI prints it
/// (without `error: `), the exit code, and for bad input the location. An argument that cannot
/// be used is an `InputError` (a `ValueError`, as Python's own functions raise) whose `key` is
/// the argument's name and whose exit code is the command line's usage code.
fn to_py_err(py: Python<'_>, e: &Error) -> PyErr {
    let mut message = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        message.push_str(&format!(": {c}"));
        cause = c.source();
    }
    let class = match e {
        Error::Input(_) => "InputError",
        Error::Io { .. } => "FileError",
        Error::Solver(_) => "SolverError",
        Error::Argument { .. } => "InputError",
    };
    let build = || -> PyResult<PyErr> {
        let class = py.import(ERRORS_MODULE)?.getattr(class)?;
        let exc = class.call1((message.clone(),))?;
        exc.setattr("exit_code", e.exit_code())?;
        if let Error::Input(input) = e {
            exc.setattr("file", &input.file)?;
            exc.setattr("line", input.line)?;
            exc.setattr("column", input.column)?;
            exc.setattr("key", input.key.as_deref())?;
            exc.setattr("reason", &input.message)?;
        }
        if let Error::Argument { name, message } = e {
            exc.setattr("key", name)?;
            exc.setattr("reason", message)?;
        }
        if let Error::Io { path, .. } = e {
            exc.setattr("filename", path.display().to_string())?;
        }
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|import_failure| import_failure)
}

/// Runs a library call with the GIL released; a panic becomes a `TolallocError` naming it as an
/// internal error rather than unwinding into the interpreter.
fn run<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, Error> + Send) -> PyResult<T> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match outcome {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => Err(to_py_err(py, &e)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let class = py.import(ERRORS_MODULE)?.getattr("TolallocError")?;
            Err(PyErr::from_value(
                class.call1((format!("internal error: {what}"),))?,
            ))
        }
    }
}

/// A validated problem (the library's `Problem`). Immutable: functions that change tolerances
/// return a new one.
#[pyclass(name = "Problem", module = "tolalloc._native", frozen)]
#[derive(Clone)]
pub struct PyProblem {
    inner: Problem,
}

#[pymethods]
impl PyProblem {
    /// Reads and validates a problem file.
    #[staticmethod]
    fn from_path(py: Python<'_>, path: PathBuf) -> PyResult<PyProblem> {
        run(py, || Problem::from_path(&path)).map(|inner| PyProblem { inner })
    }

    /// Reads and validates a problem from TOML text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, name: &str) -> PyResult<PyProblem> {
        run(py, || Problem::from_toml_str(text, name)).map(|inner| PyProblem { inner })
    }

    /// Validates TOML text as the contents of the file at `path` (which is not read).
    #[staticmethod]
    fn from_toml_at(py: Python<'_>, text: &str, path: PathBuf) -> PyResult<PyProblem> {
        run(py, || Problem::from_toml_str_at(text, &path)).map(|inner| PyProblem { inner })
    }

    /// The same problem with the tolerances of a JSON document as written by
    /// `tolalloc allocate --format json`; `name` stands for the document in messages. The
    /// document must be a solved allocation of this problem unless `force`.
    #[pyo3(signature = (json_text, name = "<tolerances>", force = false))]
    fn with_tolerances(
        &self,
        py: Python<'_>,
        json_text: &str,
        name: &str,
        force: bool,
    ) -> PyResult<PyProblem> {
        let provenance = if force {
            Provenance::Any
        } else {
            Provenance::Solved
        };
        run(py, || {
            self.inner.with_tolerances_json(json_text, name, provenance)
        })
        .map(|inner| PyProblem { inner })
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Free text from the file.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.inner.description()
    }

    /// Where the numbers come from.
    #[getter]
    fn source(&self) -> Option<&str> {
        self.inner.citation()
    }

    /// The file it was read from, if any.
    #[getter]
    fn path(&self) -> Option<String> {
        self.inner.path().map(|p| p.display().to_string())
    }

    /// `"chain"` or `"linear"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.model() {
            Model::Chain { .. } => "chain",
            Model::Linear { .. } => "linear",
        }
    }

    /// Display units: `{"length": "mm", "angle": "deg"}`.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("length", self.inner.units().length.symbol())?;
        d.set_item("angle", self.inner.units().angle.symbol())?;
        Ok(d)
    }

    /// The error sources in source order: `name`, `group`, `dimension`, `tolerance` (display
    /// units, `None` when exact) and `unit`.
    #[getter]
    fn sources<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let p = &self.inner;
        let units = p.units();
        let list = PyList::empty(py);
        for spec in p.sources() {
            let s = spec.source();
            let d = PyDict::new(py);
            d.set_item("name", &s.name)?;
            d.set_item("group", s.group.name())?;
            d.set_item("dimension", dimension_name(s.dimension))?;
            d.set_item(
                "tolerance",
                spec.tolerance().map(|t| units.from_si(s.dimension, t)),
            )?;
            d.set_item("unit", units.symbol(s.dimension))?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The pose set of a chain as `(name, joint values in display units)`, or the case names of
    /// a linear model with empty joint lists.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let p = &self.inner;
        let list = PyList::empty(py);
        match p.model() {
            Model::Chain { poses, .. } => {
                for i in 0..poses.len() {
                    let q: Vec<f64> = poses
                        .q(i)
                        .iter()
                        .enumerate()
                        .map(|(j, &q)| p.units().from_si(p.joint_dimension(j), q))
                        .collect();
                    list.append((poses.name(i), q))?;
                }
            }
            Model::Linear { cases } => {
                for c in cases {
                    list.append((c.name.as_str(), Vec::<f64>::new()))?;
                }
            }
        }
        Ok(list)
    }

    /// Whether the problem has an `[allocation]` section.
    #[getter]
    fn has_allocation(&self) -> bool {
        self.inner.allocation().is_some()
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        let size = match p.model() {
            Model::Chain { chain, poses } => {
                format!("{} joints, {} poses", chain.links.len(), poses.len())
            }
            Model::Linear { cases } => format!("{} cases", cases.len()),
        };
        format!(
            "Problem({:?}, {}, {} sources)",
            p.name(),
            size,
            p.sources().len()
        )
    }
}

fn dimension_name(d: Dimension) -> &'static str {
    match d {
        Dimension::Length => "length",
        Dimension::Angle => "angle",
    }
}

fn parse_measure(name: &str) -> PyResult<Measure> {
    name.parse().map_err(PyValueError::new_err)
}

/// The distribution from `dist` and `k`, else the file's ([`Distribution::resolve`]).
fn resolve_distribution(
    dist: Option<&str>,
    k: Option<f64>,
    file: Distribution,
) -> PyResult<Distribution> {
    let kind = dist
        .map(|d| d.parse::<DistributionKind>())
        .transpose()
        .map_err(PyValueError::new_err)?;
    Distribution::resolve(kind, k, file).map_err(PyValueError::new_err)
}

/// A document as the CLI writes it, on one line (keys in alphabetical order).
fn compact(document: &impl serde::Serialize) -> String {
    serde_json::to_value(document)
        .expect("plain data serialises")
        .to_string()
}

/// Analyses a problem: the JSON document of `tolalloc analyze --format json`, as text.
#[pyfunction]
#[pyo3(name = "analyze", signature = (problem, measure = None, dist = None, k = None, workspace = false))]
fn py_analyze(
    py: Python<'_>,
    problem: &PyProblem,
    measure: Option<&str>,
    dist: Option<&str>,
    k: Option<f64>,
    workspace: bool,
) -> PyResult<String> {
    let p = &problem.inner;
    let settings = Settings {
        measure: measure.map_or(Ok(p.analysis().measure), parse_measure)?,
        distribution: resolve_distribution(dist, k, p.analysis().distribution)?,
    };
    run(py, || {
        let survey = workspace
            .then(|| exchange::survey(p, settings))
            .transpose()?;
        let analysis = analysis::analyze(p, &settings, PerCase::Keep);
        let mut json = report::analysis::to_json(p, &analysis);
        json.workspace = survey
            .as_ref()
            .map(|s| report::workspace::survey_json(p, s));
        let mut value = serde_json::to_value(&json).expect("the analysis serialises");
        if p.calibration().is_some() {
            let c = crate::calibrated::analyze(p, &settings, PerCase::Drop)?;
            value["calibration"] = report::calibration::analysis_json(p, &c);
        }
        Ok(value.to_string())
    })
}

/// A position target: a quantity string (`"0.4 mm"`) or a number in the problem's display
/// length unit, to metres.
fn target_length(problem: &Problem, what: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    let si = if let Ok(text) = value.extract::<String>() {
        units::parse_quantity(&text, Dimension::Length, &problem.units())
    } else if let Ok(x) = value.extract::<f64>() {
        units::bare_to_si(x, Dimension::Length, &problem.units())
    } else {
        return Err(PyTypeError::new_err(format!(
            "{what} must be a length such as \"0.4 mm\" or a number in {}, found {}",
            problem.units().length.symbol(),
            value.get_type().name()?
        )));
    };
    match si {
        Ok(si) if si > 0.0 => Ok(si),
        Ok(_) => Err(PyValueError::new_err(format!(
            "{what} must be a positive length, found {value}"
        ))),
        Err(e) => Err(PyValueError::new_err(format!("{what}: {e}"))),
    }
}

/// The allocation options of `measure`, `dist` and `k`.
fn allocate_options(
    problem: &Problem,
    measure: Option<&str>,
    dist: Option<&str>,
    k: Option<f64>,
) -> PyResult<AllocateOptions> {
    let measure = measure.map(parse_measure).transpose()?;
    let distribution = if dist.is_some() || k.is_some() {
        Some(resolve_distribution(
            dist,
            k,
            problem.analysis().distribution,
        )?)
    } else {
        None
    };
    Ok(AllocateOptions {
        measure,
        distribution,
        ..AllocateOptions::default()
    })
}

/// Allocates the cheapest tolerances: the JSON document of `tolalloc allocate --format json`,
/// as text. An infeasible target or a solver failure is the document's `status`. With
/// `verify`, the allocated tolerances are also simulated on that many robots (seed `seed`, the
/// problem's distribution) and the Monte Carlo report is the document's `monte_carlo`, as with
/// `--verify`.
#[pyfunction]
#[pyo3(name = "allocate", signature = (problem, measure = None, dist = None, k = None, target = None, verify = None, seed = 1, pose_set_only = false))]
#[allow(clippy::too_many_arguments)]
fn py_allocate(
    py: Python<'_>,
    problem: &PyProblem,
    measure: Option<&str>,
    dist: Option<&str>,
    k: Option<f64>,
    target: Option<&Bound<'_, PyAny>>,
    verify: Option<u64>,
    seed: u64,
    pose_set_only: bool,
) -> PyResult<String> {
    let p = &problem.inner;
    let mut options = allocate_options(p, measure, dist, k)?;
    options.target_position = target.map(|t| target_length(p, "target", t)).transpose()?;
    let request = Request {
        options,
        simulation: verify.map(|samples| Simulation {
            samples,
            seed,
            distribution: None,
        }),
        pose_set_only,
        ..Request::default()
    };
    run(py, || {
        if p.calibration().is_some() {
            let o = crate::calibrated::allocate(p, &request)?;
            let mut value = serde_json::to_value(report::allocation::document(p, &o.outcome))
                .expect("plain data serialises");
            value["calibration"] = report::calibration::allocation_json(p, &o);
            return Ok(value.to_string());
        }
        let outcome = workflow::allocate(p, &request, None)?;
        Ok(compact(&report::allocation::document(p, &outcome)))
    })
}

/// Allocates at `steps` position targets from `start` to `stop`: the JSON document of
/// `tolalloc pareto --format json`, as text.
#[pyfunction]
#[pyo3(name = "pareto", signature = (problem, start, stop, steps = 10, measure = None, dist = None, k = None, pose_set_only = false))]
#[allow(clippy::too_many_arguments)]
fn py_pareto(
    py: Python<'_>,
    problem: &PyProblem,
    start: &Bound<'_, PyAny>,
    stop: &Bound<'_, PyAny>,
    steps: usize,
    measure: Option<&str>,
    dist: Option<&str>,
    k: Option<f64>,
    pose_set_only: bool,
) -> PyResult<String> {
    let p = &problem.inner;
    let options = allocate_options(p, measure, dist, k)?;
    let (from, to) = (
        target_length(p, "start", start)?,
        target_length(p, "stop", stop)?,
    );
    run(py, || {
        workflow::pareto(p, &options, from, to, steps, pose_set_only)
            .map(|sweep| report::allocation::pareto_json(p, &sweep))
    })
}

/// Monte Carlo of the nonlinear kinematics with the problem's tolerances: the JSON document of
/// `tolalloc verify --format json` (display units), as text. `dist` and `k` as for `analyze`
/// (default: the problem's distribution).
#[pyfunction]
#[pyo3(name = "verify", signature = (problem, samples = 100_000, seed = 1, dist = None, k = None))]
fn py_verify(
    py: Python<'_>,
    problem: &PyProblem,
    samples: u64,
    seed: u64,
    dist: Option<&str>,
    k: Option<f64>,
) -> PyResult<String> {
    let p = &problem.inner;
    let distribution = resolve_distribution(dist, k, p.analysis().distribution)?;
    run(py, || {
        if p.calibration().is_some() {
            let r = crate::calibrated::verify(
                p,
                samples,
                seed,
                distribution,
                crate::verify::calibrated::DEFAULT_ITERATIONS,
            )?;
            return Ok(report::calibration::monte_carlo_json(p, &r).to_string());
        }
        let options = MonteCarloOptions::for_problem(p, samples, seed, distribution);
        let mc = verify::monte_carlo(p, &options)?;
        Ok(compact(&report::monte_carlo::document(&mc, p.units())))
    })
}

/// Chooses calibration poses: the JSON document of `tolalloc calibration-poses --format json`
/// with the `[calibration.poses]` TOML snippet under `toml`, as text.
#[pyfunction]
#[pyo3(name = "calibration_poses", signature = (problem, count, candidates = None, seed = 1, criterion = "d-optimal"))]
fn py_calibration_poses(
    py: Python<'_>,
    problem: &PyProblem,
    count: usize,
    candidates: Option<usize>,
    seed: u64,
    criterion: &str,
) -> PyResult<String> {
    let p = &problem.inner;
    let criterion: crate::calibration::poses::Criterion =
        criterion.parse().map_err(PyValueError::new_err)?;
    let source = match candidates {
        Some(count) => crate::calibrated::CandidateSource::Random { count, seed },
        None => crate::calibrated::CandidateSource::PoseSet,
    };
    run(py, || {
        let c = crate::calibrated::select_poses(p, count, source, criterion, seed)?;
        let mut value: serde_json::Value =
            serde_json::from_str(&report::calibration::poses_json(p, &c))
                .expect("a document this crate wrote");
        value["toml"] = serde_json::Value::String(report::calibration::poses_toml(p, &c));
        Ok(value.to_string())
    })
}

/// Writes Python data (dicts, lists, tuples, strings, numbers, booleans; `None` values of dict
/// keys are left out) as a TOML document.
#[pyfunction]
fn to_toml(data: &Bound<'_, PyAny>) -> PyResult<String> {
    match to_toml_value(data, "")? {
        toml::Value::Table(t) => toml::to_string(&t)
            .map_err(|e| PyValueError::new_err(format!("cannot write the problem as TOML: {e}"))),
        _ => Err(PyTypeError::new_err(
            "a problem must be a dict of its top-level keys",
        )),
    }
}

/// One Python value as TOML; `key` is its path, for messages.
fn to_toml_value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let at = |key: &str| {
        if key.is_empty() {
            String::new()
        } else {
            format!("{key}: ")
        }
    };
    // bool before int: Python's bool is an int.
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj.extract().map_err(|_| {
            PyValueError::new_err(format!("{}integer {obj} does not fit in 64 bits", at(key)))
        })?;
        return Ok(toml::Value::Integer(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let Ok(k) = k.extract::<String>() else {
                return Err(PyTypeError::new_err(format!(
                    "{}keys must be strings, found {}",
                    at(key),
                    k.repr()?
                )));
            };
            if v.is_none() {
                continue;
            }
            let path = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            table.insert(k, to_toml_value(&v, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut array = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            let item = item?;
            let path = format!("{key}[{i}]");
            if item.is_none() {
                return Err(PyValueError::new_err(format!(
                    "{path}: None has no TOML form"
                )));
            }
            array.push(to_toml_value(&item, &path)?);
        }
        return Ok(toml::Value::Array(array));
    }
    // numpy arrays and scalars, and anything else that can say what it is as plain data.
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return to_toml_value(&plain, key);
        }
    }
    Err(PyTypeError::new_err(format!(
        "{}cannot write a value of type {} in a problem (expected str, int, float, bool, dict or list)",
        at(key),
        obj.get_type().name()?
    )))
}

/// The native module `tolalloc._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProblem>()?;
    m.add_function(wrap_pyfunction!(py_analyze, m)?)?;
    m.add_function(wrap_pyfunction!(py_allocate, m)?)?;
    m.add_function(wrap_pyfunction!(py_pareto, m)?)?;
    m.add_function(wrap_pyfunction!(py_verify, m)?)?;
    m.add_function(wrap_pyfunction!(py_calibration_poses, m)?)?;
    m.add_function(wrap_pyfunction!(to_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
