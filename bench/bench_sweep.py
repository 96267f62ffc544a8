"""Speed-up of a 2-core sweep over a serial one: Monte Carlo over the disturbance seed of the sine run.

    python bench/bench_sweep.py [--seeds 8] [--stop 2] [--step 1e-4] [--rounds 3] [--engine c|python]

Runs the same combinations serially (vsj_cosim.study.sweep.run_sweep, jobs=1), on a 2-process pool
(run_sweep, jobs=2) and on a Dask LocalCluster of 2 single-threaded worker processes
(vsj_cosim.study.sweep_dask), checks that all three give identical results, and prints the wall times
(median of --rounds; the cluster's start-up is timed separately) and the speed-ups.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import numpy as np  # noqa: E402

from vsj_cosim.fmi import fmus  # noqa: E402
from vsj_cosim.system.scenario import load_scenario, own_fmus_of  # noqa: E402
from vsj_cosim.study.sweep import run_sweep  # noqa: E402
from vsj_cosim.study.sweep_dask import run_sweep_dask, seed_combinations  # noqa: E402


LOOP_NAMES = {"c": "compiled loop (engine c)", "python": "Python loop (engine python)"}


def identical(a, b) -> bool:
    return all(la == lb and ea == eb and all(np.array_equal(ra.values[k], rb.values[k]) for k in ra.values)
               for (la, ra, ea), (lb, rb, eb) in zip(a, b))


def main() -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--stop", type=float, default=2.0)
    p.add_argument("--step", type=float, default=1e-4)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--engine", choices=["c", "python"], default="c", help="the master's stepping loop")
    p.add_argument("--write-doc", action="store_true", help="rewrite the sweep block of docs/performance.md")
    args = p.parse_args()
    from distributed import LocalCluster

    fmus.ensure_built(own_fmus_of(ROOT / "scenarios" / "paper_sine.toml"))
    scenario = load_scenario(ROOT / "scenarios" / "paper_sine.toml",
                             [f"experiment.stop_time={args.stop!r}", f"experiment.step={args.step!r}"])
    combos = seed_combinations(scenario, range(1, args.seeds + 1))
    times: dict[str, list[float]] = {"serial": [], "pool-2": [], "dask-2": []}
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=40)
    startup = time.perf_counter() - t0
    try:
        reference = None
        for _round in range(args.rounds):
            for name in times:
                t0 = time.perf_counter()
                if name == "serial":
                    out = run_sweep(combos, jobs=1, engine=args.engine)
                elif name == "pool-2":
                    out = run_sweep(combos, jobs=2, engine=args.engine)
                else:
                    out = run_sweep_dask(combos, cluster.scheduler_address, engine=args.engine)
                times[name].append(time.perf_counter() - t0)
                if any(err for _l, _r, err in out):
                    raise RuntimeError(f"{name}: a combination failed: {[e for _l, _r, e in out if e][:1]}")
                reference = reference or out
                if not identical(reference, out):
                    raise RuntimeError(f"{name}: results differ from the serial run")
    finally:
        cluster.close()
    serial = statistics.median(times["serial"])
    loops = ", ".join(LOOP_NAMES[e] for e in sorted({r.engine for _l, r, _e in reference}))  # as they ran
    lines = [f"Monte Carlo sweep: {args.seeds} seeds of dist.seed, scenarios/paper_sine.toml at stop {args.stop:g} s, "
             f"step {args.step:g} s ({scenario.n_steps} steps per run), master's {loops}; median of "
             f"{args.rounds} rounds; all three give identical results.", "",
             "| runner | wall time [min - max] | speed-up vs serial |", "|---|---|---|"]
    for name, values in times.items():
        m = statistics.median(values)
        lines.append(f"| {name} | {m:.2f} s [{min(values):.2f} - {max(values):.2f}] | {serial / m:.2f} |")
    lines += ["", f"Dask LocalCluster start-up (2 worker processes), not included above: {startup:.2f} s. "
              f"Load average (1 min) at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores."]
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        from doc_block import write_block

        write_block("sweep", text, "python bench/bench_sweep.py " + " ".join(sys.argv[1:]))
    return text


if __name__ == "__main__":
    main()
