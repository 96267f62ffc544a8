"""VSJSignal's Model Exchange interface (issue 24 item 1, the signal first): both interfaces in one archive, FMI 2.0
and 3.0, fmpy validate clean; the ME output equals the co-simulation output at every communication point in each
mode (the step and the random samples are time events), run by fmpy.simulate_fmu(fmi_type="ModelExchange") and by
the master (interface = "ME"); misuse of the ME interface is an error, not a crash. The CS results themselves are
checked bit for bit by tests/test_signal.py (unchanged)."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from me_instance import me_model, random_sequence
from scenario_files import write_scenario
from vsj_cosim.fmi import fmus
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario

MODES = {  # mode -> start values; the step lies between communication points on purpose
    "step": {"mode": 2, "offset": 0.25, "stepHeight": 1.5, "stepTime": 0.5055},
    "sine": {"mode": 3, "amplitude": 0.7, "frequency": 2.0, "phase": 0.3},
    "random": {"mode": 4, "mean": 0.1, "variance": 0.04, "bandwidth": 5.0, "Ts": 1e-3, "seed": 7},
}
STOP, STEP = 1.0, 0.01


@pytest.fixture(scope="module")
def signals(signal_fmu):
    fmus.build(["VSJSignal"], fmi_version=3, log=lambda _m: None)
    return {2: signal_fmu, 3: fmus.own_fmu_path("VSJSignal", fmi_version=3)}


def _random_bound(ys: np.ndarray) -> float:
    """ME and CS interpolate the same samples; they may differ by the rounding of the position (t - t0)/Ts
    (at most STOP/Ts = 1e3, so 1e3 eps), and CS snaps a time within 1e-6 Ts of a sample instant onto it: at a
    communication point that lies on an instant (STEP/Ts is whole) the two then differ by that rounding
    times the sample difference, bounded by the signal's range."""
    return 1e3 * np.finfo(float).eps * float(np.ptp(ys) + np.max(np.abs(ys)))


@pytest.mark.parametrize("version", [2, 3])
def test_both_interfaces_in_one_archive_validate(signals, version):
    md = fmus.model_description(signals[version])
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.numberOfContinuousStates == 0 and md.numberOfEventIndicators == 0
    assert validate_fmu(str(signals[version])) == []


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("mode", list(MODES))
def test_fmpy_me_run_equals_the_cs_run(signals, version, mode):
    fmu = str(signals[version])
    me = simulate_fmu(fmu, fmi_type="ModelExchange", stop_time=STOP, output_interval=STEP, start_values=MODES[mode],
                      record_events=False)
    cs = simulate_fmu(fmu, fmi_type="CoSimulation", stop_time=STOP, output_interval=STEP, start_values=MODES[mode])
    np.testing.assert_array_equal(me["time"], cs["time"])
    limit = _random_bound(cs["y"]) if mode == "random" else 0.0
    assert np.max(np.abs(me["y"] - cs["y"])) <= limit
    if mode == "step":  # the time event: before 0.5055 s the offset, from the next point on the step added
        assert set(np.round(cs["y"], 12)) == {0.25, 1.75}


@pytest.mark.parametrize("version", [2, 3])
def test_the_master_runs_it_as_me_and_as_cs(tmp_path, signals, version):
    for mode, params in MODES.items():
        f = write_scenario(tmp_path / f"{mode}.toml", experiment=dict(stop_time=STOP, step=STEP),
                           instances={"sig": (signals[version], params)})
        cs = run_scenario(load_scenario(f), engine="c")
        f.write_text(f.read_text().replace("[instances.sig]\n", '[instances.sig]\ninterface = "ME"\n'))
        me = run_scenario(load_scenario(f), engine="c", log=lambda _m: None)
        assert cs.engine == "c" and me.engine == "python"
        limit = _random_bound(cs.values["sig.y"]) if mode == "random" else 0.0
        assert np.max(np.abs(me.values["sig.y"] - cs.values["sig.y"])) <= limit, mode


def _model(fmu, name: str, to: str):
    """An ME instance of the FMI 2.0 VSJSignal, brought to `to`: "instantiated", "event" or "continuous"."""
    return me_model(fmu, to, name)


@pytest.mark.parametrize("to, call", [
    ("instantiated", lambda dll, c: dll.fmi2SetTime(c, 0.1)),                          # before initialization
    ("event", lambda dll, c: dll.fmi2GetDerivatives(c, (ctypes.c_double * 2)(), 2)),  # no states: n must be 0
    ("continuous", lambda dll, c: dll.fmi2DoStep(c, 0.0, 0.01, 1)),                   # ME has no doStep
])
def test_misuse_of_the_me_interface_is_an_error_not_a_crash(signals, to, call):
    model = _model(signals[2], "sig", to)
    try:
        assert call(model.dll, model.component) == 3  # fmi2Error
    finally:
        model.freeInstance()


def test_random_me_call_sequences_never_crash(signals):
    """200 random sequences of 25 Model Exchange (and some co-simulation) calls with odd arguments on one
    instance each: every call returns a status (a crash would take the test process with it), and after
    fmi2Reset the instance runs a regular ME sequence again."""
    rng = np.random.default_rng(24)
    times = [0.0, 0.3, 0.5055, 1.0, -1.0, 1e300, float("nan"), float("inf")]
    fmu = signals[2]
    for seq in range(200):
        model = _model(fmu, f"fuzz{seq}", "instantiated")
        c, dll = model.component, model.dll
        try:
            random_sequence(model, lambda: [
                lambda: dll.fmi2GetDerivatives(c, (ctypes.c_double * 3)(), int(rng.integers(3))),
            ], rng, times)
            assert np.isfinite(model.getReal([0])[0])
        finally:
            model.freeInstance()


def test_paper_sine_with_its_signals_as_me_equals_the_cs_run_bit_for_bit(tmp_path, signals):
    """The shipped paper_sine (0.5 s of it) with both VSJSignal instances run through Model Exchange, feeding the
    co-simulation controller and plant: every recorded value equals the all-CS run bit for bit. Exact by
    construction: the sine is the same formula at the same time, and the random signal's sample instants
    (Ts = the communication step) are time events whose update computes y by the co-simulation path's own code."""
    from vsj_cosim.resources import shipped_scenarios

    fmus.build(["VSJPlant", "VSJStiffnessController"], log=lambda _m: None)
    text = (shipped_scenarios() / "paper_sine.toml").read_text().replace("stop_time = 2.0", "stop_time = 0.5")
    assert "stop_time = 0.5" in text
    (tmp_path / "cs.toml").write_text(text)
    for inst in ("kref", "dist"):
        text = text.replace(f"[instances.{inst}]\n", f'[instances.{inst}]\ninterface = "ME"\n')
    (tmp_path / "me.toml").write_text(text)
    me_scenario = load_scenario(tmp_path / "me.toml")
    assert [me_scenario.system.instances[i].interface for i in ("kref", "dist", "controller", "plant")] == ["ME", "ME", "CS", "CS"]
    cs = run_scenario(load_scenario(tmp_path / "cs.toml"), engine="c")
    me = run_scenario(me_scenario, engine="c", log=lambda _m: None)
    assert me.engine == "python" and me.steps == cs.steps == 500
    assert set(me.values) == set(cs.values)
    for ref, column in cs.values.items():
        np.testing.assert_array_equal(me.values[ref], column, err_msg=ref)
