"""Running a scenario's sweep combinations in parallel over the machine's cores.

The workers are forked once per sweep and each runs many combinations: its FMU libraries, the
compiled loop and the CSV formatter stay loaded from one combination to the next (vsj_cosim.fmi.slaves
keeps each library open for the process). A combination's record is the bulk of what a worker would
send back (200 001 rows x 11 columns = 18 MB for a 20 s run at 0.1 ms), so a caller that only needs
a summary passes `finish`: the worker calls finish(index, label, scenario, result, error) itself,
e.g. to write the combination's files into its sub-folder, and sends back only what finish returns.
The serial path (jobs=1) calls the same finish in-process, so both write the same files.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable

from ..errors import SimulationError
from ..master.run import Result, run_scenario
from ..system.scenario import Scenario

Finish = Callable[[int, str, Scenario, "Result | None", str], Any]


def run_combination(scenario: Scenario, engine: str = "c") -> tuple[Result | None, str]:
    """(result, "") or (partial result or None, error message): exceptions do not cross processes intact.
    The worker of both the local pool and the Dask tasks (vsj_cosim.study.sweep_dask.run_one)."""
    try:
        return run_scenario(scenario, log=lambda _msg: None, engine=engine), ""
    except SimulationError as exc:
        return exc.partial, str(exc)


def _task(index: int, label: str, scenario: Scenario, engine: str, finish: Finish | None) -> tuple[Any, str]:
    result, error = run_combination(scenario, engine)
    return (finish(index, label, scenario, result, error) if finish is not None else result), error


def run_sweep(combos: list[tuple[str, Scenario]], jobs: int | None = None,
              progress: Callable[[int, int, str], None] | None = None, engine: str = "c",
              finish: Finish | None = None) -> list[tuple[str, Any, str]]:
    """Run every (label, scenario); returns (label, result, error) in the input order, where result is
    finish(...)'s value when finish is given (it must be picklable: a module-level function or a
    functools.partial of one)."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(combos)))
    out: list[tuple[str, Any, str] | None] = [None] * len(combos)
    if jobs == 1:
        for i, (label, sc) in enumerate(combos):
            res, err = _task(i, label, sc, engine, finish)
            out[i] = (label, res, err)
            if progress:
                progress(i + 1, len(combos), label)
        return out  # type: ignore[return-value]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(_task, i, label, sc, engine, finish): i for i, (label, sc) in enumerate(combos)}
        done = 0
        for fut in as_completed(futures):
            i = futures[fut]
            res, err = fut.result()
            out[i] = (combos[i][0], res, err)
            done += 1
            if progress:
                progress(done, len(combos), combos[i][0])
    return out  # type: ignore[return-value]
