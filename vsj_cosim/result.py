"""The one result type of a run, and of a metric evaluated on it (MetricResult, vsj_cosim.study.metrics) (beside the layers, like errors.py): the master's, either backend, and the
third-party tools' (vsj_cosim.interop.tools: ECOS, libcosim, fmpy.ssp), so outputs and comparisons work on one type."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is not imported by `vsj-cosim --help` and `list`, which import the tool registry
    import numpy as np

# How a run ended. "complete": every step done; "terminated": an FMU asked to end the run (FMI 2.0
# fmi2Discard + fmi2Terminated, FMI 3.0 terminateSimulation) -- a normal end, exit 0; "interrupted":
# stopped from outside (Ctrl-C, a time limit); "error": an FMU call failed or a value was not finite.
STATUSES = ("complete", "terminated", "interrupted", "error")


@dataclass
class RunResult:
    """Samples at the communication points: time (n,), values["inst.var"] (n,) -- float64 (full doubles),
    bool for Booleans, object arrays of str for Strings -- and units["inst.var"] ("" if none).

    status_instance / status_time name where a run that did not complete ended; error says why.
    `engine` is the stepping loop ("c", "python") or the tool ("ecos", "libcosim", "fmpy-ssp"), `version`
    the tool's version. `input_sampling` says what a recorded, connected input shows at t_k:
      "after-transfer"  the value the input holds from t_k on (the source output at t_k),
      "before-transfer" the value it held during the step that ended at t_k (the source output
                        at t_k-1): libcosim samples every variable right after doStep."""
    time: np.ndarray
    values: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    status: str = "complete"
    status_instance: str = ""
    status_time: float | None = None
    error: str = ""
    notes: list[str] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    engine: str = "c"
    version: str = ""
    input_sampling: str = "after-transfer"
    algorithm: str = "gauss-seidel"
    order: list[str] = field(default_factory=list)
    order_reason: str = ""
    warnings: int = 0
    wall_time: float = 0.0
    steps: int = 0
    loop_time: float = 0.0      # wall time of the stepping loop alone (s)
    pacing: dict | None = None  # --real-time: achieved factor, worst lag, overrun steps
    adaptive: dict | None = None  # [experiment.adaptive]: accepted, rejected, do_steps, error_estimate

    @property
    def complete(self) -> bool:
        """The run ended normally: every step done, or an FMU ended it (status "terminated")."""
        return self.status in ("complete", "terminated")

    @property
    def names(self) -> list[str]:
        """The recorded variables ("inst.var"), in the results file's column order (after "time")."""
        return list(self.values)

    def __getitem__(self, name: str) -> np.ndarray:
        """The samples of "inst.var" (or "time"), one per row; KeyError naming the recorded ones otherwise."""
        if name == "time":
            return self.time
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"{name!r} is not recorded (recorded: time, {', '.join(self.values)})") from None

    def unit(self, name: str) -> str:
        """The unit of "inst.var" ("s" for "time", "" for a variable without one)."""
        if name == "time":
            return "s"
        self[name]  # the KeyError for a name that is not recorded
        return self.units.get(name, "")

    def to_pandas(self):
        """A pandas DataFrame: one column per recorded variable, indexed by time (s); the units in
        .attrs["units"]. ImportError if pandas is not installed (it is not a dependency of vsj-cosim)."""
        try:
            import pandas  # noqa: PLC0415 - optional
        except ImportError:
            raise ImportError("RunResult.to_pandas needs pandas, which is not installed (pip install pandas); "
                              "result[name] and result.time give the same samples as numpy arrays") from None
        frame = pandas.DataFrame(dict(self.values), index=pandas.Index(self.time, name="time"))
        frame.attrs["units"] = {"time": "s", **{n: self.units.get(n, "") for n in self.values}}
        return frame


@dataclass
class MetricResult:
    """One metric of a run (vsj_cosim.study.metrics.evaluate): its values by quantity, in SI units, beside the
    paper's where it gives them; `note` says why it was not computed."""
    name: str
    kind: str
    signal: str
    values: dict[str, float]
    units: dict[str, str]
    paper: dict[str, float | str] = field(default_factory=dict)
    note: str = ""
    bound: dict[str, float] = field(default_factory=dict)  # the scenario's own pass bounds (value <= bound)

    def passed(self) -> dict[str, bool]:
        """Per bounded quantity: whether the value is within its bound (a quantity not computed fails)."""
        return {q: q in self.values and self.values[q] <= b for q, b in self.bound.items()}

    def as_dict(self) -> dict:
        out = {"name": self.name, "kind": self.kind, "signal": self.signal, "values": self.values,
               "units": self.units, "paper": self.paper, "note": self.note}
        if self.bound:
            out["bound"], out["pass"] = self.bound, self.passed()
        return out
