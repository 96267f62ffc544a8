"""The compiled stepper (vsj_cosim.master.fastloop) on its own, against an independent Python loop.

Oracle: a naive loop written here, one fmpy getReal/setReal per connection, following the documented
Gauss-Seidel / Jacobi semantics. The compiled loop must match it bit for bit, on two VSJPlant
instances wired in a loop. (The package's pure-Python backend, the same algorithm over the same plan,
is compared with the compiled one bit for bit in tests/master/test_master_engine.py.)"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from vsj_cosim.master.fastloop import LoopError, run_plan

STEP = 1e-3
N_STEPS = 300


@pytest.fixture(scope="module")
def plant(plant_dir):
    md = read_model_description(plant_dir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return md, plant_dir, vr


def open_pair(plant, stop_time: float = 10.0) -> list[FMU2Slave]:
    md, unzip, vr = plant
    slaves = []
    for name, tau_m in (("a", 0.64), ("b", 0.3)):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0, stopTime=stop_time)
        s.enterInitializationMode()
        s.setReal([vr["tau_M"], vr["tau_L"], vr["theta_R_start"]], [tau_m, 2.0, 2.4])
        s.exitInitializationMode()
        slaves.append(s)
    return slaves


def close(slaves) -> None:
    for s in slaves:
        s.freeInstance()


def wiring(vr):
    """a.tau_J -> b.tau_L, b.w_2 -> a.tau_R, b.psi -> a.tau_R_dist: feedback both ways, so the
    order of exchange and stepping shows in the result."""
    conns = [(0, vr["tau_J"], 1, vr["tau_L"], "Real"), (1, vr["w_2"], 0, vr["tau_R"], "Real"),
             (1, vr["psi"], 0, vr["tau_R_dist"], "Real")]
    record = [(0, vr["psi"], "Real"), (1, vr["psi"], "Real"), (0, vr["theta_R"], "Real"),
              (1, vr["psi_stop"], "Integer"), (0, vr["crank_stuck"], "Boolean"), (1, vr["tau_J"], "Real")]
    return conns, record


def naive_loop(slaves, conns, order, algorithm, n_steps, record) -> np.ndarray:
    """The semantics from the fastloop docs, one FMI call per value, no batching."""
    def read(inst, vr, typ):
        s = slaves[inst]
        if typ == "Real":
            return s.getReal([vr])[0]
        return float(s.getInteger([vr])[0] if typ in ("Integer", "Enumeration") else s.getBoolean([vr])[0])

    def row():
        return [read(i, vr, typ) for i, vr, typ in record]

    rows = [row()]
    for k in range(n_steps):
        t = 0.0 + k * STEP
        if algorithm == "gauss-seidel":
            for d in order:
                for src, svr, dst, dvr, _typ in conns:
                    if dst == d:
                        slaves[d].setReal([dvr], slaves[src].getReal([svr]))
                slaves[d].doStep(t, STEP)
        else:
            pending = [(dst, dvr, slaves[src].getReal([svr])) for src, svr, dst, dvr, _typ in conns]
            for dst, dvr, value in pending:
                slaves[dst].setReal([dvr], value)
            for d in order:
                slaves[d].doStep(t, STEP)
        rows.append(row())
    return np.array(rows)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_compiled_loop_matches_a_naive_python_loop_bit_for_bit(plant, algorithm):
    _md, _unzip, vr = plant
    conns, record = wiring(vr)
    results = {}
    for engine in ("c", "naive"):
        slaves = open_pair(plant)
        if engine == "naive":
            results[engine] = naive_loop(slaves, conns, [1, 0], algorithm, N_STEPS, record)
        else:
            res = run_plan(slaves, conns, [1, 0], algorithm=algorithm, start_time=0.0, step=STEP,
                           n_steps=N_STEPS, record=record)
            assert res.n_warnings == 0
            np.testing.assert_array_equal(res.time, np.arange(N_STEPS + 1) * STEP)
            results[engine] = res.values
        close(slaves)
    assert results["c"].shape == (N_STEPS + 1, len(record))
    assert np.array_equal(results["c"], results["naive"])  # bit for bit, not approximately
    # The run is not trivial: the deflections move and the exchanged torque reaches plant b.
    assert np.ptp(results["c"][:, 0]) > 1e-4 and np.ptp(results["c"][:, 1]) > 1e-4
    assert set(np.unique(results["c"][:, 4])) <= {0.0, 1.0}


def test_gauss_seidel_order_and_jacobi_give_different_runs(plant):
    """Guards against a loop that ignores `order` or `algorithm`."""
    _md, _unzip, vr = plant
    conns, record = wiring(vr)
    runs = []
    for order, algorithm in (([0, 1], "gauss-seidel"), ([1, 0], "gauss-seidel"), ([0, 1], "jacobi")):
        slaves = open_pair(plant)
        runs.append(run_plan(slaves, conns, order, algorithm=algorithm, start_time=0.0, step=STEP,
                             n_steps=100, record=record).values)
        close(slaves)
    assert not np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    # Jacobi does not depend on the stepping order.
    slaves = open_pair(plant)
    jacobi_reversed = run_plan(slaves, conns, [1, 0], algorithm="jacobi", start_time=0.0, step=STEP, n_steps=100,
                               record=record).values
    close(slaves)
    assert np.array_equal(runs[2], jacobi_reversed)


def test_preallocated_output_is_filled_in_place(plant):
    _md, _unzip, vr = plant
    conns, record = wiring(vr)
    out = np.full((51, len(record)), np.nan)
    slaves = open_pair(plant)
    res = run_plan(slaves, conns, [0, 1], start_time=0.0, step=STEP, n_steps=50, record=record, out=out)
    close(slaves)
    assert res.values is out and not np.isnan(out).any()
    with pytest.raises(ValueError, match="shape"):
        run_plan(slaves, conns, [0, 1], start_time=0.0, step=STEP, n_steps=50, record=record, out=out[:10])


def test_step_failure_stops_with_instance_time_and_partial_record(plant):
    """Stepping past the stopTime given to fmi2SetupExperiment makes VSJPlant's fmi2DoStep fail."""
    _md, _unzip, vr = plant
    conns, record = wiring(vr)
    slaves = open_pair(plant, stop_time=0.05)
    with pytest.raises(LoopError) as info:
        run_plan(slaves, conns, [1, 0], start_time=0.0, step=STEP, n_steps=100, record=record)
    close(slaves)
    err = info.value
    assert (err.instance, err.function, err.status, err.steps_done) == (1, "fmi2DoStep", 3, 50)
    assert err.time == pytest.approx(0.05, abs=1e-15)
    assert err.values.shape == (51, len(record)) and not np.isnan(err.values).any()
    assert len(err.time_values) == 51


