"""FMI 1.0 co-simulation FMUs (tests/fmus_src/Lag1, a first-order lag with Real, Integer and Boolean outputs)
in both backends, alone against fmpy.simulate_fmu and mixed with FMI 2.0 (Probe) and FMI 3.0 (VSJSignal)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus_src.testfmus import build_test_fmu, probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.errors import SimulationError
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario


@pytest.fixture(scope="module")
def lag1(tmp_path_factory):
    return build_test_fmu("Lag1", tmp_path_factory.mktemp("lag1"))


@pytest.mark.parametrize("engine", ["c", "python"])
def test_fmi1_fmu_alone_equals_fmpy(tmp_path, lag1, engine):
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.05),
                       instances={"lag": (lag1, {"tau": 0.2, "u": 1.0})})
    res = run_scenario(load_scenario(f), engine=engine)
    ref = simulate_fmu(str(lag1), stop_time=1.0, output_interval=0.05, start_values={"tau": 0.2, "u": 1.0})
    np.testing.assert_array_equal(res.time, ref["time"])
    for v in ("above", "steps"):
        np.testing.assert_array_equal(res.values[f"lag.{v}"], ref[v], err_msg=v)
    # y depends on h: fmpy passes h_k = t_(k+1) - t_k, the master the constant step (last-bit differences)
    np.testing.assert_allclose(res.values["lag.y"], ref["y"], rtol=4e-16, atol=0)
    assert res.values["lag.above"].dtype == bool and res.values["lag.above"].any()
    a = math.exp(-0.05 / 0.2)  # the closed form of the exact discretization
    np.testing.assert_allclose(res.values["lag.y"], 1 - a ** np.arange(21), rtol=1e-12)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_fmi1_fmi2_and_fmi3_in_one_scenario(tmp_path, lag1, probe, engine):
    fmus.build(["VSJSignal"], fmi_version=3, log=lambda _m: None)
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"sig": ("VSJSignal", {"mode": "step", "offset": 0.0, "stepHeight": 1.0,
                                                        "stepTime": 0.2}),
                                  "feed": (probe, {}), "lag": (lag1, {"tau": 0.1})},
                       connections=[("sig.y", "feed.u_real"), ("feed.y_real", "lag.u")],
                       record=["sig.y", "feed.y_real", "lag.y"])
    f.write_text(f.read_text().replace('fmu = "VSJSignal"', 'fmu = "VSJSignal"\nfmi_version = 3'))
    sc = load_scenario(f)
    assert [next(iter(sc.system.variables[i].values())).fmi_version for i in ("sig", "feed", "lag")] == [3, 2, 1]
    res = run_scenario(sc, engine=engine)
    np.testing.assert_array_equal(res.values["feed.y_real"], res.values["sig.y"])
    # Gauss-Seidel: the lag sees the step in the same communication step it appears in
    y, u, a = np.zeros(101), res.values["sig.y"], math.exp(-0.01 / 0.1)
    for k in range(100):
        y[k + 1] = a * y[k] + (1 - a) * u[k + 1]
    np.testing.assert_allclose(res.values["lag.y"], y, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_fmi1_messages_are_shown(tmp_path, lag1, engine):
    """Issue 25: an FMI 1.0 FMU's messages were never shown. fmpy declares fmi1InitializeSlave and fmi1DoStep as
    returning a string: a failing InitializeSlave (status 3) was read as a char pointer and the master died of
    SIGSEGV, a warning of fmi1DoStep crashed the Python stepper the same way. Now the status is an fmi1Status:
    the warning is printed (one per step, the first ten of them) and an error quotes the FMU's message. The
    messages are printf formats with arguments: fmpy declares the FMI 1.0 logger without them, so the master
    showed "step %g s longer than ..." until the C proxy of fmi/logproxy.c formatted them (issue 25)."""
    printed: list[str] = []
    f = write_scenario(tmp_path / "w.toml", experiment=dict(stop_time=0.2, step=0.05),
                       instances={"lag": (lag1, {"tau": 0.01, "u": 1.0})})
    res = run_scenario(load_scenario(f), engine=engine, log=printed.append)
    assert len(res.time) == 5
    assert printed.count("warning: lag: [warning] step 0.05 s longer than tau = 0.01 s: y jumps") == 4
    f = write_scenario(tmp_path / "e.toml", experiment=dict(stop_time=0.2, step=0.05),
                       instances={"lag": (lag1, {"tau": -1.0})})
    with pytest.raises(SimulationError) as err:
        run_scenario(load_scenario(f), engine=engine, log=printed.append)
    assert str(err.value) == "instance 'lag': fmi1InitializeSlave returned fmi1Error at t = 0 s; FMU log: " \
                             "[Error] tau = -1 must be > 0"


def test_the_fmi1_logger_formats_arguments_and_never_a_percent_n():
    """The C proxy itself, called as an FMU calls it (variadic): arguments are formatted; a %n (which would
    write through a pointer the FMU never passed) is forwarded unformatted, as fmi/logproxy.c's FMI 2.0 logger."""
    import ctypes  # noqa: PLC0415

    from vsj_cosim.fmi import logproxy  # noqa: PLC0415

    got: list[tuple] = []
    address = logproxy.fmi1_logger(b"direct", lambda *message: got.append(message))
    assert address is not None
    logger = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                              ctypes.c_char_p, ctypes.c_double, ctypes.c_int)(address)
    logger(None, b"direct", 1, b"warning", b"x = %g after %d steps", 0.25, 7)
    logger(None, b"direct", 3, b"error", b"wrote %n through nothing", 0.0, 0)
    logger(None, b"other", 0, b"", b"no route for this name", 0.0, 0)  # not an instance of ours: dropped
    assert got == [(b"direct", 1, b"warning", b"x = 0.25 after 7 steps"),
                   (b"direct", 3, b"error", b"wrote %n through nothing")]
