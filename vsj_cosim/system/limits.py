"""Size limits checked before anything runs: a scenario that validates can still ask for more memory or disk
than a machine has (`step = 1e-12` over 1000 s is 1e15 rows; a 4^10 sweep is a million runs). The estimate
is made from the scenario alone, so `validate` reports it too; `--allow-large` runs it anyway.

The estimate (docs/reliability.md): a run keeps every communication point of every fetched value as a
float64 (the master's record arrays; the compiled loop a second copy), and writes the kept rows as CSV text
of about 14 bytes per value (also built in memory before it is written). A sweep's parent process holds
every finished combination's metrics and plotted series (decimated) until the result set is written.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..errors import ScenarioError

if TYPE_CHECKING:
    from .scenario import Scenario

GiB = 2 ** 30
MEMORY_LIMIT = 4 * GiB        # estimated peak memory of the runs in flight plus what the parent holds
DISK_LIMIT = 20 * GiB         # estimated size of the result set
COMBINATION_LIMIT = 10_000    # sweep combinations
PLOT_POINTS = 20_000          # at most this many points per plotted series (an upper bound of output.decimate)
CSV_BYTES_PER_VALUE = 14      # "%.12g" plus the comma, on average over typical values
ALLOW_LARGE = "--allow-large"


@dataclass(frozen=True)
class Estimate:
    combinations: int
    run_memory: int      # bytes one run needs while it steps
    kept_memory: int     # bytes of one finished run's kept rows (what a sweep's parent holds per combination)
    disk: int            # bytes of the whole result set

    def memory(self, jobs: int) -> int:
        in_flight = min(jobs, self.combinations)
        return in_flight * self.run_memory + (self.kept_memory * self.combinations if self.combinations > 1 else 0)


def estimate(sc: "Scenario", combinations: int) -> Estimate:
    rows = sc.experiment.n_steps + 1
    kept = (sc.experiment.n_steps // sc.experiment.record_every) + 2
    # the values fetched after every step (an upper bound)
    width = len(sc.experiment.record) + len(sc.system.connections)
    tables = sum(len(i.input_table.columns) for i in sc.system.instances.values() if i.input_table is not None)
    run_memory = rows * (2 * width + tables) * 8 + kept * (len(sc.experiment.record) + 1) * CSV_BYTES_PER_VALUE
    # a sweep's parent keeps a combination's metrics and its plotted series decimated for drawing; the workers
    # write the rows into the combination's folder themselves (vsj_cosim.study.sweep)
    plotted = len({ref for p in sc.study.plots for ref in p.series})
    kept_memory = min(kept, PLOT_POINTS) * (plotted + 1) * 8 * 2 + 4096
    disk = combinations * kept * (len(sc.experiment.record) + 1) * CSV_BYTES_PER_VALUE
    return Estimate(combinations, run_memory, kept_memory, disk)


def size(n: float) -> str:
    for unit, factor in (("PiB", 2 ** 50), ("TiB", 2 ** 40), ("GiB", GiB), ("MiB", 2 ** 20)):
        if n >= factor:
            return f"{n / factor:.3g} {unit}"
    return f"{n / 1024:.3g} KiB"


def count_combinations(sc: "Scenario") -> int:
    """Without making them (sc.combinations() builds one Scenario each)."""
    if not sc.study.sweep:
        return 1
    lengths = [len(v) for v in sc.study.sweep.values()]
    return lengths[0] if sc.study.sweep_mode == "zip" else math.prod(lengths)


def check_limits(sc: "Scenario", allow_large: bool = False, jobs: int | None = None,
                 combinations: int | None = None, where: str = "sweep.parameters") -> Estimate:
    """ScenarioError (exit status 2) if the scenario's estimated memory, disk or number of combinations is
    above the limits, unless allow_large. combinations: the number of runs when it is not the sweep's (the
    samples of `run --monte-carlo N`, then `where` names the option)."""
    n = count_combinations(sc) if combinations is None else combinations
    est = estimate(sc, n)
    if allow_large:
        return est
    jobs = jobs or os.cpu_count() or 1
    hint = f"; {ALLOW_LARGE} runs it anyway"
    if n > COMBINATION_LIMIT:
        runs = "samples" if where == "--monte-carlo" else "combinations"
        raise ScenarioError(sc.path, where, f"{n} {runs} are more than the limit of "
                            f"{COMBINATION_LIMIT}{hint}")
    rows = f"{sc.experiment.n_steps + 1} rows x {len(sc.experiment.record)} recorded variables"
    if est.memory(jobs) > MEMORY_LIMIT:
        key = "experiment.step" if n == 1 else where
        raise ScenarioError(sc.path, key, f"the run needs about {size(est.memory(jobs))} of memory ({rows}"
                            + (f", {n} combinations" if n > 1 else "") + f"), more than the limit of "
                            f"{size(MEMORY_LIMIT)}: use a longer step, experiment.record_interval or fewer "
                            f"recorded variables{hint}")
    if est.disk > DISK_LIMIT:
        raise ScenarioError(sc.path, "experiment.record_interval", f"the results would take about {size(est.disk)} "
                            f"on disk ({rows}" + (f", {n} combinations" if n > 1 else "") + f"), more than the "
                            f"limit of {size(DISK_LIMIT)}: record fewer rows (experiment.record_interval) or fewer "
                            f"variables{hint}")
    return est
