"""Sweeps and Monte Carlo seed runs on a Dask LocalCluster give exactly the local results."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import distributed  # the [test] extra installs it (through [dask])

from conftest import ROOT
from sweep_checks import check_interrupted_sweep
from vsj_cosim.study.sweep import SweepInterrupted, run_sweep
from vsj_cosim.study.sweep_dask import run_sweep_anywhere, run_sweep_dask, seed_combinations
from fmus_src.testfmus import probe  # noqa: F401 - a fixture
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
    bad.system.instances["dist"].parameters["bandwidth"] = 50.0  # bandwidth * Ts > 0.01: the signal FMU refuses
    combos.append(("bad_bandwidth", bad))
    local = run_sweep(combos, jobs=1)
    with distributed.Client(cluster) as client:
        remote = run_sweep_dask(combos, client, ship_fmus=True)
    assert_same(local, remote)
    assert local[0][2] == "" and "bandwidth" in local[1][2]


def test_sweep_from_the_scenario_file_and_the_local_default(cluster, short_sine):
    sc = load_scenario(SINE, ["experiment.stop_time=0.1"])
    sc = sc.with_study(sweep={"controller.pid.Kp": [1.0, 1.48]})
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


def _worker_taken() -> int:
    from vsj_cosim.study.sweep import WORKER_INSTANCES  # noqa: PLC0415 - on the worker

    return WORKER_INSTANCES.taken


def test_dask_workers_reset_their_instances_and_give_the_fresh_results(cluster, short_sine):
    combos = seed_combinations(short_sine, [21, 22, 23, 24, 25])
    with distributed.Client(cluster) as client:
        before = sum(client.run(_worker_taken).values())
        remote = run_sweep_dask(combos, client)
        after = sum(client.run(_worker_taken).values())
    assert after > before  # five combinations on two workers: some ran on reset instances
    fresh = [(label, sc.with_options(reuse_instances=False)) for label, sc in combos]
    assert_same(run_sweep(fresh, jobs=1), remote)


def test_finish_is_called_here_as_each_result_arrives(cluster, short_sine):
    combos = seed_combinations(short_sine, [31, 32])
    seen = []

    def finish(index, label, scenario, result, error):
        seen.append(index)
        return float(result.values["dist.y"][-1]), scenario is combos[index][1]

    out = run_sweep_dask(combos, cluster.scheduler_address, finish=finish)
    local = run_sweep(combos, jobs=1)
    assert sorted(seen) == [0, 1]
    assert [o[1] for o in out] == [(float(r.values["dist.y"][-1]), True) for _l, r, _e in local]


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt here, even where the test runner was started with it ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_cancels_the_dask_tasks_and_keeps_what_finished(cluster, short_sine, sigint_raises):
    """The last tests on this cluster: its workers go on with a cancelled 2 s combination for a while."""
    fast = seed_combinations(short_sine, [41])
    slow = seed_combinations(load_scenario(SINE, ["experiment.stop_time=2.0"]), [42, 43, 44, 45])
    # paced: 2 s of wall time each, whatever the machine's load
    slow = [(label, sc.with_options(real_time=1.0)) for label, sc in slow]
    calls = []

    def progress(done, total, label):
        calls.append(label)
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C once the first combination is in

    t0 = time.monotonic()
    try:
        run_sweep_dask(fast + slow, cluster.scheduler_address, progress=progress)
        pytest.fail("the sweep was not interrupted")
    except SweepInterrupted as stop:
        partial = stop.partial
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped from run_sweep_dask instead of stopping the sweep")
    assert time.monotonic() - t0 < 4.0  # the four slow ones would take 4 s on two workers
    assert calls == [fast[0][0]] and partial[1:] == [None] * 4
    assert_same(run_sweep(fast, jobs=1), [partial[0]])


@pytest.mark.slow
def test_ctrl_c_in_a_dask_sweep_of_the_cli_exits_130_with_the_finished_combinations(cluster, tmp_path):
    scen = tmp_path / "slow.toml"
    scen.write_text('name = "slow"\n[experiment]\nstop_time = 1.5\nstep = 0.001\n[instances.plant]\nfmu = "VSJPlant"\n'
                    'parameters = { tau_M = 0.64, theta_R_start = 3.0 }\n[sweep.parameters]\n'
                    '"plant.tau_L" = [0.5, 0.6, 0.7, 0.8]\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", str(scen), "--out", str(out), "--no-plot",
                             "-q", "--scheduler", cluster.scheduler_address, "--real-time"],
                            env=dict(os.environ, PYTHONPATH=str(ROOT)), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not list(tmp_path.glob(".out.tmp-*/*/scenario.resolved.toml")):  # the first combination written here
        assert time.monotonic() - t0 < 60 and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    combinations = check_interrupted_sweep(proc, out, rows=1502)
    assert sum(c["ran"] for c in combinations) < 4, combinations


def test_shipped_fmus_are_verified_before_use(short_sine, tmp_path, monkeypatch):
    """Issue 25's probe: a file planted at the worker's cache path (predictable: the content hash) was loaded
    and its code ran. The copies live in the user's private cache (0700) and a copy there is used only when
    its SHA-256 is the shipped bytes'; a planted or damaged file is replaced. Threads of one worker writing
    the same FMU at once each use a temporary file of their own (FileNotFoundError in 2 of 4 first runs)."""
    import hashlib
    import threading

    from vsj_cosim.study import sweep_dask

    monkeypatch.setenv("VSJ_COSIM_CACHE", str(tmp_path / "cache"))
    key = str(next(iter(short_sine.system.instances.values())).fmu)
    data = Path(key).read_bytes()
    folder = tmp_path / "cache" / "dask-fmus" / hashlib.sha256(data).hexdigest()[:32]
    folder.mkdir(parents=True)
    (folder / Path(key).name).write_bytes(b"planted: not the shipped FMU")
    errors: list[BaseException] = []

    def ship() -> None:
        try:
            sc = sweep_dask._with_local_fmus(short_sine, {key: data})
            assert {i.fmu for i in sc.system.instances.values()} >= {folder / Path(key).name}
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=ship) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert (folder / Path(key).name).read_bytes() == data
    assert sorted(p.name for p in folder.iterdir()) == [Path(key).name]  # no temporary file left
    assert (tmp_path / "cache").stat().st_mode & 0o777 == 0o700


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_a_combination_that_kills_its_dask_worker_costs_only_itself(tmp_path, probe):
    """issue 25: a combination whose FMU crashes its worker (Probe's SIGSEGV at crash_time) ended the Dask sweep
    with KilledWorker's traceback and nothing kept. Now it is recorded as failed and every other combination
    finishes with its full record (11 rows), as on the local pool (test_sweep_failures). allowed-failures = 0 so
    that distributed gives up after one death (and fast): the tasks that shared the dead worker are KilledWorker
    too, and must come back from their run alone."""
    import dask

    from test_sweep_failures import crash_sweep

    sc = load_scenario(crash_sweep(tmp_path, probe, crashing=2))
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                     silence_logs=50) as lc:
        out = run_sweep_dask(sc.combinations(), lc.scheduler_address)
    errors = [err for _label, _res, err in out]
    assert "died" in errors[2] and out[2][1] is None, errors
    assert all(err == "" for i, err in enumerate(errors) if i != 2), errors
    assert all(res is not None and len(res.time) == 11 for i, (_l, res, _e) in enumerate(out) if i != 2)
