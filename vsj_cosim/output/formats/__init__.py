"""The results file formats of a run (`vsj-cosim run --format`, OutputOptions.formats), one module each.

Each module of this package defines one ResultsFile subclass, named by its `format` (the --format name) with
its `file` name and its `rank` (the order of the formats in parse_formats and in a result set's file list). Adding a
format is adding a module here: copy mat_file.py, change the three class attributes and write(); the registry
below finds it. A format's heavy library (scipy, pyarrow) is imported only when a file of it is written.
"""
from __future__ import annotations

import functools
import importlib
import pkgutil
from pathlib import Path
from typing import TYPE_CHECKING, Callable, ClassVar

from ...master.observer import Observer

if TYPE_CHECKING:
    from ...result import RunResult

Progress = Callable[[float], None]


class ResultsFile(Observer):
    """One results file of a run at `path`, written when the run ends (run_ended, or finish() by a caller that
    holds the result already, e.g. a sweep worker). A format that can write while the compiled loop steps
    overrides run_started and rows_recorded (csv_file.CsvFile). No file is left for a run without a result."""

    format: ClassVar[str] = ""   # the --format name; "" for the abstract base
    file: ClassVar[str] = ""     # its file name in a result set
    rank: ClassVar[int] = 100    # its place among the formats (csv first)

    def __init__(self, path: Path | str, scenario_name: str = ""):
        self.path = Path(path)
        self.scenario_name = scenario_name

    @classmethod
    def check_available(cls) -> None:
        """Before a run: raises ImportError (naming what to install) if this format cannot be written."""

    def run_ended(self, result: RunResult | None) -> None:
        if result is None:
            self.abort()
        else:
            self.finish(result)

    def finish(self, result: RunResult, progress: Progress | None = None) -> None:
        """Write the file for `result` (progress: the fraction written, for a long file)."""
        self.write(result, progress)

    def write(self, result: RunResult, progress: Progress | None) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        """The run ended without a result: leave no file."""


@functools.cache
def registry() -> dict[str, type[ResultsFile]]:
    """--format name -> its ResultsFile class, in rank order: every module of this package imported once."""
    for module in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{module.name}")
    found = [cls for cls in _subclasses(ResultsFile) if cls.format]
    names = [cls.format for cls in found]
    duplicate = sorted({n for n in names if names.count(n) > 1})
    if duplicate:  # two modules claiming one name: a mistake of ours, said plainly
        raise RuntimeError(f"vsj_cosim.output.formats: format {duplicate[0]!r} is defined twice")
    return {cls.format: cls for cls in sorted(found, key=lambda c: (c.rank, c.format))}


def _subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out += [sub, *_subclasses(sub)]
    return out