def test_setting_a_fixed_parameter_in_the_loop_is_reported(plant):
    """An Integer connection into a fixed parameter: fmi2SetInteger must fail at the first step."""
    _md, _unzip, vr = plant
    conns = [(0, vr["psi_stop"], 1, vr["springLaw"], "Integer")]
    slaves = open_pair(plant)
    with pytest.raises(LoopError) as info:
        run_plan(slaves, conns, [0, 1], start_time=0.0, step=STEP, n_steps=10, record=[(0, vr["psi"], "Real")])
    close(slaves)
    assert (info.value.instance, info.value.function, info.value.steps_done) == (1, "fmi2SetInteger", 0)


def test_malformed_plans_are_rejected_before_any_call(plant):
    _md, _unzip, vr = plant
    slaves = open_pair(plant)
    try:
        base = dict(start_time=0.0, step=STEP, n_steps=5, record=[(0, vr["psi"], "Real")])
        with pytest.raises(ValueError, match="order"):
            run_plan(slaves, [], [0], **base)
        with pytest.raises(ValueError, match="type 'Float'"):
            run_plan(slaves, [(0, 1, 1, 0, "Float")], [0, 1], **base)
        with pytest.raises(ValueError, match="out of range"):
            run_plan(slaves, [(0, 1, 2, 0, "Real")], [0, 1], **base)
        with pytest.raises(ValueError, match="algorithm"):
            run_plan(slaves, [], [0, 1], algorithm="newton", **base)
        with pytest.raises(ValueError, match="step"):
            run_plan(slaves, [], [0, 1], start_time=0.0, step=0.0, n_steps=5, record=[])
    finally:
        close(slaves)


