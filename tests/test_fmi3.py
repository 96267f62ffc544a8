"""The FMI 3.0 builds (build_fmu.py --fmi-version 3) of the same model.toml and model.c: fmpy
validate clean; the modelDescription carries the FMI 2.0 one's variables in FMI 3.0 form; each FMU
alone (fmpy.simulate_fmu) and the closed loop of all three (stepped here with FMU3Slave) equal the
FMI 2.0 builds bit for bit; the FMI 3.0 layer refuses misuse with fmi3Error and a logged reason
(never a crash); FMU state, reset and logging: tests/test_plant_state.py, for both versions. Run again
against the sanitized builds by tests/test_sanitizers.py (VSJ_FMU_DIR, VSJ_FMU3_DIR)."""
from __future__ import annotations

import ctypes
import shutil
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from vsj_cosim import fmubuild
from fmpy import read_model_description
from fmpy.fmi3 import (FMU3Slave, fmi3ClockUpdateCallback, fmi3LockPreemptionCallback, fmi3LogMessageCallback,
                        fmi3UnlockPreemptionCallback)
from fmpy.validation import validate_fmu

from fmi3_driver import AnyVersion, Slave3, fmi3_fmu
from fmu_helpers import unzip
from test_plant_fmi import expect_error_then_recovery  # same contract: fmi3Error (3), a logStatusError reason
from tolerances import assert_within

NAMES = ["VSJPlant", "VSJSignal", "VSJStiffnessController"]
TYPE_FMI3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "Enumeration": "Enumeration"}


@pytest.fixture(scope="module")
def fmu3():
    return {name: fmi3_fmu(name) for name in NAMES}


@pytest.fixture(scope="module")
def fmu2(plant_fmu, signal_fmu, controller_fmu):
    return {"VSJPlant": plant_fmu, "VSJSignal": signal_fmu, "VSJStiffnessController": controller_fmu}


@pytest.fixture(scope="module")
def dirs3(fmu3, tmp_path_factory):
    return {name: unzip(path, tmp_path_factory.mktemp(f"{name}_fmi3")) for name, path in fmu3.items()}


@pytest.fixture
def plant(dirs3):
    p = Slave3(dirs3["VSJPlant"], "plant")
    yield p
    p.fmu.freeInstance()


# ---------------------------------------------------------------- the FMUs and their model descriptions

@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_reports_no_problem(fmu3, name):
    assert validate_fmu(str(fmu3[name])) == []
    cli = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu3[name])], capture_output=True, text=True)
    assert cli.returncode == 0 and "No problems found" in cli.stdout


@pytest.mark.parametrize("name", NAMES)
def test_model_description_carries_the_fmi2_variables(fmu2, fmu3, name):
    md2, md3 = read_model_description(str(fmu2[name])), read_model_description(str(fmu3[name]))
    assert md3.fmiVersion == "3.0" and md3.guid == md2.guid  # instantiationToken: the same model.toml digest
    assert md3.coSimulation.modelIdentifier == name
    # the signal and the plant have Model Exchange too (issue 24); the controller is sampled: co-simulation only
    assert (md3.modelExchange is not None) == (name in ("VSJSignal", "VSJPlant"))
    assert (md2.modelExchange is not None) == (name in ("VSJSignal", "VSJPlant"))
    v3 = {v.name: v for v in md3.modelVariables}
    time = v3.pop("time")
    assert time.causality == "independent" and time.type == "Float64"
    assert time.valueReference == len(md2.modelVariables)
    assert list(v3) == [v.name for v in md2.modelVariables]
    for a in md2.modelVariables:
        b = v3[a.name]
        assert (b.type, b.valueReference, b.causality, b.variability, b.initial) == \
            (TYPE_FMI3[a.type], a.valueReference, a.causality, a.variability, a.initial), a.name
        assert (b.start, b.min, b.max, b.unit, b.displayUnit, b.description) == \
            (a.start, a.min, a.max, a.unit, a.displayUnit, a.description), a.name
        if a.declaredType is not None:
            items2 = [(i.name, int(i.value)) for i in a.declaredType.items]
            assert [(i.name, int(i.value)) for i in b.declaredType.items] == items2
    assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs]
    assert all(u.dependencies == [] for u in md3.outputs)
    assert {u.variable.name for u in md3.initialUnknowns} == {u.variable.name for u in md2.initialUnknowns}
    units2 = {u.name: [(d.name, d.factor) for d in u.displayUnits] for u in md2.unitDefinitions}
    units3 = {u.name: [(d.name, d.factor) for d in u.displayUnits] for u in md3.unitDefinitions}
    assert units3 == units2 | {"s": units3["s"]}
    e2, e3 = md2.defaultExperiment, md3.defaultExperiment
    assert (e3.startTime, e3.stopTime, e3.tolerance, e3.stepSize) == (e2.startTime, e2.stopTime, e2.tolerance,
                                                                      e2.stepSize)


