"""A Model Exchange FMU (FMI 2.0 or 3.0) as an instance the stepping loop steps like a co-simulation one:
do_step(c, t, h, _) integrates it from t to t + h with SUNDIALS CVODE (fmpy.sundials) and handles its events.

Why CVODE: it is what fmpy ships for Model Exchange (no new dependency), a variable-order BDF with a dense
Newton solver (stiff models: the joint's drive and stops are stiff), root finding on the event indicators,
and CVodeReInit restarts it after an event at the cost of a first-order step, keeping its memory. scipy's
solve_ivp has events too, but its stiff methods (BDF, Radau) restart from scratch on every call, i.e. every
communication step; docs/other_fmus.md has the measurement.

One step, from t to t_end = t + h (the FMI standards' Model Exchange algorithm):
- if an input changed since the last step (the master sets inputs at communication points, in continuous
  time mode), the integrator restarts at t: its history holds the old right-hand side;
- integrate to min(t_end, next time event); CVODE stops at a root of an event indicator (a state event);
- fmi2/fmi3CompletedIntegratorStep after each return of CVODE (it runs its internal steps in one call, as
  fmpy.simulate_fmu does): it may ask for event mode (a step event) or the end of the run;
- on a state, time or step event: event mode, fmi2NewDiscreteStates / fmi3UpdateDiscreteStates until no new
  discrete states are needed, continuous time mode, and a restart of the integrator (the right-hand side
  changed);
- until t_end. The FMU's terminateSimulation ends the run (the master's TERMINATED).

A failed FMI call or a CVODE failure returns fmi2Error from do_step with the reason in the instance's log
(quoted by the run's error); failed_call names the function that failed."""
from __future__ import annotations

from typing import Any

import numpy as np
from fmpy import fmi1, fmi2, fmi3
from fmpy.sundials import CVodeSolver, CVodeSVtolerances

from .fmpy_adapter import function
from .log import FmuLog
from .solver_spec import SolverSpec
from .types import ERROR, OK, TERMINATED, WARNING

# Time comparisons (the end of a step, an announced time event) allow this relative slack: far above the
# rounding of t0 + k * h, far below any time an FMU could mean to tell apart.
TIME_SLACK = 1e-12
MAX_EVENT_ITERATIONS = 1000   # fmi2NewDiscreteStates calls at one event instant before it is an error
MAX_EVENTS_PER_STEP = 100000  # events within one communication step (Zeno behaviour) before it is an error
# CVODE's internal steps per call (one call: to the end of the communication step or the next event). CVODE's
# own default of 500 fails a stiff relaxation jump at tight tolerances (Van der Pol, mu = 1000, rtol 1e-8);
# a model that needs more is better given a shorter communication step.
MAX_INTERNAL_STEPS = 100000


class _Failure(Exception):
    def __init__(self, function: str, status: int, reason: str = ""):
        self.function, self.status, self.reason = function, status, reason


class _Cvode(CVodeSolver):
    """fmpy's CVodeSolver whose right-hand side and root functions return -1 (CVODE stops: an
    unrecoverable failure) when an FMI call in them fails, instead of carrying on with stale values."""

    def __init__(self, owner: "ModelExchangeInstance", **kwargs: Any):
        self.owner = owner
        super().__init__(**kwargs)

    def f(self, t, y, ydot, user_data):  # noqa: D102 - CVRhsFn
        try:
            super().f(t, y, ydot, user_data)
        except _Failure as f:
            self.owner.pending = f
            return -1
        return 0

    def g(self, t, y, gout, user_data):  # noqa: D102 - CVRootFn
        try:
            super().g(t, y, gout, user_data)
        except _Failure as f:
            self.owner.pending = f
            return -1
        return 0


class _NoInput:
    """fmpy's solver interface applies input signals in its root function; the master sets inputs itself."""

    @staticmethod
    def apply(_t: float) -> None:
        return None


