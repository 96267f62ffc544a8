"""Speed-up of a 2-core sweep over a serial one: Monte Carlo over the disturbance seed of the sine run.

    python bench/bench_sweep.py [--seeds 8] [--stop 2] [--step 1e-4] [--rounds 3] [--engine c|python]
    python bench/bench_sweep.py --cli [--seeds 16] [--stop 20] [--rounds 3] [--write-doc [--block NAME]]

In memory: runs the same combinations serially (vsj_cosim.study.sweep.run_sweep, jobs=1), on a
2-process pool (run_sweep, jobs=2) and on a Dask LocalCluster of 2 single-threaded worker processes
(vsj_cosim.study.sweep_dask), and serially and on the pool again with every instance made afresh
(experiment.reuse_instances = false) instead of reset between combinations; checks that all give
identical results, and prints the wall times (median of --rounds; the cluster's start-up is timed
separately) and the speed-ups.
--cli: the sweep as a user runs it, `vsj-cosim run SEEDS.toml --no-plot -q` with --jobs 1 and --jobs 2,
each with and without --fresh-instances (fresh processes, interleaved, whole process: runs, results.csv of
every combination, summary), and checks that all write the same files byte for byte (metrics.json up to
its wall time, scenario.resolved.toml up to the reuse_instances line).
"""
from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from doc_block import load_note, publish  # noqa: E402

import numpy as np  # noqa: E402

from vsj_cosim.fmi import fmus  # noqa: E402
from vsj_cosim.system.scenario import load_scenario, own_fmus_of  # noqa: E402
from vsj_cosim.study import record_handover  # noqa: E402
from vsj_cosim.study.sweep import run_sweep  # noqa: E402
from vsj_cosim.study.sweep_dask import run_sweep_dask, seed_combinations  # noqa: E402


LOOP_NAMES = {"c": "compiled loop (engine c)", "python": "Python loop (engine python)"}


class Summary(NamedTuple):
    loop_time: float
    last: tuple[float, ...]


@contextlib.contextmanager
def _no_shm():
    """The pool's records through its pipe, as before vsj_cosim.study.record_handover: no /dev/shm."""
    saved, record_handover.SHM = record_handover.SHM, "/nonexistent-shm-for-bench_sweep"
    try:
        yield
    finally:
        record_handover.SHM = saved


def summary(index, label, scenario, result, error) -> Summary:
    """What the worker sends back in place of the record, as a `vsj-cosim run` worker does once it has written
    the combination's files: a few numbers (its stepping time and last row)."""
    return Summary(result.loop_time, tuple(float(v[-1]) for v in result.values.values()))


def identical(a, b) -> bool:
    return all(la == lb and ea == eb and all(np.array_equal(ra.values[k], rb.values[k]) for k in ra.values)
               for (la, ra, ea), (lb, rb, eb) in zip(a, b))


def _files(folder: Path) -> dict[str, bytes]:
    import json  # noqa: PLC0415

    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            data = p.read_bytes()
            if p.name == "metrics.json":  # its wall time differs from run to run
                d = json.loads(data)
                d.pop("wall_time_s", None)
                data = json.dumps(d).encode()
            if p.name == "scenario.resolved.toml":  # --fresh-instances is written down there
                data = data.replace(b"reuse_instances = false\n", b"")
            out[str(p.relative_to(folder))] = data
    return out


def _cpu() -> float:
    """CPU seconds of this process and of its reaped children."""
    import resource  # noqa: PLC0415

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _spin(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def parallel_ceiling(tasks: int = 8, n: int = 3_000_000) -> float:
    """Speed-up of 2 processes over 1 on a pure-CPU toy, right now: what the machine's other work
    leaves of its second core (2.0 on an idle 2-core machine)."""
    from concurrent.futures import ProcessPoolExecutor  # noqa: PLC0415

    t0 = time.perf_counter()
    for _ in range(tasks):
        _spin(n)
    t1 = time.perf_counter()
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_spin, [n] * tasks))
    return (t1 - t0) / (time.perf_counter() - t1)


