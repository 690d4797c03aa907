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
    "ConfigError",
    "Result",
    "RunError",
    "Test",
    "check",
    "columns",
    "resume",
    "run",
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


def _source(config: Config) -> tuple[str, Optional[str]]:
    if config is None:
        return ("default", None)
    if isinstance(config, Mapping):
        text = "".join(f"{k} = {_toml_value(v, k)}\n" for k, v in _flatten(config))
        return ("text", text)
    if isinstance(config, os.PathLike):
        return ("file", os.fspath(config))
    if isinstance(config, str):
        if "\n" in config or ("=" in config and not Path(config).is_file()):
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

            with open(self.out / "timeseries.csv", newline="", encoding="utf-8") as f:
                rows = list(csv.reader(f))
            header, body = rows[0], rows[1:]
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
          threads: Optional[int] = None) -> None:
    """Checks a configuration as ``triax check`` does; raises ConfigError."""
    kind, value = _source(config)
    _triax.check(kind, value, _sets(set), threads)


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
