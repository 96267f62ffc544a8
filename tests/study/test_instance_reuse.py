"""Sweep workers reset their FMU instances between combinations (fmi2Reset / fmi3Reset) instead of
instantiating afresh: every result equals the fresh-instance run bit for bit, for every shipped sweep and a
seeds sweep, with both engines, serially and on the pool; a reset instance ends a run in the same FMU state,
byte for byte, as a new one; failed combinations and failing resets give fresh instances."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.fmi import fmus
from vsj_cosim.fmi.instance_cache import InstanceCache
from vsj_cosim.master.run import run_scenario
from vsj_cosim.resources import shipped_scenarios
from vsj_cosim.study import sweep
from vsj_cosim.study.sweep import run_combination, run_sweep
from vsj_cosim.study.sweep_dask import seed_combinations
from vsj_cosim.system.scenario import load_scenario

SINE = shipped_scenarios() / "paper_sine.toml"
# Parameters away from the defaults and from paper_sine's, reaching internal state (the controller's delay line,
# the gear's backlash, the sensors' quantization, the random generator), some of them not set by paper_sine.
OTHER = ["plant.tau_L=1.2", "plant.load.J=0.08", "plant.adjGear.backlash=0.002", "plant.clamp.f=0.2",
         "controller.delaySamples=3", "controller.slewRate=5.0", "controller.psiSensor.counts=4096",
         "controller.pid.Kp=1.48", "dist.seed=11", "dist.variance=1e-4", "kref.amplitude=800.0"]


def shipped_sweeps() -> list[Path]:
    return sorted(p for p in shipped_scenarios().rglob("*.toml") if re.search(r"^\[sweep", p.read_text(), re.M))


def fresh(combos):
    """The same combinations with experiment.reuse_instances = false."""
    return [(label, sc.with_options(reuse_instances=False)) for label, sc in combos]


def assert_same_result(a, b, what: str = "") -> None:
    assert (a.status, a.error, a.steps, a.warnings, a.order) == (b.status, b.error, b.steps, b.warnings, b.order), what
    assert np.array_equal(a.time, b.time), what
    assert list(a.values) == list(b.values), what
    for key in a.values:
        assert a.values[key].dtype == b.values[key].dtype, f"{what} {key}"
        assert np.array_equal(a.values[key], b.values[key]), f"{what} {key}"


def assert_same(out_a, out_b) -> None:
    assert [o[0] for o in out_a] == [o[0] for o in out_b]
    for (label, a, err_a), (_l, b, err_b) in zip(out_a, out_b):
        assert err_a == err_b, label
        assert (a is None) == (b is None), label
        if a is not None:
            assert_same_result(a, b, label)


class CountingCache(InstanceCache):
    made: list["CountingCache"] = []

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        CountingCache.made.append(self)


@pytest.fixture
def counted(monkeypatch):
    """The serial sweep's instance cache, to see how many instances it handed out again."""
    CountingCache.made = []
    monkeypatch.setattr(sweep, "InstanceCache", CountingCache)
    return CountingCache.made


def at_fmi3(path: Path, tmp_path: Path) -> Path:
    """The scenario with `fmi_version = 3` on every instance of our FMUs."""
    lines = []
    for line in path.read_text().splitlines():
        lines.append(line)
        if re.match(r'fmu = "VSJ\w+"', line):
            lines.append("fmi_version = 3")
    out = tmp_path / path.name
    out.write_text("\n".join(lines) + "\n")
    return out


@pytest.fixture(scope="module")
def fmi3_built() -> None:
    fmus.build(fmi_version=3, log=lambda _m: None)


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("name", [p.stem for p in shipped_sweeps()] + ["paper_sine seeds"])
def test_every_shipped_sweep_equals_its_fresh_instance_run(counted, name, engine):
    if name == "paper_sine seeds":
        combos = seed_combinations(load_scenario(SINE), [1, 2, 3, 4])
    else:
        combos = load_scenario(next(p for p in shipped_sweeps() if p.stem == name)).combinations()
    assert len(combos) > 1
    reused = run_sweep(combos, jobs=1, engine=engine)
    n_instances = len(combos[0][1].system.instances)
    assert counted[-1].taken == (len(combos) - 1) * n_instances  # every later combination reset all its instances
    assert len(counted[-1]) == 0  # and freed them at the end of the sweep
    new = run_sweep(fresh(combos), jobs=1, engine=engine)
    assert counted[-1].taken == 0
    assert all(r.status == "complete" for _l, r, _e in reused)
    assert_same(reused, new)
    first = reused[0][1].values
    assert any(not np.array_equal(r.values[k], first[k]) for _l, r, _e in reused[1:] for k in first)  # a real sweep


def worker_taken(index, label, scenario, result, error):
    """finish in the pool's workers: the result, and how many instances this worker had reset so far."""
    return result, sweep.WORKER_INSTANCES.taken


