"""VSJPlant's Model Exchange interface (issue 24): both interfaces in one archive, FMI 2.0 and 3.0, clean for fmpy
validate and fmutool -check; the 16 states of the embedded integrator and its 5 event functions as states and
event indicators; fmpy's own ME simulation (CVODE at rtol 1e-9) and the master's ME run agree with the
co-simulation run on a 2 s run whose piecewise-constant drive command and joint load make the crank stick and
slip mid-range, hit its end stops, saturate the drive and (with backlash) take up the gear play; misuse of the
ME interface is an error, not a crash. That the co-simulation results are unchanged bit for bit is checked
against the commit before this change by bench/check_cs_unchanged.py (the recorded CSVs of rated_sine,
rated_random and a backlash/stiction run)."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import fmi2, fmi3, simulate_fmu
from fmpy.validation import validate_fmu

from fmi3_driver import fmi3_fmu
from me_instance import me_model, random_sequence
from scenario_files import write_scenario
from tolerances import bound
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario

STOP, STEP = 2.0, 1e-3
CS_TOL, ME_RTOL = 1e-10, 1e-9  # the CS integrator's solver.tolerance, CVODE's relative tolerance
ISSUE_LIMIT = 1e-5             # rad: issue 24's agreement in theta_R and psi
CASES = {  # start values: the default electrical drive, the rated envelope, the ideal drive with play and stiction
    "electrical": {},
    "rated": {"adjMotor.drive": 2},
    "ideal_backlash_stiction": {"adjMotor.drive": 1, "adjGear.backlash": 0.0349, "clamp.staticRatio": 1.5},
}


@pytest.fixture(scope="module")
def plants(plant_fmu):
    """FMI 2.0 and 3.0 builds (VSJ_FMU_DIR / VSJ_FMU3_DIR: the sanitized ones, tests/test_sanitizers.py)."""
    return {2: plant_fmu, 3: fmi3_fmu("VSJPlant")}


def _inputs() -> np.ndarray:
    """tau_M, tau_R and tau_L held for 50 ms each (steps on the communication grid, so that the co-simulation
    run, which holds an input over a step, sees the same input as the ME run): drive commands around the
    clamp's breakaway torque make the crank stick and slip between its stops."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, STOP + 1e-9, 0.05)
    levels = np.column_stack([rng.uniform(-0.2, 0.2, t.size), rng.uniform(-0.1, 0.1, t.size),
                              rng.uniform(-3.0, 3.0, t.size)])
    rows = []
    for i, ti in enumerate(t):
        if i > 0:
            rows.append((ti, *levels[i - 1]))
        rows.append((ti, *levels[i]))
    return np.array(rows, dtype=[("time", float), ("tau_M", float), ("tau_R", float), ("tau_L", float)])


OUT = ["psi", "theta_R", "crank_stuck", "theta_R_stop", "gear_free", "drive_saturated"]


def _runs(fmu: Path, start: dict) -> tuple[np.ndarray, np.ndarray]:
    values = {"solver.tolerance": CS_TOL, **start}
    me = simulate_fmu(str(fmu), fmi_type="ModelExchange", relative_tolerance=ME_RTOL, stop_time=STOP,
                      output_interval=STEP, input=_inputs(), output=OUT, start_values=values, record_events=False)
    cs = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=STOP, output_interval=STEP, input=_inputs(),
                      output=OUT, start_values=values)
    return me, cs


def _transitions(r: np.ndarray, name: str) -> int:
    return int(np.sum(np.diff(r[name].astype(int)) != 0))


def _assert_agree(name: str, me: np.ndarray, cs: np.ndarray, t: np.ndarray) -> None:
    """Both integrate the same equations with the same events: their difference is bounded by the tolerances
    (tests/tolerances.py; events located to 1e-12 s by the CS integrator, to CVODE's root tolerance, a few
    1e-14 s at t <= 2 s, plus the indicators' 1e-12 margin over |g'| >= 1e-3 by the ME run: 1e-9 s) and by the
    issue's 1e-5 rad."""
    limit = min(ISSUE_LIMIT, bound(cs, (CS_TOL, ME_RTOL), nominal=1.0, t=t, event_tol=1e-9))
    assert np.max(np.abs(me - cs)) <= limit, (name, np.max(np.abs(me - cs)), limit)


