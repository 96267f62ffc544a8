"""Robustness study of the stiffness controller on the joint as built (issue 21 item 6): writes docs/robustness.md.

    .venv/bin/python bench/robustness.py [--seeds 4] [--jobs 2] [--keep DIR] [--write-doc | --out FILE]

The report is printed; docs/robustness.md is rewritten only with --write-doc.

Every run goes through the command line, `vsj-cosim run FILE --set ... --out DIR --no-plot`, in at most
`--jobs` concurrent subprocesses (each `--jobs 1`); figures are read back from each run's metrics.json,
summary.json and results.csv. The base is the shipped rated_* files, the joint as built (electrical drive);
each case of bench/robustness_cases.py changes one factor from there and runs once on that drive and once on
the paper's ideal drive (the value beside each row): the sine reference (rated_sine), the random reference over
`--seeds` seeds (rated_random with kref.seed = s and dist.seed = 100 + s, the crank starting at the angle of
K_ref(0), found by a one-step probe run that reads the controller's feed-forward angle; one run per case of a
copy of rated_random.toml with a zip [sweep] over the seeds, written to the work folder), and the +10 deg crank
step (rated_step). Then stiffness tracking while the joint moves under loads 0-20 N.m
(scenarios/robustness/moving_sine.toml).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

CLI = Path(sys.executable).parent / "vsj-cosim"
if not CLI.is_file():  # before numpy: another python has neither the package nor its console script
    sys.exit(f"bench/robustness.py: no vsj-cosim beside {sys.executable}; run it with the python of the "
             "environment vsj-cosim is installed in: .venv/bin/python bench/robustness.py [--write-doc]")

import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robustness_cases as rc  # noqa: E402
import robustness_report as report  # noqa: E402

COLUMNS = ("kref.y", "plant.w_Rm")
MOVING_COLUMNS = ("plant.phi_2", "plant.w_2", "plant.psi", "plant.tau_J", "plant.w_Rm")


@dataclass(frozen=True)
class Job:
    key: tuple
    scenario: Path
    overrides: tuple[str, ...]
    stop_time: float | None = None
    sweep_labels: tuple = ()  # a scenario with a [sweep]: one outcome per combination, keyed key + (label,)


@dataclass
class Outcome:
    metrics: dict[str, dict[str, float]]
    columns: dict[str, np.ndarray] = field(default_factory=dict)


def read_outcome(folder: Path, columns: tuple[str, ...]) -> Outcome:
    data = json.loads((folder / "metrics.json").read_text())
    # metrics.json writes NaN (e.g. a step that never settles) as null
    metrics = {m["kind"]: {k: math.nan if v is None else v for k, v in m["values"].items()} for m in data["metrics"]}
    cols = {}
    if columns:
        header = (folder / "results.csv").read_text().splitlines()[0].split(",")
        names = [h.split(" [")[0] for h in header]
        table = np.loadtxt(folder / "results.csv", delimiter=",", skiprows=1, ndmin=2)
        cols = {c: table[:, names.index(c)] for c in ("time", *columns) if c in names}
    return Outcome(metrics, cols)


def run(job: Job, work: Path, columns: tuple[str, ...] = ()) -> dict[tuple, Outcome]:
    out = work / "_".join(str(k).replace(" ", "") for k in job.key)[:150]
    cmd = [str(CLI), "run", str(job.scenario), "--out", str(out), "--no-plot", "--jobs", "1", "--quiet"]
    for o in job.overrides:
        cmd += ["--set", o]
    if job.stop_time is not None:
        cmd += ["--stop-time", repr(job.stop_time)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
    if not job.sweep_labels:
        return {job.key: read_outcome(out, columns)}
    combos = json.loads((out / "summary.json").read_text())["combinations"]
    assert [c["label"] for c in combos] == [str(x) for x in job.sweep_labels], combos
    return {(*job.key, x): read_outcome(out / c["folder"], columns) for x, c in zip(job.sweep_labels, combos)}


def run_all(jobs: list[Job], work: Path, n: int, label: str, columns: tuple[str, ...] = ()) -> dict[tuple, Outcome]:
    done: dict[tuple, Outcome] = {}
    started = time.perf_counter()
    with ThreadPoolExecutor(max_workers=n) as pool:  # each thread waits on one vsj-cosim process
        futures = [pool.submit(run, j, work, columns) for j in jobs]
        for i, f in enumerate(futures, 1):
            done.update(f.result())
            if i % 10 == 0 or i == len(jobs):
                print(f"  {label}: {i}/{len(jobs)} vsj-cosim runs ({time.perf_counter() - started:.0f} s)", flush=True)
    return done


def derived_drive() -> dict[str, float]:
    """The electrical drive's constants in use at the FMU's defaults (adjMotor.k_eff, R_eff, i_max_eff, w_rated),
    read from the built VSJPlant after initialization: the supply case states k and R at these values."""
    import fmpy
    from vsj_cosim.fmi.fmus import own_fmu_path

    names = ["adjMotor.k_eff", "adjMotor.R_eff", "adjMotor.i_max_eff", "adjMotor.w_rated"]
    row = fmpy.simulate_fmu(str(own_fmu_path("VSJPlant")), stop_time=1e-3, output=names)[0]  # fields by name
    return {"k": float(row["adjMotor.k_eff"]), "R": float(row["adjMotor.R_eff"]),
            "i_max": float(row["adjMotor.i_max_eff"]), "w_rated": float(row["adjMotor.w_rated"])}


def est_variant(work: Path, source: Path) -> Path:
    """A copy of a base file with the torque sensor's reading wired to the controller (mode stiffnessEst)."""
    path = work / f"{source.stem}_est.toml"
    path.write_text(source.read_text(encoding="utf-8") + rc.EST_CONNECTION, encoding="utf-8")
    return path


