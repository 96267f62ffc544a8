"""Start-up cost of the command line: `vsj-cosim list` against `python -c "import numpy"`, side by side.

`list` (and `--help`) load only the command line and its light helpers, no simulation code (no fmpy,
numpy, matplotlib, scipy, dask, no FMU extraction or C build; tests/cli/test_packaging.py checks which
modules). Both commands are started as fresh processes, interleaved, and timed by wall clock; the
figure is the median of --rounds rounds. Target: `vsj-cosim list` within 2x of importing numpy.

    python bench/bench_startup.py [--rounds 21] [--write-doc]
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET = 2.0


def _time(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--write-doc", action="store_true", help="write the table into docs/performance.md")
    args = ap.parse_args(argv)
    script = shutil.which("vsj-cosim", path=str(Path(sys.executable).parent)) or shutil.which("vsj-cosim")
    if script is None:
        raise SystemExit("vsj-cosim is not installed in this environment (pip install -e .)")
    commands = {"python -c \"import numpy\"": [sys.executable, "-c", "import numpy"],
                "vsj-cosim list": [script, "list"],
                "python -c \"pass\"": [sys.executable, "-c", "pass"]}
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bytecode import NOTE, compile_package  # noqa: PLC0415
    from doc_block import load_note, publish  # noqa: PLC0415

    compile_package()
    for cmd in commands.values():  # warm the file cache
        _time(cmd)
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(args.rounds):
        for name, cmd in commands.items():
            times[name].append(_time(cmd))
    numpy_s = statistics.median(times["python -c \"import numpy\""])
    lines = [f"Start-up, median of {args.rounds} interleaved rounds (fresh processes, wall clock; {NOTE}); "
             f"target: `vsj-cosim list` <= {TARGET:g}x `import numpy`.", "",
             "| command | wall time [min - max] | vs import numpy |", "|---|---|---|"]
    for name, values in times.items():
        m = statistics.median(values)
        lines.append(f"| `{name}` | {1e3 * m:.0f} ms [{1e3 * min(values):.0f} - {1e3 * max(values):.0f}] | "
                     f"{m / numpy_s:.2f} |")
    ratio = statistics.median(times["vsj-cosim list"]) / numpy_s
    lines += ["", f"`vsj-cosim list` / `import numpy` = {ratio:.2f} ({'within' if ratio <= TARGET else 'ABOVE'} the "
              f"target). {load_note()}."]
    return publish("startup", lines, args.write_doc, "bench_startup.py")


if __name__ == "__main__":
    main()