def test_pool_workers_reset_their_instances_and_give_the_fresh_results():
    combos = seed_combinations(load_scenario(SINE, ["experiment.stop_time=0.5"]), range(1, 7))
    pooled = run_sweep(combos, jobs=2, finish=worker_taken)
    assert max(taken for _l, (_r, taken), _e in pooled) > 0  # six combinations on two workers: some reused
    new = run_sweep(fresh(combos), jobs=1)
    assert_same([(label, r, e) for label, (r, _t), e in pooled], new)


@pytest.mark.parametrize("fmi", [2, 3])
def test_b_after_a_on_reset_instances_equals_b_alone(fmi3_built, tmp_path, fmi):
    """The reset restores every start value: combination B on the instances that ran A (other parameters, some
    B does not set) ends in the same FMU state, byte for byte (the serialized state: every variable and the
    models' internal state), with the same record as B on new instances."""
    path = SINE if fmi == 2 else at_fmi3(SINE, tmp_path)
    a, b = load_scenario(path, OTHER), load_scenario(path)
    assert {i.fmu.parent.name for i in b.system.instances.values()} == {f"fmi{fmi}"}
    cache = InstanceCache()
    res_a = run_scenario(a, log=lambda _m: None, instances=cache)
    slaves_a = {k.key[0]: k.slave for k in cache._idle.values()}
    assert len(slaves_a) == 4 and cache.taken == 0
    res_b = run_scenario(b, log=lambda _m: None, instances=cache)
    assert cache.taken == 4 and {k.key[0]: k.slave for k in cache._idle.values()} == slaves_a  # the same instances
    alone = InstanceCache()
    ref_b = run_scenario(b, log=lambda _m: None, instances=alone)
    assert alone.taken == 0
    assert_same_result(res_b, ref_b)
    assert not np.array_equal(res_a.values["plant.K"], res_b.values["plant.K"])  # A really was another run
    states = {name: serialized(kept) for name, kept in ((k.key[0], k) for k in cache._idle.values())}
    states_ref = {name: serialized(kept) for name, kept in ((k.key[0], k) for k in alone._idle.values())}
    assert states == states_ref
    cache.clear()
    alone.clear()


def serialized(kept) -> bytes:
    slave = kept.slave
    if kept.version == 2:
        state = slave.getFMUstate()
        data = bytes(slave.serializeFMUstate(state))
        slave.freeFMUstate(state)
    else:
        state = slave.getFMUState()
        data = bytes(slave.serializeFMUState(state))
        slave.freeFMUState(state)
    return data


def test_failed_combinations_are_followed_by_their_fresh_results(counted, tmp_path, probe):
    """Combinations whose FMU rejects its parameters in initialization or when they are set, or fails while
    stepping (the plant's own check, Probe's fmi2Error at 0.1 s): the instances of a failed run are freed, and
    each later combination equals its run on new instances."""
    base = load_scenario(write_scenario(
        tmp_path / "mixed.toml", experiment=dict(stop_time=0.3, step=1e-3),
        instances={"kref": ("VSJSignal", {"mode": "sine", "offset": 2000.0, "amplitude": 1000.0}),
                   "dist": ("VSJSignal", {"mode": "random", "variance": 2.5e-5, "bandwidth": 10.0}),
                   "plant": ("VSJPlant", {"tau_M": 0.64, "tau_L": 2.0}),
                   "p": (probe, {})},
        connections=[("dist.y", "plant.tau_R_dist"), ("kref.y", "p.u_real")],
        record=["kref.y", "dist.y", "plant.psi", "plant.theta_R", "p.y_real", "p.ramp"]))
    combos = seed_combinations(base, [1, 2, 3, 4, 5, 6, 7])
    combos[1][1].system.instances["dist"].parameters["bandwidth"] = 50.0  # bandwidth * Ts > 0.01: refused in init
    combos[3][1].system.instances["plant"].parameters["tau_L"] = 1e9  # the plant's own error in its first step (|psi|)
    combos[4][1].system.instances["p"].parameters["fail_time"] = 0.1  # fmi2DoStep returns fmi2Error at 0.1 s
    combos[5][1].system.instances["plant"].parameters["reducer.eta"] = 1.5  # above its max: fmi2SetReal refuses it
    reused = run_sweep(combos, jobs=1)
    errors = [e for _l, _r, e in reused]
    assert errors[0] == errors[2] == errors[6] == ""
    assert "bandwidth" in errors[1] and "psi" in errors[3] and "fmi2DoStep" in errors[4]
    assert "fmi2SetReal" in errors[5] and "reducer.eta" in errors[5]
    assert reused[4][1].status == "error" and len(reused[4][1].time) > 1
    assert counted[-1].taken > 0
    assert_same(reused, run_sweep(fresh(combos), jobs=1))


