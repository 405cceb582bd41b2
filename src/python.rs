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

use crate::allocate::{AllocateOptions, TargetSweep};
use crate::analysis::{self, PerCase};
use crate::error::Error;
use crate::exchange;
use crate::inspect;
use crate::measures::{Distribution, DistributionKind, Measure, Settings};
use crate::problem::{Model, Problem, Provenance};
use crate::report;
use crate::units;
use crate::units::{Dimension, Quantity};
use crate::verify::{self, MonteCarloOptions, Watch};
use crate::workflow::{self, Request, Simulation};
use crate::workspace::{
    IkOptions, LocalMaximum, OrientationTarget, PoseTarget, SearchOptions, Target,
};
use nalgebra::{Matrix3, Vector3};
use pyo3::exceptions::{PyKeyboardInterrupt, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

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
        Error::Interrupted => return PyKeyboardInterrupt::new_err(message),
    };
    let build = || -> PyResult<PyErr> {
        let class = py.import(ERRORS_MODULE)?.getattr(class)?;
        let exc = class.call1((message.clone(),))?;
        exc.setattr("exit_code", e.exit_code())?;
        if let Error::Input(input) = e {
            exc.setattr("file", &input.file)?;
            exc.setattr("line", input.line())?;
            exc.setattr("column", input.column())?;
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
    finish(py, outcome)
}

/// The result of a library call run under [`catch_unwind`], as Python sees it.
fn finish<T>(py: Python<'_>, outcome: std::thread::Result<Result<T, Error>>) -> PyResult<T> {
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

/// How often a long run looks at Python's signals and calls the progress callback.
const POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// Runs a long library call on a thread of its own (on a rayon pool of `threads` threads, if
/// given) while this thread, holding the GIL only between naps of [`POLL`], checks Python's
/// signals and calls `progress(done, total)` when the count of robots simulated has moved. A
/// `KeyboardInterrupt` (Ctrl-C, Jupyter's interrupt) or an exception raised by the callback
/// stops the run through its cancel flag and is raised once the run has stopped.
fn run_watched<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    total: u64,
    f: impl FnOnce(Watch<'_>) -> Result<T, Error> + Send,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => {
            return Err(to_py_err(
                py,
                &Error::argument("threads", "expected at least 1 thread"),
            ));
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| PyValueError::new_err(format!("threads: {e}")))?,
        ),
        None => None,
    };
    let cancel = AtomicBool::new(false);
    let done = AtomicU64::new(0);
    let count = |n: u64| {
        done.fetch_max(n, Ordering::Relaxed);
    };
    let watch = Watch {
        progress: Some(&count),
        cancel: Some(&cancel),
    };
    let work = || {
        catch_unwind(AssertUnwindSafe(|| match &pool {
            Some(pool) => pool.install(|| f(watch)),
            None => f(watch),
        }))
    };
    std::thread::scope(|scope| {
        let worker = scope.spawn(work);
        let mut raised: Option<PyErr> = None;
        let mut reported = 0;
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(POLL));
            if raised.is_some() {
                continue;
            }
            let step = py.check_signals().and_then(|()| {
                let n = done.load(Ordering::Relaxed);
                match progress {
                    Some(callback) if n != reported => {
                        reported = n;
                        callback.call1((n, total)).map(|_| ())
                    }
                    _ => Ok(()),
                }
            });
            if let Err(e) = step {
                cancel.store(true, Ordering::Relaxed);
                raised = Some(e);
            }
        }
        let outcome = worker.join().unwrap_or_else(Err);
        if let Some(e) = raised {
            return Err(e);
        }
        if let Some(callback) = progress
            && matches!(outcome, Ok(Ok(_)))
            && reported != total
        {
            callback.call1((total, total))?;
        }
        finish(py, outcome)
    })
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

    /// The same problem judged at the poses `q` (joint values pose after pose, flat, in the
    /// display units: angle unit for revolute joints, length unit for prismatic ones) instead
    /// of its pose set; each within the joint limits.
    fn with_poses(&self, py: Python<'_>, q: Vec<f64>) -> PyResult<PyProblem> {
        let si = joints_to_si(&self.inner, &q);
        run(py, || self.inner.with_poses(&si, "poses")).map(|inner| PyProblem { inner })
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
            d.set_item("dimension", crate::units::dimension_name(s.dimension))?;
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

    /// Number of joints of a chain; `None` for a linear model.
    #[getter]
    fn dof(&self) -> Option<usize> {
        self.inner.robot().map(|r| r.dof())
    }

    /// Whether the problem has an `[allocation]` section.
    #[getter]
    fn has_allocation(&self) -> bool {
        self.inner.allocation().is_some()
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        let size = match p.model() {
            Model::Chain { robot, poses } => {
                format!("{} joints, {} poses", robot.dof(), poses.len())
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

/// The `measure`, `dist` and `k` arguments of the functions that take all three, as the Python
/// package passes them: a dict `{"measure": ..., "dist": ..., "k": ...}`, each `None` for the
/// file's.
struct MeasureArgs {
    measure: Option<String>,
    dist: Option<String>,
    k: Option<f64>,
}

impl<'py> FromPyObject<'_, 'py> for MeasureArgs {
    type Error = PyErr;

    /// A type error names the argument, as it would if each were a keyword of its own.
    fn extract(settings: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let settings = settings.cast::<PyDict>()?;
        fn item<'py, T: for<'a> FromPyObject<'a, 'py, Error = PyErr>>(
            settings: &Bound<'py, PyDict>,
            name: &str,
        ) -> PyResult<Option<T>> {
            let Some(value) = settings.get_item(name)? else {
                return Ok(None);
            };
            value.extract::<Option<T>>().map_err(|e| {
                let py = settings.py();
                if e.is_instance_of::<PyTypeError>(py) {
                    PyTypeError::new_err(format!("argument '{name}': {}", e.value(py)))
                } else {
                    e
                }
            })
        }
        Ok(MeasureArgs {
            measure: item(&settings, "measure")?,
            dist: item(&settings, "dist")?,
            k: item(&settings, "k")?,
        })
    }
}

impl MeasureArgs {
    /// The measure of `measure` and the distribution of `dist` and `k`, each else the file's.
    fn settings(&self, problem: &Problem) -> PyResult<Settings> {
        Ok(Settings {
            measure: self
                .measure
                .as_deref()
                .map_or(Ok(problem.analysis().measure), parse_measure)?,
            distribution: self.distribution(problem)?,
        })
    }

    /// The distribution of `dist` and `k`, else the file's.
    fn distribution(&self, problem: &Problem) -> PyResult<Distribution> {
        resolve_distribution(
            self.dist.as_deref(),
            self.k,
            problem.analysis().distribution,
        )
    }

    /// The allocation options: the measure and distribution given, `None` for those not given
    /// (the allocation takes the file's).
    fn allocate_options(&self, problem: &Problem) -> PyResult<AllocateOptions> {
        let measure = self.measure.as_deref().map(parse_measure).transpose()?;
        let distribution = if self.dist.is_some() || self.k.is_some() {
            Some(self.distribution(problem)?)
        } else {
            None
        };
        Ok(AllocateOptions {
            measure,
            distribution,
            ..AllocateOptions::default()
        })
    }
}

/// A document as the CLI writes it, on one line (keys in alphabetical order).
fn compact(document: &impl serde::Serialize) -> String {
    serde_json::to_value(document)
        .expect("plain data serialises")
        .to_string()
}

/// Analyses a problem: the JSON document of `tolalloc analyze --format json`, as text.
#[pyfunction]
#[pyo3(name = "analyze", signature = (problem, measure_args, workspace = false))]
fn py_analyze(
    py: Python<'_>,
    problem: &PyProblem,
    measure_args: MeasureArgs,
    workspace: bool,
) -> PyResult<String> {
    let p = &problem.inner;
    let settings = measure_args.settings(p)?;
    run(py, || {
        let survey = workspace
            .then(|| exchange::survey(p, settings))
            .transpose()?;
        let analysis = analysis::analyze(p, &settings, PerCase::Keep);
        let json = report::analysis::to_json(p, &analysis, survey.as_ref());
        if p.calibration().is_some() {
            let c = crate::calibrated::analyze(p, &settings, PerCase::Drop)?;
            let calibration = report::calibration::analysis_json(p, &c);
            return Ok(report::calibration::with_calibration(&json, calibration).to_string());
        }
        Ok(compact(&json))
    })
}

/// A position target: a quantity string (`"0.4 mm"`) or a number in the problem's display
/// length unit, to metres.
fn target_length(problem: &Problem, what: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    let si = if let Ok(text) = value.extract::<String>() {
        units::parse_to_si(&text, Quantity::Of(Dimension::Length), &problem.units())
    } else if let Ok(x) = value.extract::<f64>() {
        units::bare_to_si(x, Quantity::Of(Dimension::Length), &problem.units())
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

/// Allocates the cheapest tolerances: the JSON document of `tolalloc allocate --format json`,
/// as text. An infeasible target or a solver failure is the document's `status`. With
/// `verify`, the allocated tolerances are also simulated on that many robots (seed `seed`, the
/// problem's distribution) and the Monte Carlo report is the document's `monte_carlo`, as with
/// `--verify`.
#[pyfunction]
#[pyo3(name = "allocate", signature = (problem, measure_args, target = None, verify = None, seed = 1, pose_set_only = false, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn py_allocate(
    py: Python<'_>,
    problem: &PyProblem,
    measure_args: MeasureArgs,
    target: Option<&Bound<'_, PyAny>>,
    verify: Option<u64>,
    seed: u64,
    pose_set_only: bool,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let p = &problem.inner;
    let mut options = measure_args.allocate_options(p)?;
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
    run_watched(py, threads, progress, verify.unwrap_or(0), |watch| {
        if p.calibration().is_some() {
            let o = crate::calibrated::allocate(p, &request)?;
            let document = report::allocation::document(p, &o.outcome);
            let calibration = report::calibration::allocation_json(p, &o);
            return Ok(report::calibration::with_calibration(&document, calibration).to_string());
        }
        let outcome = workflow::allocate(p, &request, watch)?;
        Ok(compact(&report::allocation::document(p, &outcome)))
    })
}

/// Allocates at `steps` position targets from `start` to `stop`: the JSON document of
/// `tolalloc pareto --format json`, as text.
#[pyfunction]
#[pyo3(name = "pareto", signature = (problem, start, stop, steps, measure_args, pose_set_only = false))]
#[allow(clippy::too_many_arguments)]
fn py_pareto(
    py: Python<'_>,
    problem: &PyProblem,
    start: &Bound<'_, PyAny>,
    stop: &Bound<'_, PyAny>,
    steps: usize,
    measure_args: MeasureArgs,
    pose_set_only: bool,
) -> PyResult<String> {
    let p = &problem.inner;
    let options = measure_args.allocate_options(p)?;
    let (from, to) = (
        target_length(p, "start", start)?,
        target_length(p, "stop", stop)?,
    );
    run(py, || {
        TargetSweep::new(from, to, steps)
            .and_then(|targets| workflow::pareto(p, &options, &targets, pose_set_only))
            .map(|sweep| report::allocation::pareto_json(p, &sweep))
    })
}

/// Monte Carlo of the nonlinear kinematics with the problem's tolerances: the JSON document of
/// `tolalloc verify --format json` (display units), as text. `dist` and `k` as for `analyze`
/// (default: the problem's distribution).
#[pyfunction]
#[pyo3(name = "verify", signature = (problem, samples = 100_000, seed = 1, dist = None, k = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn py_verify(
    py: Python<'_>,
    problem: &PyProblem,
    samples: u64,
    seed: u64,
    dist: Option<&str>,
    k: Option<f64>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let p = &problem.inner;
    let distribution = resolve_distribution(dist, k, p.analysis().distribution)?;
    run_watched(py, threads, progress, samples, |watch| {
        if p.calibration().is_some() {
            let r = crate::calibrated::verify(
                p,
                samples,
                seed,
                distribution,
                crate::verify::calibrated::DEFAULT_ITERATIONS,
            )?;
            return Ok(report::calibration::verify_json(p, &r).to_string());
        }
        let options = MonteCarloOptions {
            watch,
            ..MonteCarloOptions::for_problem(p, samples, seed, distribution)
        };
        let mc = verify::monte_carlo(p, &options)?;
        Ok(compact(&report::monte_carlo::document(&mc, p.units())))
    })
}

/// Joint values pose after pose in display units to SI (a count that is not a whole number of
/// poses is left for the library to refuse).
fn joints_to_si(problem: &Problem, q: &[f64]) -> Vec<f64> {
    let n = problem.robot().map_or(1, |r| r.dof()).max(1);
    let units = problem.units();
    q.iter()
        .enumerate()
        .map(|(i, &v)| v * units.unit(problem.joint_dimension(i % n)).si())
        .collect()
}

/// Source deviations in display units (each in its source's unit) to SI.
fn sources_to_si(problem: &Problem, delta: &[f64]) -> PyResult<Vec<f64>> {
    let sources = problem.sources();
    if delta.len() != sources.len() {
        return Err(PyValueError::new_err(format!(
            "deviation: expected one value per source ({}), found {}",
            sources.len(),
            delta.len()
        )));
    }
    let units = problem.units();
    Ok(delta
        .iter()
        .zip(sources)
        .map(|(&d, s)| d * units.unit(s.dimension()).si())
        .collect())
}

/// The tool frame at each pose of `q` (flat, display units) as 4 × 4 homogeneous matrices,
/// row after row, the translation in the display length unit. With `deviation` (one value per
/// source, in its display unit) the frames of that as-built robot.
#[pyfunction]
#[pyo3(name = "fk", signature = (problem, q, deviation = None))]
fn py_fk(
    py: Python<'_>,
    problem: &PyProblem,
    q: Vec<f64>,
    deviation: Option<Vec<f64>>,
) -> PyResult<Vec<f64>> {
    let p = &problem.inner;
    let q = joints_to_si(p, &q);
    let delta = deviation.map(|d| sources_to_si(p, &d)).transpose()?;
    let length = p.units().unit(Dimension::Length).si();
    run(py, || {
        let frames = inspect::tool_frames(p, &q, delta.as_deref())?;
        let mut out = Vec::with_capacity(16 * frames.len());
        for f in &frames {
            let m = f.to_homogeneous();
            for r in 0..4 {
                for c in 0..4 {
                    let v = m[(r, c)];
                    out.push(if c == 3 && r < 3 { v / length } else { v });
                }
            }
        }
        Ok(out)
    })
}

/// The 6 × S parameter Jacobian at each pose of `q` (flat, display units), row after row:
/// rows `x, y, z` (display length per unit of the source) and `rx, ry, rz` (display angle per
/// unit of the source), columns in source order.
#[pyfunction]
#[pyo3(name = "jacobian")]
fn py_jacobian(py: Python<'_>, problem: &PyProblem, q: Vec<f64>) -> PyResult<Vec<f64>> {
    let p = &problem.inner;
    let q = joints_to_si(p, &q);
    let units = p.units();
    let per_source: Vec<f64> = p
        .sources()
        .iter()
        .map(|s| units.unit(s.dimension()).si())
        .collect();
    let row_unit = |r: usize| {
        units
            .unit(if r < 3 {
                Dimension::Length
            } else {
                Dimension::Angle
            })
            .si()
    };
    run(py, || {
        let jacobians = inspect::parameter_jacobians(p, &q)?;
        let mut out = Vec::with_capacity(jacobians.len() * 6 * per_source.len());
        for j in &jacobians {
            for r in 0..6 {
                for (c, &unit) in per_source.iter().enumerate() {
                    out.push(j[(r, c)] * unit / row_unit(r));
                }
            }
        }
        Ok(out)
    })
}

/// The linearised error vector `[x, y, z, rx, ry, rz]` at each pose of `q` under the problem's
/// tolerances, per axis as `measure` combines the sources (display units).
#[pyfunction]
#[pyo3(name = "errors", signature = (problem, q, measure_args))]
fn py_errors(
    py: Python<'_>,
    problem: &PyProblem,
    q: Vec<f64>,
    measure_args: MeasureArgs,
) -> PyResult<Vec<f64>> {
    let p = &problem.inner;
    let settings = measure_args.settings(p)?;
    let q = joints_to_si(p, &q);
    let units = p.units();
    run(py, || {
        let vectors = inspect::error_vectors(p, &q, &settings)?;
        Ok(vectors
            .iter()
            .flat_map(|e| {
                e.iter().enumerate().map(move |(a, &v)| {
                    units.from_si(
                        if a < 3 {
                            Dimension::Length
                        } else {
                            Dimension::Angle
                        },
                        v,
                    )
                })
            })
            .collect())
    })
}

/// Inverse kinematics of tool targets: `points` flat (x, y, z per target, display length) and
/// optionally `rotations` flat (a 3 × 3 rotation per target, row after row). Returns per target
/// `(solutions, closest, starts)`: the distinct joint solutions within the limits (display
/// units), and the closest approach `(q, position residual, orientation residual)`.
#[pyfunction]
#[pyo3(name = "ik", signature = (problem, points, rotations = None, starts = 32, seed = 0))]
#[allow(clippy::type_complexity)]
fn py_ik(
    py: Python<'_>,
    problem: &PyProblem,
    points: Vec<f64>,
    rotations: Option<Vec<f64>>,
    starts: usize,
    seed: u32,
) -> PyResult<Vec<(Vec<Vec<f64>>, (Vec<f64>, f64, f64), usize)>> {
    let p = &problem.inner;
    if !points.len().is_multiple_of(3) {
        return Err(PyValueError::new_err(format!(
            "points: expected x, y, z per target, found {} values",
            points.len()
        )));
    }
    let count = points.len() / 3;
    if let Some(r) = &rotations
        && r.len() != 9 * count
    {
        return Err(PyValueError::new_err(format!(
            "rotations: expected one 3 x 3 rotation per target ({count}), found {} values",
            r.len()
        )));
    }
    if let Some(r) = &rotations {
        for i in 0..count {
            let m = Matrix3::from_row_slice(&r[9 * i..9 * i + 9]);
            let off = (m.transpose() * m - Matrix3::identity()).norm();
            if !(off < 1e-6 && m.determinant() > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "target {}: the upper-left 3 x 3 block is not a rotation (|RᵀR − I| = \
                     {off:.3e}, det = {:.6})",
                    i + 1,
                    m.determinant()
                )));
            }
        }
    }
    let units = p.units();
    let length = units.unit(Dimension::Length).si();
    let targets: Vec<PoseTarget> = (0..count)
        .map(|i| PoseTarget {
            point: Vector3::new(points[3 * i], points[3 * i + 1], points[3 * i + 2]) * length,
            orientation: match &rotations {
                Some(r) => OrientationTarget::Fixed(Matrix3::from_row_slice(&r[9 * i..9 * i + 9])),
                None => OrientationTarget::Free,
            },
        })
        .collect();
    let options = IkOptions {
        starts,
        seed,
        ..IkOptions::default()
    };
    let shown = |q: &[f64]| -> Vec<f64> {
        q.iter()
            .enumerate()
            .map(|(j, &v)| units.from_si(p.joint_dimension(j), v))
            .collect()
    };
    run(py, || {
        let results = inspect::inverse_kinematics(p, &targets, &options)?;
        Ok(results
            .iter()
            .map(|r| {
                (
                    r.solutions.iter().map(|s| shown(&s.q)).collect(),
                    (
                        shown(&r.closest.q),
                        r.closest.position_residual / length,
                        units.from_si(Dimension::Angle, r.closest.orientation_residual),
                    ),
                    r.starts,
                )
            })
            .collect())
    })
}

