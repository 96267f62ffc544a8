"""One benchmark contender in its own process (bench/run_all.py starts one per configuration, so
that each one's peak memory is its own): runs the scenario `repeats` times after `warmup` untimed
runs and prints a JSON object with the whole-run and stepping-loop times of every repeat.

    python bench/contender.py KIND SCENARIO --stop S --step H --repeats R [--record-out FILE.npy]

KIND: master-py | master-c | ecos | libcosim (the floor is bench/floor/floor).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import numpy as np  # noqa: E402

from vsj_cosim.master import run as master  # noqa: E402
from vsj_cosim.system.scenario import Scenario  # noqa: E402
from snapshot import load_frozen  # noqa: E402


def run_master(kind: str, scenario: Scenario, repeats: int, warmup: int, record_out: Path | None) -> dict:
    """master-py / master-c: run_scenario with engine="python" / "c"; the stepping loop's own time is
    the master's Result.loop_time."""
    engine = "c" if kind == "master-c" else "python"
    whole, loop = [], []
    for i in range(warmup + repeats):
        t0 = time.perf_counter()
        result = master.run_scenario(scenario, log=lambda _m: None, engine=engine)
        elapsed = time.perf_counter() - t0
        if result.engine != engine:
            raise RuntimeError(f"{kind}: the master ran the {result.engine} loop, not {engine}")
        if i >= warmup:
            whole.append(elapsed)
            loop.append(result.loop_time)
    if record_out:
        np.save(record_out, np.column_stack([result.values[r].astype(np.float64) for r in scenario.experiment.record]))
    return {"whole_s": whole, "loop_s": loop}


def _ssp(scenario, folder: Path) -> Path:
    from vsj_cosim.interop.ssp import write_ssp

    return write_ssp(scenario, folder / f"{scenario.name}.ssp")


def run_ecos(scenario: Scenario, repeats: int, warmup: int) -> dict:
    from ecospy import EcosLib, EcosSimulation

    from vsj_cosim.interop.ssp import read_ssp

    EcosLib.set_log_level("warn")
    whole, loop = [], []
    with tempfile.TemporaryDirectory(prefix="vsj_bench_") as tmp:
        ssp = _ssp(scenario, Path(tmp))
        sets = sorted({n for c in read_ssp(ssp).components.values() for n in c.parameter_sets})
        for i in range(warmup + repeats):
            t0 = time.perf_counter()
            sim = EcosSimulation(ssp_path=str(ssp), step_size=scenario.experiment.step)
            if not sim.init(scenario.experiment.start_time, sets[0] if sets else None):
                raise RuntimeError(f"ECOS init failed: {EcosLib.get_last_error()}")
            t1 = time.perf_counter()
            sim.step(scenario.experiment.n_steps)
            t2 = time.perf_counter()
            sim.terminate()
            sim.free()
            if i >= warmup:
                whole.append(time.perf_counter() - t0)
                loop.append(t2 - t1)
    return {"whole_s": whole, "loop_s": loop}


def run_libcosim(scenario: Scenario, repeats: int, warmup: int) -> dict:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    h_ns = round(scenario.experiment.step * 1e9)
    whole, loop = [], []
    with tempfile.TemporaryDirectory(prefix="vsj_bench_") as tmp:
        ssp = _ssp(scenario, Path(tmp))
        for i in range(warmup + repeats):
            t0 = time.perf_counter()
            execution = CosimExecution.from_ssp_file(str(ssp), h_ns)
            if not execution.step(1):  # libcosim initializes inside its first step
                raise RuntimeError("libcosim: first step failed")
            t1 = time.perf_counter()
            if not execution.step(scenario.experiment.n_steps - 1):
                raise RuntimeError("libcosim: stepping failed")
            t2 = time.perf_counter()
            execution.stop()
            del execution
            if i >= warmup:
                whole.append(time.perf_counter() - t0)
                # per-step cost over the n - 1 timed steps, scaled to n steps
                loop.append((t2 - t1) * scenario.experiment.n_steps / (scenario.experiment.n_steps - 1))
    return {"whole_s": whole, "loop_s": loop}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("kind", choices=["master-py", "master-c", "ecos", "libcosim"])
    p.add_argument("scenario", type=Path)
    p.add_argument("--stop", type=float, required=True)
    p.add_argument("--step", type=float, required=True)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--warmup", type=int, default=1, help="untimed runs first")
    p.add_argument("--record-out", type=Path)
    p.add_argument("--fmu-dir", type=Path, help="take our FMUs from this folder (the bench's snapshot)")
    args = p.parse_args()
    scenario = load_frozen(args.scenario, [f"experiment.stop_time={args.stop!r}", f"experiment.step={args.step!r}"],
                           args.fmu_dir)
    if args.kind.startswith("master"):
        out = run_master(args.kind, scenario, args.repeats, args.warmup, args.record_out)
    elif args.kind == "ecos":
        out = run_ecos(scenario, args.repeats, args.warmup)
    else:
        out = run_libcosim(scenario, args.repeats, args.warmup)
    out["n_steps"] = scenario.experiment.n_steps
    print(json.dumps(out))


if __name__ == "__main__":
    main()
