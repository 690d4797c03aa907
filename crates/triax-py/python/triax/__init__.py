"""triax: DEM simulator of the drained triaxial test with a flexible membrane.

Run a test from Python exactly as ``triax run`` does (same folder, same
files, same bytes), and get its results as Python objects::

    import triax

    r = triax.run(set={"test.confining_pressure_kpa": 100.0})
    r.summary["q_peak_kpa"]          # summary.json as a dict
    r.timeseries["q_kpa"]            # timeseries.csv as NumPy arrays
    r.to_pandas()                    # ... or a DataFrame (pandas installed)

``config`` is a path to a TOML file, a TOML text, a dict of keys (nested
tables or dotted keys, as ``triax config`` prints them), or None for the
built-in default test. ``set`` holds the command line's ``--set`` keys.
Bad input raises :class:`ConfigError` before any work, naming each key,
its value and what is allowed. Ctrl-C, or an exception raised by
``on_record``, stops the test with a checkpoint: :func:`resume` continues
it.

Studies and calibration run as ``triax study`` and ``triax calibrate`` do:
:func:`study` returns a :class:`StudyResult` (``results.csv`` by column,
each test's :class:`Result`), :func:`calibrate` a :class:`Calibration`.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Union

from . import _triax
from ._triax import ConfigError, RunError

__all__ = [
    "Calibration",
    "ConfigError",
    "Result",
    "RunError",
    "StudyResult",
    "Test",
    "calibrate",
    "check",
    "columns",
    "resume",
    "run",
    "study",
]

__version__ = _triax.__version__

Config = Union[None, str, os.PathLike, Mapping[str, Any]]
OnRecord = Optional[Callable[[dict], None]]


def _toml_value(v: Any, key: str) -> str:
    """A Python value as a TOML value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    if isinstance(v, Mapping):  # an inline table (dotted keys nest, as at the top)
        return "{" + ", ".join(
            f"{k} = {_toml_value(x, f'{key}.{k}')}" for k, x in _flatten(v)) + "}"
    if hasattr(v, "tolist"):  # a NumPy scalar or array
        return _toml_value(v.tolist(), key)
    raise TypeError(f"{key}: a {type(v).__name__} is not a configuration value")


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    items = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            items.extend(_flatten(v, key + "."))
        else:
            items.append((key, v))
    return items


def _toml_text(d: Mapping[str, Any]) -> str:
    """A dict of tables (dotted keys nest) as a TOML text, a line per key."""
    return "".join(f"{k} = {_toml_value(v, k)}\n" for k, v in _flatten(d))


def _is_toml_text(s: str, exists: Callable[[Path], bool]) -> bool:
    """Whether a str is a TOML text rather than a path (or a preset's name)."""
    return "\n" in s or ("=" in s and not exists(Path(s)))


def _source(config: Config) -> tuple[str, Optional[str]]:
    if config is None:
        return ("default", None)
    if isinstance(config, Mapping):
        return ("text", _toml_text(config))
    if isinstance(config, os.PathLike):
        return ("file", os.fspath(config))
    if isinstance(config, str):
        if _is_toml_text(config, Path.is_file):
            return ("text", config)
        return ("file", config)
    raise TypeError(
        f"config: a path, a TOML text, a dict or None, not a {type(config).__name__}"
    )


def _sets(set: Optional[Mapping[str, Any]]) -> list[str]:
    if set is None:
        return []
    return [f"{k}={_toml_value(v, k)}" for k, v in _flatten(set)]


def columns() -> list[str]:
    """The columns of timeseries.csv, in order."""
    return list(_triax.columns())


