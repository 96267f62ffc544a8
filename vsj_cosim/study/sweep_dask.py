"""Parameter sweeps and Monte Carlo seed runs on a Dask distributed cluster.

    from vsj_cosim.study.sweep_dask import run_sweep_dask, run_sweep_anywhere, seed_combinations

    combos = scenario.combinations()                      # or seed_combinations(scenario, range(16))
    out = run_sweep_anywhere(combos, scheduler=None)      # this machine's cores (vsj_cosim.study.sweep)
    out = run_sweep_anywhere(combos, scheduler="tcp://10.0.0.5:8786")   # a Dask cluster
    # out: [(label, Result | None, error), ...] in the order of combos, as vsj_cosim.study.sweep.run_sweep

Each task carries one Scenario: plain data (FMU paths, parameter values, wiring), never an FMU
instance (those are not picklable); the worker loads, instantiates and runs its own FMUs with
vsj_cosim.master.run.run_scenario. The workers must therefore see the FMU files at the same paths (a
shared file system, or a LocalCluster), or be sent the files with ship_fmus=True: the client then
scatters each FMU's bytes once to every worker, which keeps a private copy per content hash
(verified by its SHA-256 before every use, in the worker user's private cache).
The result of a combination does not depend on where it ran: same FMUs, same call sequence. A
worker keeps the instances of a combination that ran to its end and resets them for its next one, as the
local pool's workers do (vsj_cosim.study.sweep, "Instances").

Ctrl-C in this process cancels the tasks not yet finished and raises SweepInterrupted with what had
finished, as a local sweep does (a task already running on a worker runs to its end there; its result is
dropped).
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable

from ..resources import cache_dir
from ..system.scenario import Scenario

if TYPE_CHECKING:
    from .sweep import Outcome  # (label, Result | None, error message), one per combination
CONNECT_TIMEOUT_S = 10.0  # a wrong address fails after this, not after distributed's default 30 s
DASK_WORKER_DIED = ("the Dask worker running it died each time it ran, alone too (a crash inside an FMU, a kill, "
                    "or out of memory: distributed's KilledWorker)")
INSTALL = "pip install 'dask[distributed]'  (or the project's extra: pip install 'vsj-cosim[dask]')"


class DaskNotInstalled(ImportError):
    def __init__(self, detail: str):
        super().__init__(f"Dask sweeps need dask.distributed: {INSTALL} ({detail})")


class SchedulerUnreachable(ConnectionError):
    """No Dask scheduler answered at the given address."""


def _client(scheduler):
    """A distributed.Client for an address string, or the given Client / cluster object."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise DaskNotInstalled(str(exc)) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if isinstance(scheduler, str) and not scheduler.strip():
        raise ValueError("scheduler address is empty; give e.g. tcp://host:8786")
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S), True  # an address, or a cluster object
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(f"no Dask scheduler reachable at {scheduler!r}: {exc}") from None


def run_one(scenario: Scenario, fmu_blobs: dict[str, bytes] | None = None, engine: str = "c") -> tuple[Any, str]:
    """Worker side: (result, "") or (partial result or None, error), as vsj_cosim.study.sweep's workers return."""
    from .sweep import WORKER_INSTANCES, run_combination  # noqa: PLC0415 - imported on the worker

    if fmu_blobs:
        scenario = _with_local_fmus(scenario, fmu_blobs)
    return run_combination(scenario, engine, WORKER_INSTANCES)


def _sha256_of_file(path: Path) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.file_digest(f, "sha256").hexdigest()
    except OSError:
        return None


def _with_local_fmus(scenario: Scenario, blobs: dict[str, bytes]) -> Scenario:
    """The scenario with each FMU path replaced by a worker-local copy of the shipped bytes.

    The copies live in this user's private cache (resources.cache_dir: 0700, owned by this user), one folder
    per content hash; a copy already there is used only if its SHA-256 is the shipped bytes' (a file planted
    or damaged there is replaced, never loaded), and every write goes to a temporary file of its own (tasks
    on several threads of one worker race here) that is renamed into place."""
    local: dict[str, Path] = {}
    for key, data in blobs.items():
        digest = hashlib.sha256(data).hexdigest()
        folder = cache_dir("dask-fmus", digest[:32])
        target = folder / Path(key).name
        if target.is_symlink() or _sha256_of_file(target) != digest:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                os.replace(tmp, target)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        local[key] = target
    return scenario.with_system(instances={
        n: dataclasses.replace(i, fmu=local.get(str(i.fmu), i.fmu), parameters=dict(i.parameters),
                               logging=list(i.logging))
        for n, i in scenario.system.instances.items()})


