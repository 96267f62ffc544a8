"""What `vsj-cosim fit` and `vsj-cosim tune` share on the command line: the check of the options every search
has, and the progress line of a search: how many simulations or
evaluations so far (of the budget, where there is one), the lowest value seen, the rate and, with a budget, the
time left at the most. On stderr, redrawn in place at most every REDRAW seconds; silent unless stderr is a
terminal (a log or a pipe gets none). Not output.progress's tqdm bar: a search's length is a budget it may stop
well short of, and the line's point is the best value so far, which a bar does not show."""
from __future__ import annotations

import math
import sys
import time
from typing import Callable, TextIO

REDRAW = 0.2  # s


def search_option_error(args) -> str | None:
    """Why --max-evals or --jobs (both searches have them) cannot be used, or None."""
    if args.max_evals < 1:
        return f"--max-evals must be >= 1, got {args.max_evals}"
    if args.jobs is not None and args.jobs < 1:
        return f"--jobs must be >= 1, got {args.jobs}"
    return None


class SearchProgress:
    def __init__(self, label: str, counted: str, rate_unit: str, value: str, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.perf_counter):
        self.label, self.counted, self.rate_unit, self.value = label, counted, rate_unit, value
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.clock = clock
        self.started = clock()
        self.best = math.inf
        self.last = -math.inf
        self.shown = False

    def __call__(self, count: int, value: float, budget: int | None = None, elapsed: float | None = None) -> None:
        """One more point: `count` so far, the value it gave (NaN: none yet), the budget if any, the seconds
        since the search began (default: since this line was made)."""
        if value == value:
            self.best = min(self.best, value)
        elapsed = self.clock() - self.started if elapsed is None else elapsed
        if not self.tty or (elapsed - self.last < REDRAW and count != budget):
            return
        self.last = elapsed
        rate = count / elapsed if elapsed > 0 else 0.0
        best = f"{self.best:.6g}" if math.isfinite(self.best) else "-"
        text = f"\r{self.label}: {self.counted} {count}" + (f"/{budget}" if budget else "") + \
            f"  {self.value} {best}  {rate:.1f} {self.rate_unit}/s"
        if budget:
            text += f"  eta {(budget - count) / rate if rate > 0 else 0.0:.0f} s (at most)"
        self.stream.write(text + " ")
        self.stream.flush()
        self.shown = True

    def done(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
