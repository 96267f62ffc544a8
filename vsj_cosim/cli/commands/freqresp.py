"""vsj-cosim freqresp SCENARIO --input INST.VAR --output INST.VAR[,INST.VAR] --offset X --amplitudes A1,A2
--frequencies LO:HI:N[:log]: stepped-sine frequency response by co-simulation; writes freqresp.json,
freqresp.csv and bode.png."""
from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from pathlib import Path

from .common import add_scenario_options, fail, load, overrides_of

EPILOG = """\
examples:
  vsj-cosim freqresp rated_sine --input controller.K_ref --output plant.K --offset 2000 \\
      --amplitudes 100,400,1000 --frequencies 0.2:20:12:log

The input's connection is replaced by offset + A sin(2 pi f t); the first harmonic of each output is fitted
over the last --periods whole periods, after at least --settle seconds and one period. docs/freqresp.md.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("freqresp", help="stepped-sine frequency response of a scenario by co-simulation (Bode plot)",
                       description="Replace an input's connection by a sine, step its amplitude and frequency, "
                                   "and fit the first harmonic of the outputs: gain, phase, distortion, bandwidth.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, or the name of a shipped one")
    p.add_argument("--input", required=True, metavar="INST.VAR", help="the Real input the sine drives")
    p.add_argument("--output", required=True, metavar="INST.VAR[,INST.VAR]", help="the output(s) analysed")
    p.add_argument("--offset", type=float, required=True, metavar="X", help="the sine's offset (input unit)")
    p.add_argument("--amplitudes", required=True, metavar="A1,A2,...", help="sine amplitudes (input unit)")
    p.add_argument("--frequencies", required=True, metavar="LO:HI:N[:log]",
                   help="N frequencies from LO to HI Hz, evenly spaced (or geometrically with :log)")
    p.add_argument("--periods", type=int, default=5, metavar="P", help="whole periods analysed (default 5)")
    p.add_argument("--settle", type=float, default=0.5, metavar="T",
                   help="transient skipped before them: at least T seconds and one period (default 0.5 s)")
    p.add_argument("--rate-limit", type=float, metavar="R",
                   help="draw the largest first-harmonic gain, 4 R / (pi 2 pi f A), of an output whose rate of change "
                        "stays within R (output unit/s)")
    p.add_argument("--jobs", type=int, metavar="N", help="worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the points on this Dask cluster instead")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/freqresp_<scenario>/)")
    p.add_argument("--engine", choices=["c", "python"], default="c", help="the master's stepping loop")
    add_scenario_options(p)
    p.set_defaults(func=run)


def _numbers(text: str, option: str) -> list[float]:
    out = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ValueError(f"{option} {text}: {part.strip()!r} is not a finite number")
        out.append(value)
    return out


def parse_frequencies(text: str) -> tuple[float, float, int, bool]:
    parts = [p.strip() for p in text.split(":")]
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
        raise ValueError(f"--frequencies {text}: expected LO:HI:N or LO:HI:N:log")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--frequencies {text}: LO and HI must be numbers and N an integer") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi) or n < 1 or (n > 1 and lo == hi):
        raise ValueError(f"--frequencies {text}: expected 0 < LO < HI (Hz) and N >= 1")
    return lo, hi, n, len(parts) == 4


def run(args: argparse.Namespace) -> int:
    from ...errors import ScenarioError  # noqa: PLC0415 - simulation code loads only when the command runs
    from ...study.driven import check_input  # noqa: PLC0415
    from ...study.forked_pool import make_pool  # noqa: PLC0415
    from ...study.sweep_dask import DaskNotInstalled, SchedulerUnreachable  # noqa: PLC0415
    from ...study.freqresp import FreqrespProblem, Point, frequencies  # noqa: PLC0415
    from ...study.freqresp_output import bandwidths, write_all  # noqa: PLC0415

    try:
        amplitudes = _numbers(args.amplitudes, "--amplitudes")
        lo, hi, n, log = parse_frequencies(args.frequencies)
    except ValueError as exc:
        return fail(str(exc))
    if any(a <= 0 for a in amplitudes) or len(set(amplitudes)) != len(amplitudes):
        return fail(f"--amplitudes {args.amplitudes}: expected distinct positive amplitudes")
    if args.periods < 1:
        return fail(f"--periods must be >= 1, got {args.periods}")
    if not args.settle >= 0:
        return fail(f"--settle must be >= 0 s, got {args.settle:g}")
    if args.jobs is not None and args.jobs < 1:
        return fail(f"--jobs must be >= 1, got {args.jobs}")
    if args.rate_limit is not None and not args.rate_limit > 0:
        return fail(f"--rate-limit must be > 0, got {args.rate_limit:g}")
    overrides = overrides_of(args)
    sc = load(args.scenario, overrides, allow_large=args.allow_large, quiet=args.quiet)
    if sc.study.sweep:
        return fail(f"{sc.path}: has a [sweep]; measure one combination (remove the sweep or fix its values with "
                     "--set)")
    check_input(sc, args.input, "--input")
    outputs = [o.strip() for o in args.output.split(",") if o.strip()]
    for key in outputs:
        inst, _dot, var = key.partition(".")
        info = sc.system.variables.get(inst, {}).get(var)
        if info is None:
            raise ScenarioError(sc.path, "--output", f"'{key}': no such variable (instances: {', '.join(sc.system.instances)})")
        if info.type not in ("Real", "Integer"):
            raise ScenarioError(sc.path, "--output", f"'{key}' is {info.type}: only numeric outputs can be analysed")
    nyquist = 0.5 / sc.experiment.step
    if hi >= nyquist:
        return fail(f"--frequencies {args.frequencies}: {hi:g} Hz is not below the Nyquist frequency {nyquist:g} Hz "
                     f"of the communication step {sc.experiment.step:g} s")
    connected = [c.src for c in sc.system.connections if c.dst == args.input]
    notes = [f"the connection {connected[0]} -> {args.input} is replaced by the sine"] if connected else []
    problem = FreqrespProblem(sc, args.input, outputs, args.offset, args.periods, args.settle, args.engine, notes)
    points = [Point(a, f) for a in amplitudes for f in frequencies(lo, hi, n, log)]
    total = sum(problem.timing(p.frequency)[0] for p in points) * sc.experiment.step
    command = "vsj-cosim freqresp " + shlex.join(_argv_of(args))
    out = args.out or Path("results") / f"freqresp_{sc.name}"
    if not args.quiet:
        print(f"freqresp {sc.name}: {', '.join(outputs)} / {args.input}, {len(amplitudes)} amplitude(s) x {n} "
              f"frequencies = {len(points)} runs ({total:.4g} s simulated)")
        for note in notes:
            print(f"  note: {note}")
    started = time.perf_counter()
    # The longest runs (lowest frequencies) first, so that the pool's workers finish together.
    order = sorted(range(len(points)), key=lambda i: -problem.timing(points[i].frequency)[0])
    try:
        with make_pool(problem, args.jobs, args.scheduler) as pool:
            done = pool.map([points[i] for i in order])
    except (DaskNotInstalled, SchedulerUnreachable) as exc:
        return fail(f"--scheduler: {exc}")
    results = [None] * len(points)
    for i, r in zip(order, done):
        results[i] = r
    wall = time.perf_counter() - started
    files = write_all(out, problem, results, command, wall, args.rate_limit)
    failed = [r for r in results if r.error]
    print(f"  {len(points)} runs in {wall:.1f} s" + (f"; {len(failed)} failed, the first: {failed[0].error}"
                                                     if failed else ""))
    for key, per in bandwidths(problem, [r for r in results if not r.error]).items():
        text = ", ".join(f"A = {a}: " + (f"{f:.4g} Hz" if f is not None else f"above {hi:g} Hz") for a, f in per.items())
        print(f"    -3 dB bandwidth of {key}: {text}")
    print(f"wrote {out}/: {', '.join(files)}")
    return 1 if len(failed) == len(results) else 0


def _argv_of(args: argparse.Namespace) -> list[str]:
    out = [args.scenario]
    for item in overrides_of(args):
        out += ["--set", item]
    out += ["--input", args.input, "--output", args.output, "--offset", repr(args.offset), "--amplitudes",
            args.amplitudes, "--frequencies", args.frequencies]
    for key, default in {"periods": 5, "settle": 0.5, "engine": "c"}.items():
        if getattr(args, key) != default:
            out += [f"--{key}", str(getattr(args, key))]
    return out
