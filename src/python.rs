//! Python bindings: the native module `tolalloc._native` behind the `python` feature.
//!
//! A thin shell like the CLI: it reads problems with [`Problem::from_toml_str`], calls the
//! library, and hands back the JSON documents the CLI prints with `--format json` (as text; the
//! Python package `tolalloc` parses them). Python data for a problem is written out as the TOML
//! of the file format and parsed like a file, so validation and messages are the same.
//!
//! Errors become the Python exceptions of `tolalloc._errors`, carrying the CLI's message; no
//! panic crosses into Python (library calls run under [`catch_unwind`]).

use crate::error::Error;
use crate::error_model::Dimension;
use crate::kinematics::JointKind;
use crate::measures::{self, Distribution, Measure, Settings};
use crate::problem::{Model, Problem, apply_tolerances_json};
use crate::report;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

/// The Python module of the exception classes (plain Python, so they can have two bases).
const ERRORS_MODULE: &str = "tolalloc._errors";

/// The exception of one library error: the class by kind, the message as the CLI prints it
/// (without `error: `), the exit code, and for bad input the location.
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
        Error::Infeasible(_) => "InfeasibleError",
        Error::CheckFailed(_) => "CheckFailedError",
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

    /// The same problem with the tolerances of a JSON document as written by
    /// `tolalloc allocate --format json`; `name` stands for the document in messages.
    #[pyo3(signature = (json_text, name = "<tolerances>"))]
    fn with_tolerances(&self, py: Python<'_>, json_text: &str, name: &str) -> PyResult<PyProblem> {
        let mut inner = self.inner.clone();
        run(py, || apply_tolerances_json(&mut inner, json_text, name))?;
        Ok(PyProblem { inner })
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Free text from the file.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.inner.description.as_deref()
    }

    /// Where the numbers come from.
    #[getter]
    fn source(&self) -> Option<&str> {
        self.inner.source.as_deref()
    }

    /// The file it was read from, if any.
    #[getter]
    fn path(&self) -> Option<String> {
        self.inner.path.as_ref().map(|p| p.display().to_string())
    }

    /// `"chain"` or `"linear"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.model {
            Model::Chain { .. } => "chain",
            Model::Linear { .. } => "linear",
        }
    }

    /// Display units: `{"length": "mm", "angle": "deg"}`.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("length", self.inner.units.length.symbol())?;
        d.set_item("angle", self.inner.units.angle.symbol())?;
        Ok(d)
    }

    /// The error sources in source order: `name`, `group`, `dimension`, `tolerance` (display
    /// units, `None` when exact) and `unit`.
    #[getter]
    fn sources<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let p = &self.inner;
        let list = PyList::empty(py);
        for (s, t) in p.sources.iter().zip(&p.tolerances) {
            let d = PyDict::new(py);
            d.set_item("name", &s.name)?;
            d.set_item("group", s.group.name())?;
            d.set_item("dimension", dimension_name(s.dimension))?;
            d.set_item("tolerance", t.map(|t| p.units.from_si(s.dimension, t)))?;
            d.set_item("unit", p.units.symbol(s.dimension))?;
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
        match &p.model {
            Model::Chain { chain, poses } => {
                for pose in poses {
                    let q: Vec<f64> = pose
                        .q
                        .iter()
                        .zip(&chain.links)
                        .map(|(&q, l)| match l.joint {
                            JointKind::Revolute => p.units.from_si(Dimension::Angle, q),
                            JointKind::Prismatic => p.units.from_si(Dimension::Length, q),
                        })
                        .collect();
                    list.append((pose.name.as_str(), q))?;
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
        self.inner.allocation.is_some()
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        let size = match &p.model {
            Model::Chain { chain, poses } => {
                format!("{} joints, {} poses", chain.links.len(), poses.len())
            }
            Model::Linear { cases } => format!("{} cases", cases.len()),
        };
        format!(
            "Problem({:?}, {}, {} sources)",
            p.name,
            size,
            p.sources.len()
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
    match name {
        "paper" => Ok(Measure::Paper),
        "worst-case" => Ok(Measure::WorstCase),
        "rss" => Ok(Measure::Rss),
        other => Err(PyValueError::new_err(format!(
            "unknown measure {other:?}; expected \"paper\", \"worst-case\" or \"rss\""
        ))),
    }
}

/// The distribution from `dist` and `k`, else the file's: the rules of the CLI's `--dist` and
/// `--k` (`k` alone implies normal; normal without `k` keeps the file's k, else 3).
fn resolve_distribution(
    dist: Option<&str>,
    k: Option<f64>,
    file: Distribution,
) -> PyResult<Distribution> {
    if let Some(k) = k
        && !(k.is_finite() && k > 0.0)
    {
        return Err(PyValueError::new_err(format!(
            "k must be a positive number, found {k}"
        )));
    }
    let file_k = match file {
        Distribution::Normal { k } => Some(k),
        Distribution::Uniform => None,
    };
    match (dist, k) {
        (Some("uniform"), _) => Ok(Distribution::Uniform),
        (Some("normal"), k) => Ok(Distribution::Normal {
            k: k.or(file_k).unwrap_or(3.0),
        }),
        (Some(other), _) => Err(PyValueError::new_err(format!(
            "unknown distribution {other:?}; expected \"uniform\" or \"normal\""
        ))),
        (None, Some(k)) => Ok(Distribution::Normal { k }),
        (None, None) => Ok(file),
    }
}

/// Analyses a problem: the JSON document of `tolalloc analyze --format json`, as text.
#[pyfunction]
#[pyo3(signature = (problem, measure = None, dist = None, k = None))]
fn analyze(
    py: Python<'_>,
    problem: &PyProblem,
    measure: Option<&str>,
    dist: Option<&str>,
    k: Option<f64>,
) -> PyResult<String> {
    let p = &problem.inner;
    let settings = Settings {
        measure: measure.map_or(Ok(p.analysis.measure), parse_measure)?,
        distribution: resolve_distribution(dist, k, p.analysis.distribution)?,
    };
    run(py, || {
        let analysis = measures::analyze(p, &settings);
        let json = report::analysis::to_json(p, &analysis);
        Ok(serde_json::to_string(&json).expect("the analysis serialises"))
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
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(to_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