def test_an_instance_whose_reset_fails_is_instantiated_afresh(tmp_path, probe):
    """Probe's fmi2Reset returns fmi2Error: the kept instance is freed and a new one runs the next combination."""
    sc = load_scenario(write_scenario(tmp_path / "p.toml", experiment=dict(stop_time=0.5, step=0.1),
                                      instances={"p": (probe, {"u_real": 2.5})}, record=["p.y_real", "p.ramp"]))
    cache = InstanceCache()
    first, _e = run_combination(sc, instances=cache)
    kept = next(iter(cache._idle.values()))
    second, _e = run_combination(sc, instances=cache)
    assert cache.taken == 1 and next(iter(cache._idle.values())).slave is not kept.slave
    assert_same_result(first, second)
    assert second.values["p.y_real"][-1] == 2.5
    cache.clear()


def test_fmi1_instances_are_never_kept(tmp_path):
    from fmus_src.testfmus import build_test_fmu  # noqa: PLC0415

    lag = build_test_fmu("Lag1", tmp_path / "lag1")
    sc = load_scenario(write_scenario(tmp_path / "l.toml", experiment=dict(stop_time=0.5, step=0.1),
                                      instances={"lag": (lag, {})}))
    cache = InstanceCache()
    run_combination(sc, instances=cache)
    assert len(cache) == 0


def test_reuse_can_be_switched_off(tmp_path):
    sc = load_scenario(SINE, ["experiment.stop_time=0.05", "experiment.reuse_instances=false"])
    assert sc.options.reuse_instances is False
    cache = InstanceCache()
    run_combination(sc, instances=cache)
    run_combination(sc, instances=cache)
    assert cache.taken == 0 and len(cache) == 0
    assert load_scenario(SINE).options.reuse_instances is True


def test_the_cache_frees_the_oldest_beyond_its_limit():
    freed = []
    cache = InstanceCache(limit=2, free=freed.append)
    from vsj_cosim.fmi.instance_cache import Kept  # noqa: PLC0415

    items = [Kept(("i", "f", str(n)), slave=None, version=2) for n in range(3)]
    for item in items:
        cache.keep(item)
    assert freed == [items[0]] and len(cache) == 2
    assert cache.take(("i", "f", "0")) is None and cache.take(("i", "f", "2")) is items[2]
    cache.clear()
    assert freed == [items[0], items[1]] and len(cache) == 0


def test_a_third_party_fmu_is_reset_too(counted, tmp_path, lag_fmu):
    """pythonfmu's Lag (another tool's fmi2Reset), driven by our signal: a sweep over its time constant, whose
    first combination sets a parameter the others leave at its default, equals the fresh-instance sweep."""
    sc = load_scenario(write_scenario(tmp_path / "lag.toml", record=["lag.y", "src.y"],
                                      experiment=dict(stop_time=0.5, step=0.005),
                                      instances={"src": ("VSJSignal", {"mode": "sine", "amplitude": 2.0}),
                                                 "lag": (lag_fmu, {})},
                                      connections=[("src.y", "lag.u")]))
    sc = sc.with_study(sweep={"lag.tau": [0.05, 0.5, 0.1]})
    combos = sc.combinations()
    combos[0][1].system.instances["src"].parameters["frequency"] = 3.0
    reused = run_sweep(combos, jobs=1)
    assert counted[-1].taken == 4
    assert_same(reused, run_sweep(fresh(combos), jobs=1))
    assert reused[1][1].values["lag.y"][-1] != reused[2][1].values["lag.y"][-1]


def test_a_reset_that_keeps_its_inputs_does_not_leak_them_into_the_next_scenario(tmp_path, keeper_fmu):
    """pythonfmu's Keeper keeps, through fmi2Reset, the inputs the previous run set (issue 25: scenario X's inputs
    reached scenario Y in the same worker). Y, which sets none of them, on the instance that ran X, must see the
    declared start values (u 0.25, n 3, b false: Keeper's y = u, m = n, c = b are exact copies, so the check is
    equality, from the first step on: row 0 holds the outputs' own start 0), as on a new instance."""
    def scenario(name: str, params: dict):
        return load_scenario(write_scenario(tmp_path / f"{name}.toml", experiment=dict(stop_time=0.05, step=0.01),
                                            instances={"k": (keeper_fmu, params)}, record=["k.y", "k.m", "k.c"]))
    x = scenario("x", {"u": 2.0, "n": 7, "b": True})
    y = scenario("y", {})
    cache = InstanceCache()
    res_x, err_x = run_combination(x, instances=cache)
    res_y, err_y = run_combination(y, instances=cache)
    assert err_x == err_y == "" and cache.taken == 1  # Y really ran on the reset instance of X
    vx, vy = ({k: v[1:] for k, v in r.values.items()} for r in (res_x, res_y))
    assert np.all(vx["k.y"] == 2.0) and np.all(vx["k.m"] == 7) and np.all(vx["k.c"])
    assert np.all(vy["k.y"] == 0.25) and np.all(vy["k.m"] == 3) and not np.any(vy["k.c"])
    cache.clear()