class ModelExchangeInstance:
    """The LoadedInstance interface of vsj_cosim.fmi.slaves (name, slave, c, fmi_version, prefix, do_step,
    pushes, fetches, enter/exit_initialization_mode, terminated) over an fmpy FMU2Model / FMU3Model.
    Not a subclass: LoadedInstance binds fmi2DoStep / fmi3DoStep, which a Model Exchange FMU does not have."""

    interface = "ME"

    def __init__(self, name: str, model, fmi_version: int, md, solver: SolverSpec, log: FmuLog,
                 tolerance: float | None, start_time: float, stop_time: float):
        self.name, self.slave, self.c = name, model, model.component
        self.fmi_version, self.prefix = fmi_version, f"fmi{fmi_version}"
        self.tolerance, self.start_time, self.stop_time = tolerance, start_time, stop_time
        self.pushes: list[tuple] = []
        self.fetches: list[tuple] = []
        self.callback = None
        self.kept = None  # never kept for a sweep's next combination: the integrator is per run
        self.log = log
        self.nx, self.nz = int(md.numberOfContinuousStates), int(md.numberOfEventIndicators)
        self.rtol, self.atol, self.max_step = solver.resolved(tolerance, start_time, stop_time)
        self.solver: _Cvode | None = None
        self.next_event: float | None = None   # the announced time event, if any
        self.terminate = False                 # the FMU asked to end the run
        self.pending: _Failure | None = None   # a failure inside CVODE's callbacks
        self.failed_call = ""                  # the function a failed do_step failed in
        self.inputs_seen: list[np.ndarray] = []
        self.events = 0                        # events handled (initialization's not counted)
        p = self.prefix
        names = {"x": f"{p}GetContinuousStates", "set_x": f"{p}SetContinuousStates",
                 "dx": f"{p}GetDerivatives" if fmi_version == 2 else "fmi3GetContinuousStateDerivatives",
                 "z": f"{p}GetEventIndicators", "nominal": f"{p}GetNominalsOfContinuousStates", "time": f"{p}SetTime"}
        self._fn = {k: (n, function(model, n)) for k, n in names.items()}
        self.do_step = self._do_step

    # ---------------------------------------------------------------------------------------- FMI calls
    def _call(self, key: str, *args) -> None:
        name, fn = self._fn[key]
        st = fn(self.c, *args)
        if st > WARNING:
            raise _Failure(name, st)

    def _mode(self, method: str, name: str, *args):
        """An fmpy model method (its FMICallException turned into a _Failure naming `name`)."""
        try:
            return getattr(self.slave, method)(*args)
        except fmi1.FMICallException as exc:
            raise _Failure(name, exc.status) from None

    # ---------------------------------------------------------------------------------------- modes
    def enter_initialization_mode(self) -> None:
        if self.fmi_version == 2:
            self.slave.enterInitializationMode()
        else:
            self.slave.enterInitializationMode(tolerance=self.tolerance, startTime=self.start_time,
                                               stopTime=self.stop_time)

    def exit_initialization_mode(self) -> None:
        """Exit initialization, iterate the initial event (FMI 2.0: in event mode after exit; FMI 3.0: exit
        leaves it in event mode), then continuous time mode. fmpy's exceptions propagate (master.run)."""
        self.slave.exitInitializationMode()
        try:
            self._iterate_event()
            self._mode("enterContinuousTimeMode", f"{self.prefix}EnterContinuousTimeMode")
        except _Failure as f:  # reported by the master as a failed exit of initialization, with this reason
            self.log._on_message(None, self.name.encode(), ERROR, b"solver",
                                 (f.reason or f"{f.function} returned status {f.status}").encode())
            raise fmi1.FMICallException(f.function, f.status) from None

    def terminated(self) -> bool:
        return self.terminate

    # ---------------------------------------------------------------------------------------- stepping
    def _do_step(self, _c, t: float, h: float, _no_set_prior) -> int:
        self.failed_call = ""
        try:
            return self._advance(t, t + h)
        except _Failure as f:
            self.failed_call = f.function
            if f.reason:
                self.log._on_message(None, self.name.encode(), ERROR, b"solver", f.reason.encode())
            return f.status

    def _advance(self, t: float, t_end: float) -> int:
        if self.terminate:
            return TERMINATED
        slack = TIME_SLACK * max(1.0, abs(t_end))
        if self.solver is None:
            self._call("time", t)
            self.solver = self._new_solver(t)
            self.inputs_seen = [view.copy() for *_rest, view in self.pushes]
        elif self._inputs_changed():
            self._call("time", t)
            self._restart(t)
        time, events = t, 0
        while time < t_end - slack:
            timed = self.next_event is not None and self.next_event <= t_end + slack
            target = min(t_end, self.next_event) if timed else t_end
            state_event = False
            if target > time:
                state_event, time = self._integrate(time, target)
            else:  # an announced time event at (or a hair before) the current time
                time = max(time, target)
            time_event = self.next_event is not None and time >= self.next_event - slack
            step_event, stop = self._completed_step()
            if stop:
                self.terminate = True
                return TERMINATED
            if state_event or time_event or step_event:
                events += 1
                if events > MAX_EVENTS_PER_STEP:
                    raise _Failure(f"{self.prefix}EnterEventMode", ERROR, f"more than {MAX_EVENTS_PER_STEP} events "
                                   f"between t = {t!r} s and {t_end!r} s (Zeno behaviour?)")
                self._event(time)
                if self.terminate:
                    return TERMINATED
        return OK

    def _integrate(self, time: float, target: float) -> tuple[bool, float]:
        """CVODE from `time` towards `target`: (stopped at a root, the time reached); the FMU is left at it."""
        assert self.solver is not None
        self.pending = None
        try:
            root, _roots, reached = self.solver.step(time, target)
        except RuntimeError as exc:  # a CVODE failure
            if self.pending is not None:
                raise self.pending from None
            info = self.solver.error_info  # (code, function, file, message) from its error handler
            detail = f"error {info[0]} in {info[1]}: {info[3]}" if info else str(exc)
            raise _Failure("CVode", ERROR, f"CVODE failed between t = {time!r} s and {target!r} s: {detail}") from None
        if self.pending is not None:
            raise self.pending
        self._call("time", reached)
        return bool(root), reached

    def _completed_step(self) -> tuple[bool, bool]:
        event, stop = self._mode("completedIntegratorStep", f"{self.prefix}CompletedIntegratorStep", True)
        return bool(event), bool(stop)

    def _event(self, time: float) -> None:
        self.events += 1
        self._mode("enterEventMode", f"{self.prefix}EnterEventMode")
        self._iterate_event()
        self._mode("enterContinuousTimeMode", f"{self.prefix}EnterContinuousTimeMode")
        if not self.terminate:
            self._restart(time)  # the right-hand side may have changed even if the states did not

    def _iterate_event(self) -> None:
        """Event iteration: new discrete states until the FMU needs no more; keeps the next time event."""
        name = "fmi2NewDiscreteStates" if self.fmi_version == 2 else "fmi3UpdateDiscreteStates"
        method = "newDiscreteStates" if self.fmi_version == 2 else "updateDiscreteStates"
        for _ in range(MAX_EVENT_ITERATIONS):
            again, stop, _nominals, _values, timed, next_time = self._mode(method, name)
            self.next_event = float(next_time) if timed else None
            if stop:
                self.terminate = True
                return
            if not again:
                return
        raise _Failure(name, ERROR, f"the event iteration did not end after {MAX_EVENT_ITERATIONS} calls")

    # ---------------------------------------------------------------------------------------- integrator
    def _new_solver(self, t: float) -> _Cvode:
        def wrap(key: str):
            name, fn = self._fn[key]
            c = self.c

            def call(*args):
                st = fn(c, *args)
                if st > WARNING:
                    raise _Failure(name, st)
            return call
        solver = _Cvode(self, nx=self.nx, nz=self.nz, get_x=wrap("x"), set_x=wrap("set_x"), get_dx=wrap("dx"),
                        get_z=wrap("z"), get_nominals=wrap("nominal"), set_time=wrap("time"), input=_NoInput(),
                        startTime=t, maxStep=self.max_step, relativeTolerance=self.rtol,
                        maxNumSteps=MAX_INTERNAL_STEPS)
        if self.atol is not None and self.nx:
            solver.npabstol[:] = self.atol
            CVodeSVtolerances(solver.cvode_mem, self.rtol, solver.abstol)
        return solver

    def _restart(self, time: float) -> None:
        """CVodeReInit at `time` from the FMU's states (fmpy's reset; absolute tolerances kept)."""
        assert self.solver is not None
        self.solver.reset(time)
        self.inputs_seen = [view.copy() for *_rest, view in self.pushes]

    def _inputs_changed(self) -> bool:
        for seen, (*_rest, view) in zip(self.inputs_seen, self.pushes):
            if not np.array_equal(seen, view):
                return True
        return False


def model_class(fmi_version: int):
    """fmpy's Model Exchange class of the FMI version."""
    return {2: fmi2.FMU2Model, 3: fmi3.FMU3Model}[fmi_version]