class Result:
    """A test's output folder, read as Python objects."""

    def __init__(self, out: Union[str, os.PathLike]):
        self.out = Path(out)
        self._summary: Optional[dict] = None
        self._timeseries: Optional[dict] = None

    def __repr__(self) -> str:
        return f"triax.Result({str(self.out)!r})"

    @property
    def summary(self) -> dict:
        """summary.json as a dict (its keys as the file has them)."""
        if self._summary is None:
            with open(self.out / "summary.json", encoding="utf-8") as f:
                self._summary = json.load(f)
        return self._summary

    @property
    def timeseries(self) -> dict:
        """timeseries.csv as a dict of NumPy arrays named as its columns
        (``stage`` an array of str, ``step`` of int, the rest float)."""
        if self._timeseries is None:
            import numpy as np

            header, body = _csv_rows(self.out / "timeseries.csv")
            cols = {}
            for k, name in enumerate(header):
                cells = [r[k] for r in body]
                if name == "stage":
                    cols[name] = np.array(cells, dtype=str)
                elif name == "step":
                    cols[name] = np.array([int(c) for c in cells], dtype=np.int64)
                else:
                    cols[name] = np.array([float(c) for c in cells], dtype=np.float64)
            self._timeseries = cols
        return self._timeseries

    def to_pandas(self):
        """timeseries.csv as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(self.timeseries)


def check(config: Config = None, *, set: Optional[Mapping[str, Any]] = None,
          threads: Optional[int] = None) -> dict:
    """Checks a configuration as ``triax check`` does; raises ConfigError.

    Returns what ``triax check`` derives from it, as a dict: ``n_grains``
    (from the packing file, else expected from the gradation),
    ``n_membrane_balls`` and the lattice, ``time_step_s``,
    ``critical_time_step_s``, ``platen_speed_mm_s``, ``strain_rate_per_s``,
    ``inertial_number``, ``shear_steps_estimate``,
    ``confine_and_shear_seconds_estimate``, ``memory_bytes_estimate``,
    ``warnings`` and the rest (names as summary.json's ``derived`` block
    where the quantity is the same). They are known before any work, from
    the configuration and the mould: a run takes the time step from the
    grains it generates (their smallest radius) and the platen speed from
    the specimen's height when shear starts (a per cent or two apart).
    """
    kind, value = _source(config)
    return json.loads(_triax.check(kind, value, _sets(set), threads))


def run(config: Config = None, *, set: Optional[Mapping[str, Any]] = None,
        out: Union[None, str, os.PathLike] = None, threads: Optional[int] = None,
        force: bool = False, progress: bool = False,
        on_record: OnRecord = None) -> Result:
    """Runs one triaxial test and returns its :class:`Result`.

    ``out`` is the output folder (default ``runs/<name>-<time>``; ``force``
    empties a non-empty one). ``threads`` overrides ``run.threads`` (the
    results do not depend on it). ``progress`` prints the command line's
    progress on stderr. ``on_record(row)`` is called with each record as
    timeseries.csv gets it (a dict named as its columns); an exception it
    raises stops the test with a checkpoint and is raised here.
    """
    kind, value = _source(config)
    folder = _triax.run(
        kind,
        value,
        _sets(set),
        os.fspath(out) if out is not None else None,
        threads,
        force,
        progress,
        on_record,
    )
    return Result(folder)


def resume(out: Union[str, os.PathLike], *, threads: Optional[int] = None,
           progress: bool = False, on_record: OnRecord = None) -> Result:
    """Continues a stopped test from its last checkpoint (``triax resume``)."""
    folder = _triax.resume(os.fspath(out), threads, progress, on_record)
    return Result(folder)


def _arrays(d: dict) -> dict:
    import numpy as np

    return {
        "id": np.asarray(d["id"], dtype=np.int64),
        "position": np.asarray(d["position"], dtype=np.float64).reshape(-1, 3),
        "radius": np.asarray(d["radius"], dtype=np.float64),
        "velocity": np.asarray(d["velocity"], dtype=np.float64).reshape(-1, 3),
        "angular_velocity": np.asarray(d["angular_velocity"], dtype=np.float64).reshape(-1, 3),
    }


class Test:
    """A test under step control.

    ``Test(config, set=..., out=...)`` checks the configuration (ConfigError
    before anything is written), generates the specimen, installs the
    membrane and writes a first checkpoint; then ``run_until(stage)`` and
    ``advance(steps)`` move it on, ``grains()`` and ``membrane()`` give the
    bodies as NumPy arrays by stable id, ``checkpoint()`` writes one now,
    and ``finish()`` runs it to its end and returns its :class:`Result`:
    the folder ``triax run`` writes, byte for byte, however the test was
    stepped. ``Test.resume(folder)`` reopens a stopped test. The folder is
    locked while the Test lives; one left unfinished keeps a checkpoint
    and is marked "interrupted" (``close()``, or when it is collected).
    """

    STAGES = ("settle", "confine", "consolidate", "shear", "done")

    def __init__(self, config: Config = None, *, set: Optional[Mapping[str, Any]] = None,
                 out: Union[None, str, os.PathLike] = None, threads: Optional[int] = None,
                 force: bool = False, progress: bool = False, _session=None):
        if _session is not None:
            self._s = _session
            return
        kind, value = _source(config)
        self._s = _triax.Session(
            kind, value, _sets(set),
            os.fspath(out) if out is not None else None,
            threads, force, progress,
        )

    @classmethod
    def resume(cls, out: Union[str, os.PathLike], *, threads: Optional[int] = None,
               progress: bool = False) -> "Test":
        """Reopens a stopped test at its last checkpoint."""
        return cls(_session=_triax.Session.resume(os.fspath(out), threads, progress))

    def __repr__(self) -> str:
        return f"triax.Test({self._s.out()!r}, stage={self.stage!r}, step={self.step})"

    @property
    def out(self) -> Path:
        """The output folder."""
        return Path(self._s.out())

    @property
    def stage(self) -> str:
        """The current stage: settle, confine, consolidate, shear or done."""
        return self._s.stage()

    @property
    def step(self) -> int:
        """Steps done."""
        return self._s.step()

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._s.time()

    def advance(self, steps: int, *, on_record: OnRecord = None) -> bool:
        """Advances by ``steps`` steps (fewer if the test ends); True when done."""
        if steps < 0:
            raise ValueError(f"steps = {steps}: a number of steps, >= 0")
        return self._s.advance(steps, on_record)

    def run_until(self, stage: str, *, on_record: OnRecord = None) -> bool:
        """Advances until the test is in ``stage`` (or past it); True when done."""
        return self._s.run_until(stage, on_record)

    def grains(self) -> dict:
        """The grains by stable id: ``id``, ``position`` (n, 3) m, ``radius`` m,
        ``velocity`` (n, 3) m/s, ``angular_velocity`` (n, 3) rad/s."""
        return _arrays(self._s.grains())

    def membrane(self) -> dict:
        """The membrane balls by stable id, as :meth:`grains` (empty with a
        rigid boundary)."""
        return _arrays(self._s.membrane())

    def checkpoint(self) -> None:
        """Writes a checkpoint now (``Test.resume`` and ``triax resume`` continue from it)."""
        self._s.checkpoint()

    def finish(self, *, on_record: OnRecord = None) -> Result:
        """Runs the test to its end, writes its results, returns its Result."""
        return Result(self._s.finish(on_record))

    def close(self) -> None:
        """Leaves the test unfinished: a checkpoint, the folder marked
        "interrupted" and unlocked."""
        self._s = None

    def __enter__(self) -> "Test":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _csv_rows(path: Path) -> tuple[list, list]:
    """A CSV file's header and rows (both empty for an empty file)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def _csv_columns(path: Path) -> dict:
    """A CSV file as a dict of columns: NumPy float arrays where every cell
    is a number (an empty cell NaN), lists of str otherwise."""
    import numpy as np

    header, body = _csv_rows(path)
    cols: dict = {}
    for k, name in enumerate(header):
        cells = [r[k] if k < len(r) else "" for r in body]
        try:
            cols[name] = np.array([float(c) if c != "" else math.nan for c in cells],
                                  dtype=np.float64)
        except ValueError:
            cols[name] = cells
    return cols


