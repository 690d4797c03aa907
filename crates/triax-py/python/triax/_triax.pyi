"""Type stubs of the native module ``triax._triax`` (pyo3).

The public API is ``triax`` itself (``triax/__init__.py``, typed inline);
these stubs describe what it calls. ``kind`` is ``"default"``, ``"path"``
or ``"text"``; ``sets`` are ``KEY=VALUE`` strings as the command line's
``--set``.
"""

from typing import Callable, Optional

OnRecord = Optional[Callable[[dict], None]]

__version__: str

class ConfigError(ValueError):
    """A bad configuration: every wrong key, its value and what is allowed."""

class RunError(Exception):
    """A test that failed while running; its folder holds what it computed."""

def check(kind: str, value: Optional[str], sets: list[str], threads: Optional[int] = None) -> None: ...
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
