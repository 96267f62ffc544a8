"""The algorithm seam (issue 20, items 2 and 6): the algorithms' operations, both backends executing the one plan
(bit for bit on every shipped scenario), multi-rate stepping and the adaptive communication step, checked on a
two-mass oscillator split into Mass and Spring FMUs (tests/fmus_src) against its exact solution."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from scipy.linalg import expm

from fmus_src.testfmus import build_test_fmu, probe  # noqa: F401 - fixture
from scenario_files import write_scenario
from vsj_cosim import api
from vsj_cosim.cli import main
from vsj_cosim.master.algorithms import algorithm, names
from vsj_cosim.master.ops import FETCH, PUSH, STEP
from vsj_cosim.master.run import run_scenario
from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.system.scenario import ALGORITHMS, load_scenario

M1, M2, K, D, X0 = 1.0, 2.0, 400.0, 10.0, 0.1
COUPLING = [("m1.x", "c.x1"), ("m1.v", "c.v1"), ("m2.x", "c.x2"), ("m2.v", "c.v2"), ("c.f1", "m1.F"),
            ("c.f2", "m2.F")]


@pytest.fixture(scope="module")
def pieces(tmp_path_factory):
    folder = tmp_path_factory.mktemp("oscillator")
    return build_test_fmu("Mass", folder), build_test_fmu("Spring", folder)


def oscillator(tmp_path, pieces, step, stop=2.0, extra="", algorithm="gauss-seidel", ratio2=None, name="osc"):
    mass, spring = pieces
    m2 = {"m": M2}
    f = write_scenario(tmp_path / f"{name}.toml", experiment=dict(stop_time=stop, step=step, algorithm=algorithm),
                       instances={"m1": (mass, {"m": M1, "x0": X0}), "m2": (mass, m2), "c": (spring, {"k": K, "d": D})},
                       connections=COUPLING, record=["m1.x", "m2.x", "m1.v", "m2.v", "c.f2"], name=name)
    text = f.read_text()
    if ratio2 is not None:
        text = text.replace("[instances.m2]\n", f"[instances.m2]\nstep_ratio = {ratio2}\n")
    f.write_text(text + extra)
    return f


def exact(t: np.ndarray) -> np.ndarray:
    """The oscillator's solution, (x1, v1, x2, v2) at t: z' = A z from x1 = X0, by the matrix exponential."""
    a = np.array([[0, 1, 0, 0], [-K / M1, -D / M1, K / M1, D / M1], [0, 0, 0, 1], [K / M2, D / M2, -K / M2, -D / M2]])
    z0 = np.array([X0, 0.0, 0.0, 0.0])
    return np.array([expm(a * ti) @ z0 for ti in t])


def position_error(res, every: int = 1) -> float:
    z = exact(res.time[::every])
    return max(np.max(np.abs(res.values["m1.x"][::every] - z[:, 0])),
               np.max(np.abs(res.values["m2.x"][::every] - z[:, 2])))


# ---- the registry and the operations


def test_the_registry_has_one_algorithm_per_file_and_the_scenario_check_knows_them():
    assert names() == ("gauss-seidel", "jacobi")
    assert set(names()) == set(ALGORITHMS)  # system/ cannot import master/: the two lists are kept equal here
    with pytest.raises(ValueError, match="'newton' must be one of gauss-seidel, jacobi"):
        algorithm("newton")


@pytest.mark.parametrize("name", ["gauss-seidel", "jacobi"])
def test_every_position_is_pushed_stepped_and_fetched_once_a_step_in_that_order(name):
    ops = algorithm(name).operations([1, 1, 1])
    for position in range(3):
        mine = [op.code for op in ops if op.position == position]
        assert mine == [PUSH, STEP, FETCH]
    if name == "jacobi":  # all pushes before any step, all steps before any fetch
        assert [op.code for op in ops] == [PUSH] * 3 + [STEP] * 3 + [FETCH] * 3


def test_a_step_ratio_pushes_and_steps_first_and_fetches_last_in_its_macro_step():
    ops = algorithm("gauss-seidel").operations([1, 4])
    slow = {op.code: (op.every, op.phase) for op in ops if op.position == 1}
    assert slow == {PUSH: (4, 0), STEP: (4, 0), FETCH: (4, 3)}
    assert all((op.every, op.phase) == (1, 0) for op in ops if op.position == 0)


# ---- both backends execute the one plan


def shipped_files():
    root = shipped_scenarios()
    return sorted(root.glob("*.toml")) + sorted((root / "robustness").glob("*.toml"))


@pytest.mark.parametrize("path", shipped_files(), ids=lambda p: p.stem)
def test_both_backends_record_every_shipped_scenario_bit_for_bit(path):
    """The compiled and the Python loop execute the same plan: the same values, to the last bit, both algorithms
    (bench/scenario_bytes.py compares the written CSV files of old and new code the same way)."""
    data = tomllib.loads(path.read_text())
    data["experiment"]["stop_time"] = data["experiment"].get("start_time", 0.0) + 0.05
    data.pop("metrics", None)  # a metric's time may lie after the shortened run
    data.pop("sweep", None)
    for name in names():
        data["experiment"]["algorithm"] = name
        sim = api.from_dict(data, base_dir=path.parent)
        runs = [sim.run(engine=engine, log=lambda _m: None) for engine in ("c", "python")]
        assert runs[0].steps == runs[1].steps > 0
        for ref in runs[0].values:
            a, b = (np.ascontiguousarray(r.values[ref]) for r in runs)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), f"{path.stem} {name} {ref}"


# ---- multi-rate


@pytest.mark.parametrize("n", [4, 100])  # 100: past the Python loop's prepared cycle (64 base steps)
@pytest.mark.parametrize("algorithm_name", ["gauss-seidel", "jacobi"])
def test_a_slow_instance_steps_every_n_steps_and_its_outputs_hold_in_between(tmp_path, pieces, algorithm_name, n):
    f = oscillator(tmp_path, pieces, 1e-3, stop=0.2, algorithm=algorithm_name, ratio2=n)
    runs = [run_scenario(load_scenario(f), engine=e, log=lambda _m: None) for e in ("c", "python")]
    for ref in runs[0].values:
        assert runs[0].values[ref].tobytes() == runs[1].values[ref].tobytes(), ref
    res = runs[0]
    x2, v2 = res.values["m2.x"], res.values["m2.v"]
    rows = len(x2)
    for k in range(0, rows - 1, n):
        # held: the rows inside m2's macro step [t_k, t_k+n] show its output of t_k
        assert np.all(x2[k + 1:k + n] == x2[k]) and np.all(v2[k + 1:k + n] == v2[k])
    if algorithm_name == "jacobi":
        # m2 steps n * h on the force of row k (Jacobi: the step's start), integrated exactly as the FMU does
        # (x += v H + 0.5 a H H, a = F / m: the same IEEE operations, C99 without contraction)
        h = n * 1e-3
        f2 = res.values["c.f2"]
        for k in range(0, rows - 1, n):
            a = f2[k] / M2
            assert x2[k + n] == x2[k] + (v2[k] * h + 0.5 * a * h * h)
            assert v2[k + n] == v2[k] + a * h
    # the fast pieces step every base step: m1's position changes at every row
    assert np.all(np.diff(res.values["m1.x"][:20]) != 0)


def test_a_step_ratio_that_does_not_divide_the_run_is_refused(tmp_path, pieces):
    with pytest.raises(api.ScenarioError, match=r"instances\.m2\.step_ratio: 3 does not divide the run's 200 steps"):
        load_scenario(oscillator(tmp_path, pieces, 1e-3, stop=0.2, ratio2=3))


@pytest.mark.parametrize("value", ["0", "1.5", "true"])
def test_a_bad_step_ratio_names_the_key(tmp_path, pieces, value):
    f = oscillator(tmp_path, pieces, 1e-3, stop=0.2)
    f.write_text(f.read_text().replace("[instances.m2]\n", f"[instances.m2]\nstep_ratio = {value}\n"))
    with pytest.raises(api.ScenarioError, match=r"instances\.m2\.step_ratio"):
        load_scenario(f)


# ---- the adaptive communication step


def adaptive(tmp_path, pieces, tolerance, name="adaptive", **keys):
    extra = f"[experiment.adaptive]\ntolerance = {tolerance}\n" + "".join(f"{k} = {v}\n" for k, v in keys.items())
    return oscillator(tmp_path, pieces, 1e-2, extra=extra, name=name)


def test_the_adaptive_step_beats_fixed_1_ms_steps_and_estimates_its_error(tmp_path, pieces):
    """Issue 20's figures on the oscillator: the adaptive run (rows every 10 ms) is at least as accurate as fixed
    1 ms steps at no more than 3x their doStep calls, and its error estimate is within 1/3 .. 30x of its true
    error (the exact solution). The tolerance is a local one per step; 1e-4 relative to max(1, |x|) lets steps
    grow to the 10 ms rows as the oscillation decays (damping ratio ~0.3), where fixed steps keep paying."""
    fixed = run_scenario(load_scenario(oscillator(tmp_path, pieces, 1e-3, name="fixed")), log=lambda _m: None)
    fixed_error = position_error(fixed, every=10)
    fixed_do_steps = 3 * fixed.steps
    sc = load_scenario(adaptive(tmp_path, pieces, 1e-4))
    res, py = (run_scenario(sc, engine=e, log=lambda _m: None) for e in ("c", "python"))
    assert res.engine == "c" and py.engine == "python"
    # both loops take the same steps (the same arithmetic in C and in Python): the same rows and counts
    assert res.adaptive == py.adaptive
    for ref in res.values:
        assert res.values[ref].tobytes() == py.values[ref].tobytes(), ref
    stats = res.adaptive
    true_error = position_error(res)
    assert true_error <= fixed_error
    assert stats["do_steps"] <= 3 * fixed_do_steps
    assert stats["do_steps"] == 3 * 3 * (stats["accepted"] + stats["rejected"])  # 3 instances, 3 doSteps a try
    assert true_error / 3 <= stats["error_estimate"] <= 30 * true_error
    assert stats["largest_step"] <= 1e-2 * (1 + 1e-12) and stats["smallest_step"] > 0
    # the rows stay on the experiment's grid
    assert np.array_equal(res.time, 0.0 + np.arange(201) * 1e-2)


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_the_adaptive_step_with_jacobi_in_both_loops(tmp_path, pieces):
    """Jacobi through the same seam: both loops take the same adaptive steps, more accurate than fixed 1 ms
    Jacobi steps."""
    extra = "[experiment.adaptive]\ntolerance = 1e-4\n"
    f = oscillator(tmp_path, pieces, 1e-2, extra=extra, algorithm="jacobi", name="jacobi_adaptive")
    res, py = (run_scenario(load_scenario(f), engine=e, log=lambda _m: None) for e in ("c", "python"))
    assert res.adaptive == py.adaptive and res.values["m1.x"].tobytes() == py.values["m1.x"].tobytes()
    fixed = run_scenario(load_scenario(oscillator(tmp_path, pieces, 1e-3, algorithm="jacobi", name="jacobi_fixed")),
                         log=lambda _m: None)
    assert position_error(res) <= position_error(fixed, every=10)


def test_a_tighter_tolerance_is_more_accurate(tmp_path, pieces):
    loose = run_scenario(load_scenario(adaptive(tmp_path, pieces, 1e-4, "loose")), log=lambda _m: None)
    tight = run_scenario(load_scenario(adaptive(tmp_path, pieces, 1e-6, "tight")), log=lambda _m: None)
    assert position_error(tight) < position_error(loose) / 3
    assert tight.adaptive["do_steps"] > loose.adaptive["do_steps"]


def test_metrics_json_reports_the_adaptive_run(tmp_path, pieces, capsys):
    f = adaptive(tmp_path, pieces, 1e-4, "cli")
    assert main(["run", str(f), "--no-plot", "-q", "--stop-time", "0.2", "--out", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert set(data["adaptive"]) >= {"accepted", "rejected", "do_steps", "error_estimate"}
    assert data["adaptive"]["accepted"] >= 20  # at least one step per 10 ms row
    resolved = tmp_path / "out" / "scenario.resolved.toml"  # the scenario as run keeps its adaptive settings
    assert load_scenario(resolved).experiment.adaptive == load_scenario(f).experiment.adaptive


def test_the_resolved_scenario_keeps_the_step_ratio(tmp_path, pieces):
    f = oscillator(tmp_path, pieces, 1e-3, stop=0.2, ratio2=4)
    assert main(["run", str(f), "--no-plot", "-q", "--out", str(tmp_path / "out")]) == 0
    resolved = load_scenario(tmp_path / "out" / "scenario.resolved.toml")
    instances = resolved.system.instances
    assert instances["m2"].step_ratio == 4 and instances["m1"].step_ratio == 1


@pytest.mark.parametrize("keys, match", [
    ({"max_step": 0.02}, r"experiment\.adaptive\.max_step: .*longer than experiment\.step"),
    ({"min_step": -1.0}, r"experiment\.adaptive\.min_step: expected a positive"),
    ({"min_step": 0.005, "max_step": 0.001}, r"experiment\.adaptive\.min_step: .*longer than max_step"),
])
def test_bad_adaptive_settings_name_the_key(tmp_path, pieces, keys, match):
    with pytest.raises(api.ScenarioError, match=match):
        load_scenario(adaptive(tmp_path, pieces, 1e-4, **keys))


def test_adaptive_needs_fmus_that_restore_their_state(tmp_path, probe):
    f = write_scenario(tmp_path / "stateless.toml", experiment=dict(stop_time=0.02, step=0.01),
                       instances={"p": (probe, {}), "q": (probe, {})}, connections=[("p.y_real", "q.u_real")])
    f.write_text(f.read_text() + "[experiment.adaptive]\ntolerance = 1e-6\n")
    with pytest.raises(api.ScenarioError, match="experiment.adaptive: instance 'p' .*canGetAndSetFMUstate"):
        load_scenario(f)


def test_adaptive_and_a_step_ratio_are_not_combined(tmp_path, pieces):
    f = oscillator(tmp_path, pieces, 1e-2, stop=0.2, ratio2=2, extra="[experiment.adaptive]\ntolerance = 1e-4\n")
    with pytest.raises(api.ScenarioError, match="experiment.adaptive: .*step_ratio cannot be combined"):
        load_scenario(f)