/// The worst pose of the problem's tolerances over its joint limits for `target`
/// (`"position"`, `"orientation"` or `"repeatability"`): `(value, q, others, starts,
/// local_searches)` with `others` the next distinct local maxima as `(value, q)`, values and
/// joint values in display units. `seeds` (flat joint values, display units) are refined too.
#[pyfunction]
#[pyo3(name = "worst_pose", signature = (problem, target, measure_args, seeds = Vec::new(), starts = 1000, local_searches = 16, seed = 0))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn py_worst_pose(
    py: Python<'_>,
    problem: &PyProblem,
    target: &str,
    measure_args: MeasureArgs,
    seeds: Vec<f64>,
    starts: usize,
    local_searches: usize,
    seed: u32,
) -> PyResult<(f64, Vec<f64>, Vec<(f64, Vec<f64>)>, usize, usize)> {
    let p = &problem.inner;
    let settings = measure_args.settings(p)?;
    let target = match target {
        "position" => Target::Position,
        "orientation" => Target::Orientation,
        "repeatability" => Target::Repeatability,
        other => {
            return Err(PyValueError::new_err(format!(
                "target: expected \"position\", \"orientation\" or \"repeatability\", found {other:?}"
            )));
        }
    };
    let options = SearchOptions {
        starts,
        local_searches,
        seed,
        ..SearchOptions::default()
    };
    let seeds = joints_to_si(p, &seeds);
    let units = p.units();
    let value_dim = match target {
        Target::Orientation => Dimension::Angle,
        _ => Dimension::Length,
    };
    let shown = |m: &LocalMaximum| -> (f64, Vec<f64>) {
        (
            units.from_si(value_dim, m.value),
            m.q.iter()
                .enumerate()
                .map(|(j, &v)| units.from_si(p.joint_dimension(j), v))
                .collect(),
        )
    };
    run(py, || {
        let found = inspect::worst_pose(p, settings, target, &seeds, &options)?;
        let (value, q) = shown(&found.worst);
        Ok((
            value,
            q,
            found.others.iter().map(shown).collect(),
            found.coverage.starts,
            found.coverage.local_searches,
        ))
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
    m.add_function(wrap_pyfunction!(py_fk, m)?)?;
    m.add_function(wrap_pyfunction!(py_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(py_errors, m)?)?;
    m.add_function(wrap_pyfunction!(py_ik, m)?)?;
    m.add_function(wrap_pyfunction!(py_worst_pose, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
