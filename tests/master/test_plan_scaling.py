"""The plan's steps are linear in instances, connections and recorded variables (issue 25: compile_plan took
60 s for 1e5 recorded outputs, 3000 SSP components over 120 s), and give what the former quadratic code gave:
compile_plan and plan_order against straightforward re-statements of their rules (the oracles below), on random
tables; initialization stops passing values once a pass changes nothing."""
from __future__ import annotations

import random
import time
from types import SimpleNamespace

import pytest

from scenario_files import write_scenario
from vsj_cosim.master import run as master_run
from vsj_cosim.master.plan import N_KINDS, compile_plan
from vsj_cosim.master.run import plan_order, run_scenario
from vsj_cosim.fmi.types import KIND_STORE
from vsj_cosim.system.scenario import load_scenario


def naive_compile(connections, order, record, table=()):
    """The plan's rule as stated in its docstring, by full scans: per instance in order, per kind, the
    connections' source vrs then the recorded vrs, first occurrence kept; pushes in connection order, then the
    table's slots after the fetched values of their store."""
    sizes, fetch = [0, 0, 0], {}
    for inst in order:
        for kind in range(N_KINDS):
            wanted = [c[1] for c in connections if c[0] == inst and c[4] == kind]
            wanted += [r[1] for r in record if r[0] == inst and r[2] == kind]
            vrs = list(dict.fromkeys(wanted))
            fetch[inst, kind] = (sizes[KIND_STORE[kind]], vrs)
            sizes[KIND_STORE[kind]] += len(vrs)
    push = {}
    for src, svr, dst, dvr, sk, dk in connections:
        off, vrs = fetch[src, sk]
        push.setdefault((dst, dk), []).append((dvr, off + vrs.index(svr)))
    for inst, vr, kind in table:
        push.setdefault((inst, kind), []).append((vr, sizes[KIND_STORE[kind]]))
        sizes[KIND_STORE[kind]] += 1
    columns = [(KIND_STORE[k], fetch[i, k][0] + fetch[i, k][1].index(vr)) for i, vr, k in record]
    return fetch, push, sizes, columns


@pytest.mark.parametrize("seed", range(8))
def test_compile_plan_equals_the_rule_by_full_scans(seed):
    rng = random.Random(seed)
    n = rng.randint(1, 12)
    kinds = [0, 1, 2] if seed % 2 else list(range(N_KINDS))
    store_kinds = {}
    for k in kinds:
        store_kinds.setdefault(KIND_STORE[k], []).append(k)
    connections = []
    for _ in range(rng.randint(0, 40)):
        sk = rng.choice(kinds)
        dk = rng.choice(store_kinds[KIND_STORE[sk]])
        connections.append((rng.randrange(n), rng.randrange(6), rng.randrange(n), rng.randrange(100, 110), sk, dk))
    record = [(rng.randrange(n), rng.randrange(8), rng.choice(kinds)) for _ in range(rng.randint(0, 40))]
    table = [(rng.randrange(n), rng.randrange(200, 210), rng.choice(kinds)) for _ in range(rng.randint(0, 5))]
    order = list(range(n))
    rng.shuffle(order)
    plan = compile_plan(connections, order, record, table)
    fetch, push, sizes, columns = naive_compile(connections, order, record, table)
    assert plan.sizes == sizes and plan.columns == columns
    got_fetch = {(b.inst, b.kind): (b.offset, b.vrs) for batches in plan.fetch for b in batches}
    assert got_fetch == {k: v for k, v in fetch.items() if v[1]}
    got_push = {(b.inst, b.kind): list(zip(b.vrs, b.src)) for batches in plan.push for b in batches}
    assert got_push == push


def test_compile_plan_of_1e5_recorded_outputs_is_fast():
    """1e5 outputs of one instance: 60 s before (list.index per value); the linear plan takes ~0.1 s. The bound,
    10 s, leaves a factor of about 100 for a loaded machine and still fails the quadratic code by 6x."""
    record = [(0, vr, 0) for vr in range(100_000)]
    t = time.perf_counter()
    plan = compile_plan([], [0], record)
    assert time.perf_counter() - t < 10.0
    assert plan.columns[-1] == (0, 99_999) and plan.sizes[0] == 100_000


