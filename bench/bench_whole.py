"""The whole process of a run as a user starts it, side by side with ECOS writing the same CSV.

    python bench/bench_whole.py [--rounds 5] [--stop 20] [--step 1e-4] [--write-doc]

Three commands, each a fresh process, interleaved round by round, timed by wall clock (median):
  ours          vsj-cosim run paper_sine --stop-time S --step H --no-plot -q --out TMP
                (build check, load, run, metrics, results.csv + metrics.json + scenario.resolved.toml)
  ecos          python bench/ecos_csv.py: ECOS (ecospy) on the exported SSP, its CSV writer on the same
                variables, init, step, terminate (the SSP is exported once, before timing)
  ours, 1M steps  the same vsj-cosim run with 1 000 000 steps (20 s at 20 us), with --no-plot and with
                the scenario's plots and report.html, against its own stepping time (metrics.json's wall_time_s:
                run_scenario, i.e. instantiation, initialization and the stepping loop)
Targets (issue 15): ours <= 0.5x ecos; the 1M-step run's whole process <= 1.5x its stepping time.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from doc_block import load_note, publish  # noqa: E402

SINE = ROOT / "scenarios" / "paper_sine.toml"


def vsj_cosim() -> str:
    exe = Path(sys.executable).parent / "vsj-cosim"
    return str(exe) if exe.is_file() else "vsj-cosim"


CPU: dict[str, list[float]] = {}


def timed(cmd: list[str], name: str = "") -> tuple[float, str]:
    import resource  # noqa: PLC0415

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.setdefault(name, []).append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    if done.returncode != 0:
        raise RuntimeError(f"$ {' '.join(cmd)}\nexit {done.returncode}\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return elapsed, done.stdout


def stepping_time(folder: Path) -> float:
    """The run's own time (run_scenario: instantiation, initialization, the stepping loop), from its metrics.json
    (-q prints no "run: N steps in X s" line)."""
    return float(json.loads((folder / "metrics.json").read_text(encoding="utf-8"))["wall_time_s"])


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--stop", type=float, default=20.0)
    p.add_argument("--step", type=float, default=1e-4)
    p.add_argument("--no-ecos", action="store_true")
    p.add_argument("--no-million", action="store_true")
    p.add_argument("--write-doc", action="store_true")
    args = p.parse_args(argv)
    from bytecode import NOTE, compile_package
    from vsj_cosim.fmi import fmus
    from vsj_cosim.output.plot_specs import run_plots
    from vsj_cosim.system.scenario import load_scenario, own_fmus_of

    compile_package()
    fmus.ensure_built(own_fmus_of(SINE))
    sc = load_scenario(SINE, [f"experiment.stop_time={args.stop!r}", f"experiment.step={args.step!r}"])
    times: dict[str, list[float]] = {"ours": [], "ecos": [], "ours 1M": [], "ours 1M + plots": []}
    stepping: dict[str, list[float]] = {"ours 1M": [], "ours 1M + plots": []}
    with tempfile.TemporaryDirectory(prefix="vsj_bench_whole_") as tmp:
        tmp = Path(tmp)
        commands = {"ours": [vsj_cosim(), "run", str(SINE), "--stop-time", repr(args.stop), "--step", repr(args.step),
                             "--no-plot", "-q", "--out", str(tmp / "ours")]}
        if not args.no_ecos:
            from vsj_cosim.interop.ssp import write_ssp

            ssp = write_ssp(sc, tmp / "paper_sine.ssp")
            commands["ecos"] = [sys.executable, str(ROOT / "bench" / "ecos_csv.py"), str(ssp), repr(args.step),
                                str(sc.experiment.n_steps), str(tmp / "ecos.csv"), *sc.experiment.record]
        if not args.no_million:
            million = [vsj_cosim(), "run", str(SINE), "--stop-time", "20.0", "--step", "2e-05", "-q"]
            commands["ours 1M"] = million + ["--no-plot", "--out", str(tmp / "million")]
            commands["ours 1M + plots"] = million + ["--out", str(tmp / "million_plots")]
        for cmd in commands.values():  # warm-up: file cache, .pyc files, the compiled libraries
            timed(cmd)
        for _ in range(args.rounds):
            for name, cmd in commands.items():
                elapsed, _out = timed(cmd, name)
                times[name].append(elapsed)
                if name in stepping:
                    stepping[name].append(stepping_time(Path(cmd[cmd.index("--out") + 1])))
        size = {n: (tmp / f).stat().st_size for n, f in (("ours", "ours/results.csv"), ("ecos", "ecos.csv"))
                if (tmp / f).is_file()}
    med = {k: statistics.median(v) for k, v in times.items() if v}

    def cpu(name: str) -> str:  # user + system time of the process and its children, median
        return f"{statistics.median(CPU[name]):.2f} s" if CPU.get(name) else "-"

    lines = [f"Whole process, fresh processes, median of {args.rounds} interleaved rounds after one warm-up "
             f"[min - max]; paper_sine at stop {args.stop:g} s, step {args.step:g} s ({sc.experiment.n_steps} steps, "
             f"{len(sc.experiment.record)} variables to CSV); {NOTE}.", "",
             "| command | wall time [min - max] | CPU time | ratio | target |", "|---|---|---|---|---|"]
    if "ecos" in med:
        lines.append(f"| ECOS on the exported SSP, its CSV writer ({size.get('ecos', 0) / 1e6:.0f} MB) | "
                     f"{med['ecos']:.2f} s [{min(times['ecos']):.2f} - {max(times['ecos']):.2f}] | {cpu('ecos')} | 1.00 | |")
    ratio = med["ours"] / med["ecos"] if "ecos" in med else float("nan")
    lines.append(f"| `vsj-cosim run` ({size.get('ours', 0) / 1e6:.0f} MB results.csv, full precision) | "
                 f"{med['ours']:.2f} s [{min(times['ours']):.2f} - {max(times['ours']):.2f}] | {cpu('ours')} | "
                 f"{ratio:.2f} of ECOS's | <= 0.5 ({'met' if ratio <= 0.5 else 'MISSED'}) |")
    for name, what in (("ours 1M", "--no-plot"), ("ours 1M + plots", f"with its {len(run_plots(sc))} plots and report.html")):
        if stepping[name]:
            st = statistics.median(stepping[name])
            r = med[name] / st
            lines.append(f"| `vsj-cosim run`, 1 000 000 steps (20 s at 20 us), {what} | {med[name]:.2f} s "
                         f"[{min(times[name]):.2f} - {max(times[name]):.2f}] | {cpu(name)} | "
                         f"{r:.2f} of its stepping ({st:.2f} s) | <= 1.5 ({'met' if r <= 1.5 else 'MISSED'}) |")
    lines += ["", f"{load_note()}."]
    return publish("whole", lines, args.write_doc, "bench_whole.py")


if __name__ == "__main__":
    main()
