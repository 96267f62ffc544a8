"""An FMI 2.0 Model Exchange instance of one of our FMUs (VSJPlant, VSJSignal) for the tests that call its C
functions directly, and the random call sequences both fuzz it with."""
from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy import fmi2

from vsj_cosim.fmi import fmus

VECTOR_CALLS = ("fmi2GetDerivatives", "fmi2SetContinuousStates", "fmi2GetContinuousStates", "fmi2GetEventIndicators",
                "fmi2GetNominalsOfContinuousStates")  # (component, double array, length)


def me_model(fmu: Path, to: str, name: str) -> fmi2.FMU2Model:
    """An ME instance brought to "instantiated", "event" or "continuous", its vector calls typed for ctypes."""
    md = fmus.model_description(fmu)
    model = fmi2.FMU2Model(guid=md.guid, unzipDirectory=str(fmus.unzipped(fmu)),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    model.instantiate()
    if to != "instantiated":
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()  # Model Exchange: now in event mode
    if to == "continuous":
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
    dll = model.dll
    for fn in VECTOR_CALLS:
        getattr(dll, fn).argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
    dll.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    dll.fmi2SetTime.argtypes = [ctypes.c_void_p, ctypes.c_double]
    dll.fmi2NewDiscreteStates.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    dll.fmi2CompletedIntegratorStep.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    return model


def random_sequence(model: fmi2.FMU2Model, own: Callable[[], list[Callable[[], int]]], rng: np.random.Generator,
                    times: list[float], n: int = 25) -> None:
    """n calls drawn from the mode changes and event calls every ME FMU has, `own()` (the FMU's vector calls) and
    a few co-simulation and initialization calls, with odd arguments: each returns a status (a crash would take
    the test process with it). Then fmi2Reset and a regular ME start to continuous time mode at t = 0.25."""
    c, dll = model.component, model.dll
    info, flag, stop = fmi2.fmi2EventInfo(), ctypes.c_int(), ctypes.c_int()
    calls = [
        lambda: dll.fmi2SetTime(c, times[rng.integers(len(times))]),
        lambda: dll.fmi2EnterEventMode(ctypes.c_void_p(c)),
        lambda: dll.fmi2NewDiscreteStates(c, ctypes.byref(info)),
        lambda: dll.fmi2NewDiscreteStates(c, None),
        lambda: dll.fmi2EnterContinuousTimeMode(ctypes.c_void_p(c)),
        lambda: dll.fmi2CompletedIntegratorStep(c, 1, ctypes.byref(flag), ctypes.byref(stop)),
        lambda: dll.fmi2CompletedIntegratorStep(c, 1, None, None),
        *own(),
        lambda: dll.fmi2DoStep(c, times[rng.integers(len(times))], 0.01, 1),
        lambda: dll.fmi2EnterInitializationMode(ctypes.c_void_p(c)),
        lambda: dll.fmi2ExitInitializationMode(ctypes.c_void_p(c)),
        lambda: dll.fmi2Terminate(ctypes.c_void_p(c)),
    ]
    for _ in range(n):
        st = calls[rng.integers(len(calls))]()
        assert st in (0, 1, 2, 3), st
    assert dll.fmi2Reset(ctypes.c_void_p(c)) == 0
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    model.setTime(0.25)
