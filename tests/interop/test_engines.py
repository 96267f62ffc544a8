"""The third-party engine wrappers on a small system of two coupled plants: each engine runs the exported
SSP, agrees with our Jacobi master, and its documented pitfalls are handled (ECOS steps on after
fmi2Error, libcosim aborts the process and samples inputs before the transfer, fmpy.ssp zeroes inputs
in the first step, fixed-step engines cannot stop between communication points)."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from conftest import built_fmu
from vsj_cosim.study.compare import compare
from vsj_cosim.interop.tools import ENGINES, EngineError, EngineNotInstalled, get_engine
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import validate
from vsj_cosim.interop.ssp import write_ssp

RECORD = ["a.phi_2", "a.w_2", "a.tau_J", "a.theta_R", "a.crank_stuck", "a.psi_stop", "a.tau_R_dist",
          "a.tau_M", "b.w_2", "b.tau_L", "b.psi", "b.tau_f"]


def two_plants(plant_fmu, tmp_path, stop=0.2, **extra_a):
    """Plant a (driven, pre-deflected so its initial joint torque is not zero) loads plant b through
    tau_J -> tau_L; b's clamp friction torque disturbs a's crank: a loop, so ordering matters."""
    data = {"name": "two_plants", "experiment": {"stop_time": stop, "step": 1e-3, "algorithm": "jacobi"},
            "instances": {
                "a": {"fmu": str(plant_fmu), "parameters": {"tau_M": 0.64, "tau_L": 2.0, "phi_1_start": 0.01,
                                                            **extra_a}},
                "b": {"fmu": str(plant_fmu), "parameters": {"tau_M": 0.3, "springLaw": 2}}},
            "connections": [{"from": "a.tau_J", "to": "b.tau_L"}, {"from": "b.tau_f", "to": "a.tau_R_dist"}],
            "record": RECORD}
    return validate(data, tmp_path / "two_plants.toml")


@pytest.fixture(scope="module")
def system(fmu_dir, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("engines")
    sc = two_plants(built_fmu(fmu_dir, "VSJPlant"), tmp)
    return sc, write_ssp(sc, tmp / "two.ssp"), run_scenario(sc, log=lambda _m: None)


@pytest.mark.parametrize("engine", list(ENGINES))
def test_engine_agrees_with_our_jacobi_master(system, engine):
    sc, ssp, ours = system
    result = get_engine(engine).run_ssp(ssp, record=RECORD)
    assert len(result.time) == sc.experiment.n_steps + 1
    assert np.allclose(result.time, sc.experiment.start_time + np.arange(sc.experiment.n_steps + 1) * sc.experiment.step, rtol=0, atol=1e-12)
    assert result.version and result.engine == engine
    cmp = compare(ours.time, ours.values, result, t0=0.0, h=sc.experiment.step, connected_inputs={"b.tau_L", "a.tau_R_dist"},
                  reference="ours", same_algorithm=True)
    assert {r.name for r in cmp.rows} == set(RECORD)
    for row in cmp.rows:
        # fmpy.ssp has no t0 row; a shifted input column then also lacks t1
        assert row.samples >= sc.experiment.n_steps - (1 if row.shifted else 0), row
        assert row.max_rel <= 1e-9, (engine, row)
    # the system really moves, so agreement is not trivial
    assert np.ptp(ours.values["a.tau_J"]) > 1.0 and np.ptp(ours.values["b.w_2"]) > 0.1


@pytest.mark.needs_engine("ecos", "libcosim")
def test_input_sampling_conventions(system):
    """libcosim records an input as it was during the step that just ended, ECOS after the transfer."""
    _, ssp, _ = system
    lc = get_engine("libcosim").run_ssp(ssp, record=["a.tau_J", "b.tau_L"])
    ec = get_engine("ecos").run_ssp(ssp, record=["a.tau_J", "b.tau_L"])
    assert lc.input_sampling == "before-transfer" and ec.input_sampling == "after-transfer"
    assert np.array_equal(lc.values["b.tau_L"][1:], lc.values["a.tau_J"][:-1])
    assert np.array_equal(ec.values["b.tau_L"], ec.values["a.tau_J"])


def test_fmpy_ssp_unseeded_shows_its_first_step_zero_inputs(system):
    """As shipped, fmpy.ssp feeds 0.0 to connected inputs in the first step: b sees no load from a
    during [0, h], which the pre-deflected a would have applied. The seeded run removes exactly that."""
    sc, ssp, ours = system
    raw = get_engine("fmpy-ssp").run_ssp(ssp, record=["b.w_2", "a.tau_J"], seed_initial_outputs=False)
    assert ours.values["a.tau_J"][0] > 1.0  # the torque the first step should carry
    diff = np.nanmax(np.abs(raw.values["b.w_2"] - ours.values["b.w_2"]))
    assert diff > 1e-6 * np.max(np.abs(ours.values["b.w_2"]))
    assert any("0.0" in n for n in raw.notes)


@pytest.mark.parametrize("engine", list(ENGINES))
def test_stop_time_not_a_multiple_of_the_step(system, engine):
    sc, ssp, _ = system
    r = get_engine(engine).run_ssp(ssp, record=["a.w_2"], stop_time=0.0105)
    assert len(r.time) == 11 and abs(r.time[-1] - 0.010) < 1e-12
    assert any("not a multiple of the step" in n for n in r.notes)


@pytest.fixture(scope="module")
def failing(fmu_dir, tmp_path_factory):
    """theta_R_start outside the crank end stops: the plant returns fmi2Error when it initializes."""
    tmp = tmp_path_factory.mktemp("failing")
    sc = two_plants(built_fmu(fmu_dir, "VSJPlant"), tmp, stop=0.01)
    sc.system.instances["a"].parameters["theta_R_start"] = 4.0  # 229 deg: declared range, beyond the stop
    return write_ssp(sc, tmp / "failing.ssp")


@pytest.mark.parametrize("engine", list(ENGINES))
def test_fmu_error_is_reported_not_hidden(failing, engine):
    """ECOS logs the fmi2Error (at debug level) and steps on; libcosim aborts the process; fmpy raises.
    Every wrapper turns it into an EngineError carrying the FMU's message."""
    with pytest.raises(EngineError) as err:
        get_engine(engine).run_ssp(failing, record=["a.w_2"])
    assert "theta_R_start must lie within the crank end stops" in str(err.value)


