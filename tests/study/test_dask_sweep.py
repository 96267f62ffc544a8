"""Sweeps and Monte Carlo seed runs on a Dask LocalCluster give exactly the local results."""
from __future__ import annotations

import numpy as np
import pytest

import distributed  # the [test] extra installs it (through [dask])

from conftest import ROOT
from vsj_cosim.study.sweep import run_sweep
from vsj_cosim.study.sweep_dask import run_sweep_anywhere, run_sweep_dask, seed_combinations
from vsj_cosim.system.scenario import load_scenario

SINE = ROOT / "scenarios" / "paper_sine.toml"


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as lc:
        yield lc


@pytest.fixture(scope="module")
def short_sine():
    return load_scenario(SINE, ["experiment.stop_time=0.3"])


def assert_same(local, remote) -> None:
    assert [o[0] for o in local] == [o[0] for o in remote]
    for (label, a, err_a), (_l, b, err_b) in zip(local, remote):
        assert err_a == err_b, label
        if a is None:
            assert b is None
            continue
        assert np.array_equal(a.time, b.time)
        assert a.values.keys() == b.values.keys()
        for key in a.values:
            assert np.array_equal(a.values[key], b.values[key]), f"{label}: {key}"
            assert a.values[key].dtype == b.values[key].dtype


def test_monte_carlo_seeds_on_dask_equal_the_serial_run(cluster, short_sine):
    combos = seed_combinations(short_sine, [1, 2, 3])
    local = run_sweep(combos, jobs=1)
    remote = run_sweep_dask(combos, cluster.scheduler_address)
    assert_same(local, remote)
    # The seeds matter: otherwise this test could not tell a sweep from three copies of one run.
    dist = [r.values["dist.y"] for _l, r, _e in local]
    assert not np.array_equal(dist[0], dist[1]) and not np.array_equal(dist[1], dist[2])


def test_shipped_fmus_and_failing_combinations(cluster, short_sine):
    """ship_fmus sends the FMU bytes instead of relying on shared paths; a combination whose FMU
    rejects its parameters reports the same error whichever way it ran."""
    combos = seed_combinations(short_sine, [4])
    bad = seed_combinations(short_sine, [5])[0][1]
    bad.instances["dist"].parameters["bandwidth"] = 50.0  # bandwidth * Ts > 0.01: the signal FMU refuses
    combos.append(("bad_bandwidth", bad))
    local = run_sweep(combos, jobs=1)
    with distributed.Client(cluster) as client:
        remote = run_sweep_dask(combos, client, ship_fmus=True)
    assert_same(local, remote)
    assert local[0][2] == "" and "bandwidth" in local[1][2]


def test_sweep_from_the_scenario_file_and_the_local_default(cluster, short_sine):
    sc = load_scenario(SINE, ["experiment.stop_time=0.1"])
    sc.sweep = {"controller.pid.Kp": [1.0, 1.48]}
    combos = sc.combinations()
    assert len(combos) == 2
    assert_same(run_sweep_anywhere(combos, jobs=1), run_sweep_anywhere(combos, scheduler=cluster.scheduler_address))


def test_seed_parameter_is_checked(short_sine):
    with pytest.raises(ValueError, match="no instance 'noise'"):
        seed_combinations(short_sine, [1], parameter="noise.seed")
    with pytest.raises(ValueError, match="no Integer parameter 'mean'"):
        seed_combinations(short_sine, [1], parameter="dist.mean")


def test_empty_scheduler_address_is_an_error(short_sine):
    with pytest.raises(ValueError, match="scheduler address is empty"):
        run_sweep_dask(seed_combinations(short_sine, [1]), "  ")


def test_engines_agree_on_dask_and_locally(cluster, short_sine):
    """The engine travels with each task: the compiled loop on the workers gives the Python loop's results."""
    combos = seed_combinations(short_sine, [8, 9])
    python_local = run_sweep(combos, jobs=1, engine="python")
    compiled_remote = run_sweep_dask(combos, cluster.scheduler_address, engine="c")
    assert_same(python_local, compiled_remote)
    assert [r.engine for _l, r, _e in python_local] == ["python", "python"]
    assert [r.engine for _l, r, _e in compiled_remote] == ["c", "c"]