def main_cli(args) -> str:
    import subprocess  # noqa: PLC0415
    import tempfile  # noqa: PLC0415

    from bytecode import NOTE, compile_package  # noqa: PLC0415

    compile_package()

    exe = Path(sys.executable).parent / "vsj-cosim"
    seeds = ", ".join(str(s) for s in range(1, args.seeds + 1))
    import resource  # noqa: PLC0415

    cmds_extra = {"serial (--jobs 1)": ["--jobs", "1"], "serial, --fresh-instances": ["--jobs", "1", "--fresh-instances"],
                  "pool (--jobs 2)": ["--jobs", "2"], "pool, --fresh-instances": ["--jobs", "2", "--fresh-instances"]}
    times: dict[str, list[float]] = {name: [] for name in cmds_extra}
    cpu: dict[str, list[float]] = {name: [] for name in times}
    with tempfile.TemporaryDirectory(prefix="vsj_bench_sweep_") as tmp:
        tmp = Path(tmp)
        scen = tmp / "seeds.toml"
        scen.write_text((ROOT / "scenarios" / "paper_sine.toml").read_text()
                        + f'\n[sweep]\nparameters = {{ "dist.seed" = [{seeds}] }}\n')
        base = [str(exe), "run", str(scen), "--stop-time", repr(args.stop), "--step", repr(args.step), "--no-plot",
                "-q", "--engine", args.engine]
        cmds = {name: base + extra + ["--out", str(tmp / f"out{i}")] for i, (name, extra) in enumerate(cmds_extra.items())}
        for cmd in cmds.values():  # warm-up
            subprocess.run(cmd, check=True, capture_output=True)
        ceilings = []
        for r in range(args.rounds):
            ceilings.append(parallel_ceiling())
            for name, cmd in (list(cmds.items()) if r % 2 == 0 else list(cmds.items())[::-1]):  # no order bias
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                times[name].append(time.perf_counter() - t0)
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[name].append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        outs = [_files(tmp / f"out{i}") for i in range(len(cmds))]
        n_files = len(outs[0])
    if any(o != outs[0] for o in outs[1:]):
        raise RuntimeError("the sweeps wrote different files")
    med = {name: statistics.median(values) for name, values in times.items()}
    serial = med["serial (--jobs 1)"]
    n_steps = int(round(args.stop / args.step))
    fresh_of = {"serial (--jobs 1)": "serial, --fresh-instances", "pool (--jobs 2)": "pool, --fresh-instances"}
    lines = [f"Whole `vsj-cosim run` of a Monte Carlo sweep: {args.seeds} seeds of dist.seed, paper_sine at stop "
             f"{args.stop:g} s, step {args.step:g} s ({n_steps} steps per run), --no-plot, engine {args.engine}; "
             f"fresh processes ({NOTE}), median of {args.rounds} interleaved rounds after a warm-up; all write the same "
             f"{n_files} files byte for byte (metrics.json up to its wall time). By default a worker resets the "
             "instances of its previous combination (fmi2Reset); --fresh-instances makes them anew.", "",
             "| command | wall time [min - max] | speed-up vs serial | fresh instances' time / this | "
             "CPU time (all processes) |",
             "|---|---|---|---|---|"]
    for name, values in times.items():
        m = med[name]
        vs_fresh = f"{med[fresh_of[name]] / m:.3f}" if name in fresh_of else "-"
        lines.append(f"| {name} | {m:.2f} s [{min(values):.2f} - {max(values):.2f}] | {serial / m:.2f} | "
                     f"{vs_fresh} | {statistics.median(cpu[name]):.2f} s |")
    mcpu = {name: statistics.median(values) for name, values in cpu.items()}
    lines += ["", "Reset instead of new instances saves "
              f"{(med['serial, --fresh-instances'] - serial) / args.seeds * 1e3:.1f} ms of wall time and "
              f"{(mcpu['serial, --fresh-instances'] - mcpu['serial (--jobs 1)']) / args.seeds * 1e3:.1f} ms of CPU "
              "time per combination in the serial sweep (differences of the medians, over the combinations).",
              "", ("Target (issue 15): >= 1.8. " if (args.seeds, args.stop) == (16, 20.0) else "")
              + "The same machine at the same time: 2 processes of a pure-CPU toy ran "
              f"{statistics.median(ceilings):.2f}x [{min(ceilings):.2f} - {max(ceilings):.2f}] faster than one (2.0 "
              f"when the second core is free): the ceiling any sweep had here. {load_note()} (other work on the "
              "machine takes cores from the pool, not from the "
              "serial run)."]
    return publish(args.block or "sweepcli", lines, args.write_doc, "bench_sweep.py")


