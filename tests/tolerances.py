"""Bounds for comparing two numerical solutions of the same equations (an FMU and its scipy oracle), derived
from the tolerances in play, never from one machine's output.

Each integrator keeps the local error of a step below `tol * (|x| + nominal)` for every state x (the FMU:
solver.tolerance as rtol, `tol * nominal` as atol, fmu_src/VSJPlant/model.c; the oracle: its rtol/atol). Over
a run those local errors add up and are carried along by the dynamics, so the global error of either solution
is a multiple of its tolerance: GLOBAL_GAIN = 1e3 covers the runs compared here (at most a few thousand
accepted steps of stable, damped dynamics; the sum of independent step errors grows like the step count, and
rounding at eps = 2.2e-16 a step adds at most 1e3 * eps relative over 1e3-1e4 steps). Two solutions that each
meet their bound differ by at most the sum of both.

An event (stick-slip, a stop, taking up backlash) that the two locate at times `event_tol` apart shifts what
follows by at most `event_tol * max|dx/dt|`: that term is added where events occur. The FMU locates its events
to 1e-12 s (ode.c); scipy's event location is exact to a few eps in t.

These bounds are far looser than what the tests usually see on one machine and still some 1e5 times tighter
than any modelling error (a wrong term moves the signals by 1e-6 and more): they separate numerics from physics,
which is what an oracle comparison is for."""
from __future__ import annotations

import numpy as np

GLOBAL_GAIN = 1e3
FMU_EVENT_TOL = 1e-12  # s: the FMU's event location (fmu_src/common/ode.c)


def bound(reference: np.ndarray, tolerances: tuple[float, ...], nominal: float = 0.0,
          t: np.ndarray | None = None, event_tol: float = 0.0) -> float:
    """The largest |solution - reference| two integrators at `tolerances` can show for this signal: its
    scale (max |reference| + the state's nominal) times GLOBAL_GAIN times the sum of the tolerances, plus the
    event-location term when `t` and `event_tol` are given."""
    ref = np.asarray(reference, dtype=float)
    scale = float(np.max(np.abs(ref))) + nominal
    out = GLOBAL_GAIN * sum(tolerances) * scale
    if t is not None and event_tol > 0.0 and ref.size > 1:
        out += event_tol * float(np.max(np.abs(np.gradient(ref, t))))
    return out


def assert_within(name: str, value: np.ndarray, reference: np.ndarray, tolerances: tuple[float, ...],
                  nominal: float = 0.0, t: np.ndarray | None = None, event_tol: float = 0.0) -> None:
    """|value - reference| within bound(...); the message gives the error and the bound it was held to."""
    err = float(np.max(np.abs(np.asarray(value, dtype=float) - reference)))
    limit = bound(reference, tolerances, nominal, t, event_tol)
    assert err <= limit, f"{name}: max error {err:.3g} > bound {limit:.3g} (tolerances {tolerances})"
