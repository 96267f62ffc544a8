"""What a scenario says about a Model Exchange instance's integrator (`[instances.X] solver`, parsed by
vsj_cosim.system.solver, used by vsj_cosim.fmi.model_exchange). Kept apart from the integrator so that reading a
scenario does not load SUNDIALS."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

SOLVERS = ("cvode",)  # the integrators a scenario may name (vsj_cosim.system.solver parses the table)
DEFAULT_RTOL = 1e-6


@dataclass(frozen=True)
class SolverSpec:
    """A Model Exchange instance's integrator as the scenario gives it (`[instances.X] solver`); None fields
    take the defaults: rtol the instance's tolerance else DEFAULT_RTOL, atol rtol x nominal, max_step
    (stop_time - start_time) / 50."""
    name: str = "cvode"
    rtol: float | None = None
    atol: float | None = None
    max_step: float | None = None

    def as_table(self) -> dict[str, Any]:
        """The keys as written (None left out), for scenario.resolved.toml."""
        return {k: v for k, v in (("name", self.name), ("rtol", self.rtol), ("atol", self.atol),
                                  ("max_step", self.max_step)) if v is not None}

    def resolved(self, tolerance: float | None, start_time: float, stop_time: float) -> tuple[float, float | None, float]:
        """(rtol, atol or None for rtol x nominal, max_step) with the defaults filled in; `tolerance` is the
        instance's (experiment.tolerance, else its FMU's DefaultExperiment tolerance)."""
        return (self.rtol or tolerance or DEFAULT_RTOL, self.atol,
                self.max_step or (stop_time - start_time) / 50.0)

    def describe(self, tolerance: float | None, start_time: float, stop_time: float) -> str:
        """The run header's words for it."""
        rtol, atol, max_step = self.resolved(tolerance, start_time, stop_time)
        return (f"CVODE (BDF, root finding), rtol {rtol:g}, atol {'rtol x nominal' if atol is None else f'{atol:g}'}, "
                f"max step {max_step:g} s")
