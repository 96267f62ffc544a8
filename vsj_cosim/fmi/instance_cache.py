"""Instances kept between the runs of a sweep worker, to be reset (fmi2Reset / fmi3Reset) instead of freed
and instantiated afresh (fmpy's slave object, fmi2Instantiate, the function table: docs/performance.md).

A kept instance is found again only by the same instance name and the same FMU file (path and the SHA-256
of its bytes), so a rebuilt FMU or another scenario's instance of that name never gets it. Only instances of
a run that ended "complete" are kept (vsj_cosim.master.run); vsj_cosim.fmi.slaves resets what it takes, gives it
back every start value of its inputs and parameters (so that values the previous run set, possibly another
scenario's, cannot outlive a reset that keeps them: issue 25) and, should the reset or one of those calls fail,
frees it and instantiates afresh. What a faulty reset keeps beyond its variables (internal state) is not
visible to the master: experiment.reuse_instances = false is for such FMUs. FMI 1.0 has no reset: its
instances are never kept.

Thread-safe (a Dask worker may run several tasks at once, each takes its own instances); at most `limit`
idle instances are kept, the oldest freed first (a long-lived Dask worker sees many sweeps)."""
from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from . import fmus
from .fmpy_adapter import function

Key = tuple[str, str, str]  # (instance name, FMU path, SHA-256 of the FMU file)
LIMIT = 32


def key_of(instance: str, fmu: Path) -> Key:
    return instance, str(fmu), fmus.content_hash(fmu)


@dataclass
class Kept:
    """An instantiated slave between runs. callback: FMI 3.0's log callback (kept alive with the instance);
    log_target: [FmuLog] that callback forwards to, pointed at each new run's log."""
    key: Key
    slave: Any
    version: int
    callback: Any = None
    log_target: list = field(default_factory=lambda: [None])


class InstanceCache:
    def __init__(self, limit: int = LIMIT, free: Callable[[Kept], None] | None = None):
        self.limit = limit
        self._free = free or _free
        self._idle: OrderedDict[int, Kept] = OrderedDict()  # insertion order: oldest first
        self._lock = threading.Lock()
        self.taken = 0  # instances handed out again (for tests and the benchmark)

    def take(self, key: Key) -> Kept | None:
        """An idle instance of `key` (removed from the cache: the caller owns it now), or None."""
        with self._lock:
            for ident, kept in self._idle.items():
                if kept.key == key:
                    del self._idle[ident]
                    self.taken += 1
                    return kept
        return None

    def keep(self, kept: Kept) -> None:
        with self._lock:
            self._idle[id(kept)] = kept
            evicted = [self._idle.popitem(last=False)[1] for _ in range(len(self._idle) - self.limit)]
        for old in evicted:
            self._free(old)

    def clear(self) -> None:
        """Free every idle instance (the end of a serial sweep, a worker's exit)."""
        with self._lock:
            idle, self._idle = list(self._idle.values()), OrderedDict()
        for kept in idle:
            self._free(kept)

    def __len__(self) -> int:
        return len(self._idle)


def _free(kept: Kept) -> None:
    free_slave(kept.slave, kept.version)


def free_slave(slave, version: int) -> None:
    """Free the instance and drop its library reference, whatever state it is in."""
    try:
        function(slave, "fmi1FreeSlaveInstance" if version == 1 else f"fmi{version}FreeInstance")(slave.component)
        slave.freeLibrary()
    except Exception:
        pass
