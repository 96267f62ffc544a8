"""Are the co-simulation results of this tree those of another commit, bit for bit?

Exports the base commit (git archive) into a temporary folder, then runs each scenario twice, once with the
base tree's package and FMU sources and once with this tree's, each in its own Python process and FMU
cache (`python -S` with only the virtual environment's site-packages on the path, so that the editable
install's finder cannot hand this tree's fmu_src/ to the base run), and compares the recorded results.csv
files byte for byte. Made for changes that must not touch the co-simulation path (issue 24's Model
Exchange plant): a difference names the scenario, the first differing line and column.

    .venv/bin/python bench/check_cs_unchanged.py --base 70fa7b4
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# (label, scenario, overrides): the two rated scenarios as shipped, and the sine one with 2 deg of gear
# backlash and a static clamp friction above the kinetic one (stick-slip with gear contact events)
CASES = [
    ("rated_sine", "rated_sine", []),
    ("rated_random", "rated_random", []),
    ("rated_sine_backlash_stiction", "rated_sine",
     ["plant.adjGear.backlash=0.03490658503988659", "plant.clamp.staticRatio=1.5"]),
]
RUNNER = """
import sys
sys.path[:0] = [sys.argv[1], sys.argv[2]]
import vsj_cosim.resources as r
assert r.fmu_sources().parent == __import__("pathlib").Path(sys.argv[1]).resolve(), r.fmu_sources()
from vsj_cosim.cli.app import main
sys.exit(main(sys.argv[3:]))
"""


def run(tree: Path, cache: Path, scenario: str, overrides: list[str], out: Path) -> Path:
    site = sysconfig.get_paths()["purelib"]
    args = ["run", scenario, "--out", str(out), "--quiet", "--no-plot"]
    for o in overrides:
        args += ["--set", o]
    env = dict(os.environ, VSJ_COSIM_CACHE=str(cache))
    done = subprocess.run([sys.executable, "-S", "-c", RUNNER, str(tree), site, *args], env=env, cwd=out.parent,
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{tree}: vsj-cosim run {scenario} failed:\n{done.stdout}{done.stderr}")
    return out / "results.csv"


def first_difference(a: bytes, b: bytes) -> str:
    for n, (la, lb) in enumerate(zip(a.splitlines(), b.splitlines()), start=1):
        if la != lb:
            for col, (ca, cb) in enumerate(zip(la.split(b","), lb.split(b",")), start=1):
                if ca != cb:
                    return f"line {n}, column {col}: {ca.decode()} != {cb.decode()}"
            return f"line {n}: {la.decode()} != {lb.decode()}"
    return f"lengths differ ({len(a.splitlines())} and {len(b.splitlines())} lines)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the commit whose co-simulation results must be reproduced")
    args = parser.parse_args()
    failed = 0
    with tempfile.TemporaryDirectory(prefix="cs-unchanged-") as tmp:
        work = Path(tmp)
        base = work / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
        for label, scenario, overrides in CASES:
            files = [run(tree, work / f"cache-{name}", scenario, overrides, work / f"{name}-{label}")
                     for name, tree in (("base", base), ("this", ROOT))]
            a, b = (f.read_bytes() for f in files)
            if a == b:
                print(f"{label}: results.csv identical ({len(a)} bytes, {len(a.splitlines())} lines)")
            else:
                failed += 1
                print(f"{label}: results.csv DIFFERS from {args.base}'s: {first_difference(a, b)}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