def test_fmu_contents(fmu3):
    with zipfile.ZipFile(fmu3["VSJPlant"]) as z:
        names = set(z.namelist())
        md = ET.fromstring(z.read("modelDescription.xml"))
        build = ET.fromstring(z.read("sources/buildDescription.xml"))
    assert "binaries/x86_64-linux/VSJPlant.so" in names or sys.platform != "linux"
    listed = [f.get("name") for f in build.iter("SourceFile")]
    assert listed[:2] == ["fmu_core.c", "fmi3_layer.c"] and all(f"sources/{f}" in names for f in listed)
    assert "sources/fmi2_layer.c" not in names and "sources/fmi3_layer.h" in names
    cs = md.find("CoSimulation")
    assert cs.get("canGetAndSetFMUState") == "true" and cs.get("canSerializeFMUState") == "true"
    assert cs.get("hasEventMode") == "false" and cs.get("providesIntermediateUpdate") == "false"
    assert {c.get("name") for c in md.iter("Category")} >= {"logEvents", "logStatusError", "logStatusWarning"}
    declared = [t.name for t in fmubuild.load_model(fmubuild.model_folders(["VSJPlant"])[0]).types]
    assert [(e.tag, e.get("name")) for e in md.find("TypeDefinitions")] == [("EnumerationType", n) for n in declared]


# ---------------------------------------------------------------- the same results as FMI 2.0

ALONE = {
    "signal sine": ("VSJSignal", dict(mode=3, offset=2000.0, amplitude=1000.0, frequency=1.0), "y"),
    "signal random": ("VSJSignal", dict(mode=4, mean=0.0, variance=2.5e-5, bandwidth=10.0, seed=7), "y"),
    "plant, crank moving": ("VSJPlant", dict(tau_M=0.64, tau_L=2.0, tau_R=0.15, theta_R_start=2.3), "theta_R"),
    "controller, constant inputs": ("VSJStiffnessController",
                                    dict(K_ref=2100.0, psi=0.0, theta_R=2.3161094530728743), "tau_R"),
}


@pytest.mark.parametrize("case", sorted(ALONE))
def test_simulate_fmu_alone_equals_fmi2_bit_for_bit(fmu2, fmu3, case):
    name, start, moving = ALONE[case]
    kw = dict(start_values=start, stop_time=0.5, output_interval=1e-3)
    a = fmpy.simulate_fmu(str(fmu2[name]), **kw)
    b = fmpy.simulate_fmu(str(fmu3[name]), **kw)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == 501
    assert np.ptp(a[moving]) > 0.0  # something happens
    for field in a.dtype.names:
        assert np.array_equal(a[field], b[field]), field


