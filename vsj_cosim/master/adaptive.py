"""[experiment.adaptive]: the error-controlled communication step (step doubling), in the Python loop; fastloop.c's
adaptive_row does the same arithmetic in the compiled loop, so both take the same steps bit for bit.

Each row interval [t_k, t_k+1] of the experiment's grid is covered by communication steps h chosen here: from
the saved states (vsj_cosim.master.states) the plan's step (plan_step: the algorithm's operations) is taken once
with h, then, restored, twice with h / 2. The difference of the two results over the exchanged Real values
(every store slot a push reads), relative to max(1, |value|), estimates the local coupling error of the kept
(two half-steps) result: with inputs held over a step the local error is ~ C h^2, so one step's error is twice
that of two half steps and their difference equals the latter's. A step whose estimate is at most the tolerance
is kept, else the states and stores are restored and h shrunk; the next h is h * 0.9 (tol / err)^(1/2), within
[0.2 h, 5 h] and [min_step, max_step] (a step at min_step is kept whatever its estimate). The steps end on the
next row (the last two before it share what is left, so that none is a sliver).

The run's global error estimate adds the kept steps' local estimates in quadrature: the local errors of a coupled
oscillating system largely cancel one another, as a random walk's steps do (on tests/master's two-mass
oscillator at tolerance 1e-4, measured: their plain sum, kept as `error_bound`, ~360x the true error; the
quadrature sum ~12x).
Input tables are held over each row interval; String values are exchanged at every step but not rolled back."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fmi.slaves import LoadedInstance
from ..system.algorithm_spec import AdaptiveSpec
from .layout import Layout
from .states import FmuStates, StateFailure
from .step_python import StepFailure

GROW, SHRINK, SAFETY = 5.0, 0.2, 0.9


@dataclass
class AdaptiveStats:
    accepted: int = 0
    rejected: int = 0
    do_steps: int = 0        # doStep calls of all instances
    error_squares: float = 0.0   # sum of the kept steps' local estimates squared
    error_bound: float = 0.0     # and their sum
    smallest_step: float = float("inf")
    largest_step: float = 0.0

    def report(self) -> dict:
        return {"accepted": self.accepted, "rejected": self.rejected, "do_steps": self.do_steps,
                "error_estimate": self.error_squares ** 0.5, "error_bound": self.error_bound,
                "smallest_step": self.smallest_step,
                "largest_step": self.largest_step}


def coupling_slots(lay: Layout) -> np.ndarray:
    """The Real store slots the plan's pushes read: the values the coupling exchanges."""
    idx = {i for batches in lay.plan.push for b in batches if b.type == 0 for i in b.src}
    return np.array(sorted(idx), dtype=np.intp)


class AdaptiveStep:
    """One row interval's communication steps; `stats` adds up what they cost and estimate."""

    def __init__(self, step, seq: list[LoadedInstance], spec: AdaptiveSpec, lay: Layout):
        self.step, self.seq, self.spec, self.store_np = step, seq, spec, lay.store_np
        self.slots = coupling_slots(lay)
        self.real = lay.store_np["Real"]
        self.states = FmuStates(seq)
        self.h = spec.max_step
        self.stats = AdaptiveStats()

    def _restore(self, start: dict) -> None:
        self.states.restore()
        for t, s in self.store_np.items():
            s[:] = start[t]

    def __call__(self, seq, t_row, h_row, t_end, k, log, strings) -> None:
        try:
            self._row(seq, t_row, h_row, t_end, k, log, strings)
        except StateFailure as f:
            raise StepFailure(f.inst, f.function, t_row, f.status, k) from None

    def _row(self, seq, t_row, h_row, t_end, k, log, strings) -> None:
        t = t_row
        spec, n = self.spec, len(seq)
        while t < t_end:
            left = t_end - t
            h = self.h if left >= 2 * self.h else left if left <= self.h else 0.5 * left  # no sliver before the row
            last = t + h >= t_end - 1e-9 * h_row
            end = t_end if last else t + h
            h = end - t
            self.states.save()
            start = {tp: s.copy() for tp, s in self.store_np.items()}
            self.step(seq, t, h, end, k, log, strings)
            one = self.real[self.slots].copy()
            self._restore(start)
            mid = t + 0.5 * h
            self.step(seq, t, mid - t, mid, k, log, strings)
            self.step(seq, mid, end - mid, end, k, log, strings)
            two = self.real[self.slots]
            self.stats.do_steps += 3 * n
            err = float(np.max(np.abs(two - one) / np.maximum(1.0, np.abs(two)))) if len(two) else 0.0
            factor = SAFETY * (spec.tolerance / err) ** 0.5 if err > 0 else GROW
            if err <= spec.tolerance or h <= spec.min_step * (1 + 1e-9) or not np.isfinite(err):
                self.stats.accepted += 1
                self.stats.error_squares += err * err
                self.stats.error_bound += err
                self.stats.smallest_step = min(self.stats.smallest_step, h)
                self.stats.largest_step = max(self.stats.largest_step, h)
                t = end
                if not last or h >= self.h:  # a step shortened to end on the row says nothing of the next
                    self.h = min(spec.max_step, max(spec.min_step, h * min(GROW, max(SHRINK, factor))))
            else:
                self.stats.rejected += 1
                self._restore(start)
                self.h = max(spec.min_step, h * max(SHRINK, min(factor, 1.0)))

    def release(self) -> None:
        self.states.release()
