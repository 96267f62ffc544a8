#!/usr/bin/env python3
"""Issue 24's check of the Model Exchange plant outside our code and outside fmpy: the Reference FMUs' `fmusim`
(v0.0.39, the last release that ships it) simulates VSJPlant.fmu (FMI 2.0 and 3.0) through Model Exchange with
its own CVODE; each run is compared with fmpy's co-simulation run of the same FMU, on the communication grid.

    python bench/verify_plant_fmusim_me.py /path/to/fmusim        # prints the largest difference per run

Two runs per FMU: constant inputs (the crank breaks away, slips, sticks against the clamp with backlash and
stiction), and tests/test_plant_me.py's piecewise-constant inputs. With constant inputs fmusim agrees with
the co-simulation run about as closely as fmpy's ME run does (a few 1e-9 rad); with the input steps the
difference grows to 1e-6 .. 2e-5 rad. Attributed to fmusim's input handling, not shown further: it sets the
inputs in CVODE's root function (FMICVode.c `g`), i.e. at the times CVODE checks for roots, which may lie past
an input step, sets no stop time and no maximum step, while fmpy (same structure) limits the step to
(stop - start) / 50. fmusim also skips the grid point right after a state event that falls just before it
(FMI2MESimulation.c); such points are left out of the comparison and counted.

Building fmusim (Debian 12: cmake, libxml2-dev, zlib1g-dev): the sources of Reference-FMUs v0.0.39 (fmusim/,
include/, src/), CVODE from the LLNL sundials v7.3.0 sources (`cmake -DBUILD_SHARED_LIBS=OFF
-DBUILD_ARKODE=OFF -DBUILD_CVODES=OFF -DBUILD_IDA=OFF -DBUILD_IDAS=OFF -DBUILD_KINSOL=OFF`, then install),
minizip from zlib v1.3.1's contrib/minizip, then one gcc call with fmusim/CMakeLists.txt's source list,
`-DFMUSIM_VERSION='"0.0.39"'`, the cvode, libxml2 and minizip include folders, and
`libsundials_cvode.a libsundials_core.a -lxml2 -lz -ldl -lm`."""
from __future__ import annotations

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from test_plant_me import CASES, CS_TOL, ME_RTOL, _inputs  # noqa: E402
from vsj_cosim.fmi import fmus  # noqa: E402

CONSTANT = {"tau_R": 0.08, "tau_L": 1.0, "tau_M": 0.1, "adjMotor.drive": 1, "adjGear.backlash": 0.0349,
            "clamp.staticRatio": 1.5}
OUT = ("theta_R", "psi")


def fmusim_me(fmusim: Path, fmu: Path, start: dict, table: Path | None, out: Path) -> dict[str, np.ndarray]:
    args = [str(fmusim), "--interface-type", "me", "--solver", "cvode", "--tolerance", repr(ME_RTOL),
            "--stop-time", "2", "--output-interval", "1e-3", "--output-file", str(out)]
    for name in OUT:
        args += ["--output-variable", name]
    for name, value in start.items():
        args += ["--start-value", name, repr(value)]
    if table is not None:
        args += ["--input-file", str(table)]
    done = subprocess.run(args + [str(fmu)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"fmusim failed on {fmu}:\n{done.stdout}{done.stderr}")
    rows = list(csv.reader(out.open()))
    head = [h.strip('"') for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, head.index(name)] for name in head}


def compare(me: dict[str, np.ndarray], cs: np.ndarray) -> str:
    """On the grid points fmusim recorded (its last row at a time: after an event there)."""
    hits = [np.nonzero(np.abs(me["time"] - t) < 1e-9)[0] for t in cs["time"]]
    ok = np.array([len(h) > 0 for h in hits])
    last = np.array([h[-1] for h in hits if len(h)])
    parts = [f"max |delta {n}| {np.max(np.abs(me[n][last] - cs[n][ok])):.2e} rad" for n in OUT]
    return ", ".join(parts) + f" ({int((~ok).sum())} grid points not recorded by fmusim)"


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.split("\n\n")[1])
        return 2
    fmusim = Path(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        table = work / "in.csv"
        inputs = _inputs()
        table.write_text("time,tau_M,tau_R,tau_L\n" +
                         "".join(",".join(repr(float(v)) for v in row) + "\n" for row in inputs))
        for version in (2, 3):
            fmus.build(["VSJPlant"], fmi_version=version, log=lambda _m: None)
            fmu = fmus.own_fmu_path("VSJPlant", fmi_version=version)
            runs = [("constant inputs, backlash and stiction", {"solver.tolerance": CS_TOL, **CONSTANT}, None)]
            runs += [(f"input steps, {case}", {"solver.tolerance": CS_TOL, **start}, table)
                     for case, start in CASES.items()]
            for label, start, tab in runs:
                me = fmusim_me(fmusim, fmu, start, tab, work / "me.csv")
                cs = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-3,
                                  output=list(OUT), start_values=start, input=inputs if tab else None)
                print(f"FMI {version}.0, {label}: {compare(me, cs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