def seeds_scenario(work: Path, source: Path, seeds: list[int], starts: dict[int, tuple[float, float]]) -> Path:
    """A random base file plus a zip [sweep] over the seeds (and each seed's start), so that one vsj-cosim
    run covers the seeds of a case: the reference seed, R_e's seed 100 + s, K_ref(0) and its crank angle."""
    params = {"kref.seed": seeds, "dist.seed": [100 + s for s in seeds],
              "controller.K_ref": [starts[s][0] for s in seeds], "controller.theta_R": [starts[s][1] for s in seeds],
              "plant.theta_R_start": [starts[s][1] for s in seeds]}
    labels = ", ".join(f'"{s}"' for s in seeds)
    lines = ["", "[sweep]", 'mode = "zip"', f"labels = [{labels}]", "[sweep.parameters]"]
    lines += [f'"{k}" = [{", ".join(repr(v) for v in vals)}]' for k, vals in params.items()]
    path = work / f"{source.stem}_seeds.toml"
    path.write_text(source.read_text(encoding="utf-8") + "\n".join(lines) + "\n", encoding="utf-8")
    return path


def start_angles(seeds: list[int], work: Path, n: int) -> dict[int, tuple[float, float]]:
    """seed -> (K_ref(0), crank angle of K_ref(0)) from a one-step run: the controller's feed-forward angle
    theta_R_ref at t = 0 is the inverse of Eqs. 22/27 at K_ref(0) and psi = 0 (the joint starts at rest)."""
    jobs = [Job(("probe", s), rc.BASES["random"], (f"kref.seed={s}",), 1e-3) for s in seeds]
    out = run_all(jobs, work, n, "start angles", ("kref.y", "controller.theta_R_ref"))  # one-step runs
    return {s: (float(out[("probe", s)].columns["kref.y"][0]), float(out[("probe", s)].columns["controller.theta_R_ref"][0]))
            for s in seeds}


def study_jobs(cases: list[rc.Case], files: dict[tuple[str, bool], Path], seeds: list[int]) -> list[Job]:
    """files: (base, est) -> scenario file. Keys: (drive label, case index, base[, seed])."""
    jobs = []
    for i, case in enumerate(cases):
        for label, drive in (("built", case.drive), ("ideal", rc.IDEAL)):
            if label == "ideal" and not case.ideal:
                continue
            o = (drive, *case.overrides)
            for base in case.bases:
                jobs.append(Job((label, i, base), files[(base, case.est)], o,
                                sweep_labels=tuple(seeds) if base == "random" else ()))
    return jobs


def moving_jobs() -> list[Job]:
    return [Job(("moving", label, tau_l), rc.MOVING, (drive, *rc.moving_overrides(tau_l)))
            for tau_l in rc.LOADS_MOVING for label, drive in (("built", rc.ELECTRICAL), ("ideal", rc.IDEAL))]


def ci95(x: list[float]) -> tuple[float, float]:
    a = np.asarray(x)
    return float(a.mean()), float(stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4, help="random references per case (default 4)")
    parser.add_argument("--jobs", type=int, default=2, help="concurrent vsj-cosim processes (default 2)")
    parser.add_argument("--keep", type=Path, help="keep every run's output folder here (default: a removed temp dir)")
    parser.add_argument("--write-doc", action="store_true", help="rewrite docs/robustness.md with the report")
    parser.add_argument("--out", type=Path, help="write the report to this file instead")
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error("--seeds must be at least 2 (a confidence interval needs two)")
    started = time.perf_counter()
    work = args.keep or Path(tempfile.mkdtemp(prefix="vsj-robustness-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run([str(CLI), "build"], check=True, capture_output=True)
        derived = derived_drive()
        cases = rc.cases(derived)
        seeds = list(range(1, args.seeds + 1))
        starts = start_angles(seeds, work, args.jobs)
        files = {("sine", False): rc.BASES["sine"], ("step", False): rc.BASES["step"],
                 ("sine", True): est_variant(work, rc.BASES["sine"]),
                 ("random", False): seeds_scenario(work, rc.BASES["random"], seeds, starts)}
        files[("random", True)] = seeds_scenario(work, est_variant(work, rc.BASES["random"]), seeds, starts)
        jobs = study_jobs(cases, files, seeds)
        res = run_all(jobs, work, args.jobs, "cases", COLUMNS)
        moving = run_all(moving_jobs(), work, args.jobs, "moving joint", MOVING_COLUMNS)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    text = report.markdown(report.Study(res, moving, cases, seeds, derived, len(jobs) + len(moving) + len(seeds)),
                           ci95, time.perf_counter() - started, args)
    target = args.out or (rc.ROOT / "docs" / "robustness.md" if args.write_doc else None)
    if target is None:
        print(text)
        print(f"({time.perf_counter() - started:.0f} s; --write-doc rewrites docs/robustness.md)")
    else:
        target.write_text(text, encoding="utf-8")
        print(f"wrote {target} ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
