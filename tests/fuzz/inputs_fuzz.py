"""A seeded fuzzer of input tables (`vsj-cosim run X.fmu --inputs table.csv`; issue 25: 2147483648 in a later row
was fed to the FMU as -2147483648, in the first row or as inf it was a traceback, a `time [h]` header was taken as
seconds). Each case is a random table for Probe's inputs (u_real Real, u_int Integer, u_bool Boolean; u_str String,
which a table cannot drive): headers with units ([s], [h], [ms], [-], [rad], garbage), cells at and beyond the
integer limits (2^31 - 1, 2^31, -2^31 - 1, 2^63, 1e3, 1.5, inf, nan, 1e308, text, empty), times that repeat,
decrease or are not numbers, 1 to 6 rows. The table is read and the run made in this process (either engine).
A finding: an exception other than ScenarioError (one line) or SimulationError; a time unit other than seconds
accepted; a recorded Integer or Boolean output that is not one of the table's values (a wrapped integer); a
recorded Real beyond the column's range (the linear interpolation stays within it).

    python tests/fuzz/inputs_fuzz.py --cases 1000 --seed 1
"""
from __future__ import annotations

import random
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

INT_CELLS = ["0", "1", "-1", "2147483647", "-2147483648", "2147483648", "-2147483649", "9223372036854775808",
             "1e3", "1.5", "inf", "nan", "", " 7 ", "x", "1e400", "-0"]
REAL_CELLS = ["0", "1.5", "-2", "1e308", "-1e308", "5e-324", "inf", "-inf", "nan", "1e400", "x", "", "2147483648"]
BOOL_CELLS = ["0", "1", "true", "false", "True", "2", "-1", "yes", "", "1.0"]
UNITS = ["", " [s]", " [h]", " [ms]", " [-]", " [rad]", " [", " []", " [s] [s]"]


@dataclass
class Report:
    cases: int = 0
    accepted: int = 0
    refused: int = 0
    findings: list[str] = field(default_factory=list)


def table(rng: random.Random) -> tuple[str, dict[str, list[str]], str]:
    """(CSV text, column -> cells, the time column's unit text)."""
    columns = rng.sample(["u_real", "u_int", "u_bool"] + (["u_str"] if rng.random() < 0.1 else []),
                         rng.randint(1, 3))
    time_unit = rng.choice(UNITS) if rng.random() < 0.4 else rng.choice(["", " [s]"])
    head = ["time" + time_unit] + [c + (rng.choice(UNITS) if rng.random() < 0.2 else "") for c in columns]
    n = rng.randint(1, 6)
    times = sorted(round(rng.uniform(0, 1.2), 2) for _ in range(n))
    if rng.random() < 0.1:
        times[rng.randrange(n)] = rng.choice([-1.0, float("nan"), 5.0])
    cells: dict[str, list[str]] = {c: [] for c in columns}
    rows = [",".join(head)]
    for t in times:
        row = [repr(t)]
        for c in columns:
            pool = {"u_real": REAL_CELLS, "u_int": INT_CELLS, "u_bool": BOOL_CELLS, "u_str": ["a"]}[c]
            cell = rng.choice(pool) if rng.random() < 0.5 else pool[rng.randrange(min(3, len(pool)))]
            cells[c].append(cell)
            row.append(cell)
        rows.append(",".join(row))
    return "\n".join(rows) + "\n", cells, time_unit


def _number(cell: str) -> float:
    s = cell.strip().lower()
    if s in ("true", "false"):
        return float(s == "true")
    return float(s) if s else float("nan")


def one_case(rng: random.Random, folder: Path, probe: Path) -> tuple[str, str | None]:
    from vsj_cosim.errors import ScenarioError, SimulationError  # noqa: PLC0415
    from vsj_cosim.master.run import run_scenario  # noqa: PLC0415
    from vsj_cosim.system.scenario import single_fmu_scenario  # noqa: PLC0415

    text, cells, time_unit = table(rng)
    path = folder / "inputs.csv"
    path.write_text(text)
    engine = rng.choice(["c", "python"])
    where = f"table {text!r}, engine {engine}"
    try:
        res = run_scenario(single_fmu_scenario(probe, (), inputs=path), engine=engine, log=lambda _m: None)
    except ScenarioError as exc:
        if "\n" in str(exc):
            return "refused", f"{where}: a multi-line error {exc!r}"
        return "refused", None
    except SimulationError:
        return "failed", None
    except Exception as exc:  # noqa: BLE001 - the finding itself
        return "error", f"{where}: {type(exc).__name__}: {exc}"
    if time_unit.strip().strip("[]").strip() not in ("", "s"):  # "time", "time []", "time [s]": seconds
        return "accepted", f"{where}: the time unit {time_unit.strip()!r} was taken as seconds"
    for column, out in (("u_int", "p.y_int"), ("u_bool", "p.y_bool"), ("u_real", "p.y_real")):
        ref = next((r for r in res.values if r.endswith("." + out.split(".")[1])), None)
        if column not in cells or ref is None:
            continue
        given = np.array([_number(c) for c in cells[column]])
        got = np.asarray(res.values[ref], dtype=np.float64)[1:]  # row 0: before the table's first value is set
        if column == "u_real":
            # w0 v0 + w1 v1 (fmpy's formula) may round one ulp or two beyond the end values it lies between
            slack = 4 * np.finfo(float).eps * np.abs(given).max()
            if len(got) and (got.min() < given.min() - slack or got.max() > given.max() + slack):
                return "accepted", f"{where}: {ref} reaches {got.min()!r} .. {got.max()!r}, outside the column"
        elif not set(got.tolist()) <= set(given.tolist()):
            return "accepted", f"{where}: {ref} holds {sorted(set(got.tolist()) - set(given.tolist()))[:3]}, " \
                               "not a value of the table"
    return "accepted", None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            outcome, finding = one_case(rng, Path(tmp), probe)
            report.cases += 1
            report.accepted += outcome == "accepted"
            report.refused += outcome == "refused"
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 300, argv)
    report = harness.with_probe(lambda probe: fuzz(args.cases, args.seed, probe))
    return harness.finish(f"{report.cases} cases: {report.accepted} accepted, {report.refused} refused, "
                          f"{len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.exit(main())