def closed_loop(dirs: dict[str, str], fmi_version: int, n: int = 400, h: float = 1e-3) -> np.ndarray:
    """The paper's sine loop (Fig. 17): controller stepped before the plant, as tests/test_closed_loop.py."""
    plant = AnyVersion(dirs["VSJPlant"], fmi_version, "plant")
    ctrl = AnyVersion(dirs["VSJStiffnessController"], fmi_version, "controller")
    kref = AnyVersion(dirs["VSJSignal"], fmi_version, "kref")
    dist = AnyVersion(dirs["VSJSignal"], fmi_version, "dist")
    units = [plant, ctrl, kref, dist]
    try:
        plant.initialize(tau_M=0.64, tau_L=2.0, theta_R_start=2.3161094530728743)
        ctrl.initialize(mode=1, theta_R=2.3161094530728743, K_ref=2000.0)
        kref.initialize(mode=3, offset=2000.0, amplitude=1000.0, frequency=1.0)
        dist.initialize(mode=4, mean=0.0, variance=2.5e-5, bandwidth=10.0, seed=7)
        rows = []
        for k in range(n):
            t = k * h
            theta, psi, K = plant.get("theta_R", "psi", "K")
            (K_ref,), (R_e,) = kref.get("y"), dist.get("y")
            ctrl.set(K_ref=K_ref, psi=psi, theta_R=theta)
            ctrl.step(t, h)
            (tau_R,) = ctrl.get("tau_R")
            plant.set(tau_R=tau_R, tau_R_dist=R_e)
            for u in (plant, kref, dist):
                u.step(t, h)
            rows.append([theta, psi, K, K_ref, R_e, tau_R, *ctrl.get("K_est", "saturated")])
        return np.array(rows)
    finally:
        for u in units:
            u.close()


def test_closed_loop_of_fmi3_fmus_equals_fmi2_bit_for_bit(fmu2, dirs3, tmp_path):
    dirs2 = {name: unzip(path, tmp_path / name) for name, path in fmu2.items()}
    a, b = closed_loop(dirs2, 2), closed_loop(dirs3, 3)
    assert np.ptp(a[:, 2]) > 100.0 and np.ptp(a[:, 5]) > 0.0  # K follows the sine; the motor torque acts
    assert np.array_equal(a, b)


# ---------------------------------------------------------------- misuse

def init(p: Slave3, **parameters) -> Slave3:
    p.initialize(**parameters)
    return p


def raw(p: Slave3, fn: str, *args):
    return getattr(p.fmu, fn)(p.fmu.component, *args)


def vrs(*values: int):
    return (ctypes.c_uint32 * len(values))(*values)


