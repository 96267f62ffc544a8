#!/usr/bin/env python3
"""How the master's set-up scales (issue 25): the stepping plan in recorded variables, and a whole SSP system in
components, each measured at a size and at twice that size, with the ratio of the times side by side. A linear
step doubles (ratio ~2); a quadratic one quadruples (~4), a cubic one ~8.

1. master.plan.compile_plan with N recorded outputs of one instance (no FMU: the plan's tables only).
2. An SSP package of N components (N/2 VSJSignal -> VSJPlant pairs, each plant's psi recorded), written by
   export-ssp's write_ssp, then load_ssp (parse, validate against the FMUs) and a run of 2 steps
   (plan_order, compile_plan, instantiation, initialization, the compiled loop), each phase timed.

3. --pairs N: the per-step cost of an N-instance system (N/2 VSJSignal -> VSJPlant pairs, 0.1 ms steps) in the
   compiled loop (run_scenario's loop_time) against ECOS's on the same SSP (its sim.step loop), interleaved round
   by round, median per step and the ratio (issue 20: at most 0.4x ECOS's).

    python bench/bench_scaling.py                         # 1e5 / 2e5 outputs; 1500 / 3000 components
    python bench/bench_scaling.py --outputs 20000 --components 400
    python bench/bench_scaling.py --pairs 50 [--pair-stop 1.0] [--rounds 5]   # only the per-step ratio
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vsj_cosim.fmi import fmus  # noqa: E402
from vsj_cosim.interop.ssp import load_ssp, write_ssp  # noqa: E402
from vsj_cosim.master.plan import compile_plan  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402


def plan_seconds(n_outputs: int) -> float:
    record = [(0, vr, 0) for vr in range(n_outputs)]
    t = time.perf_counter()
    compile_plan([], [0], record)
    return time.perf_counter() - t


def pairs_scenario(folder: Path, n_components: int, light: Path | None = None) -> Path:
    """N/2 VSJSignal -> VSJPlant pairs; with `light` (the Gain test FMU) VSJSignal -> Gain pairs, whose doStep
    costs next to nothing, so that what is left is the master's own cost."""
    pairs = n_components // 2
    fmu, inp, out = (f'"{light}"', "u", "y") if light else ('"VSJPlant"', "tau_R_dist", "psi")
    lines = ["record = [" + ", ".join(f'"p{i}.{out}"' for i in range(pairs)) + "]",
             "[experiment]", "stop_time = 0.002", "step = 0.001"]
    for i in range(pairs):
        lines += [f"[instances.s{i}]", 'fmu = "VSJSignal"', f"[instances.p{i}]", f"fmu = {fmu}"]
    for i in range(pairs):
        lines += ["[[connections]]", f'from = "s{i}.y"', f'to = "p{i}.{inp}"']
    path = folder / f"pairs_{n_components}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def ssp_seconds(folder: Path, n_components: int) -> dict[str, float]:
    sc = load_scenario(pairs_scenario(folder, n_components))
    package = write_ssp(sc, folder / f"pairs_{n_components}.ssp")
    t = time.perf_counter()
    system = load_ssp(package)
    loaded = time.perf_counter() - t
    t = time.perf_counter()
    res = run_scenario(system, log=lambda _m: None)
    ran = time.perf_counter() - t
    assert res.status == "complete" and len(res.values) == n_components // 2
    return {"load_ssp": loaded, "run": ran, "total": loaded + ran}


def light_fmu(folder: Path) -> Path:
    """The Gain test FMU (tests/fmus_src/Gain: y = k u + b + c t), built into folder."""
    sys.path.insert(0, str(ROOT / "tests"))
    from fmus_src.testfmus import build_test_fmu  # noqa: PLC0415

    return build_test_fmu("Gain", folder)