def run_sweep_dask(combos: list[tuple[str, Scenario]], scheduler, *, ship_fmus: bool = False,
                   progress: Callable[[int, int, str], None] | None = None, engine: str = "c",
                   finish: Callable | None = None) -> list[Outcome]:
    """Run every (label, scenario) as one Dask task; returns (label, result, error) in input order.

    scheduler: an address ("tcp://host:8786"), a distributed.Client, or a cluster object.
    finish(index, label, scenario, result, error): called here as each result arrives; its value takes the
    result's place, and the result (the whole record) is let go, here and on the worker. Without it every
    record is held until the sweep ends.
    Ctrl-C: the unfinished tasks are cancelled; SweepInterrupted.partial has None for them."""
    from distributed import KilledWorker, as_completed, wait  # noqa: PLC0415 - optional dependency

    from .sweep import Outcome, SweepInterrupted  # noqa: PLC0415

    client, owned = _client(scheduler)
    out: list[Outcome | None] = [None] * len(combos)
    futures: list = []
    try:
        blobs = None
        if ship_fmus:
            paths = sorted({str(spec.fmu) for _l, sc in combos for spec in sc.system.instances.values()})
            data = {p: Path(p).read_bytes() for p in paths}
            blobs = client.scatter(data, broadcast=True)  # once per worker, not once per task
        futures = [client.submit(run_one, sc, blobs, engine, pure=False, key=f"vsj-{i}-{_safe(label)}")
                   for i, (label, sc) in enumerate(combos)]
        index = {f.key: i for i, f in enumerate(futures)}
        done = [0]

        def settle(i: int, fut) -> bool:
            """The combination's outcome from its finished future; False if its worker died (KilledWorker)."""
            try:
                result, error = fut.result()
            except KilledWorker:
                return False
            except Exception as exc:  # noqa: BLE001 - the task raised (run_one returns a run's own failure)
                result, error = None, f"the Dask task failed: {type(exc).__name__}: {exc}"
            label, sc = combos[i]
            value = finish(i, label, sc, result, error) if finish is not None else result
            out[i] = Outcome(label, value, error)
            done[0] += 1
            if progress:
                progress(done[0], len(combos), label)
            return True

        killed = []
        for fut in as_completed(futures):
            i = index[fut.key]
            futures[i] = None  # the last reference (after `fut`): the cluster may forget the result
            if not settle(i, fut):
                killed.append(i)
            fut = None
        # A worker that dies (a crash inside an FMU, a kill, out of memory) takes the tasks it held with it, and
        # distributed gives up on each of them after allowed-failures deaths (KilledWorker), the innocent ones
        # beside the crashing one too. Each is run again alone, so that a death then is its own; that one is
        # recorded as failed and every other combination kept (issue 25: a traceback, nothing kept), as the
        # local pool does (vsj_cosim.study.sweep).
        for i in sorted(killed):
            label, sc = combos[i]
            futures[i] = client.submit(run_one, sc, blobs, engine, pure=False, key=f"vsj-{i}-{_safe(label)}-alone")
            wait([futures[i]])
            fut, futures[i] = futures[i], None
            if not settle(i, fut):
                out[i] = Outcome(label, None, DASK_WORKER_DIED)
                done[0] += 1
                if progress:
                    progress(done[0], len(combos), label)
            fut = None
        return out  # type: ignore[return-value]
    except KeyboardInterrupt:
        _cancel(client, futures)
        raise SweepInterrupted(out) from None
    finally:
        if owned:
            client.close()


def _cancel(client, futures: list) -> None:
    pending = [f for f in futures if f is not None and not f.done()]
    try:
        client.cancel(pending, force=True)
    except Exception:  # noqa: BLE001 - a lost connection: closing the client drops the tasks as well
        pass


def _safe(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._=-" else "_" for ch in label)[:60] or "run"


def run_sweep_anywhere(combos: list[tuple[str, Scenario]], scheduler=None, jobs: int | None = None,
                       progress: Callable[[int, int, str], None] | None = None, ship_fmus: bool = False,
                       engine: str = "c", finish: Callable | None = None) -> list[Outcome]:
    """This machine's cores (vsj_cosim.study.sweep.run_sweep) unless a Dask scheduler is given.
    finish(index, label, scenario, result, error): see run_sweep; on this machine the workers call it,
    with Dask this process does, as each result arrives (the workers may not see this file system).
    Ctrl-C raises vsj_cosim.study.sweep.SweepInterrupted either way."""
    if scheduler is None:
        from .sweep import run_sweep  # noqa: PLC0415

        return run_sweep(combos, jobs=jobs, progress=progress, engine=engine, finish=finish)
    return run_sweep_dask(combos, scheduler, ship_fmus=ship_fmus, progress=progress, engine=engine, finish=finish)


def seed_combinations(scenario: Scenario, seeds: Iterable[int], parameter: str = "dist.seed"
                      ) -> list[tuple[str, Scenario]]:
    """Monte Carlo: one scenario per seed of a random-signal instance (default dist.seed)."""
    inst, _sep, var = parameter.partition(".")
    if inst not in scenario.system.instances:
        raise ValueError(f"seed parameter {parameter!r}: no instance {inst!r} in scenario {scenario.name!r} "
                         f"(instances: {', '.join(scenario.system.instances)})")
    info = scenario.system.variables.get(inst, {}).get(var)
    if info is None or info.causality != "parameter" or info.type != "Integer":
        raise ValueError(f"seed parameter {parameter!r}: {inst} has no Integer parameter {var!r}")
    base = scenario.with_study(sweep={parameter: [int(seed) for seed in seeds]}, sweep_mode="product",
                               sweep_labels=None)
    return base.combinations()  # the scenario's own sweep expansion, so labels and copies match it
