#!/usr/bin/env python3
"""Per-step overhead of the vsj_cosim master's two stepping loops against bare FMU calls, side by side.

For a scenario, the master's stepping loop (Result.loop_time) with engine="c" (the compiled loop,
vsj_cosim.master.fastloop) and with engine="python" (vsj_cosim.master.step_python) is compared with a bare Python loop
over the same FMU instances that only makes the unavoidable calls with prebuilt ctypes arrays: per
instance and step, fmi2SetReal of its connected inputs (no data moved), fmi2DoStep, fmi2GetReal of the
values the master fetches. The difference is what the master adds: moving values between instances,
recording, status checks, progress (the compiled loop also saves the Python call overhead of the bare
loop, so its ratio can be below 1). Reported: median over repeats of the per-step times, each engine's
ratio to the bare loop, and its overhead.

    python bench/bench_master_overhead.py                       # open-loop plant + paper_sine
    python bench/bench_master_overhead.py scenarios/x.toml --repeats 7
"""
from __future__ import annotations

import argparse
import ctypes
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import fmpy
from fmpy import fmi2

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.fmi import fmus  # noqa: E402
from vsj_cosim.system.scenario import Scenario, load_scenario, own_fmus_of  # noqa: E402


def bare_loop(sc: Scenario) -> float:
    """Seconds for the bare stepping loop over the scenario's instances (same order, same values fetched)."""
    slaves, dirs, calls = [], [], []
    fetch: dict[str, list[int]] = {n: [] for n in sc.system.instances}
    inputs: dict[str, list[int]] = {n: [] for n in sc.system.instances}
    input_values: dict[str, list[float]] = {n: [] for n in sc.system.instances}
    for c in sc.system.connections:
        fetch[c.src_instance].append(sc.system.variables[c.src_instance][c.src_variable].vr)
        info = sc.system.variables[c.dst_instance][c.dst_variable]
        inputs[c.dst_instance].append(info.vr)
        # no data moves in the bare loop: each input keeps its start value
        input_values[c.dst_instance].append(float(sc.system.instances[c.dst_instance].parameters.get(info.name,
                                                                                             info.start or 0.0)))
    for ref in sc.experiment.record:
        inst, var = ref.split(".", 1)
        info = sc.system.variables[inst][var]
        if info.type == "Real":
            fetch[inst].append(info.vr)
    try:
        for name, spec in sc.system.instances.items():
            md = fmpy.read_model_description(str(spec.fmu), validate=False)
            d = fmpy.extract(str(spec.fmu), unzipdir=tempfile.mkdtemp())
            dirs.append(d)
            s = fmi2.FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
            s.instantiate()
            s.setupExperiment(startTime=sc.experiment.start_time)
            table = sc.system.variables[name]
            real = {k: v for k, v in spec.parameters.items() if table[k].type == "Real"}
            ints = {k: v for k, v in spec.parameters.items() if table[k].type in ("Integer", "Enumeration")}
            if real:
                s.setReal([table[k].vr for k in real], list(real.values()))
            if ints:
                s.setInteger([table[k].vr for k in ints], list(ints.values()))
            s.enterInitializationMode()
            s.exitInitializationMode()
            slaves.append(s)
            fv = sorted(set(fetch[name]))
            iv = inputs[name]
            f = s._functions
            calls.append((f["fmi2SetReal"], f["fmi2DoStep"], f["fmi2GetReal"], s.component,
                          (ctypes.c_uint * max(len(iv), 1))(*iv), len(iv),
                          (ctypes.c_double * max(len(iv), 1))(*input_values[name]),
                          (ctypes.c_uint * max(len(fv), 1))(*fv), len(fv), (ctypes.c_double * max(len(fv), 1))()))
        t0, h, n = sc.experiment.start_time, sc.experiment.step, sc.experiment.n_steps
        start = time.perf_counter()
        for k in range(n):
            t = t0 + k * h
            for set_real, do_step, get_real, c, ivr, ni, ibuf, fvr, nf, fbuf in calls:
                if ni and set_real(c, ivr, ni, ibuf):
                    raise RuntimeError("fmi2SetReal failed in the bare loop")
                if do_step(c, t, h, 1) or get_real(c, fvr, nf, fbuf):
                    raise RuntimeError(f"fmi2DoStep/fmi2GetReal failed in the bare loop at t = {t}")
        return time.perf_counter() - start
    finally:
        for s in slaves:
            s.terminate()
            s.freeInstance()
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)


ENGINES = ("c", "python")


def measure(path: Path, repeats: int, overrides: list[str]) -> dict:
    fmus.ensure_built(own_fmus_of(path))
    sc = load_scenario(path, overrides)
    sc = sc.combinations()[0][1]
    loop: dict[str, list[float]] = {e: [] for e in ENGINES}
    bare: list[float] = []
    for _ in range(repeats):  # interleaved, so drifts of the machine hit all alike
        for engine in ENGINES:
            res = run_scenario(sc, log=lambda _m: None, engine=engine)
            if res.engine != engine:
                raise RuntimeError(f"engine {engine!r} was asked for, {res.engine!r} ran")
            loop[engine].append(res.loop_time / sc.experiment.n_steps)
        bare.append(bare_loop(sc) / sc.experiment.n_steps)
    b = statistics.median(bare)
    out = {"scenario": sc.name, "instances": len(sc.system.instances), "connections": len(sc.system.connections),
           "recorded": len(sc.experiment.record), "steps": sc.experiment.n_steps, "bare_us": 1e6 * b}
    for engine in ENGINES:
        m = statistics.median(loop[engine])
        out[engine] = {"us": 1e6 * m, "ratio": m / b, "overhead_us": 1e6 * (m - b),
                       "overhead_per_instance_us": 1e6 * (m - b) / len(sc.system.instances)}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="*", type=Path,
                   default=[ROOT / "scenarios" / "paper_open_loop.toml", ROOT / "scenarios" / "paper_sine.toml"])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    args = p.parse_args(argv)
    print(f"{'scenario':<18} {'inst':>4} {'conn':>4} {'rec':>4} {'steps':>6} {'engine':>6} {'master us/step':>15} "
          f"{'bare us/step':>13} {'ratio':>6} {'overhead us/step':>17} {'per instance':>13}")
    for path in args.scenarios:
        r = measure(path, args.repeats, args.overrides)
        for engine in ENGINES:
            e = r[engine]
            print(f"{r['scenario']:<18} {r['instances']:>4} {r['connections']:>4} {r['recorded']:>4} "
                  f"{r['steps']:>6} {engine:>6} {e['us']:>15.2f} {r['bare_us']:>13.2f} {e['ratio']:>6.3f} "
                  f"{e['overhead_us']:>17.2f} {e['overhead_per_instance_us']:>13.2f}")
    print(f"(median of {args.repeats} interleaved repeats; bare = the same FMU calls from a Python loop with "
          "prebuilt ctypes arrays, no data exchange and no recording)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
