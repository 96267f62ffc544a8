"""A run's figures drawn by this process and a forked helper together.

Each figure costs matplotlib about 0.1 s whatever the run's length, so on a long run the figures are a
large part of the wall time after stepping. The helper is forked as soon as the run ends and starts
drawing while this process writes the results files and metrics; then this process joins in. Both take
figure numbers from one pipe (each a 2-byte read, which a pipe serves whole), so neither waits for the
other; the helper reports each figure it finished on a second pipe. A figure the helper took but did not
report (it failed or was killed) is drawn again here, so an error is raised as it would be in a serial run.
"""
from __future__ import annotations

import os
import signal
import struct
from pathlib import Path
from typing import Callable, Sequence

Draw = Callable[[object, Path], None]
_TOKEN = struct.Struct("<H")
MAX_SHARED_JOBS = 16_384  # the job pipe is filled before the fork: it must not exceed the pipe's 64 KiB


class PlotPool:
    """draw(spec, path) for every (spec, path) of `jobs`; `parallel` forks the helper at once (if it can)."""

    def __init__(self, draw: Draw, jobs: Sequence[tuple[object, Path]], parallel: bool):
        self.draw, self.jobs = draw, list(jobs)
        self.pid = 0
        self.todo = self.done = -1
        if parallel and hasattr(os, "fork") and 1 < len(self.jobs) <= MAX_SHARED_JOBS:
            self._fork()

    def _fork(self) -> None:
        todo_r, todo_w = os.pipe()
        os.write(todo_w, b"".join(_TOKEN.pack(i) for i in range(len(self.jobs))))
        os.close(todo_w)  # an empty pipe then reads as end of file: no jobs left
        done_r, done_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the helper: never returns into the caller's code
            os.close(done_r)
            code = 1
            try:
                self.todo = todo_r
                while (i := self._take()) is not None:
                    self.draw(*self.jobs[i])
                    os.write(done_w, _TOKEN.pack(i))
                code = 0
            except BaseException:  # noqa: BLE001 - silent on purpose: this process draws them again
                pass
            os._exit(code)  # no atexit handlers, no flushing of the buffers inherited from the parent
        os.close(done_w)
        self.pid, self.todo, self.done = pid, todo_r, done_r

    def _take(self) -> int | None:
        if self.todo < 0:
            return None
        token = os.read(self.todo, _TOKEN.size)
        return _TOKEN.unpack(token)[0] if token else None

    def finish(self, advance: Callable[[int], None] = lambda n: None) -> None:
        """Draw the figures the helper has not taken, wait for it, redraw what it did not finish."""
        if not self.pid:
            for job in self.jobs:
                self.draw(*job)
                advance(1)
            return
        mine = set()
        while (i := self._take()) is not None:
            mine.add(i)
            self.draw(*self.jobs[i])
            advance(1)
        os.waitpid(self.pid, 0)
        self.pid = 0
        reported = b""
        while chunk := os.read(self.done, 4096):
            reported += chunk
        theirs = {_TOKEN.unpack_from(reported, k)[0] for k in range(0, len(reported) - 1, _TOKEN.size)}
        advance(len(theirs))
        for i in range(len(self.jobs)):
            if i not in mine and i not in theirs:
                self.draw(*self.jobs[i])
                advance(1)

    def close(self) -> None:
        """End the helper if it still runs (this process failed or was interrupted) and release the pipes."""
        if self.pid:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self.pid, 0)
            self.pid = 0
        for fd in (self.todo, self.done):
            if fd >= 0:
                os.close(fd)
        self.todo = self.done = -1

    def __enter__(self) -> PlotPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