@pytest.mark.parametrize("version", [2, 3])
def test_both_interfaces_in_one_archive_validate(plants, version):
    md = fmus.model_description(plants[version])
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.numberOfContinuousStates == 16 and md.numberOfEventIndicators == 5
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states[:6] == ["psi", "w_1", "phi_2", "w_2", "theta_R", "state.w_R"]
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in states]
    assert validate_fmu(str(plants[version])) == []


@pytest.mark.parametrize("version", [2, 3])
def test_fmutool_check_is_clean(plants, version):
    pytest.importorskip("fmu_manipulation_toolbox")
    tool = shutil.which("fmutool", path=str(Path(sys.executable).parent)) or shutil.which("fmutool")
    done = subprocess.run([tool, "-input", str(plants[version]), "-check"], capture_output=True, text=True)
    text = done.stdout + done.stderr
    assert done.returncode == 0, text
    assert f"compliant with FMI-{version}.0" in text and "No semantic error" in text, text


@pytest.mark.parametrize("version, case", [(2, c) for c in CASES] + [(3, "electrical")])
def test_fmpy_me_run_agrees_with_the_cs_run(plants, version, case):
    me, cs = _runs(plants[version], CASES[case])
    np.testing.assert_allclose(me["time"], cs["time"], rtol=0, atol=1e-12)
    for name in ("theta_R", "psi"):
        _assert_agree(name, me[name], cs[name], cs["time"])
    # the run crosses what it is meant to: stick-slip away from the stops, the stops, the drive's limits, the play
    mid_range_sticks = np.sum(np.diff((cs["crank_stuck"] & (cs["theta_R_stop"] == 0)).astype(int)) > 0)
    assert mid_range_sticks >= 3 and _transitions(cs, "theta_R_stop") >= 2
    if case != "ideal_backlash_stiction":
        assert _transitions(cs, "drive_saturated") >= 4
    else:
        assert _transitions(cs, "gear_free") >= 4
    for name in ("crank_stuck", "theta_R_stop", "gear_free"):  # the same hybrid modes at every point
        assert _transitions(me, name) == _transitions(cs, name), name


@pytest.mark.parametrize("version", [2, 3])
def test_the_master_runs_the_plant_as_me(tmp_path, plants, version):
    """`interface = "ME"` on the plant instance, with the same input table: the master's CVODE run agrees with the
    co-simulation run of the same scenario within the same bound."""
    inputs = _inputs()
    table = tmp_path / "in.csv"
    with table.open("w") as f:
        f.write("time,tau_M,tau_R,tau_L\n")
        for row in inputs:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    f = write_scenario(tmp_path / "plant.toml", experiment=dict(stop_time=STOP, step=STEP),
                       instances={"plant": (plants[version], {"solver.tolerance": CS_TOL})},
                       record=["plant.theta_R", "plant.psi", "plant.crank_stuck"])
    f.write_text(f.read_text().replace("[instances.plant]\n", '[instances.plant]\ninputs = "in.csv"\n'))
    cs = run_scenario(load_scenario(f), engine="c")
    f.write_text(f.read_text().replace("[instances.plant]\n",
                                       f'[instances.plant]\ninterface = "ME"\nsolver = {{ rtol = {ME_RTOL} }}\n'))
    me = run_scenario(load_scenario(f), engine="c", log=lambda _m: None)
    assert cs.engine == "c" and me.engine == "python"  # an ME instance steps in the Python loop
    assert _transitions({"x": cs.values["plant.crank_stuck"]}, "x") >= 6
    for name in ("plant.theta_R", "plant.psi"):
        _assert_agree(name, me.values[name], cs.values[name], cs.time)