def test_missing_engine_names_the_package(monkeypatch):
    for module, engine, package in (("ecospy", "ecos", "ecospy"), ("libcosimpy", "libcosim", "libcosimpy")):
        monkeypatch.setitem(sys.modules, module, None)  # makes `import module` raise ImportError
        for sub in [m for m in sys.modules if m.startswith(module + ".")]:
            monkeypatch.setitem(sys.modules, sub, None)
        with pytest.raises(EngineNotInstalled) as err:
            get_engine(engine).run_ssp("unused.ssp", record=["a.x"])
        assert f"pip install {package}" in str(err.value)
    with pytest.raises(EngineNotInstalled, match="libtbb12"):
        get_engine("ecos").version()


def test_unknown_engine():
    with pytest.raises(ValueError, match="expected one of ecos, libcosim, fmpy-ssp"):
        get_engine("omsimulator")


def test_missing_system_library_is_named(monkeypatch):
    """ECOS's wheel links Debian's libtbb12 without bundling it: without it the engine is reported as
    not installed, with the apt package to install, instead of failing inside the child process."""
    import ctypes.util
    from vsj_cosim.interop import tools as engines
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    assert "libtbb12" in engines.unavailable("ecos")
    assert engines.unavailable("libcosim") is None
    with pytest.raises(EngineNotInstalled) as err:
        get_engine("ecos").run_ssp("unused.ssp", record=["a.x"])
    assert "apt-get install libtbb12" in str(err.value)