MISUSE = {
    "doStep before initialization": (lambda p: p.fmu.doStep(0.0, 1e-3), "fmi3DoStep: illegal call"),
    "exitInitializationMode without enter": (lambda p: p.fmu.exitInitializationMode(), "illegal call"),
    "exitInitializationMode twice": (lambda p: (init(p), p.fmu.exitInitializationMode()),
                                     "fmi3ExitInitializationMode: illegal call"),
    "enterInitializationMode twice": (lambda p: (p.enter(), p.fmu.enterInitializationMode()), "illegal call"),
    "fixed parameter after init": (lambda p: (init(p), p.set(spring__E=200e9)),
                                   "fixed parameter spring.E can only be set before fmi3ExitInitializationMode"),
    "doStep after terminate": (lambda p: (init(p), p.fmu.terminate(), p.fmu.doStep(0.0, 1e-3)), "illegal call"),
    "unknown value reference get": (lambda p: (init(p), p.fmu.getFloat64([99999])), "unknown value reference 99999"),
    "unknown value reference set": (lambda p: p.fmu.setFloat64([4000000000], [1.0]), "unknown value reference"),
    "Float64 as Int32": (lambda p: (init(p), p.fmu.getInt32([p.vr["tau_M"]])), "(tau_M) is not of type Int32"),
    "Enumeration as Int32": (lambda p: p.fmu.setInt32([p.vr["springLaw"]], [1]), "(springLaw) is not of type Int32"),
    "Int32 as Int64": (lambda p: (init(p), p.fmu.getInt64([p.vr["theta_R_stop"]])),
                       "(theta_R_stop) is not of type Int64"),
    "Enumeration as Boolean": (lambda p: p.fmu.setBoolean([p.vr["springLaw"]], [True]), "is not of type Boolean"),
    "Boolean as Float64": (lambda p: (init(p), p.fmu.getFloat64([p.vr["crank_stuck"]])), "is not of type Float64"),
    "NaN input": (lambda p: (init(p), p.set(tau_M=math.nan)), "tau_M = nan is not finite"),
    "inf input": (lambda p: (init(p), p.set(tau_L=math.inf)), "tau_L = inf is not finite"),
    "parameter above max": (lambda p: p.set(reducer__eta=1.5), "reducer.eta = 1.5 is outside [0.01"),
    "parameter below min": (lambda p: p.set(load__J=0.0), "load.J = 0 is outside"),
    "Enumeration out of range": (lambda p: p.set(springLaw=3), "springLaw = 3 is outside [1, 2]"),
    "Enumeration beyond int": (lambda p: p.fmu.setInt64([p.vr["springLaw"]], [2 ** 40]), "springLaw = 1099511627776"),
    "cross-parameter check": (lambda p: init(p, theta_R_start=math.radians(100)),
                              "theta_R_start must lie within the crank end stops"),
    "set an output": (lambda p: p.set(w_2=1.0), "w_2 is not an input or parameter"),
    "set a calculated parameter": (lambda p: p.set(K_min=1.0), "K_min is not an input or parameter"),
    "set the independent variable": (lambda p: p.fmu.setFloat64([p.vr["time"]], [1.0]),
                                     "time (value reference"),
    "step zero": (lambda p: (init(p), p.fmu.doStep(0.0, 0.0)), "must be finite and > 0"),
    "step NaN": (lambda p: (init(p), p.fmu.doStep(0.0, math.nan)), "must be finite and > 0"),
    "communication point ahead": (lambda p: (init(p), p.fmu.doStep(0.5, 1e-3)), "does not match the FMU time"),
    "beyond stopTime": (lambda p: (init(p, stop=0.01), p.fmu.doStep(0.0, 0.02)), "goes beyond stopTime"),
    "stopTime before startTime": (lambda p: p.fmu.enterInitializationMode(startTime=1.0, stopTime=0.5),
                                  "must be finite and >= startTime"),
    "startTime NaN": (lambda p: p.fmu.enterInitializationMode(startTime=math.nan), "startTime is not finite"),
    "unknown log category": (lambda p: p.fmu.setDebugLogging(True, ["logNothing"]), "unknown log category"),
    "NULL value array": (lambda p: (init(p), raw(p, "fmi3GetFloat64", None, 1, None, 1)), "NULL array"),
    "NULL value array in a setter": (lambda p: raw(p, "fmi3SetFloat64", vrs(0), 1, None, 1), "NULL array"),
    "nValues differs": (lambda p: (init(p), p.fmu.getFloat64([0], nValues=2)), "nValues = 2 differs"),
    "NULL doStep out-argument": (lambda p: (init(p), raw(p, "fmi3DoStep", 0.0, 1e-3, True, None, None, None, None)),
                                 "is NULL"),
    "Float32": (lambda p: (init(p), p.fmu.getFloat32([0])), "has no Float32 variables"),
    "UInt64": (lambda p: p.fmu.setUInt64([0], [1]), "has no UInt64 variables"),
    "String": (lambda p: (init(p), p.fmu.getString([0])), "has no String variables"),
    "Binary": (lambda p: p.fmu.setBinary([0], [b"x"]), "has no Binary variables"),
    "Clock": (lambda p: (init(p), p.fmu.getClock([0])), "has no Clock variables"),
    # the plant has Model Exchange (issue 24): its ME calls are refused on a co-simulation instance by the state machine
    "event mode": (lambda p: (init(p), p.fmu.enterEventMode()), "fmi3EnterEventMode: illegal call in the current state"),
    "step mode": (lambda p: (init(p), p.fmu.enterStepMode()), "fmi3EnterStepMode: not supported"),
    "configuration mode": (lambda p: p.fmu.enterConfigurationMode(), "not supported"),
    "update discrete states": (lambda p: (init(p), p.fmu.updateDiscreteStates()), "illegal call in the current state"),
    "directional derivative": (lambda p: (init(p), raw(p, "fmi3GetDirectionalDerivative", None, 0, None, 0, None, 0,
                                                       None, 0)), "not supported"),
    "output derivatives": (lambda p: (init(p), p.fmu.getOutputDerivatives([0], [1])), "not supported"),
    "clock interval": (lambda p: raw(p, "fmi3SetIntervalDecimal", vrs(0), 1, None), "not supported"),
    "model exchange call": (lambda p: (init(p), raw(p, "fmi3SetTime", 0.1)), "illegal call in the current state"),
    "activate model partition": (lambda p: raw(p, "fmi3ActivateModelPartition", 0, 0.0), "not supported"),
    "variable dependencies": (lambda p: raw(p, "fmi3GetNumberOfVariableDependencies", 0,
                                            ctypes.byref(ctypes.c_size_t())), "not supported"),
    "deserialize garbage": (lambda p: p.fmu.deserializeFMUState(bytes(range(256)) * 4), "bytes given"),
    "serialize into a short buffer": (lambda p: (init(p), raw(p, "fmi3SerializeFMUState", p.fmu.getFMUState(),
                                                              (ctypes.c_uint8 * 8)(), 8)), "is too small"),
    "setFMUState NULL": (lambda p: p.fmu.setFMUState(None), "FMUstate is NULL"),
}