def naive_order(names, connections):
    """plan_order's rule restated: repeatedly the first-declared instance whose upstream ones are all placed,
    else the first-declared one not placed (a feedback loop broken there)."""
    upstream = {n: {s for s, d in connections if d == n and s != n} for n in names}
    order, broken, remaining = [], [], list(names)
    while remaining:
        ready = [n for n in remaining if not (upstream[n] - set(order))]
        if not ready:
            ready = [remaining[0]]
            broken.append(remaining[0])
        order.append(ready[0])
        remaining.remove(ready[0])
    return order, broken


def fake_scenario(names, connections):
    system = SimpleNamespace(instances={n: None for n in names},
                             connections=[SimpleNamespace(src_instance=s, dst_instance=d) for s, d in connections])
    return SimpleNamespace(system=system, experiment=SimpleNamespace(order=None))


@pytest.mark.parametrize("seed", range(20))
def test_plan_order_equals_its_rule_with_and_without_loops(seed):
    rng = random.Random(seed)
    names = [f"i{k}" for k in range(rng.randint(1, 15))]
    connections = [(rng.choice(names), rng.choice(names)) for _ in range(rng.randint(0, 30))]
    order, reason = plan_order(fake_scenario(names, connections))
    want, broken = naive_order(names, connections)
    assert order == want
    assert ("feedback loop broken at " + ", ".join(broken)) in reason if broken else "broken" not in reason


def test_plan_order_of_3000_instances_is_fast():
    """A chain of 3000 instances declared downstream first (each pick has to look past all the others): cubic
    before (minutes), ~10 ms now; 10 s bounds a loaded machine."""
    names = [f"c{k}" for k in range(3000)]
    connections = [(names[k + 1], names[k]) for k in range(2999)]
    t = time.perf_counter()
    order, _reason = plan_order(fake_scenario(names, connections))
    assert time.perf_counter() - t < 10.0
    assert order == names[::-1]


def test_initialization_stops_passing_values_at_a_fixed_point(tmp_path, monkeypatch):
    """Ten signal -> plant pairs, in an order that follows the connections: the first pass settles every input,
    a pass that changes nothing ends them, so at most two passes (and the one after exiting initialization)
    instead of one per instance (20 before); the run equals one with every pass made (bit for bit)."""
    n = 10
    instances = {}
    for k in range(n):
        instances[f"s{k}"] = ("VSJSignal", {"mode": "sine", "amplitude": 0.01 * (k + 1)})
        instances[f"p{k}"] = ("VSJPlant", {})
    f = write_scenario(tmp_path / "pairs.toml", experiment=dict(stop_time=0.01, step=0.001), instances=instances,
                       connections=[(f"s{k}.y", f"p{k}.tau_R_dist") for k in range(n)],
                       record=[f"p{k}.psi" for k in range(n)])
    sc = load_scenario(f)
    calls = []
    real = master_run._push_then_fetch
    monkeypatch.setattr(master_run, "_push_then_fetch", lambda *a, **k: (calls.append(1), real(*a, **k))[1])
    fast = run_scenario(sc, log=lambda _m: None)
    # at most two passes over the 2n instances, then one after initialization (every pass: 2n x 2n + 2n = 420)
    assert len(calls) <= 2 * (2 * n) + 2 * n
    monkeypatch.setattr(master_run, "_push_then_fetch", real)
    slow = _run_every_pass(sc, monkeypatch)
    for key in fast.values:
        assert (fast.values[key] == slow.values[key]).all(), key


def _run_every_pass(sc, monkeypatch):
    """The run with the fixed-point check off: _initialize as given no store to compare."""
    real = master_run._initialize

    def every_pass(seq, messages, t0, strings=None, iterate=None, slots=None, store_np=None):
        return real(seq, messages, t0, strings, iterate, slots, None)
    monkeypatch.setattr(master_run, "_initialize", every_pass)
    return run_scenario(sc, log=lambda _m: None)
