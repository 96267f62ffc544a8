#!/usr/bin/env python3
"""Issue 24's check on another tool's Model Exchange FMUs: the Reference FMUs BouncingBall, VanDerPol and
Dahlquist (FMI 2.0 and 3.0), built from a Reference-FMUs source checkout with the machine's C compiler as
ME-only copies (their modelDescription.xml without the CoSimulation element), run by `vsj-cosim run X.fmu` and
by fmpy.simulate_fmu(fmi_type="ModelExchange") with the same DefaultExperiment, compared on every output.

    python bench/verify_reference_fmus_me.py /path/to/Reference-FMUs     # prints the largest difference per FMU

Not a test: it needs the sources (github.com/modelica/Reference-FMUs; checked with v0.0.41)."""
from __future__ import annotations

import csv
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vsj_cosim.cli import main as vsj_main  # noqa: E402

MODELS = ("BouncingBall", "VanDerPol", "Dahlquist")
# The Reference FMUs give no DefaultExperiment tolerance: vsj-cosim then integrates at 1e-6
# (vsj_cosim.fmi.solver_spec.DEFAULT_RTOL), fmpy at 1e-5; fmpy is given the same 1e-6.
RTOL = 1e-6


def build_me_only(src: Path, model: str, version: int, out: Path) -> Path:
    """<out>/<model>_fmi<version>_me.fmu: the model's library (FMI_VERSION, DISABLE_PREFIX as the project's
    CMakeLists.txt sets them) and its FMI<version>.xml with the CoSimulation element removed."""
    xml = (src / model / f"FMI{version}.xml").read_text()
    xml = re.sub(r"\s*<CoSimulation\b([^>]*?/>|[^>]*>.*?</CoSimulation>)", "", xml, count=1, flags=re.S)
    assert "<CoSimulation" not in xml and "<ModelExchange" in xml
    lib = out / f"{model}{version}.so"
    cc = shutil.which("cc") or "gcc"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-DFMI_VERSION={version}", "-DDISABLE_PREFIX",
                    f"-I{src / 'include'}", f"-I{src / model}", "-o", str(lib), str(src / model / "model.c"),
                    str(src / "src" / f"fmi{version}Functions.c"), str(src / "src" / "cosimulation.c"), "-lm"],
                   check=True, capture_output=True)
    fmu = out / f"{model}_fmi{version}_me.fmu"
    platform = "linux64" if version == 2 else "x86_64-linux"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/{platform}/{model}.so")
    return fmu


def vsj_run(fmu: Path, out: Path) -> dict[str, np.ndarray]:
    rc = vsj_main(["run", str(fmu), "--no-plot", "--out", str(out)])
    assert rc == 0, f"vsj-cosim run {fmu.name}: exit {rc}"
    rows = list(csv.reader((out / "results.csv").open()))
    names = [h.rsplit(" [", 1)[0] for h in rows[0]]
    return {n.split(".", 1)[-1]: np.array([float(r[j]) for r in rows[1:]]) for j, n in enumerate(names)}


def main() -> None:
    src = Path(sys.argv[1]).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        for version in (2, 3):
            for model in MODELS:
                fmu = build_me_only(src, model, version, Path(tmp))
                ours = vsj_run(fmu, Path(tmp) / f"out_{model}{version}")
                ref = simulate_fmu(str(fmu), fmi_type="ModelExchange", record_events=False, relative_tolerance=RTOL,
                                   output_interval=float(ours["time"][1] - ours["time"][0]))
                assert np.allclose(ours["time"], ref["time"], atol=1e-9), model
                diffs = {v: float(np.max(np.abs(ours[v] - ref[v]))) for v in ref.dtype.names if v != "time"}
                print(f"FMI {version}.0 {model:13s} {len(ref)} rows, max |vsj-cosim - fmpy|: "
                      + ", ".join(f"{v} {d:.2e}" for v, d in diffs.items()))


if __name__ == "__main__":
    main()