def test_states_derivatives_and_indicators_are_the_model_variables(plants):
    """fmi2GetContinuousStates returns the state variables' values (the `derivative` attributes name them),
    fmi2GetDerivatives the der() variables', and the kinematic derivatives are what they must be: der(psi) =
    w_1 - w_2, der(phi_2) = w_2 (a state vector the host sets is read back as such)."""
    md = fmus.model_description(plants[2])
    model = _model(plants[2], "continuous")
    try:
        vr = {v.name: v.valueReference for v in md.modelVariables}
        x = _get(model.getContinuousStates, 16)
        x[0] += 1e-3  # psi
        x[3] += 0.5   # w_2
        _set(model.setContinuousStates, x)
        states = [d.variable.derivative.valueReference for d in md.derivatives]
        np.testing.assert_array_equal(_get(model.getContinuousStates, 16), x)
        np.testing.assert_array_equal(x, model.getReal(states))
        dx = _get(model.getDerivatives, 16)
        np.testing.assert_array_equal(dx, model.getReal([d.variable.valueReference for d in md.derivatives]))
        w1, w2 = model.getReal([vr["w_1"], vr["w_2"]])
        assert dx[0] == w1 - w2 and dx[2] == w2
        z = _get(model.getEventIndicators, 5)
        assert np.all(z > 0)  # every event function non-negative between events, the indicators above it
        np.testing.assert_array_equal(z, model.getReal([v.valueReference for v in md.modelVariables
                                                        if v.name.startswith("event.")]))
        assert np.all(_get(model.getNominalsOfContinuousStates, 16) > 0)
    finally:
        model.freeInstance()


def _model(fmu: Path, to: str, name: str = "plant"):
    """An ME instance of the FMI 2.0 plant brought to "instantiated", "event" or "continuous"."""
    return me_model(fmu, to, name)


def _get(method, n: int) -> np.ndarray:
    """A vector getter of fmpy's FMU2Model / FMU3Model (it takes the array and its length)."""
    buf = (ctypes.c_double * n)()
    method(buf, n)
    return np.array(buf)


def _set(method, x: np.ndarray) -> None:
    method((ctypes.c_double * len(x))(*x), len(x))


def _nan_states(n: int):
    return (ctypes.c_double * n)(*([float("nan")] * n))


@pytest.mark.parametrize("to, call", [
    ("event", lambda dll, c: dll.fmi2SetContinuousStates(c, (ctypes.c_double * 16)(), 16)),  # not in event mode
    ("continuous", lambda dll, c: dll.fmi2GetDerivatives(c, (ctypes.c_double * 16)(), 15)),   # wrong length
    ("continuous", lambda dll, c: dll.fmi2GetEventIndicators(c, (ctypes.c_double * 5)(), 16)),
    ("continuous", lambda dll, c: dll.fmi2GetContinuousStates(c, None, 16)),                  # NULL array
    ("continuous", lambda dll, c: dll.fmi2SetContinuousStates(c, _nan_states(16), 16)),      # not finite
    ("continuous", lambda dll, c: dll.fmi2NewDiscreteStates(c, ctypes.byref(fmi2.fmi2EventInfo()))),  # not event mode
    ("continuous", lambda dll, c: dll.fmi2DoStep(c, 0.0, 0.01, 1)),                           # ME has no doStep
    ("instantiated", lambda dll, c: dll.fmi2GetDerivatives(c, (ctypes.c_double * 16)(), 16)),  # before init
])
def test_misuse_of_the_me_interface_is_an_error_not_a_crash(plants, to, call):
    model = _model(plants[2], to)
    try:
        assert call(model.dll, model.component) == 3  # fmi2Error
    finally:
        model.freeInstance()


def test_a_co_simulation_instance_has_no_continuous_states(plant_dir, plants):
    from fmu_helpers import Slave

    slave = Slave(plant_dir)
    try:
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        dll = slave.fmu.dll
        dll.fmi2GetContinuousStates.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
        assert dll.fmi2GetContinuousStates(slave.fmu.component, (ctypes.c_double * 16)(), 16) == 3
        assert any("instantiated for co-simulation" in m.message for m in slave.messages)
    finally:
        slave.fmu.freeInstance()