def pairs_per_step(n_components: int, stop: float, rounds: int, write_doc: bool = False, light: bool = False) -> None:
    """The compiled loop's and ECOS's per-step cost on the pairs system, side by side (bench/contender.py)."""
    import statistics  # noqa: PLC0415

    sys.path.insert(0, str(ROOT / "bench"))
    from contender import run_ecos, run_master  # noqa: PLC0415

    def scenario_of(folder: Path, gain: Path | None):
        path = pairs_scenario(folder, n_components, gain)
        path.write_text(path.read_text().replace("stop_time = 0.002", f"stop_time = {stop}")
                        .replace("step = 0.001", "step = 0.0001"))
        return load_scenario(path)

    def per_step(sc) -> float:
        res = run_scenario(sc, log=lambda _m: None)
        assert res.engine == "c", res.engine
        return res.loop_time / sc.experiment.n_steps

    with tempfile.TemporaryDirectory() as tmp:
        gain = light_fmu(Path(tmp) / "gain")
        sc = scenario_of(Path(tmp), gain if light else None)
        # With the plants: the same system with Gain in their place, run by the compiled loop in each round,
        # bounds what is the master's own (signals, Gains and the loop) from above, so that the plants'
        # doStep work, which ECOS pays as well, bounds from below the ratio any master could reach.
        (Path(tmp) / "light").mkdir()
        sc_light = None if light else scenario_of(Path(tmp) / "light", gain)
        ours: list[float] = []
        ecos: list[float] = []
        ours_light: list[float] = []
        run_master("master-c", sc, 1, 1, None)  # warm-up: the libraries loaded, the loop built
        for _ in range(rounds):
            ours.append(per_step(sc))
            if sc_light is not None:
                ours_light.append(per_step(sc_light))
            ecos.append(statistics.median(run_ecos(sc, 1, 0)["loop_s"]) / sc.experiment.n_steps)
    from doc_block import load_note, verdict_of_two, write_block  # noqa: PLC0415

    a, b = statistics.median(ours), statistics.median(ecos)
    ratios = [o / e for o, e in zip(ours, ecos)]  # round by round: the two ran back to back
    verdict = verdict_of_two(a / b, min(ours) / min(ecos), 0.4)
    what = "Gain (the test FMU y = k u + b + c t: next to no work of its own)" if light else "VSJPlant"
    text = (f"{n_components} instances ({n_components // 2} VSJSignal -> {what} pairs, each pair's output recorded), "
            f"{sc.experiment.n_steps} steps of 0.1 ms, median of {rounds} interleaved rounds: the compiled loop "
            f"{a * 1e6:.2f} us/step (run_scenario's loop_time), ECOS {b * 1e6:.2f} us/step on the same SSP (its "
            f"sim.step loop); ratio of the medians {a / b:.3f}, of the minima {min(ours) / min(ecos):.3f}, per "
            f"round {statistics.median(ratios):.3f} [{min(ratios):.3f} - {max(ratios):.3f}] (issue 20 target: <= 0.4, "
            f"{verdict}).")
    if ours_light:
        floors = [(o - g) / e for o, g, e in zip(ours, ours_light, ecos)]
        text += (f" The same system with Gain in the plants' place took the compiled loop "
                 f"{statistics.median(ours_light) * 1e6:.2f} us/step in the same rounds, an upper bound of the "
                 f"master's own cost with the signals; the rest, the {n_components // 2} plants' own doStep, is "
                 f"{(a - statistics.median(ours_light)) / b:.3f} of ECOS's step by the medians, per round "
                 f"{statistics.median(floors):.3f} [{min(floors):.3f} - {max(floors):.3f}] (the ratio's own per-round "
                 "figures above are the ones to compare it with): no master can reach a ratio below that on this "
                 "system.")
    text += f" {load_note()}."
    print(text)
    if write_doc:
        write_block("pairs-light" if light else "pairs", text, f"python bench/bench_scaling.py --pairs {n_components} "
                    f"--rounds {rounds}{' --light' if light else ''} --write-doc")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, help="only the per-step cost of this many instances against ECOS's")
    ap.add_argument("--pair-stop", type=float, default=1.0, help="stop time of the --pairs run (s)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--write-doc", action="store_true", help="--pairs: rewrite the pairs block of docs/performance.md")
    ap.add_argument("--light", action="store_true", help="--pairs: Gain test FMUs in place of the plants")
    ap.add_argument("--outputs", type=int, default=100_000, help="recorded outputs for compile_plan (and twice)")
    ap.add_argument("--components", type=int, default=1500, help="SSP components (and twice)")
    args = ap.parse_args()
    fmus.ensure_built(["VSJSignal", "VSJPlant"])
    if args.pairs:
        pairs_per_step(args.pairs, args.pair_stop, args.rounds, args.write_doc, args.light)
        return
    n = args.outputs
    a, b = plan_seconds(n), plan_seconds(2 * n)
    print(f"compile_plan, recorded outputs: {n}: {a:.3f} s, {2 * n}: {b:.3f} s, ratio {b / a:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        m = args.components
        ssp_seconds(Path(tmp), 20)  # warm-up: the FMU libraries loaded, the compiled loop built, imports done
        small, large = ssp_seconds(Path(tmp), m), ssp_seconds(Path(tmp), 2 * m)
    for phase in small:
        print(f"SSP components, {phase}: {m}: {small[phase]:.2f} s, {2 * m}: {large[phase]:.2f} s, "
              f"ratio {large[phase] / small[phase]:.2f}")


if __name__ == "__main__":
    main()
