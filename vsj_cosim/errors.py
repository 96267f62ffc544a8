"""Error types: user errors (exit status 2, no traceback) and simulation failures (exit status 1)."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .result import RunResult


def one_line(text: str) -> str:
    """text with every character that is not printable (a newline, a tab, an escape, U+2028...) written as
    Python's repr writes it (\\n, \\t, \\x1b, \\u2028): a variable name from a file or the command line may
    hold one, and a user error is one line (issue 25: 'a<newline>b' split the message in two). Printable
    text, backslashes included, is left as it is, so escaping twice changes nothing."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ScenarioError(Exception):
    """A scenario file (or an override) is invalid. str() names the file and the key path, on one line
    (one_line: names are shown with their control characters escaped); path, key and message keep them."""

    def __init__(self, path: Path | str | None, key: str, message: str):
        self.path = path
        self.key = key
        self.message = message
        where = f"{path}: " if path is not None else ""
        super().__init__(one_line(f"{where}{key}: {message}" if key else f"{where}{message}"))


class SimulationError(Exception):
    """A run failed: an FMU returned fmi2Discard/fmi2Error/fmi2Fatal (vsj_cosim.fmi.log.FmuLog.failure words
    the message, naming the status), an output was not finite, or the run was interrupted. `partial` holds
    what was recorded up to then."""

    def __init__(self, message: str, instance: str = "", function: str = "", time: float | None = None,
                 status: int = 0, log: list[str] | None = None, partial: "RunResult | None" = None):
        self.instance = instance
        self.function = function
        self.time = time
        self.status = status
        self.log = list(log or [])
        self.partial = partial
        super().__init__(message)


class BuildFailed(Exception):
    """Compiling one of our FMUs failed (compiler output in the message)."""
