"""Algebraic loops (issue 20, item 6): feedthrough FMUs wired in a ring are found from their ModelStructure
(FMI 2.0 and 3.0; no dependency information = feed-through, as the standard says) and the master says so once,
in `run` and `validate`; a ring that passes through an output without feed-through, or FMUs that declare none
(ours), is no loop. The lag the warning announces is checked against the gains' own equations."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from fmus_src.testfmus import build_test_fmu, gain, probe  # noqa: F401 - fixtures
from scenario_files import write_scenario
from vsj_cosim import api
from vsj_cosim.cli import main
from vsj_cosim.fmi.structure import feedthrough
from vsj_cosim.master.loops import algebraic_loops
from vsj_cosim.master.run import run_scenario
from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.system.scenario import load_scenario

RING = [("a.y", "b.u"), ("b.y", "a.u")]
GAINS = {"a": {"k": 0.5, "b": 1.0}, "b": {"k": -0.25, "b": 2.0}}


@pytest.fixture(scope="module")
def lag1(tmp_path_factory):
    return build_test_fmu("Lag1", tmp_path_factory.mktemp("lag1"))


@pytest.fixture(scope="module")
def types3(tmp_path_factory):
    return build_test_fmu("Types3", tmp_path_factory.mktemp("types3"))


def ring_file(tmp_path, gain_fmu, connections=RING, name="ring"):
    return write_scenario(tmp_path / f"{name}.toml", experiment=dict(stop_time=0.05, step=0.01),
                          instances={n: (gain_fmu, p) for n, p in GAINS.items()}, connections=connections,
                          record=["a.y", "b.y", "a.u", "b.u"], name=name)


def test_the_gain_declares_its_feedthrough(gain):
    assert feedthrough(gain) == {"y": frozenset({"u"}), "clock": frozenset()}


def test_a_ring_of_feedthrough_gains_is_found_and_said_once(tmp_path, gain):
    sc = load_scenario(ring_file(tmp_path, gain))
    loops = algebraic_loops(sc)
    assert [(loop.instances, loop.connections) for loop in loops] == [(("a", "b"), ("a.y -> b.u", "b.y -> a.u"))]
    said: list[str] = []
    res = run_scenario(sc, log=said.append)
    warnings = [m for m in said if "algebraic loop" in m]
    assert len(warnings) == 1 and "a, b" in warnings[0] and "a.y -> b.u" in warnings[0] and "one-step lag" in warnings[0]
    # the lag it announces: Gauss-Seidel steps a first, on b's output of the previous point, then b on a's new one
    # (y = k u + b, the same two IEEE operations in the FMU (C99, no contraction) and here: equal bit for bit)
    ya, yb = res.values["a.y"], res.values["b.y"]
    assert np.array_equal(ya[1:], 0.5 * yb[:-1] + 1.0)
    assert np.array_equal(yb[1:], -0.25 * ya[1:] + 2.0)
    # ... and not the loop's consistent solution, where a's output would follow b's output of the same point
    assert np.max(np.abs(ya[1:] - (0.5 * yb[1:] + 1.0))) > 0


def test_validate_lists_the_loop(tmp_path, gain, capsys):
    assert main(["validate", str(ring_file(tmp_path, gain))]) == 0
    out = capsys.readouterr().out
    assert out.count("algebraic loop through instances a, b") == 1
    assert main(["validate", str(iterated_ring(tmp_path, gain))]) == 0
    out = capsys.readouterr().out
    assert "algebraic loop through instances a, b: iterated" in out and "one-step lag" not in out


def test_a_ring_through_an_output_without_feedthrough_is_no_loop(tmp_path, gain):
    # b.y depends on b.u, but a.clock (= t) on no input: the ring is broken inside a
    sc = load_scenario(ring_file(tmp_path, gain, [("a.clock", "b.u"), ("b.y", "a.u")], "clock_ring"))
    assert algebraic_loops(sc) == []
    said: list[str] = []
    run_scenario(sc, log=said.append)
    assert not [m for m in said if "algebraic loop" in m]


def test_a_chain_is_no_loop(tmp_path, gain):
    assert algebraic_loops(load_scenario(ring_file(tmp_path, gain, [("a.y", "b.u")], "chain"))) == []


def test_undeclared_dependencies_are_taken_as_feedthrough(tmp_path, probe, lag1, types3):
    # Probe (FMI 2.0: <Unknown> without dependencies), Lag1 (FMI 1.0: no ModelStructure), Types3 (FMI 3.0:
    # <Output> without dependencies): every output may depend on every input
    assert feedthrough(probe)["y_real"] is None and feedthrough(lag1)["y"] is None
    assert feedthrough(types3)["y_f64"] is None
    for fmu, out, inp in ((probe, "y_real", "u_real"), (lag1, "y", "u"), (types3, "y_f64", "u_f64")):
        f = write_scenario(tmp_path / f"{fmu.stem}.toml", experiment=dict(stop_time=0.02, step=0.01),
                           instances={"p": (fmu, {}), "q": (fmu, {})},
                           connections=[(f"p.{out}", f"q.{inp}"), (f"q.{out}", f"p.{inp}")])
        loops = algebraic_loops(load_scenario(f))
        assert [loop.instances for loop in loops] == [("p", "q")], fmu.stem


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_our_feedback_loop_is_no_algebraic_loop(fmi_version):
    """The plant and the controller are wired both ways (paper_sine), but our FMUs declare that no output depends
    directly on an input (dependencies="", FMI 2.0 and 3.0 builds): no warning."""
    data = tomllib.loads((shipped_scenarios() / "paper_sine.toml").read_text())
    for inst in data["instances"].values():
        inst["fmi_version"] = fmi_version
    data["experiment"]["stop_time"] = 0.01
    sim = api.from_dict(data, base_dir=shipped_scenarios())
    assert all(set(feedthrough(spec.fmu).values()) == {frozenset()} for spec in sim.scenario.system.instances.values())
    assert algebraic_loops(sim.scenario) == []
    said: list[str] = []
    sim.run(log=said.append)
    assert not [m for m in said if "algebraic loop" in m]


# ---- [experiment.iterate] (both loops): the ring solved at every point

SLOPES = {"a": {"k": 0.5, "b": 1.0, "c": 3.0}, "b": {"k": -0.25, "b": 2.0, "c": -1.0}}


def fixed_point(t):
    """y_a = k_a y_b + b_a + c_a t, y_b = k_b y_a + b_b + c_b t, solved: the ring's consistent values."""
    (ka, ba, ca), (kb, bb, cb) = ([SLOPES[n][q] for q in "kbc"] for n in "ab")
    ya = (ba + ca * t + ka * (bb + cb * t)) / (1 - ka * kb)
    return ya, kb * ya + bb + cb * t


