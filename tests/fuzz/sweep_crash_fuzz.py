"""A seeded fuzzer of crashing FMUs in sweeps (issue 25: a segfault in one combination broke the pool, every
unfinished combination was "worker died"). Each case is a local sweep of 2 to 7 combinations of Probe where a
random subset crashes at a random time in a random way (SIGSEGV, abort(), exit(3), a write through NULL) or fails
with fmi2Error, run with 1 to 3 workers. The oracle is the case itself: a finding is a combination that should have
crashed or failed and is recorded without an error, one that should have run and has an error or not all its rows
(Probe's ramp = t checked), or an exception escaping run_sweep.

    python tests/fuzz/sweep_crash_fuzz.py --cases 20 --seed 1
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

ROOT = Path(__file__).resolve().parents[2]
STEPS = 10
STEP = 0.01


@dataclass
class Report:
    cases: int = 0
    crashed: int = 0
    findings: list[str] = field(default_factory=list)


def one_case(rng: random.Random, folder: Path, probe: Path) -> tuple[int, str | None]:
    from vsj_cosim.study.sweep import run_sweep  # noqa: PLC0415
    from vsj_cosim.system.scenario import load_scenario  # noqa: PLC0415

    n = rng.randint(2, 7)
    plan = [rng.choice(["ok", "ok", "crash", "fail"]) for _ in range(n)]
    crash = [rng.uniform(0.0, STEPS * STEP) if p == "crash" else 1e300 for p in plan]
    fail = [rng.uniform(0.0, STEPS * STEP) if p == "fail" else 1e300 for p in plan]
    how = [float(rng.randrange(4)) for _ in plan]
    f = folder / "s.toml"
    f.write_text(f'[experiment]\nstop_time = {STEPS * STEP!r}\nstep = {STEP!r}\n\n[instances.p]\nfmu = "{probe}"\n\n'
                 f'[sweep]\nmode = "zip"\n[sweep.parameters]\n"p.crash_time" = {crash!r}\n"p.fail_time" = {fail!r}\n'
                 f'"p.crash_how" = {how!r}\n')
    jobs = rng.randint(1, 3)
    where = f"plan {plan}, jobs {jobs}"
    if jobs == 1 and "crash" in plan:  # a serial sweep runs in this process: a crash would end the fuzzer too
        jobs = 2
    try:
        out = run_sweep(load_scenario(f).combinations(), jobs=jobs)
    except Exception as exc:  # noqa: BLE001 - the finding itself
        return plan.count("crash"), f"{where}: {type(exc).__name__}: {exc}"
    for i, ((_label, res, err), p) in enumerate(zip(out, plan)):
        if p != "ok" and not err:
            return plan.count("crash"), f"{where}: combination {i} ({p}) has no error"
        if p == "crash" and "died" not in err:
            return plan.count("crash"), f"{where}: combination {i} crashed, its error says {err!r}"
        if p == "ok":
            if err or res is None or len(res.time) != STEPS + 1:
                return plan.count("crash"), f"{where}: combination {i} should have run: {err!r}"
            k = np.arange(STEPS + 1)
            if not np.array_equal(res.values["p.ramp"], np.where(k == 0, 0.0, (k - 1) * STEP + STEP)):
                return plan.count("crash"), f"{where}: combination {i}'s ramp is not its time"
    return plan.count("crash"), None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            crashed, finding = one_case(rng, Path(tmp), probe)
            report.cases += 1
            report.crashed += crashed
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 10, argv)
    report = harness.with_probe(lambda probe: fuzz(args.cases, args.seed, probe))
    return harness.finish(f"{report.cases} cases, {report.crashed} crashing combinations, "
                          f"{len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.exit(main())
