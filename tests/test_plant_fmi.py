"""VSJPlant's FMI 2.0 behaviour: misuse returns fmi2Error with a logged reason (never a crash),
communication-step independence and no time drift (FMU state, reset and logging, FMI 2.0 and 3.0:
tests/test_plant_state.py). Run again against the sanitized build by tests/test_sanitizers.py
(VSJ_FMU_DIR)."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime

import plant_oracle as o
from plant_driver import Plant, PlantFactory, crank_case

FMI2_ERROR = 3


@pytest.fixture(scope="module")
def factory(plant_fmu):
    f = PlantFactory(plant_fmu)
    yield f
    f.cleanup()


@pytest.fixture
def plant(factory):
    p = factory.open()
    yield p
    p.fmu.freeInstance()


def expect_error(plant: Plant, action, reason: str) -> None:
    """`action` must fail with fmi2Error (FMICallException) and log an error containing `reason`."""
    before = len(plant.messages)
    with pytest.raises(FMICallException) as exc:
        action()
    assert exc.value.status == FMI2_ERROR
    logged = [m for m in plant.messages[before:] if m.status == FMI2_ERROR]
    assert logged, "no error message was logged"
    assert any(reason in m.message for m in logged), [m.message for m in logged]
    assert all(m.category == "logStatusError" for m in logged)


def expect_error_then_recovery(plant, action, reason: str) -> None:  # noqa: ANN001 - Plant or fmi3_driver.Slave3
    """`action` fails as in expect_error; the instance is then in the error state: stepping is refused,
    fmi2Reset / fmi3Reset recovers it."""
    expect_error(plant, action, reason)
    expect_error(plant, lambda: plant.fmu.doStep(plant.time, 1e-3), "illegal call")
    plant.fmu.reset()
    plant.initialize(tau_M=0.64, tau_L=2.0)
    plant.step(1e-3)
    assert plant.get("w_1") > 0.0 and plant.errors() == [m.message for m in plant.messages if m.status >= 3]


def initialized(plant: Plant, **parameters) -> Plant:
    plant.initialize(**parameters)
    return plant


# ---------------------------------------------------------------- misuse

def test_wrong_guid_is_refused_with_a_reason(factory):
    with pytest.raises(Exception, match="Failed to instantiate"):
        factory.open(guid="{00000000-0000-0000-0000-000000000000}")
    # The refusal is logged through the callbacks given to fmi2Instantiate: check them directly.
    plant = factory.open()
    messages = plant.messages
    c = plant.fmu.fmi2Instantiate(b"x", 1, b"{wrong}", b"", ctypes.byref(plant._callbacks), 0, 0)  # type: ignore[attr-defined]
    assert c is None
    assert any("GUID '{wrong}' does not match" in m.message and m.status == FMI2_ERROR for m in messages)
    # fmi2ModelExchange (0) is an interface of the plant (issue 24); a type that is neither is refused
    c = plant.fmu.fmi2Instantiate(b"x", 0, plant.fmu.guid.encode(), b"", ctypes.byref(plant._callbacks), 0, 0)  # type: ignore[attr-defined]
    assert c is not None
    plant.fmu.fmi2FreeInstance(c)
    c = plant.fmu.fmi2Instantiate(b"x", 7, plant.fmu.guid.encode(), b"", ctypes.byref(plant._callbacks), 0, 0)  # type: ignore[attr-defined]
    assert c is None and "neither fmi2ModelExchange nor fmi2CoSimulation" in messages[-1].message
    plant.fmu.freeInstance()


MISUSE = {
    "doStep before initialization": (lambda p: p.fmu.doStep(0.0, 1e-3), "illegal call"),
    "exitInitializationMode without enter": (lambda p: p.fmu.exitInitializationMode(), "illegal call"),
    "exitInitializationMode twice": (
        lambda p: (initialized(p), p.fmu.exitInitializationMode()), "fmi2ExitInitializationMode: illegal call"),
    "enterInitializationMode twice": (
        lambda p: (p.fmu.enterInitializationMode(), p.fmu.enterInitializationMode()), "illegal call"),
    "setupExperiment after init": (lambda p: (initialized(p), p.fmu.setupExperiment(startTime=0.0)), "illegal call"),
    "fixed parameter after init": (lambda p: (initialized(p), p.set(spring__E=200e9)), "fixed parameter spring.E"),
    "doStep after terminate": (lambda p: (initialized(p), p.fmu.terminate(), p.fmu.doStep(0.0, 1e-3)),
                               "illegal call"),
    "unknown value reference get": (lambda p: (initialized(p), p.fmu.getReal([99999])),
                                    "unknown value reference 99999"),
    "unknown value reference set": (lambda p: p.fmu.setReal([4000000000], [1.0]), "unknown value reference"),
    "wrong type get": (lambda p: (initialized(p), p.fmu.getInteger([p.vr["tau_M"]])), "is not of type Integer"),
    "wrong type set": (lambda p: p.fmu.setBoolean([p.vr["springLaw"]], [True]), "is not of type Boolean"),
    "NaN input": (lambda p: (initialized(p), p.set(tau_M=math.nan)), "tau_M = nan is not finite"),
    "inf input": (lambda p: (initialized(p), p.set(tau_L=math.inf)), "tau_L = inf is not finite"),
    "-inf parameter": (lambda p: p.set(load__J=-math.inf), "load.J = -inf is not finite"),
    "step zero": (lambda p: (initialized(p), p.fmu.doStep(0.0, 0.0)), "must be finite and > 0"),
    "step negative": (lambda p: (initialized(p), p.fmu.doStep(0.0, -1e-3)), "must be finite and > 0"),
    "step NaN": (lambda p: (initialized(p), p.fmu.doStep(0.0, math.nan)), "must be finite and > 0"),
    "parameter above max": (lambda p: p.set(reducer__eta=1.5), "reducer.eta = 1.5 is outside [0.01"),
    "parameter below min": (lambda p: p.set(load__J=0.0), "load.J = 0 is outside"),
    "integer parameter out of range": (lambda p: p.set(springLaw=3), "springLaw = 3 is outside [1, 2]"),
    "cross-parameter check": (lambda p: initialized(p, theta_R_start=math.radians(100)),
                              "theta_R_start must lie within the crank end stops"),
    "crank stops reversed": (lambda p: initialized(p, crank__theta_R_min=3.4),
                             "crank.theta_R_min must be < crank.theta_R_max"),
    "set an output": (lambda p: p.set(w_2=1.0), "w_2 is not an input or parameter"),
    "set a calculated parameter": (lambda p: p.set(K_min=1.0), "K_min is not an input or parameter"),
    "communication point ahead": (lambda p: (initialized(p), p.fmu.doStep(0.5, 1e-3)), "does not match the FMU time"),
    "communication point behind": (lambda p: (initialized(p), p.step(0.1), p.fmu.doStep(0.05, 1e-3)),
                                   "does not match the FMU time"),
    "beyond stopTime": (lambda p: (p.fmu.setupExperiment(startTime=0.0, stopTime=0.01),
                                   p.fmu.enterInitializationMode(), p.fmu.exitInitializationMode(),
                                   p.fmu.doStep(0.0, 0.02)), "goes beyond stopTime"),
    "stopTime before startTime": (lambda p: p.fmu.setupExperiment(startTime=1.0, stopTime=0.5), "must be finite"),
    "unknown log category": (lambda p: p.fmu.setDebugLogging(True, ["logNothing"]), "unknown log category 'logNothing'"),
    "getString": (lambda p: (initialized(p), p.fmu.getString([0])), "has no String variables"),
    "NULL value array": (lambda p: (initialized(p), p.fmu.fmi2GetReal(p.fmu.component, None, 1, None)),
                         "NULL array"),
    "directional derivative": (lambda p: (initialized(p),
                                          p.fmu.fmi2GetDirectionalDerivative(p.fmu.component, None, 0, None, 0,
                                                                             None, None)), "not supported"),
    "cancelStep": (lambda p: (initialized(p), p.fmu.fmi2CancelStep(p.fmu.component)), "not supported"),
    "deserialize garbage": (lambda p: p.fmu.deSerializeFMUstate(bytes(range(256)) * 4), "bytes given"),
}


@pytest.mark.parametrize("case", sorted(MISUSE))
def test_misuse_returns_error_with_reason(plant, case):
    action, reason = MISUSE[case]
    expect_error_then_recovery(plant, lambda: action(plant), reason)


def test_extreme_inputs_and_step_sizes_never_crash(factory):
    """Random tolerances (1e-13..1e-2), torques up to 1e8 N.m and steps from 1e-9 to 3 s: every
    call either succeeds with finite outputs or returns fmi2Error with a logged reason. (Under the
    sanitized build this also checks memory safety on these paths.)"""
    rng = np.random.default_rng(1)
    for _ in range(30):
        plant = factory.open()
        try:
            plant.initialize(solver__tolerance=10 ** rng.uniform(-13, -2),
                             theta_R_start=math.radians(rng.uniform(120, 190)))
            for _ in range(15):
                mag = 10 ** rng.uniform(-3, 8)
                plant.set(tau_M=rng.normal() * mag, tau_L=rng.normal() * mag, tau_R=rng.normal() * mag * 1e-2,
                          tau_R_dist=rng.normal() * mag * 1e-3)
                try:
                    plant.step(10 ** rng.uniform(-9, 0.5))
                except FMICallException:
                    assert plant.errors()
                    break
                assert all(math.isfinite(v) for v in plant.outputs().values())
                assert o.P.theta_min - 1e-12 <= plant.get("theta_R") <= o.P.theta_max + 1e-12
        finally:
            plant.fmu.freeInstance()


# ---------------------------------------------------------------- communication steps and time

def run_with_steps(factory: PlantFactory, grid: np.ndarray, steps_between: list[np.ndarray]) -> np.ndarray:
    plant = factory.open()
    try:
        crank_case(plant)
        rows = [plant.outputs()]
        t = 0.0
        for k in range(1, len(grid)):
            for h in steps_between[k - 1]:
                plant.fmu.doStep(t, h)
                t += h
            t = grid[k]  # the master snaps to its grid point; the FMU accepts within its tolerance
            plant.time = t
            rows.append(plant.outputs())
            assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(t, abs=1e-12)
        return np.array([[r["theta_R"], r["w_2"], r["psi"], r["phi_2"]] for r in rows])
    finally:
        plant.close()


def test_results_do_not_depend_on_the_communication_step(factory):
    """Same run (crank stick-slip under load, tolerance 1e-8) with steps 1e-3, 1e-4 and random
    variable steps; compared on a 10 ms grid. Bound: 1e-7 in every compared output (rad, rad/s)."""
    grid = np.linspace(0.0, 0.3, 31)
    rng = np.random.default_rng(7)

    def uniform(h):
        return [np.full(int(round(0.01 / h)), 0.01 / round(0.01 / h)) for _ in grid[1:]]

    def variable():
        out = []
        for _ in grid[1:]:
            cuts = np.sort(rng.uniform(0.0, 0.01, rng.integers(1, 12)))
            out.append(np.diff(np.r_[0.0, cuts, 0.01]))
        return out

    a = run_with_steps(factory, grid, uniform(1e-3))
    b = run_with_steps(factory, grid, uniform(1e-4))
    c = run_with_steps(factory, grid, variable())
    assert np.ptp(a[:, 0]) > 0.01  # the crank moves
    assert np.max(np.abs(a - b)) <= 1e-7
    assert np.max(np.abs(a - c)) <= 1e-7


def test_communication_point_within_rounding_is_adopted(factory):
    """A master whose clock differs from the FMU's by rounding (here 3e-13 s at t = 0.25 s) is
    accepted, and the FMU adopts the master's time; 1e-6 s off is refused (test above)."""
    plant = factory.open()
    try:
        plant.initialize(tau_M=0.64, tau_L=2.0)
        plant.fmu.doStep(0.0, 0.25)
        plant.fmu.doStep(0.25 + 3e-13, 0.25)
        assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == (0.25 + 3e-13) + 0.25
        expect_error(plant, lambda: plant.fmu.doStep(0.5 + 1e-6, 0.1), "does not match the FMU time")
    finally:
        plant.fmu.freeInstance()


