"""The benchmark: the paper's sine run, side by side, in one process tree.

    python bench/run_all.py [--repeats 5] [--quick] [--write-doc]

Contenders (each configuration in its own child process, so peak memory is per contender):
  floor           bench/floor/floor: the FMU sources linked into one C program, plain loop
  master-py       vsj_cosim.master.run.run_scenario, its pure-Python loop
  master-c        the same master with the compiled loop (vsj_cosim.master.fastloop)
  ecos, libcosim  the scenario exported as SSP (vsj_cosim.interop.ssp.write_ssp), run by ecospy / libcosimpy
Configurations: stop 2 s and 20 s (6 s too, for the growth fit) x communication step 1 ms, 0.1 ms.
Repeats are interleaved (round r runs every contender once), each in a fresh child process that
first does one untimed warm-up run.
Prints the tables and, with --write-doc, rewrites the results block of docs/performance.md.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import numpy as np  # noqa: E402

from floor.build import build_floor  # noqa: E402
from doc_block import verdict_of_two, write_block  # noqa: E402
from snapshot import load_frozen, snapshot_fmus  # noqa: E402

WARMUP_MAX_STEPS = 60_000
CONTENDERS = ["floor", "master-py", "master-c", "ecos", "libcosim"]
FMU_SNAPSHOT = ROOT / "build" / "bench" / "fmus"
LAST_RUN = ROOT / "build" / "bench" / "last_run.json"


def run_child(cmd: list[str], warmup: int) -> tuple[dict, int]:
    """Run cmd, return (its JSON output, its peak resident memory in kB)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
        _pid, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        text, errors = out.read(), err.read()
    if proc.returncode != 0:
        raise RuntimeError(f"$ {' '.join(cmd)}\nexit {proc.returncode}\n{text[-2000:]}{errors[-4000:]}")
    lines = [line for line in text.splitlines() if line.startswith("{")]
    if cmd[0].endswith("floor"):
        rows = [json.loads(line) for line in lines]
        data = {"whole_s": [r["whole_s"] for r in rows[warmup:]], "loop_s": [r["loop_s"] for r in rows[warmup:]]}
    else:
        data = json.loads(lines[-1])
    return data, usage.ru_maxrss


def measure(kind: str, floor_exe: Path, scenario: Path, stop: float, step: float, repeats: int,
            record_out: Path | None = None) -> dict:
    n_steps = int(round(stop / step))
    warmup = 1 if n_steps <= WARMUP_MAX_STEPS else 0  # long runs amortize the cold start themselves
    if kind == "floor":
        cmd = [str(floor_exe), repr(step), str(n_steps), str(repeats + warmup)]
        if record_out:
            cmd.append(str(record_out))
    else:
        cmd = [sys.executable, str(ROOT / "bench" / "contender.py"), kind, str(scenario), "--stop", repr(stop),
               "--step", repr(step), "--repeats", str(repeats), "--warmup", str(warmup), "--fmu-dir", str(FMU_SNAPSHOT)]
        if record_out:
            cmd += ["--record-out", str(record_out)]
    data, rss = run_child(cmd, warmup)
    data.update(kind=kind, stop=stop, step=step, n_steps=n_steps, rss_kb=rss)
    return data


def measure_interleaved(kinds: list[str], floor_exe: Path, scenario: Path, stop: float, step: float,
                        repeats: int) -> list[dict]:
    """`repeats` rounds, each running every contender once (in a fresh child, after one untimed
    warm-up run in that child): load from other processes on the machine then spreads over all
    contenders alike instead of falling on whichever ran at a busy moment."""
    merged: dict[str, dict] = {}
    for _round in range(repeats):
        for kind in kinds:
            r = measure(kind, floor_exe, scenario, stop, step, 1)
            m = merged.setdefault(kind, {**r, "whole_s": [], "loop_s": [], "rss_kb": 0})
            m["whole_s"] += r["whole_s"]
            m["loop_s"] += r["loop_s"]
            m["rss_kb"] = max(m["rss_kb"], r["rss_kb"])
    for kind in kinds:
        r = merged[kind]
        print(f"{kind:15s} stop {stop:4g} s step {step:g} s: loop {statistics.median(r['loop_s']):.4f} s, "
              f"whole {statistics.median(r['whole_s']):.4f} s, peak {r['rss_kb'] / 1024:.0f} MiB", flush=True)
    return list(merged.values())