def test_fmi3_state_machine_refuses_illegal_calls(plants):
    fmu = plants[3]
    md = fmus.model_description(fmu)
    model = fmi3.FMU3Model(guid=md.guid, unzipDirectory=str(fmus.unzipped(fmu)),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName="plant3")
    model.instantiate()
    try:
        dll, c = model.dll, model.component
        for fn in ("fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives"):
            getattr(dll, fn).argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
        n = ctypes.c_size_t()
        assert dll.fmi3GetNumberOfContinuousStates(c, ctypes.byref(n)) == 0 and n.value == 16
        assert dll.fmi3GetNumberOfEventIndicators(c, ctypes.byref(n)) == 0 and n.value == 5
        model.enterInitializationMode(startTime=0.0)
        model.exitInitializationMode()  # event mode
        assert dll.fmi3SetContinuousStates(c, (ctypes.c_double * 16)(), 16) == 3  # only in continuous time mode
    finally:
        model.freeInstance()
    model = fmi3.FMU3Model(guid=md.guid, unzipDirectory=str(fmus.unzipped(fmu)),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName="plant3b")
    model.instantiate()
    try:
        model.enterInitializationMode(startTime=0.0)
        model.exitInitializationMode()
        model.updateDiscreteStates()
        model.enterContinuousTimeMode()
        _set(model.setContinuousStates, _get(model.getContinuousStates, 16))
        assert np.all(np.isfinite(_get(model.getContinuousStateDerivatives, 16)))
        assert np.all(_get(model.getEventIndicators, 5) > 0)
        dll = model.dll
        dll.fmi3GetContinuousStateDerivatives.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
        assert dll.fmi3GetContinuousStateDerivatives(model.component, (ctypes.c_double * 16)(), 3) == 3
    finally:
        model.freeInstance()


def test_random_me_call_sequences_never_crash(plants):
    """150 random sequences of 25 Model Exchange (and some co-simulation) calls with odd arguments on one instance
    each: every call returns a status (a crash would take the test process with it), and after fmi2Reset the
    instance runs a regular ME sequence again."""
    rng = np.random.default_rng(2424)
    times = [0.0, 0.3, 1.0, -1.0, 1e300, float("nan"), float("inf")]
    for seq in range(150):
        model = _model(plants[2], "instantiated", name=f"fuzz{seq}")
        c, dll = model.component, model.dll
        buf = (ctypes.c_double * 17)()

        def states():
            values = rng.choice([0.0, 1e-3, -2.0, 1e300, float("nan")], size=17)
            return (ctypes.c_double * 17)(*values)

        try:
            random_sequence(model, lambda: [
                lambda: dll.fmi2GetDerivatives(c, buf, int(rng.choice([0, 16, 17]))),
                lambda: dll.fmi2GetEventIndicators(c, buf, int(rng.choice([0, 5, 6]))),
                lambda: dll.fmi2GetContinuousStates(c, buf, int(rng.choice([0, 16]))),
                lambda: dll.fmi2SetContinuousStates(c, states(), int(rng.choice([16, 15]))),
                lambda: dll.fmi2GetNominalsOfContinuousStates(c, buf, 16),
            ], rng, times)
            assert np.all(np.isfinite(_get(model.getDerivatives, 16)))
        finally:
            model.freeInstance()


def test_derived_variables_are_current_in_co_simulation_too(plant_dir):
    """The der() and event.* variables are computed when read (not in every doStep): read after steps of a
    co-simulation instance they are those of the state reached, der(psi) = w_1 - w_2 and der(phi_2) = w_2."""
    from fmu_helpers import Slave

    slave = Slave(plant_dir)
    try:
        vr = slave.vr
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        slave.fmu.setReal([vr["tau_M"], vr["tau_L"]], [0.1, 1.0])
        slave.fmu.exitInitializationMode()
        for k in range(3):
            slave.fmu.doStep(k * 1e-2, 1e-2)
            w1, w2, d_psi, d_phi2, z = slave.fmu.getReal([vr["w_1"], vr["w_2"], vr["der(psi)"], vr["der(phi_2)"],
                                                          vr["event.psiPos"]])
            assert d_psi == w1 - w2 and d_phi2 == w2 and w2 != 0.0 and z > 0.0
    finally:
        slave.fmu.freeInstance()


def test_every_event_update_asks_the_host_to_restart_its_integrator(plants):
    """valuesOfContinuousStatesChanged after each event update (docs/interop.md): a host that restarts its integrator
    only on that flag (fmusim) must restart across the plant's mode switches and input steps."""
    model = _model(plants[2], "event")
    try:
        info = fmi2.fmi2EventInfo()
        assert model.dll.fmi2NewDiscreteStates(model.component, ctypes.byref(info)) == 0
        assert info.valuesOfContinuousStatesChanged and not info.newDiscreteStatesNeeded
        assert not info.nextEventTimeDefined and not info.terminateSimulation
    finally:
        model.freeInstance()
