"""What running a single run isolated costs (vsj_cosim.master.isolated, `vsj-cosim run --isolate`): the same run
of a third-party FMU (tests/fmus_src/Probe) with --isolate and --no-isolate, side by side.

Both are run in this process through the command line's main() (so the imports and the FMU extraction are paid
once, before the first round), interleaved, timed by wall clock; the figure is the median of --rounds rounds per
size, and the ratio isolated / in-process. What isolation adds is one fork of this process, the child's copy-on-write
page faults and the crash guard's arming; a run that does not crash writes its files in the child as it would here.

    python bench/bench_isolation.py [--rounds 9] [--steps 1000 100000 1000000]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _probe(folder: Path) -> Path:
    sys.path.insert(0, str(ROOT / "tests"))
    from fmus_src.testfmus import build_test_fmu  # noqa: PLC0415

    return build_test_fmu("Probe", folder)


def _scenario(folder: Path, fmu: Path, steps: int) -> Path:
    f = folder / f"probe_{steps}.toml"
    f.write_text(f'[experiment]\nstop_time = {steps * 1e-3!r}\nstep = 0.001\n\n[instances.p]\nfmu = "{fmu}"\n')
    return f


def _time(main, scenario: Path, out: Path, isolate: bool) -> float:
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(["run", str(scenario), "--no-plot", "-q", "--out", str(out),
                     "--isolate" if isolate else "--no-isolate"])
    if code != 0:
        raise SystemExit(f"the run of {scenario} failed (exit {code})")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> list[tuple[int, float, float, float]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--steps", type=int, nargs="+", default=[1000, 100_000, 1_000_000])
    args = ap.parse_args(argv)
    from vsj_cosim.cli import main as cli  # noqa: PLC0415

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fmu = _probe(folder / "probe")
        for steps in args.steps:
            scenario = _scenario(folder, fmu, steps)
            for isolate in (True, False):  # warm-up: extraction, compiled loop, crash guard
                _time(cli, scenario, folder / "out", isolate)
            times: dict[bool, list[float]] = {True: [], False: []}
            for _ in range(args.rounds):
                for isolate in (True, False):
                    times[isolate].append(_time(cli, scenario, folder / "out", isolate))
            iso, inproc = statistics.median(times[True]), statistics.median(times[False])
            rows.append((steps, inproc, iso, iso / inproc))
    print("| steps | --no-isolate (s) | --isolate (s) | ratio |")
    print("|---|---|---|---|")
    for steps, inproc, iso, ratio in rows:
        print(f"| {steps} | {inproc:.3f} | {iso:.3f} | {ratio:.2f} |")
    return rows


if __name__ == "__main__":
    main()