def test_scenario_tables_index_instances_by_stepping_order(plant, tmp_path):
    """The tables for a scenario file: slave index = position in the given order."""
    from vsj_cosim.master.plan import scenario_tables
    from vsj_cosim.system.scenario import load_scenario

    _md, _unzip, vr = plant
    path = tmp_path / "two.toml"
    path.write_text('record = ["b.psi", "a.psi_stop"]\n[experiment]\nstop_time = 0.01\nstep = 1e-3\n'
                    '[instances.a]\nfmu = "VSJPlant"\n[instances.b]\nfmu = "VSJPlant"\n'
                    '[[connections]]\nfrom = "a.tau_J"\nto = "b.tau_L"\n')
    conns, record = scenario_tables(load_scenario(path), ["b", "a"])
    assert conns == [(1, vr["tau_J"], 0, vr["tau_L"], "Real")]
    assert record == [(0, vr["psi"], "Real"), (1, vr["psi_stop"], "Integer")]


def test_the_c_library_checks_its_plan_itself():
    """A plan that bypasses the Python checks (NULL functions, bad order) is refused by the C side."""
    import ctypes

    from vsj_cosim.master import fastloop

    lib = fastloop.load_library()
    instances = (fastloop._Instance * 1)()
    instances[0].component = 1  # non-NULL, never called: the plan is refused first
    order = (ctypes.c_int * 1)(0)
    starts = (ctypes.c_int * 2)(0, 0)
    plan = fastloop._Plan(n_instances=1, instances=instances, n_positions=1, order=order, fetch_start=starts,
                          push_start=starts, step=1e-3, n_steps=10)
    outcome, err = fastloop._Outcome(), ctypes.create_string_buffer(256)
    assert lib.fastloop_run(ctypes.byref(plan), None, ctypes.byref(outcome), err, len(err)) == -1
    assert b"NULL component or function" in err.value
    bad_order = (ctypes.c_int * 1)(3)
    plan.order = bad_order
    assert lib.fastloop_run(ctypes.byref(plan), None, ctypes.byref(outcome), err, len(err)) == -1
    assert b"unknown or repeated instance" in err.value


def test_the_c_library_refuses_a_malformed_plan_of_operations_and_states():
    """The tables Python hands over are checked again in C: an operation of an unknown position or with every < 1,
    a fetch batch outside its store, an iterated or adaptive plan whose instance lacks the state functions."""
    import ctypes

    from vsj_cosim.master import fastloop

    lib = fastloop.load_library()
    instances = (fastloop._Instance * 1)()
    instances[0].component = instances[0].do_step = 1  # non-NULL, never called: the plan is refused first
    instances[0].fmi_version = 2
    order = (ctypes.c_int * 1)(0)
    starts = (ctypes.c_int * 2)(0, 0)

    def refused(**fields) -> bytes:
        plan = fastloop._Plan(n_instances=1, instances=instances, n_positions=1, order=order, fetch_start=starts,
                              push_start=starts, step=1e-3, n_steps=10)
        for key, value in fields.items():
            setattr(plan, key, value)
        outcome, err = fastloop._Outcome(), ctypes.create_string_buffer(256)
        assert lib.fastloop_run(ctypes.byref(plan), None, ctypes.byref(outcome), err, len(err)) == -1
        return err.value

    assert b"unknown code or position" in refused(n_ops=1, ops=(fastloop._Op * 1)(fastloop._Op(1, 3, 1, 0)))
    assert b"unknown code or position" in refused(n_ops=1, ops=(fastloop._Op * 1)(fastloop._Op(1, 0, 0, 0)))
    assert b"unknown code or position" in refused(n_ops=1, ops=(fastloop._Op * 1)(fastloop._Op(7, 0, 1, 0)))
    assert b"get/set/free state" in refused(max_iterations=3)
    assert b"get/set/free state" in refused(adaptive=1, adaptive_min_step=1e-4, adaptive_max_step=1e-3)
    assert b"adaptive plan with bad steps" in refused(adaptive=1, adaptive_min_step=0.0, adaptive_max_step=1e-3)
    vr = (ctypes.c_uint * 1)(0)
    batch = (fastloop._Batch * 1)(fastloop._Batch(0, 0, 0, 1, 5, vr, None))  # one Real at index 5 of a store of 1
    instances[0].get[0] = 1
    fetch_starts = (ctypes.c_int * 2)(0, 1)
    store = (ctypes.c_int * 3)(1, 0, 0)
    assert b"outside its store" in refused(fetch_start=fetch_starts, fetch=batch, store_size=store)
