"""Plain stderr progress: a bar redrawn in place on a terminal, a few lines otherwise; silent on short runs."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, stream=None, delay: float = 0.5):
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.perf_counter()
        self.delay = delay          # nothing is shown for runs shorter than this
        self.last_draw = 0.0
        self.last_quarter = 0
        self.shown = False

    def __call__(self, fraction: float, detail: str = "") -> None:
        now = time.perf_counter()
        if now - self.start < self.delay:
            return
        if self.tty:
            if now - self.last_draw < 0.1 and fraction < 1.0:
                return
            self.last_draw = now
            n = int(30 * fraction)
            eta = (now - self.start) * (1 - fraction) / fraction if fraction > 0 else 0.0
            self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {100 * fraction:5.1f} % "
                              f"{detail} eta {eta:.0f} s ")
            self.stream.flush()
            self.shown = True
        else:
            quarter = int(4 * fraction)
            if quarter > self.last_quarter:
                self.last_quarter = quarter
                self.stream.write(f"{self.label}: {100 * fraction:.0f} % {detail}\n")
                self.stream.flush()

    def done(self) -> None:
        if self.tty and self.shown:
            self.stream.write("\n")
            self.stream.flush()
