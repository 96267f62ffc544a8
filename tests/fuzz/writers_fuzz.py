"""A seeded fuzzer of the result writers (CSV, MAT, Parquet; vsj_cosim.output.writers) with every FMI type (issue 25:
`--format mat` with a String variable recorded raised ValueError after stepping, nothing kept). Each case is a
random result: 0 to 40 rows, columns of the dtypes the master and the interop tools hand over -- float64 (Real,
Float64), float32 (Float32), int8 .. uint64 (FMI 3.0 integers), int32 (Integer, Enumeration), bool (Boolean),
str (String) -- holding their extremes (NaN, +-inf, -0.0, subnormals, +-1e308, type limits; strings empty, with
commas, quotes, newlines, NUL, non-ASCII), random names (dots, spaces, clashes after MATLAB's renaming) and units.
Every format is written and read back with an independent reader (Python's csv module, scipy.io.loadmat,
pyarrow). A finding: a writer raises, or a value read back is not the value written (doubles bit for bit; a
float32 as the double it is; integers exactly; NaN as NaN).

    python tests/fuzz/writers_fuzz.py --cases 500 --seed 1
"""
from __future__ import annotations

import csv
import random
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

FLOATS = [0.0, -0.0, 1.0, -1.5, 0.1, 1e308, -1e308, 5e-324, 2.2250738585072014e-308, float("nan"), float("inf"),
          float("-inf"), 1 / 3, 2 ** 53 + 1.0]
TEXTS = ["", "a", "a,b", 'say "hi"', "line\nbreak", "tab\tx", "\u00e9\u4e2d\U0001f600", " lead", "trail ", "x" * 300,
         "\r", "=1+1", "0", "-"]
INTS = [np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64, np.uint64]
NAMES = ["p.y", "p.y_real", "a.b.c", "p.end", "p.1x", "p.x y", "p.\u00e9", "q.y", "p.Y", "x.time", "p.data", "p." + "v" * 70,
         "p.v" + "v" * 69]


@dataclass
class Report:
    cases: int = 0
    columns: int = 0
    findings: list[str] = field(default_factory=list)


def column(rng: random.Random, kind: str, n: int) -> np.ndarray:
    if kind == "float64":
        return np.array([rng.choice(FLOATS) if rng.random() < 0.6 else rng.uniform(-1e6, 1e6) for _ in range(n)])
    if kind == "float32":
        with np.errstate(over="ignore"):  # 1e308 as a float32 is inf, on purpose
            return np.array([rng.choice(FLOATS) for _ in range(n)], dtype=np.float64).astype(np.float32)
    if kind == "bool":
        return np.array([rng.random() < 0.5 for _ in range(n)], dtype=bool)
    if kind == "str":
        a = np.empty(n, dtype=object)
        a[:] = [rng.choice(TEXTS) for _ in range(n)]
        return a
    t = np.dtype(kind)
    info = np.iinfo(t)
    picks = [info.min, info.max, 0, 1, -1 if info.min < 0 else 2, info.min + 1, info.max - 1]
    return np.array([rng.choice(picks) if rng.random() < 0.7 else rng.randint(int(info.min), int(info.max))
                     for _ in range(n)], dtype=t)


def result(rng: random.Random):
    from vsj_cosim.result import RunResult  # noqa: PLC0415

    n = rng.choice([0, 1, 2, 5, 40])
    kinds = ["float64", "float32", "bool", "str"] + [np.dtype(t).name for t in INTS]
    names = rng.sample(NAMES, rng.randint(1, 6))
    values = {name: column(rng, rng.choice(kinds), n) for name in names}
    units = {name: rng.choice(["", "rad", "N.m", "m/s^2", "\u00b0C", "a,b", "[x]"]) for name in names}
    return RunResult(time=np.arange(n) * 0.001, values=values, units=units)


def _same(written: np.ndarray, read: np.ndarray) -> bool:
    """Read-back values equal to the written ones (doubles bit for bit, NaN as NaN)."""
    if written.dtype == object:
        return [str(v) for v in written] == [str(v) for v in read]
    if written.dtype.kind == "f":
        w, r = written.astype(np.float64), np.asarray(read, dtype=np.float64)
        return w.shape == r.shape and bool(np.all((w == r) & (np.signbit(w) == np.signbit(r)) | np.isnan(w) & np.isnan(r)))
    return [int(v) for v in written] == [int(v) for v in np.asarray(read).ravel()]