@pytest.mark.parametrize("case", sorted(MISUSE))
def test_misuse_returns_error_with_reason(plant, case):
    action, reason = MISUSE[case]
    expect_error_then_recovery(plant, lambda: action(plant), reason)


@pytest.mark.parametrize("case", ["wrong token", "eventModeUsed", "intermediate variables", "empty name",
                                  "model exchange", "scheduled execution"])
def test_instantiation_is_refused_with_a_reason(dirs3, case):
    name = "VSJStiffnessController" if case == "model exchange" else "VSJSignal"  # the signal has ME (issue 24)
    unzipdir = dirs3[name]
    md = read_model_description(unzipdir)
    messages: list[bytes] = []
    args = dict(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=name, instanceName="x")
    kwargs: dict = {"logMessage": lambda _env, status, _cat, msg: messages.append(msg)}
    if case == "wrong token":
        args["guid"] = "{00000000-0000-0000-0000-000000000000}"
    elif case == "empty name":
        args["instanceName"] = ""
    elif case == "eventModeUsed":
        kwargs["eventModeUsed"] = True
    elif case == "intermediate variables":
        kwargs["requiredIntermediateVariables"] = [0]
    fmu = FMU3Slave(**args)
    try:
        if case in ("model exchange", "scheduled execution"):
            callback = fmi3LogMessageCallback(kwargs["logMessage"])
            if case == "model exchange":
                c = fmu.fmi3InstantiateModelExchange(b"x", md.guid.encode(), b"", False, False, None, callback)
            else:
                c = fmu.fmi3InstantiateScheduledExecution(b"x", md.guid.encode(), b"", False, False, None, callback,
                                                          fmi3ClockUpdateCallback(), fmi3LockPreemptionCallback(),
                                                          fmi3UnlockPreemptionCallback())
            assert not c
        else:
            with pytest.raises(Exception, match="Failed to instantiate"):
                fmu.instantiate(**kwargs)
    finally:
        fmu.freeLibrary()
    expected = {"wrong token": "instantiationToken '{00000000", "eventModeUsed": "no event mode",
                "intermediate variables": "providesIntermediateUpdate = false", "empty name": "non-empty",
                "model exchange": "supports Co-Simulation only", "scheduled execution": "Co-Simulation only"}[case]
    assert any(expected in m.decode() for m in messages), messages


# ---------------------------------------------------------------- stepping

def test_do_step_out_arguments_and_time(plant):
    init(plant, tau_M=0.64, tau_L=2.0)
    assert plant.get("time") == 0.0
    assert plant.fmu.doStep(0.0, 0.25) == (False, False, False, 0.25)
    # a master whose clock differs by rounding is accepted, and the FMU adopts its time
    assert plant.fmu.doStep(0.25 + 3e-13, 0.25)[3] == (0.25 + 3e-13) + 0.25
    assert plant.get("time") == (0.25 + 3e-13) + 0.25


def test_initialization_mode_outputs_equal_fmi2(dirs3, plant_dir):
    a = AnyVersion(plant_dir, 2, "a").slave
    b = Slave3(dirs3["VSJPlant"], "b")
    try:
        a.fmu.setupExperiment(startTime=0.0)
        a.fmu.enterInitializationMode()
        b.enter()
        for s in (a, b):
            s.set(theta_R_start=2.2, tau_L=3.0)
        names = [v.name for v in b.md.modelVariables if v.causality in ("output", "calculatedParameter")]
        assert [a.get(n) for n in names] == [b.get(n) for n in names]
    finally:
        a.fmu.freeInstance()
        b.fmu.freeInstance()