def iterated_ring(tmp_path, gain_fmu, gains=SLOPES, iterate="tolerance = 1e-12", name="iterated", algorithm="gauss-seidel"):
    f = write_scenario(tmp_path / f"{name}.toml", experiment=dict(stop_time=0.2, step=0.01, algorithm=algorithm),
                       instances={n: (gain_fmu, p) for n, p in gains.items()}, connections=RING,
                       record=["a.y", "b.y"], name=name)
    f.write_text(f.read_text() + f"[experiment.iterate]\n{iterate}\n")
    return f


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_an_iterated_ring_is_at_its_fixed_point_at_every_row(tmp_path, gain, algorithm):
    sc = load_scenario(iterated_ring(tmp_path, gain, algorithm=algorithm))
    said: list[str] = []
    res = run_scenario(sc, engine="python", log=said.append)
    ya, yb = fixed_point(res.time)
    # the iteration stops when no input changes by more than 1e-12 relative (|u| <= 3 here); the loop gain is
    # |k_a k_b| = 0.125, so the values left are within 0.125 / (1 - 0.125) of that change: < 1e-12 * 3 * 0.15,
    # far inside the 1e-9 asked for; row 0 is initialization's (iterated too)
    assert np.max(np.abs(res.values["a.y"] - ya)) < 1e-9 and np.max(np.abs(res.values["b.y"] - yb)) < 1e-9
    assert not [m for m in said if "algebraic loop" in m]  # iterated, the loop is solved: no warning
    # without iterating, the same ring lags: a's output misses the fixed point by about k_a c_b h = 0.005
    lagged = run_scenario(load_scenario(_without_iterate(iterated_ring(tmp_path, gain, name="lagged"))),
                          engine="python", log=lambda _m: None)
    assert np.max(np.abs(lagged.values["a.y"][1:] - fixed_point(lagged.time[1:])[0])) > 1e-3


