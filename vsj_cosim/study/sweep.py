"""Running a scenario's sweep combinations in parallel over the machine's cores.

Each worker process loads its own FMUs (run_scenario instantiates them per run, from the extracted-FMU
cache of vsj_cosim.fmi.fmus).
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable

from ..errors import SimulationError
from ..master.run import Result, run_scenario
from ..system.scenario import Scenario


def run_combination(scenario: Scenario, engine: str = "c") -> tuple[Result | None, str]:
    """(result, "") or (partial result or None, error message): exceptions do not cross processes intact.
    The worker of both the local pool and the Dask tasks (vsj_cosim.study.sweep_dask.run_one)."""
    try:
        return run_scenario(scenario, log=lambda _msg: None, engine=engine), ""
    except SimulationError as exc:
        return exc.partial, str(exc)


def run_sweep(combos: list[tuple[str, Scenario]], jobs: int | None = None,
              progress: Callable[[int, int, str], None] | None = None, engine: str = "c"
              ) -> list[tuple[str, Result | None, str]]:
    """Run every (label, scenario); returns (label, result, error) in the input order."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(combos)))
    out: list[tuple[str, Result | None, str] | None] = [None] * len(combos)
    if jobs == 1:
        for i, (label, sc) in enumerate(combos):
            res, err = run_combination(sc, engine)
            out[i] = (label, res, err)
            if progress:
                progress(i + 1, len(combos), label)
        return out  # type: ignore[return-value]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_combination, sc, engine): i for i, (_label, sc) in enumerate(combos)}
        done = 0
        for fut in as_completed(futures):
            i = futures[fut]
            res, err = fut.result()
            out[i] = (combos[i][0], res, err)
            done += 1
            if progress:
                progress(done, len(combos), combos[i][0])
    return out  # type: ignore[return-value]