def check_csv(path: Path, res) -> str | None:
    with open(path, encoding="utf-8", newline="") as fh:  # newline="": a quoted "\r" is a value, not a line end
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    if len(body) != len(res.time):
        return f"results.csv: {len(body)} rows, {len(res.time)} written"
    for j, (name, a) in enumerate(res.values.items(), start=1):
        if not head[j].startswith(name + " ["):
            return f"results.csv: column {j} is {head[j]!r}, not {name}"
        texts = [r[j] for r in body]
        if a.dtype == object:
            read = np.array(texts, dtype=object)
        elif a.dtype.kind == "f":
            read = np.array([float(t) for t in texts])
        else:
            read = np.array([int(t) for t in texts], dtype=object)
        if not _same(a, read):
            return f"results.csv: {name} ({a.dtype}) reads back as {texts[:3]}..., written {a[:3].tolist()}..."
    return None


def check_mat(path: Path, res) -> str | None:
    from scipy.io import loadmat  # noqa: PLC0415

    from vsj_cosim.output.mat_writer import variables  # noqa: PLC0415 - the names it chose

    got = loadmat(str(path))
    columns = [str(c[0]) for c in got["columns"].ravel()]
    numeric = [r for r, a in res.values.items() if a.dtype != object]
    if columns != ["time", *numeric]:
        return f"results.mat: columns {columns}, expected {['time', *numeric]}"
    data = got["data"]
    for j, ref in enumerate(numeric, start=1):  # the data matrix is double: integers as the double they round to
        if not _same(res.values[ref].astype(np.float64), data[:, j] if len(res.time) else np.zeros(0)):
            return f"results.mat: data column {ref} ({res.values[ref].dtype}) differs"
    # The structs: one field per variable, in its own type (integers exact, text as cells), under the names the
    # writer chose (variables(), whose renaming is tested in tests/output/test_mat_parquet.py).
    chosen = {k: v for k, v in variables(res).items() if isinstance(v, dict) and k != "units"}
    if sum(len(fs) for fs in chosen.values()) != len(res.values):
        return f"results.mat: {sum(len(fs) for fs in chosen.values())} struct fields for {len(res.values)} variables"
    tops, queues = {}, {top: list(fs) for top, fs in chosen.items()}
    for ref in res.values:  # structs in the order their instance first appears, fields in record order
        inst = ref.partition(".")[0]
        if inst not in tops:
            tops[inst] = list(chosen)[len(tops)]
    for ref, a in res.values.items():
        top = tops[ref.partition(".")[0]]
        name = queues[top].pop(0)
        stored = got[top][0, 0][name]
        read = [c[0] if len(c) else "" for c in stored.ravel()] if a.dtype == object else stored.ravel()
        if a.dtype == object:
            read = np.array([str(v) for v in read], dtype=object)
        if not _same(a, np.asarray(read) if a.dtype != object else read):
            return f"results.mat: {top}.{name} ({ref}, {a.dtype}) differs: {list(read)[:3]} for {a[:3].tolist()}"
    return None


def check_parquet(path: Path, res) -> str | None:
    import pyarrow.parquet as pq  # noqa: PLC0415

    table = pq.read_table(path)
    if table.column_names != ["time", *res.values]:
        return f"results.parquet: columns {table.column_names}"
    for ref, a in res.values.items():
        read = table.column(ref).to_pylist()
        if not _same(a, np.array(read, dtype=object if a.dtype == object or a.dtype.kind in "iub" else np.float64)):
            return f"results.parquet: {ref} ({a.dtype}) differs"
    return None


def one_case(rng: random.Random, folder: Path) -> str | None:
    from vsj_cosim.output.writers import results_files  # noqa: PLC0415

    res = result(rng)
    folder.mkdir(parents=True, exist_ok=True)
    for f in folder.iterdir():
        f.unlink()
    kinds = {ref: str(a.dtype) for ref, a in res.values.items()}
    try:
        for out in results_files(lambda name: folder / name, ["csv", "mat", "parquet"], "fuzz"):
            out.finish(res)
    except Exception as exc:  # noqa: BLE001 - the finding itself
        return f"{type(exc).__name__}: {exc} (columns {kinds}, {len(res.time)} rows)"
    for check, name in ((check_csv, "results.csv"), (check_mat, "results.mat"), (check_parquet, "results.parquet")):
        try:
            why = check(folder / name, res)
        except Exception as exc:  # noqa: BLE001 - a file its reader cannot read
            why = f"{name} unreadable: {type(exc).__name__}: {exc}"
        if why:
            return f"{why} (columns {kinds}, {len(res.time)} rows)"
    return None


def fuzz(cases: int, seed: int, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            finding = one_case(rng, Path(tmp) / "set")
            report.cases += 1
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 300, argv)
    report = fuzz(args.cases, args.seed)
    return harness.finish(f"{report.cases} cases, {len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    sys.exit(main())
