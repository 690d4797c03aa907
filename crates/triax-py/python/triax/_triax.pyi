"""Type stubs of the native module ``triax._triax`` (pyo3).

The public API is ``triax`` itself (``triax/__init__.py``, typed inline);
these stubs describe what it calls. A configuration's ``kind`` is
``"default"``, ``"file"`` or ``"text"``; a study's ``"named"`` (a preset,
a study file or folder) or ``"text"``; ``sets`` are ``KEY=VALUE`` strings as the command line's
``--set``.
"""

from typing import Callable, Optional

OnRecord = Optional[Callable[[dict], None]]

__version__: str

class ConfigError(ValueError):
    """A bad configuration: every wrong key, its value and what is allowed."""

class RunError(Exception):
    """A test that failed while running; its folder holds what it computed."""

def check(kind: str, value: Optional[str], sets: list[str], threads: Optional[int] = None) -> str: ...
def run(
    kind: str,
    value: Optional[str],
    sets: list[str],
    out: Optional[str] = None,
    threads: Optional[int] = None,
    force: bool = False,
    progress: bool = False,
    on_record: OnRecord = None,
) -> str: ...
def resume(
    dir: str,
    threads: Optional[int] = None,
    progress: bool = False,
    on_record: OnRecord = None,
) -> str: ...
def columns() -> list[str]: ...
def study(
    kind: str,
    value: str,
    sets: list[str],
    out: Optional[str] = None,
    jobs: Optional[int] = None,
    threads: Optional[int] = None,
    measured: Optional[str] = None,
) -> tuple[str, list[tuple[str, str, Optional[str], float]]]: ...
def calibrate(
    kind: str,
    value: Optional[str],
    sets: list[str],
    out: str,
    threads: Optional[int] = None,
    target_initial_modulus_mpa: Optional[float] = None,
    target_e50_mpa: Optional[float] = None,
    target_q_peak_kpa: Optional[float] = None,
    target_phi_deg: Optional[float] = None,
    curve: Optional[str] = None,
    tolerance: float = 0.05,
    max_evaluations: int = 8,
    modulus_strain: float = 0.005,
    refine_steps: int = 4,
    peak_stress: str = "tensor",
) -> str: ...

class Session:
    def __init__(
        self,
        kind: str,
        value: Optional[str],
        sets: list[str],
        out: Optional[str] = None,
        threads: Optional[int] = None,
        force: bool = False,
        progress: bool = False,
    ) -> None: ...
    @staticmethod
    def resume(dir: str, threads: Optional[int] = None, progress: bool = False) -> "Session": ...
    def out(self) -> str: ...
    def stage(self) -> str: ...
    def step(self) -> int: ...
    def time(self) -> float: ...
    def advance(self, steps: int, on_record: OnRecord = None) -> bool: ...
    def run_until(self, stage: str, on_record: OnRecord = None) -> bool: ...
    def grains(self) -> dict: ...
    def membrane(self) -> dict: ...
    def checkpoint(self) -> None: ...
    def finish(self, on_record: OnRecord = None) -> str: ...
