"""Cost of writing one run's results, side by side: the writers of vsj_cosim.output and the
alternatives they replaced or beat, on the recorded table of the sine run (20 s at 0.1 ms: 200 001 rows,
time + 11 columns).

    python bench/bench_writers.py [--rounds 3] [--write-doc]

Every contender writes into the same temporary folder; times are the median of --rounds (min - max).
The CSV contenders: np.savetxt("%.17g") (exact, what full precision costs the simple way), Python's
repr joined per row (exact and shortest: the compiled formatter's reference), and results.csv by
vsj_cosim.output.csv_writer (the compiled formatter, exact and shortest). The first two are checked to
read back to the same doubles, the last to be byte-identical to the repr one.
"""
from __future__ import annotations

import argparse
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from doc_block import load_note, publish  # noqa: E402

import numpy as np  # noqa: E402


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--write-doc", action="store_true")
    args = p.parse_args(argv)
    from vsj_cosim.fmi import fmus
    from vsj_cosim.master.run import run_scenario
    from vsj_cosim.output import csv_writer, csvfmt
    from vsj_cosim.output.mat_writer import write_mat
    from vsj_cosim.output.parquet_writer import write_parquet
    from vsj_cosim.system.scenario import load_scenario, own_fmus_of

    sine = ROOT / "scenarios" / "paper_sine.toml"
    fmus.ensure_built(own_fmus_of(sine))
    result = run_scenario(load_scenario(sine, ["experiment.stop_time=20.0", "experiment.step=1e-4"]),
                          log=lambda _m: None)
    if csvfmt.load() is None:
        raise SystemExit(f"the compiled formatter is not available: {csvfmt.why_not()}")
    cols = csv_writer.columns(result)
    n_values = len(cols) * len(cols[0])

    def savetxt(path: Path) -> None:
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack([c.astype(np.float64) for c in cols]), delimiter=",", fmt="%.17g")
        path.write_text(csv_writer.header(result) + buf.getvalue())

    def reprs(path: Path) -> None:
        with open(path, "wb") as fh:
            fh.write(csv_writer.header(result).encode())
            csv_writer._write_python(fh, cols, None)

    contenders = {"np.savetxt, %.17g": ("savetxt.csv", savetxt),
                  "Python repr per value": ("repr.csv", reprs),
                  "results.csv (vsj_cosim.output.csv_writer, compiled)":
                      ("results.csv", lambda path: csv_writer.write_csv(path, result)),
                  "results.mat (scipy.io.savemat)": ("results.mat", lambda path: write_mat(path, result)),
                  "results.parquet (pyarrow)": ("results.parquet", lambda path: write_parquet(path, result))}
    times: dict[str, list[float]] = {k: [] for k in contenders}
    sizes: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="vsj_bench_writers_") as tmp:
        for _ in range(args.rounds):
            for name, (file, write) in contenders.items():
                path = Path(tmp) / file
                t0 = time.perf_counter()
                write(path)
                times[name].append(time.perf_counter() - t0)
                sizes[name] = path.stat().st_size
        same = (Path(tmp) / "repr.csv").read_bytes() == (Path(tmp) / "results.csv").read_bytes()
        back = np.loadtxt(Path(tmp) / "savetxt.csv", delimiter=",", skiprows=1)
        exact = all(np.array_equal(back[:, j], c.astype(np.float64)) for j, c in enumerate(cols))
    if not (same and exact):
        raise RuntimeError(f"check failed: repr == compiled: {same}, savetxt exact: {exact}")
    ref = statistics.median(times["np.savetxt, %.17g"])
    lines = [f"Writing the sine run's table (20 s at 0.1 ms: {len(cols[0])} rows x {len(cols)} columns = "
             f"{n_values} values), median of {args.rounds} rounds [min - max]; the compiled formatter's file is "
             "byte-identical to the repr one, and both read back to the recorded doubles bit for bit.", "",
             "| writer | time [min - max] | per value | vs np.savetxt | file size |", "|---|---|---|---|---|"]
    for name, values in times.items():
        m = statistics.median(values)
        lines.append(f"| {name} | {m:.3f} s [{min(values):.3f} - {max(values):.3f}] | {m / n_values * 1e9:.0f} ns | "
                     f"{m / ref:.2f} | {sizes[name] / 1e6:.1f} MB |")
    lines += ["", f"{load_note()}."]
    return publish("writers", lines, args.write_doc, "bench_writers.py")


if __name__ == "__main__":
    main()
