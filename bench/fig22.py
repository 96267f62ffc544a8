"""Fig. 22 of the paper against the model: does the adjustment motor's torque fall as the stiffness rises?

    .venv/bin/python bench/fig22.py [--write-doc]

The paper (Section 4, Fig. 22): "When the expected tracking stiffness increase, the output torque of the
stiffness adjustment motor decreases and vice versa", explained by the spring bar's potential energy falling as
the stiffness rises. This script runs paper_sine, rated_sine, paper_random and rated_random (Figs. 22a/22b) with
`vsj-cosim run ... --no-plot`, and over each whole run measures the Pearson correlations of the adjustment torque
with K_e, with dK_e/dt (central differences of the recorded reference) and of |torque| with K_e, for the
commanded torque controller.tau_R and, where recorded, the torque delivered at the motor shaft plant.tau_Rm.
The trend counts as reproduced when corr(tau_R, K_e) <= -R_TREND (a fall visible by eye in a figure: this
project's threshold, the paper gives no number). The report is printed; with --write-doc it is also written into
docs/model.md (the block fig22) and into the notes of the four scenarios (the note starting "Fig. 22").
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CLI = Path(sys.executable).parent / "vsj-cosim"
if not CLI.is_file():
    sys.exit(f"bench/fig22.py: no vsj-cosim beside {sys.executable}; run it with the python of the environment "
             "vsj-cosim is installed in: .venv/bin/python bench/fig22.py [--write-doc]")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_block import write_block  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("paper_sine", "rated_sine", "paper_random", "rated_random")
TORQUES = ("controller.tau_R", "plant.tau_Rm")  # commanded, delivered at the motor shaft
R_TREND = 0.5
MODEL_DOC = ROOT / "docs" / "model.md"
NOTE_START = '  "Fig. 22'


def read_columns(csv: Path) -> dict[str, np.ndarray]:
    names = [h.split(" [")[0] for h in csv.read_text().splitlines()[0].split(",")]
    table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return {n: table[:, i] for i, n in enumerate(names)}


def corr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a, b)[0, 1])


def measure(name: str, work: Path) -> dict:
    out = work / name
    cmd = [str(CLI), "run", name, "--out", str(out), "--no-plot", "--quiet", "--jobs", "1"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
    c = read_columns(out / "results.csv")
    drive = json.loads((out / "metrics.json").read_text())["model_settings"]["plant"]["adjMotor.drive"]
    k_e = c["kref.y"]
    dk_e = np.gradient(k_e, c["time"])  # central differences: relative error (2 pi f h)^2 / 6 < 1e-5 at 1 Hz, 1 ms
    figures = {}
    for t in TORQUES:
        if t in c:
            figures[t] = {"K_e": corr(c[t], k_e), "dK_e/dt": corr(c[t], dk_e), "|.| vs K_e": corr(np.abs(c[t]), k_e)}
    return {"scenario": name, "drive": drive, "figures": figures}


def verdict(r: float) -> str:
    return "reproduced" if r <= -R_TREND else "not reproduced"


def report_lines(results: list[dict]) -> list[str]:
    rows = ["| scenario | drive | torque | corr(tau, K_e) | corr(tau, dK_e/dt) | corr(abs(tau), K_e) | Fig. 22 trend |",
            "|---|---|---|---|---|---|---|"]
    for r in results:
        for t, f in r["figures"].items():
            rows.append(f"| {r['scenario']} | {r['drive']} | `{t}` | {f['K_e']:+.2f} | {f['dK_e/dt']:+.2f} "
                        f"| {f['|.| vs K_e']:+.2f} | {verdict(f['K_e'])} |")
    return rows


def note(r: dict) -> str:
    f = r["figures"]["controller.tau_R"]
    trend = ("reproduced" if f["K_e"] <= -R_TREND else "NOT reproduced")
    return (f"{NOTE_START}'s trend (the adjustment torque falls as the stiffness rises) is {trend} here: over this run "
            f"corr(tau_R, K_e) = {f['K_e']:+.2f}, corr(tau_R, dK_e/dt) = {f['dK_e/dt']:+.2f}, corr(|tau_R|, K_e) = "
            f"{f['|.| vs K_e']:+.2f} (bench/fig22.py --write-doc, docs/model.md section 2c): the torque follows the "
            "direction of the crank's motion (it works against the clamp friction), not the stiffness level.\",")


def write_note(path: Path, text: str) -> None:
    """Replace the scenario file's Fig. 22 note (or add it at the end of its notes)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("notes = ["))
    end = next(i for i in range(start, len(lines)) if lines[i] == "]")
    kept = [ln for ln in lines[start + 1:end] if not ln.startswith(NOTE_START)]
    lines[start + 1:end] = [*kept, text]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-doc", action="store_true",
                        help="write the table into docs/model.md (block fig22) and the scenarios' Fig. 22 notes")
    args = parser.parse_args(argv)
    subprocess.run([str(CLI), "build"], check=True, capture_output=True)
    with tempfile.TemporaryDirectory(prefix="vsj-fig22-") as tmp:
        results = [measure(s, Path(tmp)) for s in SCENARIOS]
    lines = report_lines(results)
    print("\n".join(lines))
    if args.write_doc:
        write_block("fig22", "\n".join(lines), "python bench/fig22.py --write-doc", doc=MODEL_DOC)
        for r in results:
            write_note(ROOT / "scenarios" / f"{r['scenario']}.toml", note(r))
        print("rewrote the Fig. 22 note of " + ", ".join(f"scenarios/{s}.toml" for s in SCENARIOS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