def _without_iterate(path):
    path.write_text(path.read_text().split("[experiment.iterate]")[0])
    return path


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_both_loops_iterate_the_ring_alike(tmp_path, gain, algorithm, capsys):
    """The compiled loop iterates as the Python loop does (the same passes, calls and values, bit for bit), at
    the fixed point to 1e-9 at every row; the command line runs it with the default (compiled) engine."""
    f = iterated_ring(tmp_path, gain, algorithm=algorithm)
    runs = [run_scenario(load_scenario(f), engine=e, log=lambda _m: None) for e in ("c", "python")]
    assert runs[0].engine == "c"
    for ref in ("a.y", "b.y"):
        assert runs[0].values[ref].tobytes() == runs[1].values[ref].tobytes()
    ya, yb = fixed_point(runs[0].time)
    assert np.max(np.abs(runs[0].values["a.y"] - ya)) < 1e-9 and np.max(np.abs(runs[0].values["b.y"] - yb)) < 1e-9
    assert main(["run", str(f), "--no-plot", "-q", "--out", str(tmp_path / "c")]) == 0
    resolved = tmp_path / "c" / "scenario.resolved.toml"  # the scenario as run keeps its iterate settings
    assert load_scenario(resolved).experiment.iterate == load_scenario(f).experiment.iterate


@pytest.mark.parametrize("engine", ["c", "python"])
def test_a_diverging_iteration_is_the_same_error_in_both_loops(tmp_path, gain, engine):
    gains = {"a": {"k": 2.0, "b": 1.0}, "b": {"k": -0.75, "b": 2.0}}  # loop gain 1.5: the iteration diverges
    f = iterated_ring(tmp_path, gain, gains, "tolerance = 1e-12\nmax_iterations = 20", "diverges")
    with pytest.raises(api.SimulationError, match="did not converge .* max_iterations = 20"):
        run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_an_iteration_that_stops_converging_mid_run_keeps_the_rows(tmp_path, gain, engine):
    """A ring that initialization settles (its passes before and while iterating) but whose step of 0.1 s moves the
    outputs by ~ c h = 0.3, so that 2 passes leave ~ 0.3 |k_a k_b| = 0.04 > the tolerance 0.01: the run fails in
    its first step, not in initialization, and both loops keep row 0."""
    f = write_scenario(tmp_path / "coarse.toml", experiment=dict(stop_time=0.5, step=0.1),
                       instances={n: (gain, p) for n, p in SLOPES.items()}, connections=RING, record=["a.y", "b.y"],
                       name="coarse")
    f.write_text(f.read_text() + "[experiment.iterate]\ntolerance = 0.01\nmax_iterations = 2\n")
    with pytest.raises(api.SimulationError, match="did not converge at t = 0 s within max_iterations = 2") as info:
        run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)
    assert "(in initialization)" not in str(info.value)
    assert info.value.partial is not None and len(info.value.partial.time) == 1


def test_iterating_needs_fmus_that_restore_their_state(tmp_path, probe):
    f = write_scenario(tmp_path / "stateless.toml", experiment=dict(stop_time=0.02, step=0.01),
                       instances={"p": (probe, {}), "q": (probe, {})},
                       connections=[("p.y_real", "q.u_real"), ("q.y_real", "p.u_real")])
    f.write_text(f.read_text() + "[experiment.iterate]\ntolerance = 1e-9\n")
    with pytest.raises(api.ScenarioError, match="experiment.iterate: instance 'p' .*canGetAndSetFMUstate"):
        load_scenario(f)


@pytest.mark.parametrize("body, key", [("tolerance = -1.0", "experiment.iterate.tolerance"),
                                       ("tolerance = 1e-9\nmax_iterations = 0", "experiment.iterate.max_iterations"),
                                       ("max_iterations = 3", "experiment.iterate.tolerance"),
                                       ("tolerance = 1e-9\ntol = 1", "experiment.iterate.tol")])
def test_bad_iterate_settings_name_the_key(tmp_path, gain, body, key):
    with pytest.raises(api.ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(iterated_ring(tmp_path, gain, iterate=body))


def test_iterating_changes_nothing_without_an_algebraic_loop():
    """Only the outputs closing algebraic loops are iterated: the paper's controller-plant loop (no feed-through)
    keeps its one-step coupling, so the run is the one without [experiment.iterate], bit for bit."""
    data = tomllib.loads((shipped_scenarios() / "paper_sine.toml").read_text())
    data["experiment"]["stop_time"] = 0.2
    plain = api.from_dict(data, base_dir=shipped_scenarios()).run(engine="python", log=lambda _m: None)
    data["experiment"]["iterate"] = {"tolerance": 1e-10}
    iterated = api.from_dict(data, base_dir=shipped_scenarios()).run(engine="python", log=lambda _m: None)
    assert all(np.array_equal(plain[n], iterated[n]) for n in plain.names)
