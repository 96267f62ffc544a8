"""Real-time pacing of the Python stepper (`vsj-cosim run --real-time [FACTOR]`), as fastloop.c paces the
compiled one: after the step that reached t, wait until (t - start_time) / factor of wall time has passed
since the loop started; a step that ends later counts as an overrun, and the largest lag is kept. Pacing
only waits: the calls and the results are those of an unpaced run."""
from __future__ import annotations

import time

SLICE_S = 0.05  # the longest single sleep


class Pacer:
    def __init__(self, factor: float, start_time: float):
        self.factor, self.start_time = factor, start_time
        self.wall0 = time.perf_counter()
        self.worst_lag, self.overruns, self.steps, self.t = 0.0, 0, 0, start_time

    def __call__(self, t: float) -> None:
        target = self.wall0 + (t - self.start_time) / self.factor
        now = time.perf_counter()
        self.steps += 1
        self.t = t
        if now > target:
            self.overruns += 1
            self.worst_lag = max(self.worst_lag, now - target)
        else:
            # in slices: a tiny factor makes the wait overflow time.sleep (OverflowError at 1e-308)
            while now < target:
                time.sleep(min(target - now, SLICE_S))
                now = time.perf_counter()

    def report(self) -> dict:
        wall = time.perf_counter() - self.wall0
        return {"factor": self.factor, "achieved": (self.t - self.start_time) / wall if wall > 0 else 0.0,
                "worst_lag_s": self.worst_lag, "overruns": self.overruns, "steps": self.steps}


def describe(pacing: dict) -> str:
    return (f"real time: factor {pacing['factor']:g} asked, {pacing['achieved']:.4g} achieved; worst lag "
            f"{1e3 * pacing['worst_lag_s']:.3g} ms; {pacing['overruns']} of {pacing['steps']} steps overran")
