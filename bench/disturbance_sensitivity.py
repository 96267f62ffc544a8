"""How much of the tracking error the random disturbance R_e makes: rated_sine and rated_random without it, at
the shipped sigma (0.005 N.m) and at twice that, each over several seeds of R_e.

    .venv/bin/python bench/disturbance_sensitivity.py [--seeds 4] [--write-doc]

Each figure is the mean tracking error |K - K_e| / K_e of one `vsj-cosim run NAME --set dist.variance=V
--set dist.seed=S --no-plot` (read back from its metrics.json); a range is over the seeds. The report is printed;
with --write-doc it also replaces the block disturbance of docs/signal.md.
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
    sys.exit(f"bench/disturbance_sensitivity.py: no vsj-cosim beside {sys.executable}; run it with the python of "
             "the environment vsj-cosim is installed in: .venv/bin/python bench/disturbance_sensitivity.py")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_block import write_block  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIGNAL_DOC = ROOT / "docs" / "signal.md"
SCENARIOS = ("rated_sine", "rated_random")
SIGMAS = (0.0, 0.005, 0.01)  # N.m: none, the shipped R_e, twice it


def tracking_mean(name: str, sigma: float, seed: int, work: Path) -> float:
    out = work / f"{name}-{sigma:g}-{seed}"
    cmd = [str(CLI), "run", name, "--out", str(out), "--no-plot", "--quiet", "--set", f"dist.variance={sigma ** 2!r}",
           "--set", f"dist.seed={seed}"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
    metrics = json.loads((out / "metrics.json").read_text())["metrics"]
    return float(next(m["values"]["mean"] for m in metrics if m["kind"] == "tracking"))


def span(values: list[float]) -> str:
    lo, hi = min(values) * 100, max(values) * 100
    return f"{lo:.2f} %" if f"{lo:.2f}" == f"{hi:.2f}" else f"{lo:.2f}-{hi:.2f} %"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4, help="seeds of R_e per sigma (default 4)")
    parser.add_argument("--write-doc", action="store_true", help="replace the block disturbance of docs/signal.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for name in SCENARIOS:
            cells = []
            for sigma in SIGMAS:
                seeds = [1] if sigma == 0.0 else list(range(1, args.seeds + 1))  # no disturbance: one run
                cells.append(span([tracking_mean(name, sigma, s, Path(tmp)) for s in seeds]))
            rows.append(f"| {name} | " + " | ".join(cells) + " |")
    lines = [f"Mean tracking error |K - K_e| / K_e over the run, R_e over seeds 1-{args.seeds}:", "",
             "| scenario | no R_e | sigma 0.005 N.m (shipped) | sigma 0.01 N.m |", "|---|---|---|---|", *rows]
    text = "\n".join(lines)
    print(text)
    if args.write_doc:
        write_block("disturbance", text, "python bench/disturbance_sensitivity.py " + " ".join(sys.argv[1:]),
                    doc=SIGNAL_DOC)


if __name__ == "__main__":
    main()