def stats(values: list[float]) -> tuple[float, float, float]:
    return statistics.median(values), min(values), max(values)


def growth_exponent(points: list[tuple[int, float]]) -> float:
    """Least-squares slope of log(cost) against log(n_steps)."""
    x = np.log([p[0] for p in points])
    y = np.log([p[1] for p in points])
    return float(np.polyfit(x, y, 1)[0])


def bit_for_bit(floor_exe: Path, scenario: Path, stop: float, step: float) -> dict[str, bool]:
    """Record arrays of the floor and master-c: identical to master-py's?"""
    with tempfile.TemporaryDirectory(prefix="vsj_bench_") as tmp:
        files = {}
        for kind in ("floor", "master-py", "master-c"):
            files[kind] = Path(tmp) / (f"{kind}.bin" if kind == "floor" else f"{kind}.npy")
            measure(kind, floor_exe, scenario, stop, step, 0, files[kind])
        ref = np.load(files["master-py"])
        floor = np.fromfile(files["floor"]).reshape(ref.shape)
        return {"floor": bool(np.array_equal(floor, ref)),
                "master-c": bool(np.array_equal(np.load(files["master-c"]), ref))}


def tolerance_study(plant_fmu: Path, step: float, stop: float = 2.0) -> list[dict]:
    """The plant alone (paper's open-loop setup plus a crank drive): cost per simulated second and
    error against a tolerance-1e-12 reference, for several solver.tolerance values."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from vsj_cosim.master.fastloop import run_plan

    md = read_model_description(str(plant_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["psi", "w_2", "theta_R", "tau_J"]
    n_steps = int(round(stop / step))
    with tempfile.TemporaryDirectory(prefix="vsj_bench_") as tmp:
        unzip = extract(str(plant_fmu), unzipdir=tmp)

        def run(tol: float, repeats: int) -> tuple[np.ndarray, float, int]:
            best, values, n_ode = float("inf"), None, 0
            for _ in range(repeats):
                s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="VSJPlant", instanceName="plant")
                s.instantiate()
                s.setupExperiment(startTime=0.0, stopTime=stop)
                s.enterInitializationMode()
                s.setReal([vr["tau_M"], vr["tau_L"], vr["tau_R"], vr["theta_R_start"], vr["solver.tolerance"]],
                          [0.64, 2.0, 0.05, 2.36, tol])
                s.exitInitializationMode()
                t0 = time.perf_counter()
                res = run_plan([s], [], [0], start_time=0.0, step=step, n_steps=n_steps,
                               record=[(0, vr[n], "Real") for n in names])
                best = min(best, time.perf_counter() - t0)
                values = res.values
                n_ode = s.getInteger([vr["solver.nSteps"]])[0]
                s.terminate()
                s.freeInstance()
            return values, best, n_ode

        ref, ref_cost, ref_steps = run(1e-12, 1)
        span = np.ptp(ref, axis=0)
        rows = []
        for tol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-10, 1e-12):
            values, cost, n_ode = (ref, ref_cost, ref_steps) if tol == 1e-12 else run(tol, 5)
            err = np.max(np.abs(values - ref), axis=0) / span
            rows.append({"step": step, "tolerance": tol, "us_per_sim_s": cost / stop * 1e6, "ode_steps": int(n_ode),
                         "error": dict(zip(names, map(float, err)))})
        return rows


def fmt_t(seconds: float) -> str:
    return f"{seconds * 1e3:.2f} ms" if seconds >= 1e-3 else f"{seconds * 1e6:.1f} us"


TARGET_OVERHEAD_VS_ECOS = 1.0  # issue 6: the compiled loop's per-step overhead at or below ECOS's
TARGET_WHOLE_VS_FLOOR = 1.5    # issue 6: a whole sine run within 1.5x of the native floor


def targets(by: dict, kinds: list[str]) -> list[str]:
    """Issue 6's two targets for the compiled loop (master-c), each verdict computed (doc_block.verdict_of_two)."""
    out = ["**Targets** (compiled loop; verdict: met when the ratio of the medians and that of the minima are both "
           "within the target, missed when both are beyond, undecided when they straddle it)", "",
           "| run | overhead per step / ECOS's (target <= 1.0) | verdict | whole / floor (target <= 1.5) | verdict |",
           "|---|---|---|---|---|"]
    if "master-c" not in kinds:
        return []
    for (kind, stop, step), r in sorted(by.items()):
        f, e = by.get(("floor", stop, step)), by.get(("ecos", stop, step))
        if kind != "master-c" or not f:
            continue
        n = f["n_steps"]
        whole = (statistics.median(r["whole_s"]) / statistics.median(f["whole_s"]), min(r["whole_s"]) / min(f["whole_s"]))
        over, over_v = "-", "-"
        if e:
            fm, fl = statistics.median(f["loop_s"]) / n, min(f["loop_s"]) / n
            em, el = statistics.median(e["loop_s"]) / n, min(e["loop_s"]) / n
            rm, rl = statistics.median(r["loop_s"]) / n, min(r["loop_s"]) / n
            if em > fm and el > fl:
                ratios = ((rm - fm) / (em - fm), (rl - fl) / (el - fl))
                over = f"{ratios[0]:.2f} ({ratios[1]:.2f})"
                over_v = verdict_of_two(*ratios, TARGET_OVERHEAD_VS_ECOS)
        out.append(f"| {stop:g} s at {step * 1e3:g} ms | {over} | {over_v} | {whole[0]:.2f} ({whole[1]:.2f}) | "
                   f"{verdict_of_two(*whole, TARGET_WHOLE_VS_FLOOR)} |")
    return out + [""]