@pytest.mark.slow
def test_fmpy_compile_from_sources_gives_the_same_results(fmu3, tmp_path):
    """`fmpy compile` builds the FMI 3.0 binary from sources/buildDescription.xml alone (CMake,
    all warnings as errors); the random signal (every arithmetic path of VSJSignal) is unchanged."""
    if not shutil.which("cmake"):
        pytest.skip("cmake is not installed: fmpy compile needs it")
    rebuilt = tmp_path / "VSJSignal.fmu"
    with zipfile.ZipFile(fmu3["VSJSignal"]) as src, zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error", str(rebuilt)],
                   check=True, capture_output=True)
    with zipfile.ZipFile(rebuilt) as z:
        assert any(n.endswith("/VSJSignal.so") or n.endswith("/VSJSignal.dylib") for n in z.namelist())
    kw = dict(start_values=ALONE["signal random"][1], stop_time=1.0, output_interval=1e-3)
    a, b = fmpy.simulate_fmu(str(fmu3["VSJSignal"]), **kw), fmpy.simulate_fmu(str(rebuilt), **kw)
    assert np.ptp(a["y"]) > 0.0 and np.array_equal(a["y"], b["y"])


# ---------------------------------------------------------------- third-party importers

@pytest.mark.parametrize("name", NAMES)
def test_fmutool_check_reports_no_problem(fmu3, name):
    tool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    if not Path(tool).exists():
        pytest.skip("fmutool is not installed: pip install 'vsj-cosim[interop]'")
    out = subprocess.run([tool, "-input", str(fmu3[name]), "-check"], capture_output=True, text=True, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "This FMU seems to be compliant with FMI-3.0" in text, text
    assert "No semantic error against the FMI-3 standard" in text, text


ECOS_RUN = """
import sys
import numpy as np
from ecospy import EcosSimulation, EcosSimulationStructure
ss = EcosSimulationStructure()
ss.add_model("p", sys.argv[1])
ss.add_parameter_set("s", {"p::tau_M": 0.64, "p::tau_L": 2.0, "p::tau_R": 0.15, "p::theta_R_start": 2.3})
names = ["theta_R", "w_2", "K", "psi"]
with EcosSimulation(structure=ss, step_size=1e-3) as sim:
    sim.init(parameter_set="s")
    rows = [[sim.get_real("p::" + n) for n in names]]
    for _ in range(500):
        sim.step()
        rows.append([sim.get_real("p::" + n) for n in names])
    sim.terminate()
np.save(sys.argv[2], np.array(rows))
"""


@pytest.mark.needs_engine("ecos")
def test_ecos_runs_the_fmi3_plant_as_the_fmi2_one(fmu2, fmu3, tmp_path):
    """ECOS loads FMI 3.0 FMUs with its own loader: the open-loop plant (crank driven through its
    range) equals the FMI 2.0 FMU in ECOS bit for bit and fmpy's FMI 3.0 run within the plant's solver
    tolerance (solver.tolerance 1e-6, the default: ECOS accumulates t += h, so the communication points
    differ by rounding and the adaptive integrator may take other steps; two runs each within their global
    error of the truth differ by at most tolerances.bound of both). Each run in its own process."""
    runs = {}
    for version, fmus in ((2, fmu2), (3, fmu3)):
        out = tmp_path / f"ecos{version}.npy"
        subprocess.run([sys.executable, "-c", ECOS_RUN, str(fmus["VSJPlant"]), str(out)], check=True,
                       capture_output=True, timeout=300)
        runs[version] = np.load(out)
    ref = fmpy.simulate_fmu(str(fmu3["VSJPlant"]), start_values=dict(tau_M=0.64, tau_L=2.0, tau_R=0.15,
                                                                     theta_R_start=2.3),
                            stop_time=0.5, output_interval=1e-3)
    ref = np.array([ref[n] for n in ("theta_R", "w_2", "K", "psi")]).T
    assert runs[3].shape == ref.shape == (501, 4) and np.ptp(ref[:, 0]) > 0.5
    assert np.array_equal(runs[3], runs[2])
    for k, name in enumerate(("theta_R", "w_2", "K", "psi")):
        assert_within(name, runs[3][:, k], ref[:, k], (1e-6, 1e-6))

