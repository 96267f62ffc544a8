"""Every instance's FMU state, saved and restored together (fmi2GetFMUstate / fmi3GetFMUState, one state per
instance overwritten save after save): what an iterated or an adaptive step rolls back to."""
from __future__ import annotations

import ctypes

from ..fmi.fmpy_adapter import function
from ..fmi.slaves import LoadedInstance
from ..fmi.types import WARNING


class StateFailure(Exception):
    """A get/set state call returned worse than a warning."""

    def __init__(self, inst: str, function: str, status: int):
        self.inst, self.function, self.status = inst, function, status


class FmuStates:
    def __init__(self, seq: list[LoadedInstance]):
        self.seq = seq
        self.names = [("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate") if rt.fmi_version == 2 else
                      ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState") for rt in seq]
        self.calls = [tuple(function(rt.slave, n) for n in trio) for rt, trio in zip(seq, self.names)]
        self.states = [ctypes.c_void_p() for _ in seq]

    def save(self) -> None:
        for rt, (get, _set, _free), state, (name, _s, _f) in zip(self.seq, self.calls, self.states, self.names):
            st = get(rt.c, ctypes.byref(state))
            if st > WARNING:
                raise StateFailure(rt.name, name, st)

    def restore(self) -> None:
        for rt, (_get, set_state, _free), state, (_g, name, _f) in zip(self.seq, self.calls, self.states, self.names):
            st = set_state(rt.c, state)
            if st > WARNING:
                raise StateFailure(rt.name, name, st)

    def release(self) -> None:
        for rt, (_get, _set, free), state in zip(self.seq, self.calls, self.states):
            if state.value:
                free(rt.c, ctypes.byref(state))
