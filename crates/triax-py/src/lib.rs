//! `triax._triax`: the Rust side of the Python package `triax`
//! (`python/triax/__init__.py` is the interface a user sees). It runs a
//! test through `triax::api` with the interpreter released, hands each
//! record to a Python callback, and stops the run (a checkpoint, the folder
//! resumable) on Ctrl-C or when the callback raises.

use std::path::PathBuf;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use triax::api::{self, Options, RunObserver, Source};

create_exception!(
    _triax,
    ConfigError,
    PyValueError,
    "A configuration refused before any work: the message names each key, its value and what is allowed."
);
create_exception!(
    _triax,
    RunError,
    PyException,
    "A test that failed while running; what it computed is in its output folder."
);

/// Hands records to the Python callback and asks Python whether to stop
/// (a pending Ctrl-C, or an exception the callback raised).
struct PyObserver {
    on_record: Option<Py<PyAny>>,
    error: Option<PyErr>,
}

impl PyObserver {
    fn new(on_record: Option<Py<PyAny>>) -> Self {
        PyObserver {
            on_record,
            error: None,
        }
    }
}

/// The checked configuration and the options of a run: bad input is a
/// ConfigError, raised before anything is written.
#[allow(clippy::too_many_arguments)]
fn checked(
    kind: &str,
    value: Option<String>,
    sets: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
    progress: bool,
) -> PyResult<(api::Checked, Options)> {
    let src = source(kind, value)?;
    let opts = Options {
        sets,
        out,
        threads,
        force,
        progress,
    };
    let checked = api::check(&src, &opts).map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    Ok((checked, opts))
}

impl RunObserver for PyObserver {
    fn record(&mut self, columns: &[&str], values: &[f64], stage: &str) {
        let Some(callback) = &self.on_record else {
            return;
        };
        if self.error.is_some() {
            return;
        }
        let result = Python::attach(|py| -> PyResult<()> {
            let row = PyDict::new(py);
            for (c, v) in columns.iter().zip(values) {
                if *c == "stage" {
                    row.set_item(c, stage)?;
                } else if *c == "step" {
                    row.set_item(c, *v as u64)?;
                } else {
                    row.set_item(c, *v)?;
                }
            }
            callback.call1(py, (row,))?;
            Ok(())
        });
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn stop(&mut self) -> bool {
        if self.error.is_none() {
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.error = Some(e);
            }
        }
        self.error.is_some()
    }
}

fn source(kind: &str, value: Option<String>) -> PyResult<Source> {
    match (kind, value) {
        ("default", _) => Ok(Source::Default),
        ("file", Some(p)) => Ok(Source::File(PathBuf::from(p))),
        ("text", Some(text)) => Ok(Source::Text {
            text,
            origin: "<python configuration>".into(),
        }),
        (k, _) => Err(PyValueError::new_err(format!(
            "source kind {k:?}: one of \"default\", \"file\" (a path), \"text\" (TOML)"
        ))),
    }
}

/// A call's outcome in Python: its value, or the callback's own exception
/// or Ctrl-C's KeyboardInterrupt for a stop (the test checkpointed), or a
/// RunError.
fn outcome<T>(result: anyhow::Result<T>, obs: PyObserver) -> PyResult<T> {
    match result {
        Ok(v) => Ok(v),
        Err(e) if api::is_interruption(&e) => Err(match obs.error {
            Some(err) => err,
            None => PyKeyboardInterrupt::new_err(format!("{e:#}")),
        }),
        Err(e) => Err(run_error(e)),
    }
}

/// Checks a configuration before any work; raises ConfigError.
#[pyfunction]
#[pyo3(signature = (kind, value, sets, threads=None))]
fn check(
    kind: &str,
    value: Option<String>,
    sets: Vec<String>,
    threads: Option<usize>,
) -> PyResult<()> {
    let src = source(kind, value)?;
    let opts = Options {
        sets,
        threads,
        ..Options::default()
    };
    api::check(&src, &opts)
        .map(|_| ())
        .map_err(|e| ConfigError::new_err(format!("{e:#}")))
}

/// Runs one test; returns its output folder.
#[pyfunction]
#[pyo3(signature = (kind, value, sets, out=None, threads=None, force=false, progress=false, on_record=None))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    kind: &str,
    value: Option<String>,
    sets: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    force: bool,
    progress: bool,
    on_record: Option<Py<PyAny>>,
) -> PyResult<String> {
    let (ready, opts) = checked(kind, value, sets, out, threads, force, progress)?;
    let mut obs = PyObserver::new(on_record);
    let result = py.detach(|| api::run(ready, &opts, &mut obs));
    outcome(result, obs).map(|out| out.display().to_string())
}

