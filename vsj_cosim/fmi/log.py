"""The FMUs' log messages during a run: collected per instance, warnings printed (a few, then a count),
and the last ones quoted when a call fails."""
from __future__ import annotations

import ctypes
from collections import deque
from contextlib import contextmanager
from typing import Callable

import fmpy
from fmpy import fmi2

from ..errors import SimulationError
from .types import WARNING, status_name

MAX_PRINTED_WARNINGS = 10


class FmuLog:
    """Collects each instance's log messages; prints warnings (a few, then a count)."""

    def __init__(self, log: Callable[[str], None]):
        self.log = log
        self.messages: dict[str, deque] = {}
        self.warnings: dict[str, int] = {}

    def _on_message(self, _env, name, status, category, message):
        inst = name.decode(errors="replace") if name else "?"
        text = message.decode(errors="replace") if message else ""
        cat = category.decode(errors="replace") if category else ""
        self.messages.setdefault(inst, deque(maxlen=20)).append((status, cat, text))
        if status == WARNING:
            self.warn(inst, f"[{cat}] {text}" if cat else text)

    def warn(self, inst: str, text: str) -> None:
        n = self.warnings.get(inst, 0) + 1
        self.warnings[inst] = n
        if n <= MAX_PRINTED_WARNINGS:
            self.log(f"warning: {inst}: {text}")
        elif n == MAX_PRINTED_WARNINGS + 1:
            self.log(f"warning: {inst}: further warnings are counted, not printed")

    def report(self, inst: str) -> list[str]:
        msgs = list(self.messages.get(inst, ()))
        bad = [m for m in msgs if m[0] >= WARNING] or msgs
        labels = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
        return [f"[{labels[min(s, 5)]}] {text}" for s, _c, text in bad[-5:]]

    def failure(self, inst: str, function: str, t: float, status: int) -> SimulationError:
        """The error for a failed fmi2 call, quoting the instance's last messages."""
        log = self.report(inst)
        message = f"instance '{inst}': {function} returned {status_name(status, function)} at t = {t:.9g} s"
        message += "; FMU log: " + " | ".join(log) if log else " (the FMU logged no message)"
        return SimulationError(message, inst, function, t, status, log)


# fmpy's native logger proxy keeps ONE process-wide pointer to the last Python logger registered.
# A per-run ctypes callback would be freed after the run and the next FMU that logs anywhere in the
# process would call freed memory, so a single callback lives as long as the process and forwards
# to the run that is active.
_ACTIVE_LOG: list[FmuLog | None] = [None]


def _dispatch(env, name, status, category, message) -> None:
    log = _ACTIVE_LOG[0]
    if log is not None:
        log._on_message(env, name, status, category, message)


_LOGGER_CALLBACK = fmi2.fmi2CallbackLoggerTYPE(_dispatch)


def activate(log: FmuLog) -> fmi2.fmi2CallbackFunctions:
    """Make `log` receive every FMU message from now on; returns the callbacks to instantiate with."""
    _ACTIVE_LOG[0] = log
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = _LOGGER_CALLBACK
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    from .logproxy import install  # noqa: PLC0415 - compiles the proxy on first use

    if install(callbacks, _dispatch):  # formats printf-style messages in C, refusing %n (logproxy.c)
        return callbacks
    try:  # no C compiler: fmpy's native proxy (which formats a %n too)
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(callbacks))
    except Exception:  # pragma: no cover - platform without the proxy library
        pass
    return callbacks


def deactivate() -> None:
    """Drop messages from now on (the run is over)."""
    _ACTIVE_LOG[0] = None


@contextmanager
def redirected(log: FmuLog | None):
    """Messages to `log` (None: dropped) for the duration, then to the active run's again."""
    previous, _ACTIVE_LOG[0] = _ACTIVE_LOG[0], log
    try:
        yield
    finally:
        _ACTIVE_LOG[0] = previous
