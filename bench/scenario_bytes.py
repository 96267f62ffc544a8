"""Before/after check of a change to the master: the bytes of results.csv of every shipped scenario.

    python bench/scenario_bytes.py --json before.json [--stop-time 0.2]      # on the old code
    python bench/scenario_bytes.py --json after.json --compare before.json  # on the new code

Every scenario in scenarios/ (and scenarios/robustness/) is run with both engines and both algorithms
(vsj-cosim run NAME --stop-time S --engine E --algorithm A --no-plot -q --format csv), and each results.csv
the run writes (a sweep's too, one per combination) is hashed (sha256). --compare exits 1 and names every
run whose files differ from the other file's. Nothing is kept but the JSON: no golden files in git. To run
the old code, point PYTHONPATH at a checkout of it (e.g. `git archive main | tar -x -C /tmp/old`).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENGINES = ("c", "python")
ALGORITHMS = ("gauss-seidel", "jacobi")
LONGER = {"rated_stiffness_step": 0.6}  # a metric's time is later than the default stop time


def scenario_files() -> list[Path]:
    return sorted((ROOT / "scenarios").glob("*.toml")) + sorted((ROOT / "scenarios" / "robustness").glob("*.toml"))


def run_hashes(scenario: Path, engine: str, algorithm: str, stop_time: float) -> dict[str, str]:
    """relative path of each results.csv written -> its sha256; {"error": message} if the run failed."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, "-m", "vsj_cosim.cli", "run", str(scenario), "--stop-time", str(stop_time),
               "--engine", engine, "--algorithm", algorithm, "--no-plot", "-q", "--format", "csv",
               "--out", str(out), "--jobs", "1"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            return {"error": (done.stderr.strip().splitlines() or ["exit %d" % done.returncode])[-1]}
        return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(out.rglob("results.csv"))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, required=True, help="where to write the hashes")
    ap.add_argument("--compare", type=Path, help="hashes of the other code to compare with")
    ap.add_argument("--stop-time", type=float, default=0.2)
    ap.add_argument("--only", nargs="*", help="scenario stems to run (default: all)")
    args = ap.parse_args()
    hashes: dict[str, dict[str, str]] = {}
    for path in scenario_files():
        if args.only and path.stem not in args.only:
            continue
        for engine in ENGINES:
            for algorithm in ALGORITHMS:
                key = f"{path.relative_to(ROOT / 'scenarios')} {engine} {algorithm}"
                hashes[key] = run_hashes(path, engine, algorithm, max(args.stop_time, LONGER.get(path.stem, 0.0)))
                print(key, "error: " + hashes[key]["error"] if "error" in hashes[key] else
                      f"{len(hashes[key])} file(s)", flush=True)
    args.json.write_text(json.dumps(hashes, indent=1, sort_keys=True))
    if args.compare is None:
        return 0
    other = json.loads(args.compare.read_text())
    differ = [k for k in hashes if hashes[k] != other.get(k)]
    for k in differ:
        print(f"DIFFERS: {k}: {hashes[k]} vs {other.get(k)}")
    print(f"{len(hashes) - len(differ)} of {len(hashes)} runs bit for bit the same")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