/// Continues a stopped test from its last checkpoint; returns its folder.
#[pyfunction]
#[pyo3(signature = (dir, threads=None, progress=false, on_record=None))]
fn resume(
    py: Python<'_>,
    dir: PathBuf,
    threads: Option<usize>,
    progress: bool,
    on_record: Option<Py<PyAny>>,
) -> PyResult<String> {
    let mut obs = PyObserver::new(on_record);
    let result = py.detach(|| api::resume(&dir, threads, progress, &mut obs));
    outcome(result, obs).map(|out| out.display().to_string())
}

/// The bodies of one family as Python lists, ordered by stable id.
fn bodies(py: Python<'_>, b: api::Bodies) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", b.id)?;
    d.set_item("position", b.position)?;
    d.set_item("radius", b.radius)?;
    d.set_item("velocity", b.velocity)?;
    d.set_item("angular_velocity", b.angular_velocity)?;
    Ok(d)
}

fn run_error(e: anyhow::Error) -> PyErr {
    RunError::new_err(format!("{e:#}"))
}

/// A test under step control (`triax.Test` wraps it).
#[pyclass(unsendable)]
struct Session {
    test: api::Test,
}

#[pymethods]
impl Session {
    #[new]
    #[pyo3(signature = (kind, value, sets, out=None, threads=None, force=false, progress=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kind: &str,
        value: Option<String>,
        sets: Vec<String>,
        out: Option<PathBuf>,
        threads: Option<usize>,
        force: bool,
        progress: bool,
    ) -> PyResult<Self> {
        let (ready, opts) = checked(kind, value, sets, out, threads, force, progress)?;
        let test = py
            .detach(|| api::Test::start(ready, &opts))
            .map_err(run_error)?;
        Ok(Session { test })
    }

    #[staticmethod]
    #[pyo3(signature = (dir, threads=None, progress=false))]
    fn resume(dir: PathBuf, threads: Option<usize>, progress: bool) -> PyResult<Self> {
        let test = api::Test::resume(&dir, threads, progress).map_err(run_error)?;
        Ok(Session { test })
    }

    fn out(&self) -> String {
        self.test.out().display().to_string()
    }

    fn stage(&self) -> PyResult<&'static str> {
        self.test.stage().map_err(run_error)
    }

    fn step(&self) -> PyResult<u64> {
        self.test.step().map_err(run_error)
    }

    fn time(&self) -> PyResult<f64> {
        self.test.time().map_err(run_error)
    }

    #[pyo3(signature = (steps, on_record=None))]
    fn advance(
        &mut self,
        py: Python<'_>,
        steps: u64,
        on_record: Option<Py<PyAny>>,
    ) -> PyResult<bool> {
        let mut obs = PyObserver::new(on_record);
        let test = &mut self.test;
        let r = py.detach(|| test.advance(steps, &mut obs));
        outcome(r, obs)
    }

    #[pyo3(signature = (stage, on_record=None))]
    fn run_until(
        &mut self,
        py: Python<'_>,
        stage: &str,
        on_record: Option<Py<PyAny>>,
    ) -> PyResult<bool> {
        let mut obs = PyObserver::new(on_record);
        let test = &mut self.test;
        let r = py.detach(|| test.run_until(stage, &mut obs));
        outcome(r, obs)
    }

    fn grains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        bodies(py, self.test.grains().map_err(run_error)?)
    }

    fn membrane<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        bodies(py, self.test.membrane().map_err(run_error)?)
    }

    fn checkpoint(&mut self) -> PyResult<()> {
        self.test.checkpoint().map_err(run_error)
    }

    #[pyo3(signature = (on_record=None))]
    fn finish(&mut self, py: Python<'_>, on_record: Option<Py<PyAny>>) -> PyResult<String> {
        let mut obs = PyObserver::new(on_record);
        let test = &mut self.test;
        let r = py.detach(|| test.finish(&mut obs));
        outcome(r, obs).map(|out| out.display().to_string())
    }
}

/// The columns of timeseries.csv, in order.
#[pyfunction]
fn columns() -> Vec<&'static str> {
    api::columns()
}

#[pymodule]
fn _triax(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    m.add_class::<Session>()?;
    Ok(())
}
