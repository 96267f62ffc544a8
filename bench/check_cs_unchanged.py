"""Are the co-simulation results of this tree those of another commit, bit for bit?

Exports the base commit (git archive) into a temporary folder, then runs each scenario twice, once with the
base tree's package and FMU sources and once with this tree's, each in its own Python process and FMU
cache (`python -S` with only the virtual environment's site-packages on the path, so that the editable
install's finder cannot hand this tree's fmu_src/ to the base run), and compares the recorded results.csv
files byte for byte. Made for changes that must not touch the co-simulation path (issue 24's Model
Exchange plant): a difference names the scenario, the first differing line and column.

    .venv/bin/python bench/check_cs_unchanged.py --base 70fa7b4 [--speed]

--speed also times the two plant builds side by side: 20000 fmi2DoStep calls of 0.1 ms (the crank moving
under load), alternating between the builds, 7 rounds, the best round of each; prints the ratio.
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


SPEED_CODE = """
import sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier="VSJPlant", instanceName="t")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode()
s.setReal([vr["tau_R"], vr["tau_L"]], [0.05, 1.0]); s.exitInitializationMode()
step, c, t, h = s.dll.fmi2DoStep, s.component, 0.0, 1e-4
t0 = time.perf_counter()
for k in range(20000):
    step(c, t, h, 1)
    t += h
print(time.perf_counter() - t0)
"""


def speed(fmus: dict[str, Path]) -> None:
    best = {name: float("inf") for name in fmus}
    for _round in range(7):
        for name, fmu in fmus.items():
            done = subprocess.run([sys.executable, "-c", SPEED_CODE, str(fmu)], capture_output=True, text=True,
                                  check=True)
            best[name] = min(best[name], float(done.stdout))
    print("20000 doSteps of 0.1 ms, best of 7: " + ", ".join(f"{n} {t * 1e3:.1f} ms" for n, t in best.items()) +
          f"; this / base = {best['this'] / best['base']:.3f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the commit whose co-simulation results must be reproduced")
    parser.add_argument("--speed", action="store_true", help="also time the two plant builds' doStep")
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
        if args.speed:
            speed({name: work / f"cache-{name}" / "fmus" / "fmi2" / "VSJPlant.fmu" for name in ("base", "this")})
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
