"""Error types: user errors (exit status 2, no traceback) and simulation failures (exit status 1)."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .fmi.types import status_name

if TYPE_CHECKING:
    from .master.run import Result


class ScenarioError(Exception):
    """A scenario file (or an override) is invalid. str() names the file and the key path."""

    def __init__(self, path: Path | str | None, key: str, message: str):
        self.path = path
        self.key = key
        self.message = message
        where = f"{path}: " if path is not None else ""
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")


class SimulationError(Exception):
    """An FMU returned fmi2Discard/fmi2Error/fmi2Fatal. `partial` holds what was recorded up to then."""

    def __init__(self, instance: str, function: str, time: float, status: int, log: list[str],
                 partial: "Result | None" = None):
        self.instance = instance
        self.function = function
        self.time = time
        self.status = status
        self.log = log
        self.partial = partial
        label = status_name(status)
        msg = f"instance '{instance}': {function} returned {label} at t = {time:.9g} s"
        if log:
            msg += "; FMU log: " + " | ".join(log)
        else:
            msg += " (the FMU logged no message)"
        super().__init__(msg)


class BuildFailed(Exception):
    """Compiling one of our FMUs failed (compiler output in the message)."""