def report(results: list[dict], identical: dict, tol_rows: list[dict], scenario: Path, repeats: int,
           elapsed: float) -> str:
    by = {(r["kind"], r["stop"], r["step"]): r for r in results}
    kinds = [k for k in CONTENDERS if any(r["kind"] == k for r in results)]
    out = [f"Scenario: `{os.path.relpath(scenario, ROOT)}`; {repeats} interleaved rounds; each timed run in a "
           f"fresh child process after one untimed warm-up run there; times: median [min - max]; ratios: of the "
           f"medians (of the minima, the more robust estimate when other work loads the machine). Machine: {platform.machine()}, {os.cpu_count()} cores, "
           f"{platform.python_implementation()} {platform.python_version()}; load average at the end "
           f"{os.getloadavg()[0]:.1f} (other work on the machine inflates and spreads the times). Total bench time "
           f"{elapsed:.0f} s.", ""]
    for stop in (2.0, 20.0):
        for step in (1e-3, 1e-4):
            f, e = by.get(("floor", stop, step)), by.get(("ecos", stop, step))
            if not f:
                continue
            n = f["n_steps"]
            f_step, f_min = statistics.median(f["loop_s"]) / n, min(f["loop_s"]) / n
            e_step = statistics.median(e["loop_s"]) / n if e else None
            e_min = min(e["loop_s"]) / n if e else None
            out += [f"**{stop:g} s, step {step * 1e3:g} ms ({n} steps)**", "",
                    "| contender | per step, loop | whole run | loop / floor | whole / floor | loop / ECOS "
                    "| overhead per step / ECOS's | peak RSS |",
                    "|---|---|---|---|---|---|---|---|"]
            for k in kinds:
                r = by.get((k, stop, step))
                if not r:
                    continue
                lm, lmin, lmax = stats(r["loop_s"])
                wm, wmin, wmax = stats(r["whole_s"])
                per, per_min = lm / n, lmin / n

                def pair(a: float, b: float) -> str:
                    return f"{a:.2f} ({b:.2f})"

                ratio_e = pair(per / e_step, per_min / e_min) if e_step else "-"
                over_s = "-"
                if k != "floor" and e_step and e_step > f_step and e_min > f_min:
                    over_s = pair((per - f_step) / (e_step - f_step), (per_min - f_min) / (e_min - f_min))
                out.append(f"| {k} | {fmt_t(per)} [{fmt_t(per_min)} - {fmt_t(lmax / n)}] | {fmt_t(wm)} "
                           f"[{fmt_t(wmin)} - {fmt_t(wmax)}] | {pair(lm / statistics.median(f['loop_s']), lmin / min(f['loop_s']))} | "
                           f"{pair(wm / statistics.median(f['whole_s']), wmin / min(f['whole_s']))} | {ratio_e} | "
                           f"{over_s} | {r['rss_kb'] / 1024:.0f} MiB |")
            out.append("")
    out += targets(by, kinds)
    out += ["**Growth of the stepping-loop cost with the number of steps** (least-squares exponent of "
            "loop time vs n_steps over stop = 2, 6, 20 s at a fixed step, from the medians (from the minima); "
            "1 = linear)", "",
            "| contender | step 1 ms | step 0.1 ms |", "|---|---|---|"]
    for k in kinds:
        cells = []
        for step in (1e-3, 1e-4):
            rs = [r for r in results if r["kind"] == k and r["step"] == step]
            med = [(r["n_steps"], statistics.median(r["loop_s"])) for r in rs]
            low = [(r["n_steps"], min(r["loop_s"])) for r in rs]
            cells.append(f"{growth_exponent(med):.3f} ({growth_exponent(low):.3f})" if len(rs) >= 2 else "-")
        out.append(f"| {k} | " + " | ".join(cells) + " |")
    out += ["", "**Bit-for-bit** (whole record array of the 2 s / 1 ms run equal to master-py's): "
            + ", ".join(f"{k}: {'identical' if v else 'DIFFERENT'}" for k, v in identical.items()), ""]
    for step in sorted({row["step"] for row in tol_rows}, reverse=True):
        out += [f"**VSJPlant alone: cost per simulated second vs solver.tolerance, communication step "
                f"{step * 1e3:g} ms** (2 s, tau_M = 0.64, tau_L = 2, tau_R = 0.05 N.m, compiled loop, best of 5; "
                "error = max |x - x_ref| / range(x_ref) over the communication points, against the "
                "tolerance-1e-12 run at the same step)", "",
                "| solver.tolerance | cost per simulated s | DOPRI steps | error psi | error w_2 | error theta_R | "
                "error tau_J |", "|---|---|---|---|---|---|---|"]
        for row in (r for r in tol_rows if r["step"] == step):
            e = row["error"]
            mark = " (default)" if row["tolerance"] == 1e-6 else (" (reference)" if row["tolerance"] == 1e-12 else "")
            out.append(f"| {row['tolerance']:.0e}{mark} | {row['us_per_sim_s'] / 1e3:.2f} ms | {row['ode_steps']} | "
                       f"{e['psi']:.1e} | {e['w_2']:.1e} | {e['theta_R']:.1e} | {e['tau_J']:.1e} |")
        out.append("")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper_sine.toml")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="2 s runs only, 3 repeats")
    p.add_argument("--contenders", default=",".join(CONTENDERS))
    p.add_argument("--no-tolerance", action="store_true", help="skip the plant tolerance study")
    p.add_argument("--write-doc", action="store_true", help="rewrite the results block of docs/performance.md")
    p.add_argument("--from-json", type=Path, help="only re-render the report of a saved run (build/bench/last_run.json)")
    args = p.parse_args()
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        print(report(saved["results"], saved["identical"], saved["tolerance"], Path(saved["scenario"]),
                     saved["repeats"], saved["elapsed"]))
        return
    started = time.perf_counter()
    repeats = 3 if args.quick else args.repeats
    kinds = [k for k in args.contenders.split(",") if k]
    unknown = set(kinds) - set(CONTENDERS)
    if unknown:
        p.error(f"unknown contenders {sorted(unknown)}; choose from {CONTENDERS}")
    snapshot_fmus(FMU_SNAPSHOT)
    scenario = args.scenario.resolve()
    sc = load_frozen(scenario, [], FMU_SNAPSHOT)
    floor_exe = build_floor(sc, ROOT / "build" / "bench" / "floor")
    stops = (2.0,) if args.quick else (2.0, 6.0, 20.0)
    results = []
    for stop in stops:
        for step in (1e-3, 1e-4):
            results += measure_interleaved(kinds, floor_exe, scenario, stop, step, repeats)
    identical = bit_for_bit(floor_exe, scenario, 2.0, 1e-3)
    print("bit for bit:", identical, flush=True)
    plant = FMU_SNAPSHOT / "VSJPlant.fmu"
    tol_rows = [] if args.no_tolerance else tolerance_study(plant, 1e-3) + tolerance_study(plant, 20e-3)
    elapsed = time.perf_counter() - started
    LAST_RUN.write_text(json.dumps({"results": results, "identical": identical, "tolerance": tol_rows,
                                    "scenario": str(scenario), "repeats": repeats, "elapsed": elapsed}))
    text = report(results, identical, tol_rows, scenario, repeats, elapsed)
    print(text)
    if args.write_doc:
        command = "python bench/run_all.py " + " ".join(sys.argv[1:])
        write_block("bench", text, command.strip())


if __name__ == "__main__":
    main()