def test_tiny_communication_steps_are_accepted(factory):
    """Steps below the integrator's time resolution (a master's rounding remainder, e.g. 5e-16 s)
    must succeed and leave the state (practically) unchanged. The original ode.c failed them with
    'step size underflow'."""
    plant = factory.open()
    try:
        plant.initialize(tau_M=0.64, tau_L=2.0)
        plant.fmu.doStep(0.0, 5e-16)
        for t, h in ((5e-16, 0.5 - 5e-16), (0.5, 3e-16)):
            before = plant.outputs()
            plant.fmu.doStep(t, h)
        after = plant.outputs()
        assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.5 + 3e-16
        assert abs(after["w_2"] - before["w_2"]) <= 1e-12 and after["theta_R"] == before["theta_R"]
    finally:
        plant.close()


@pytest.mark.slow
def test_no_time_drift_over_a_long_run(factory):
    """1e5 steps of 1e-3 s with the master accumulating t += h: the FMU's time is the master's,
    and phi_2(100 s) agrees with the oracle (a drifting clock would integrate w_2 = 1.586 rad/s over
    a wrong interval)."""
    plant = factory.open()
    try:
        plant.initialize(theta_R_start=math.radians(150), tau_M=0.64, tau_L=2.0, solver__tolerance=1e-10)
        t, h = 0.0, 1e-3
        do_step = plant.fmu.fmi2DoStep
        component = plant.fmu.component
        for _ in range(100_000):
            do_step(component, t, h, 1)
            t += h
        assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == t
        phi_2 = plant.get("phi_2")
    finally:
        plant.close()
    ref = o.CrankModel(rtol=1e-11, atol=1e-12).simulate(o.initial_state(math.radians(150)),
                                                         o.Inputs(0.64, 2.0, 0.0), np.array([0.0, t]))
    assert phi_2 == pytest.approx(ref.y[2, -1], abs=1e-7)