def main() -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--stop", type=float, default=2.0)
    p.add_argument("--step", type=float, default=1e-4)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--engine", choices=["c", "python"], default="c", help="the master's stepping loop")
    p.add_argument("--write-doc", action="store_true", help="rewrite the sweep block of docs/performance.md")
    p.add_argument("--cli", action="store_true", help="time the whole command line, --jobs 1 against --jobs 2")
    p.add_argument("--block", help="the block of docs/performance.md --write-doc rewrites (default: sweepcli with "
                                   "--cli, else sweep)")
    args = p.parse_args()
    if args.cli:
        return main_cli(args)
    from distributed import LocalCluster

    fmus.ensure_built(own_fmus_of(ROOT / "scenarios" / "paper_sine.toml"))
    scenario = load_scenario(ROOT / "scenarios" / "paper_sine.toml",
                             [f"experiment.stop_time={args.stop!r}", f"experiment.step={args.step!r}"])
    combos = seed_combinations(scenario, range(1, args.seeds + 1))
    fresh = [(label, sc.with_options(reuse_instances=False)) for label, sc in combos]
    times: dict[str, list[float]] = {"serial": [], "serial, fresh instances": [], "pool-2": [],
                                     "pool-2, fresh instances": [], "pool-2, summaries": [], "pool-2, records by pipe": [],
                                     "dask-2": []}
    cpu: dict[str, list[float]] = {name: [] for name in times}
    stepping: dict[str, list[float]] = {name: [] for name in times}  # the runs' own loop_time, summed
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=40)
    startup = time.perf_counter() - t0
    try:
        reference = None
        ceilings = []
        run_sweep(combos[:2], jobs=1, engine=args.engine)  # untimed: the process's one-off loads and compiles
        for r in range(args.rounds):
            ceilings.append(parallel_ceiling())
            for name in (list(times) if r % 2 == 0 else list(times)[::-1]):  # no order bias
                t0, c0 = time.perf_counter(), _cpu()
                if name.startswith("serial"):
                    out = run_sweep(fresh if "fresh" in name else combos, jobs=1, engine=args.engine)
                elif name == "pool-2, summaries":
                    out = run_sweep(combos, jobs=2, engine=args.engine, finish=summary)
                elif name == "pool-2, records by pipe":  # as before issue 20's hand-over through /dev/shm
                    with _no_shm():
                        out = run_sweep(combos, jobs=2, engine=args.engine)
                elif name.startswith("pool-2"):
                    out = run_sweep(fresh if "fresh" in name else combos, jobs=2, engine=args.engine)
                else:
                    out = run_sweep_dask(combos, cluster.scheduler_address, engine=args.engine)
                times[name].append(time.perf_counter() - t0)
                cpu[name].append(_cpu() - c0)  # the pool's workers have been reaped by now; Dask's have not
                stepping[name].append(sum(r.loop_time for _l, r, _e in out))
                if any(err for _l, _r, err in out):
                    raise RuntimeError(f"{name}: a combination failed: {[e for _l, _r, e in out if e][:1]}")
                if name == "pool-2, summaries":  # the same runs: their last rows are the reference's
                    if reference and any(o.result.last != tuple(float(v[-1]) for v in r.result.values.values())
                                         for o, r in zip(out, reference)):
                        raise RuntimeError(f"{name}: results differ from the serial run")
                    continue
                reference = reference or out
                if not identical(reference, out):
                    raise RuntimeError(f"{name}: results differ from the serial run")
    finally:
        cluster.close()
    serial = statistics.median(times["serial"])
    loops = ", ".join(LOOP_NAMES[e] for e in sorted({r.engine for _l, r, _e in reference}))  # as they ran
    lines = [f"Monte Carlo sweep: {args.seeds} seeds of dist.seed, scenarios/paper_sine.toml at stop {args.stop:g} s, "
             f"step {args.step:g} s ({scenario.experiment.n_steps} steps per run), master's {loops}; median of "
             f"{args.rounds} rounds; all give identical results. A worker resets the instances of its previous "
             "combination (fmi2Reset) unless \"fresh instances\" (experiment.reuse_instances = false).", "",
             "| runner | wall time [min - max] | speed-up vs serial | fresh instances' time / this | CPU time "
             "(this process and the pool's) | fresh instances' CPU time / this |", "|---|---|---|---|---|---|"]
    med = {name: statistics.median(values) for name, values in times.items()}
    mcpu = {name: statistics.median(values) for name, values in cpu.items()}
    for name, values in times.items():
        m, fresh_name = med[name], name + ", fresh instances"
        vs_fresh = f"{med[fresh_name] / m:.3f}" if fresh_name in med else "-"
        cpu_fresh = f"{mcpu[fresh_name] / mcpu[name]:.3f}" if fresh_name in med else "-"
        lines.append(f"| {name} | {m:.3f} s [{min(values):.3f} - {max(values):.3f}] | {serial / m:.2f} | {vs_fresh} | "
                     + (f"{mcpu[name]:.3f} s | {cpu_fresh} |" if not name.startswith("dask") else "- | - |"))
    lines += ["", "Reset instead of new instances saves "
              f"{(med['serial, fresh instances'] - serial) / args.seeds * 1e3:.2f} ms of wall time and "
              f"{(mcpu['serial, fresh instances'] - mcpu['serial']) / args.seeds * 1e3:.2f} ms of CPU time per "
              "combination in the serial sweep (differences of the medians, over the combinations)."]
    # Issue 20: what a sweep adds to the stepping of its combinations (serial: the wall time beyond the runs' own
    # loop_time; the pool: its CPU time, this process's and the workers', beyond theirs), per round, median.
    added = {name: statistics.median(w / st - 1 for w, st in zip(times[name] if name.startswith("serial") else cpu[name],
                                                             stepping[name]))
             for name in ("serial", "pool-2", "pool-2, records by pipe", "pool-2, summaries")}
    per_combo = {name: statistics.median((w - st) / args.seeds for w, st in
                                          zip(times[name] if name.startswith("serial") else cpu[name], stepping[name]))
                 for name in added}
    verdicts = {name: "met" if v <= 0.15 else "missed" for name, v in added.items()}
    lines += ["", "What the sweep adds to its combinations' stepping time (the sum of their runs' loop_time, the "
              "stepping loop alone; instantiation, reset, initialization and the pool are the overhead), median over "
              f"the rounds: serial, wall time {added['serial'] * 100:+.1f} % ({per_combo['serial'] * 1e3:.2f} ms a "
              f"combination); pool-2, CPU time of this process and its workers {added['pool-2'] * 100:+.1f} % "
              f"({per_combo['pool-2'] * 1e3:.2f} ms a combination; each record handed over through /dev/shm), with "
              f"the records sent through the pool's pipe instead {added['pool-2, records by pipe'] * 100:+.1f} % "
              f"({per_combo['pool-2, records by pipe'] * 1e3:.2f} ms), and with the workers sending back only a "
              "summary (as those of `vsj-cosim run` do, having written the combination's files) "
              f"{added['pool-2, summaries'] * 100:+.1f} % ({per_combo['pool-2, summaries'] * 1e3:.2f} ms a "
              f"combination). Target (issue 20, 64 x 2 s): <= +15 % (serial {verdicts['serial']}, pool "
              f"{verdicts['pool-2']}, records by pipe {verdicts['pool-2, records by pipe']}, pool with summaries "
              f"{verdicts['pool-2, summaries']})."]
    lines += ["", f"Dask LocalCluster start-up (2 worker processes), not included above: {startup:.2f} s. "
              f"The same machine at the same time: 2 processes of a pure-CPU toy ran {statistics.median(ceilings):.2f}x "
              f"[{min(ceilings):.2f} - {max(ceilings):.2f}] faster than one (2.0 when the second core is free). "
              f"{load_note()}."]
    return publish(args.block or "sweep", lines, args.write_doc, "bench_sweep.py")


if __name__ == "__main__":
    main()