class StudyResult:
    """A study folder (``triax study``'s), read as Python objects."""

    def __init__(self, out: Union[str, os.PathLike]):
        self.out = Path(out)

    def __repr__(self) -> str:
        return f"triax.StudyResult({str(self.out)!r})"

    @property
    def status(self) -> list:
        """status.json's tests: name, status, error and wall time of each."""
        with open(self.out / "status.json", encoding="utf-8") as f:
            return json.load(f)["tests"]

    @property
    def results(self) -> dict:
        """results.csv (one row per test) as a dict of columns: NumPy
        arrays for the numbers, lists of str for the text columns."""
        return _csv_columns(self.out / "results.csv")

    @property
    def tests(self) -> dict:
        """Each test's :class:`Result`, by name, in study order (the tests
        whose folder holds a summary)."""
        names = [t["test"] for t in self.status]
        return {n: Result(self.out / n) for n in names
                if (self.out / n / "summary.json").is_file()}

    @property
    def report(self) -> Path:
        """The self-contained report.html."""
        return self.out / "report.html"

    def to_pandas(self):
        """results.csv as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("StudyResult.to_pandas() needs pandas: pip install pandas") from e
        return pd.read_csv(self.out / "results.csv")


Study = Union[str, os.PathLike, Mapping[str, Any]]


def _study_source(study: Study) -> tuple[str, str]:
    if isinstance(study, Mapping):
        return ("text", _toml_text(study))
    if isinstance(study, os.PathLike):
        return ("named", os.fspath(study))
    if isinstance(study, str):
        if _is_toml_text(study, Path.exists):
            return ("text", study)
        return ("named", study)
    raise TypeError(
        "study: a preset's name, a study file or folder, a study's TOML text or a dict, "
        f"not a {type(study).__name__}"
    )


def study(study: Study, *, out: Union[None, str, os.PathLike] = None,
          jobs: Optional[int] = None, set: Optional[Mapping[str, Any]] = None,
          threads: Optional[int] = None,
          measured: Union[None, str, os.PathLike] = None) -> StudyResult:
    """Runs a study as ``triax study`` does and returns its :class:`StudyResult`.

    ``study`` is a preset's name (``"case2"``, ``"paper"``, ...), a study
    file, a study folder (continued there), a study file's TOML text, or a
    dict of its tables (``{"study": {...}, "base": {...}, "vary": [{...}]}``;
    dotted keys nest). ``out`` is the study folder (default
    ``studies/<name>``); tests already finished there are kept and a test
    stopped earlier resumes from its checkpoint. ``jobs`` tests run at once
    (default: the cores), each on ``threads`` threads (default 1 with
    several jobs); ``set`` overrides keys of every test; ``measured`` is a
    measured (ε1, q) curve to overlay. Bad input raises ConfigError before
    any work; Ctrl-C stops every running test with a checkpoint (call again
    to continue); a failed test raises RunError once the others have run
    and the collection is written (read it with ``StudyResult(out)``).
    """
    kind, value = _study_source(study)
    folder, _tests = _triax.study(
        kind,
        value,
        _sets(set),
        os.fspath(out) if out is not None else None,
        jobs,
        threads,
        os.fspath(measured) if measured is not None else None,
    )
    return StudyResult(folder)


class Calibration:
    """A calibration folder (``triax calibrate``'s), read as Python objects."""

    def __init__(self, out: Union[str, os.PathLike]):
        self.out = Path(out)
        with open(self.out / "calibration.json", encoding="utf-8") as f:
            self._log = json.load(f)

    def __repr__(self) -> str:
        return (f"triax.Calibration({str(self.out)!r}: kn = ks = "
                f"{self.kn_n_per_m:.4e} N/m, friction = {self.friction:.4f})")

    @property
    def kn_n_per_m(self) -> float:
        """kn = ks found (N/m)."""
        return float(self._log["kn_n_per_m"])

    @property
    def friction(self) -> float:
        """The friction coefficient found."""
        return float(self._log["friction"])

    @property
    def converged(self) -> bool:
        """Whether every search reached the tolerance."""
        return bool(self._log["converged"])

    @property
    def misfit(self) -> Optional[float]:
        """RMS misfit to the measured curve, if one was given."""
        m = self._log.get("misfit")
        return None if m is None else float(m)

    @property
    def evaluations(self) -> list:
        """Each evaluation of the searches, in order (calibration.json's)."""
        return list(self._log["evaluations"])

    @property
    def config(self) -> Path:
        """calibrated.toml: the base configuration with kn, ks and μ set
        (``triax.run(c.config)`` runs it)."""
        return self.out / "calibrated.toml"


def calibrate(config: Config = None, *, out: Union[str, os.PathLike] = "calibration",
              set: Optional[Mapping[str, Any]] = None, threads: Optional[int] = None,
              target_initial_modulus_mpa: Optional[float] = None,
              target_e50_mpa: Optional[float] = None,
              target_q_peak_kpa: Optional[float] = None,
              target_phi_deg: Optional[float] = None,
              curve: Union[None, str, os.PathLike] = None,
              tolerance: float = 0.05, max_evaluations: int = 8,
              modulus_strain: float = 0.005, refine_steps: int = 4,
              peak_stress: str = "tensor") -> Calibration:
    """Calibrates kn = ks and μ as ``triax calibrate`` does (docs/studies.md,
    "Calibration") and returns its :class:`Calibration`.

    kn = ks is searched so that the short runs' initial modulus (or E50)
    matches its target, then μ so that q_peak (or φ) matches, in the
    measurement ``peak_stress`` (``"tensor"`` or ``"platens"``); with a
    measured ``curve`` (CSV: axial strain, q kPa) the targets come from it
    and μ is refined on the misfit. Every evaluation is a test folder under
    ``out/evaluations``; a calibration called again in the same folder reads
    back the evaluations already finished and resumes a stopped one. Bad
    settings raise ConfigError before any work (named as these arguments
    are); Ctrl-C stops the running evaluation with a checkpoint.
    """
    kind, value = _source(config)
    folder = _triax.calibrate(
        kind, value, _sets(set), os.fspath(out), threads,
        target_initial_modulus_mpa, target_e50_mpa, target_q_peak_kpa, target_phi_deg,
        os.fspath(curve) if curve is not None else None,
        float(tolerance), int(max_evaluations), float(modulus_strain), int(refine_steps),
        peak_stress,
    )
    return Calibration(folder)
