//! `triax._triax`: the Rust side of the Python package `triax`
//! (`python/triax/__init__.py` is the interface a user sees). It runs a
//! test through `triax::api` with the interpreter released, hands each
//! record to a Python callback, and stops the run (a checkpoint, the folder
//! resumable) on Ctrl-C or when the callback raises.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Checks a configuration before any work; raises ConfigError. Returns
/// what `triax check` derives from it, as a JSON text.
#[pyfunction]
#[pyo3(signature = (kind, value, sets, threads=None))]
fn check(
    kind: &str,
    value: Option<String>,
    sets: Vec<String>,
    threads: Option<usize>,
) -> PyResult<String> {
    let src = source(kind, value)?;
    let opts = Options {
        sets,
        threads,
        ..Options::default()
    };
    api::check(&src, &opts)
        .map(|c| c.derived().to_string())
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
    outcome(result, obs.error).map(|out| out.display().to_string())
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
    outcome(result, obs.error).map(|out| out.display().to_string())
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
        outcome(r, obs.error)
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
        outcome(r, obs.error)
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
        outcome(r, obs.error).map(|out| out.display().to_string())
    }
}

/// Runs `work` on a thread of its own with the interpreter released, while
/// this thread (the one Python delivers signals to) looks for Ctrl-C every
/// tenth of a second; on one it sets the stop flag `work` was given, waits
/// for it to stop (its tests checkpointed) and returns the KeyboardInterrupt
/// beside `work`'s result.
fn watched<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> anyhow::Result<T> + Send,
) -> (anyhow::Result<T>, Option<PyErr>) {
    let stop = AtomicBool::new(false);
    let mut signal: Option<PyErr> = None;
    let result = py.detach(|| {
        std::thread::scope(|s| {
            let worker = s.spawn(|| work(&stop));
            while !worker.is_finished() {
                std::thread::sleep(Duration::from_millis(100));
                if signal.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        signal = Some(e);
                        stop.store(true, Ordering::SeqCst);
                    }
                }
            }
            worker
                .join()
                .unwrap_or_else(|_| Err(anyhow::anyhow!("the run panicked")))
        })
    });
    (result, signal)
}

/// A call's outcome in Python: its value, or for a stop (everything
/// checkpointed) the exception that asked for it (`stopped_by`: Ctrl-C's
/// KeyboardInterrupt, or the callback's own) or else a KeyboardInterrupt,
/// or a RunError.
fn outcome<T>(result: anyhow::Result<T>, stopped_by: Option<PyErr>) -> PyResult<T> {
    match result {
        Ok(v) => Ok(v),
        Err(e) if api::is_interruption(&e) => {
            Err(stopped_by.unwrap_or_else(|| PyKeyboardInterrupt::new_err(format!("{e:#}"))))
        }
        Err(e) => Err(run_error(e)),
    }
}

/// A study's source: a preset, file or folder by name, or a TOML text.
fn study_source(kind: &str, value: String) -> PyResult<api::StudySource> {
    match kind {
        "named" => Ok(api::StudySource::Named(value)),
        "text" => Ok(api::StudySource::Text {
            text: value,
            origin: "<python study>".into(),
        }),
        k => Err(PyValueError::new_err(format!(
            "study kind {k:?}: one of \"named\" (a preset, a study file or a study folder), \
             \"text\" (a study file's TOML)"
        ))),
    }
}

/// Runs a study as `triax study` does; returns its folder and, per test,
/// (name, status, error, wall seconds). Bad input is a ConfigError before
/// any work; failed tests a RunError after the collection is written.
#[pyfunction]
#[pyo3(signature = (kind, value, sets, out=None, jobs=None, threads=None, measured=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn study(
    py: Python<'_>,
    kind: &str,
    value: String,
    sets: Vec<String>,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    threads: Option<usize>,
    measured: Option<PathBuf>,
) -> PyResult<(String, Vec<(String, String, Option<String>, f64)>)> {
    let source = study_source(kind, value)?;
    let opts = api::StudyOptions {
        out,
        jobs,
        sets,
        measured,
        threads,
    };
    api::check_study(&source, &opts).map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    let (result, signal) = watched(py, |stop| api::study(&source, &opts, stop));
    let ran = outcome(result, signal)?;
    if let Some(e) = ran.failure() {
        return Err(run_error(e));
    }
    let tests = ran
        .tests
        .into_iter()
        .map(|(name, o)| (name, o.status, o.error, o.wall_s))
        .collect();
    Ok((ran.out.display().to_string(), tests))
}

/// Calibrates kn = ks and μ as `triax calibrate` does; returns the folder.
#[pyfunction]
#[pyo3(signature = (kind, value, sets, out, threads=None, target_initial_modulus_mpa=None,
    target_e50_mpa=None, target_q_peak_kpa=None, target_phi_deg=None, curve=None,
    tolerance=0.05, max_evaluations=8, modulus_strain=0.005, refine_steps=4,
    peak_stress="tensor"))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    kind: &str,
    value: Option<String>,
    sets: Vec<String>,
    out: PathBuf,
    threads: Option<usize>,
    target_initial_modulus_mpa: Option<f64>,
    target_e50_mpa: Option<f64>,
    target_q_peak_kpa: Option<f64>,
    target_phi_deg: Option<f64>,
    curve: Option<PathBuf>,
    tolerance: f64,
    max_evaluations: usize,
    modulus_strain: f64,
    refine_steps: usize,
    peak_stress: &str,
) -> PyResult<String> {
    let peak_stress = match peak_stress {
        "tensor" => api::PeakStress::Tensor,
        "platens" => api::PeakStress::Platens,
        other => {
            return Err(ConfigError::new_err(format!(
                "peak_stress = {other:?}: allowed \"tensor\" (the contact stress tensor's) or \
                 \"platens\" (the platens' with the cell pressure, the laboratory's convention)"
            )))
        }
    };
    let name = |k: &str| k.to_string();
    let (modulus, peak) = api::calibration_targets(
        target_initial_modulus_mpa,
        target_e50_mpa,
        target_q_peak_kpa,
        target_phi_deg,
        &name,
    )
    .map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    let opts = api::CalibrateOptions {
        threads,
        modulus,
        peak,
        curve,
        tolerance,
        max_evaluations,
        modulus_strain,
        refine_steps,
        peak_stress,
        ..api::CalibrateOptions::new(out)
    };
    let src = source(kind, value)?;
    api::check_calibration(&src, &sets, &opts, &name)
        .map_err(|e| ConfigError::new_err(format!("{e:#}")))?;
    let (result, signal) = watched(py, |stop| api::calibrate(&src, &sets, &opts, &name, stop));
    outcome(result, signal)?;
    Ok(opts.out.display().to_string())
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
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_class::<Session>()?;
    Ok(())
}
