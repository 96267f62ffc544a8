"""The figures of docs/controller.md section 7 (controller modes beyond the paper) and of `vsj-cosim tune`.

    python bench/bench_tune.py            # all sections (about 1-2 min on one core)
    python bench/bench_tune.py --quick    # skip the tuning runs of section 3
    python bench/bench_tune.py --regenerate   # first re-run the tuning behind scenarios/rated_*_best_nominal.toml

1. The best mode on the rated joint (rated drive, encoders, 1-sample delay): scenarios/rated_sine_best_nominal.toml
   and rated_random_best_nominal.toml (mode stiffnessFF, the nominal-only tuning; the robust configuration of
   rated_*_best.toml is bench/robust_best.py's and bench/robust_figures.py's) against the paper's structure with the `rated` gain set
   (rated_sine.toml, rated_random.toml): mean / RMS / max tracking errors, other seeds, and the crank step
   of rated_step.toml with either PID (mode crankAngle: the step has no reference motion to feed forward).
2. The controller's model off by +2 % in E and +1 % in d_T (K over-estimated by 1.02 * 1.01^4 = 6.1 %):
   the paper's structure, stiffnessFF and stiffnessEst (tau_J connected from the plant) on the sine and the
   random reference.
3. `vsj-cosim tune` from a start 3x off in every PID gain (x3 and /3) on rated_sine_best_nominal: objective reached
   against the best known one, evaluations and wall time.
4. Gain scheduling: the best mode's error per stiffness band (does one band dominate?).

Every run is one in-process master run (vsj_cosim.master.run.run_scenario); the tuning runs go through the
CLI entry point (vsj_cosim.cli.app.main), as a user would call them.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from vsj_cosim import fmubuild  # noqa: E402
from vsj_cosim.cli.app import main as cli  # noqa: E402
from vsj_cosim.master.run import Result, run_scenario  # noqa: E402
from vsj_cosim.study.metrics import evaluate_all, step_response  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

SCEN = ROOT / "scenarios"
MISMATCH = ["controller.spring.E=210.12e9", "controller.spring.d_T=3.03e-3"]  # +2 % E, +1 % d_T
PID = ("pid.Kp", "pid.Ki", "pid.Kd", "pid.Tf")


def run(path: Path, overrides: list[str] = (), record: tuple[str, ...] = ()) -> tuple[Result, dict]:
    sc = load_scenario(path, list(overrides))
    sc = sc.with_experiment(record=sc.experiment.record + [r for r in record if r not in sc.experiment.record])
    result = run_scenario(sc, log=lambda _m: None)
    return result, {m.name: m.values for m in evaluate_all(sc.study.metrics, result)}


def tracking(path: Path, overrides: list[str] = ()) -> dict[str, float]:
    _r, metrics = run(path, overrides)
    return next(v for k, v in metrics.items() if "tracking" in k)


def pct(x: float) -> str:
    return f"{100 * x:6.3f} %"


def row(label: str, m: dict[str, float]) -> None:
    print(f"  {label:66s}{pct(m['mean'])}{pct(m['rms'])}{pct(m['max'])}")


def controller_params(path: Path) -> dict:
    import tomllib
    return tomllib.loads(path.read_text())["instances"]["controller"]["parameters"]


def with_tau_j(path: Path, folder: Path) -> Path:
    """The scenario with the plant's joint torque wired to the controller's tau_J (mode stiffnessEst)."""
    import tomllib

    import tomli_w
    data = tomllib.loads(path.read_text())
    data["connections"].append({"from": "plant.tau_J", "to": "controller.tau_J"})
    out = folder / path.name
    out.write_text(tomli_w.dumps(data))
    return out


def section_best() -> None:
    print("1. best mode (stiffnessFF, rated_*_best.toml) vs the paper's structure (rated gain set), rated joint")
    print(f"  {'':66s}{'mean':>8s}{'RMS':>8s}{'max':>8s}")
    for ref in ("sine", "random"):
        row(f"rated_{ref}: paper's structure, `rated` gains", tracking(SCEN / f"rated_{ref}.toml"))
        row(f"rated_{ref}_best: stiffnessFF, tuned", tracking(SCEN / f"rated_{ref}_best_nominal.toml"))
    for label, name, sets in (("sine, R_e seed 8", "sine", ["dist.seed=8"]), ("sine, R_e seed 9", "sine", ["dist.seed=9"]),
                              ("random, K_ref seed 3", "random", ["kref.seed=3"]),
                              ("random, R_e seed 11", "random", ["dist.seed=11"]),
                              ("sine, joint load 20 N.m (paper Fig. 12)", "sine", ["plant.tau_L=20.0"])):
        row(f"rated_{name}_best, {label} (not tuned for)", tracking(SCEN / f"rated_{name}_best_nominal.toml", sets))
    best = controller_params(SCEN / "rated_sine_best_nominal.toml")
    print("\n  crank step of rated_step.toml (+10 deg at 0.5 s, mode crankAngle: the PID alone)")
    print(f"  {'':58s}{'overshoot':>10s}{'rise':>10s}{'settling':>10s}")
    for label, sets in (("`rated` gain set (as shipped)", []),
                        ("PID gains of rated_*_best", [f"controller.{k}={best[k]!r}" for k in PID])):
        r, _m = run(SCEN / "rated_step.toml", sets)
        s = step_response(r.time, r.values["plant.theta_R"], r.values["cmd.y"], band=0.02)
        print(f"  {label:58s}{100 * s['overshoot']:8.2f} %{1e3 * s['rise_time']:7.1f} ms{1e3 * s['settling_time']:7.1f} ms")


def section_mismatch(folder: Path) -> None:
    print("\n2. controller model off by +2 % E and +1 % d_T (controller.spring.E, .d_T; the plant is nominal)")
    print(f"  {'':66s}{'mean':>8s}{'RMS':>8s}{'max':>8s}")
    for ref in ("sine", "random"):
        best = with_tau_j(SCEN / f"rated_{ref}_best_nominal.toml", folder)
        row(f"{ref}: paper's structure (rated_{ref}), nominal model", tracking(SCEN / f"rated_{ref}.toml"))
        row(f"{ref}: paper's structure, model off", tracking(SCEN / f"rated_{ref}.toml", MISMATCH))
        row(f"{ref}: stiffnessFF (best), model off", tracking(best, MISMATCH))
        row(f"{ref}: stiffnessEst (best gains + estimate), nominal model",
            tracking(best, ["controller.mode=\"stiffnessEst\""]))
        row(f"{ref}: stiffnessEst (best gains + estimate), model off",
            tracking(best, ["controller.mode=\"stiffnessEst\"", *MISMATCH]))
    r, _m = run(with_tau_j(SCEN / "rated_sine_best_nominal.toml", folder), ["controller.mode=\"stiffnessEst\"", *MISMATCH],
                ("controller.K_scale", "controller.est_events"))
    print(f"  estimated scale at 2 s: {r.values['controller.K_scale'][-1]:.4f} (true 1 / 1.0614 = {1 / 1.0614:.4f}); "
          f"edge events accepted: {int(r.values['controller.est_events'][-1])}")


def section_recovery(folder: Path) -> None:
    print("\n3. vsj-cosim tune from a start 3x off in every PID gain, on rated_sine_best_nominal (stiffnessFF)")
    best_path = SCEN / "rated_sine_best_nominal.toml"
    known = tracking(best_path)["mean"]
    p = controller_params(best_path)
    bounds = {"pid.Kp": "0.3:30:log", "pid.Ki": "10:10000:log", "pid.Kd": "1e-3:0.2:log", "pid.Tf": "1e-6:1e-3:log"}
    print(f"  best known objective (mean sine error of rated_sine_best_nominal): {100 * known:.4f} %")
    for factor in (3.0, 1 / 3.0):
        out = folder / f"recover_{factor:.3f}"
        args = ["tune", str(best_path), "--objective", "tracking.mean", "--method", "global", "--seed", "1",
                "--max-evals", "400", "--out", str(out)]
        for k in PID:
            args += ["--vary", f"controller.{k}={bounds[k]}", "--start", f"controller.{k}={p[k] * factor!r}"]
        started = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            code = cli(args)
        wall = time.perf_counter() - started
        h = json.loads((out / "history.json").read_text())
        first = next(i for i, e in enumerate(h["history"]) if e["objective"] <= 1.05 * known) + 1 \
            if any(e["objective"] <= 1.05 * known for e in h["history"]) else None
        print(f"  start x{factor:.3g}: {100 * h['start']['objective']:.4f} % -> {100 * h['best']['objective']:.4f} % "
              f"({h['best']['objective'] / known:.3f} x best known) after {h['evaluations_run']} evaluations, "
              f"{wall:.1f} s wall (exit {code}); within 5 % from evaluation {first}")
    print("  command: vsj-cosim tune rated_sine_best_nominal --objective tracking.mean --method global --seed 1 "
          "--max-evals 400 --vary controller.pid.Kp=0.3:30:log --vary controller.pid.Ki=10:10000:log "
          "--vary controller.pid.Kd=1e-3:0.2:log --vary controller.pid.Tf=1e-6:1e-3:log --start controller.pid.Kp=... "
          "(the best gains times 3, or divided by 3)")


def section_scheduling() -> None:
    print("\n4. gain scheduling: error of the best mode per stiffness band (sine and random, same runs)")
    for name in ("sine", "random"):
        r, _m = run(SCEN / f"rated_{name}_best_nominal.toml")
        K, ref = r.values["plant.K"], r.values["kref.y"]
        e = np.abs(K - ref) / ref
        bands = [(0, 1500), (1500, 2500), (2500, 1e9)]
        parts = []
        for lo, hi in bands:
            m = (ref >= lo) & (ref < hi)
            parts.append(f"K_ref in [{lo:g}, {hi:g}): {pct(float(e[m].mean())) if m.any() else '   -   '} ({m.sum()} samples)")
        print(f"  {name}: " + "; ".join(parts).replace("1e+09", "inf"))


BEST_COMMAND = [
    "tune", "rated_sine", "rated_random", "--set", "controller.mode=stiffnessFF",
    "--vary", "controller.pid.Kp=0.3:30:log", "--vary", "controller.pid.Ki=10:10000:log",
    "--vary", "controller.pid.Kd=1e-3:0.2:log", "--vary", "controller.pid.Tf=1e-5:1e-2:log",
    "--vary", "controller.ff.lead=-0.005:0.005", "--vary", "controller.ff.Tf=1e-4:5e-2:log",
    "--vary", "controller.ff.wSmooth=1e-3:1:log", "--vary", "controller.ff.f=0.05:0.2",
    "--vary", "controller.corr.k=0.5:200:log", "--objective", "tracking.mean", "--method", "global", "--seed", "1",
    "--max-evals", "2000", "--suffix", "_best"]
STALE_NOTE = ('"Gains: the `rated` set of gain_sets.toml, tuned for this drive, sensors and delay (docs/controller.md '
              'section 5.3). Drive, sensors, delay, slew limit and gains are the FMUs\' defaults, stated here; the '
              'paper\'s idealised joint is set explicitly by the paper_* files."')


def regenerate(folder: Path) -> None:
    """Run the tuning command of docs/controller.md 7.5 and write scenarios/rated_{sine,random}_best.toml: the
    tuner's files, with the source's note on the gains (no longer true) replaced by one on the mode."""
    out = folder / "best"
    code = cli([*BEST_COMMAND, "--out", str(out)])
    if code != 0:
        raise SystemExit(f"the tuning command failed (exit {code})")
    for name in ("sine", "random"):
        text = (out / f"rated_{name}_best.toml").read_text()
        if STALE_NOTE not in text:
            raise SystemExit(f"rated_{name}.toml no longer has the note this script replaces: update STALE_NOTE")
        note = ('"Controller: mode stiffnessFF (feed-forward of the reference motion, beyond the paper; docs/controller.md '
                'section 7) with PID, feed-forward and correction gains tuned for this drive, sensors and delay by the '
                'command in the last note (not a gain set of gain_sets.toml; the paper\'s structure with the `rated` '
                f'set is rated_{name}.toml)."')
        text = text.replace(STALE_NOTE, note).replace(
            f"# Tuned from rated_{name}.toml by vsj-cosim tune (see the last note).\n",
            f"# Tuned from rated_{name}.toml by vsj-cosim tune (the command is the last note; docs/controller.md section "
            "7).\n# Written by python bench/bench_tune.py --regenerate: the tuner's output, the note on the controller "
            "rewritten.\n")
        text = text.replace(f'name = "rated_{name}_best"', f'name = "rated_{name}_best_nominal"')
        (SCEN / f"rated_{name}_best_nominal.toml").write_text(text)
        print(f"wrote {SCEN / f'rated_{name}_best_nominal.toml'}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the tuning runs (section 3)")
    parser.add_argument("--regenerate", action="store_true", help="re-run the tuning behind rated_*_best.toml "
                        "(about 90 s) and rewrite those two files, then print the figures")
    args = parser.parse_args(argv)
    fmubuild.build_all(log=lambda msg: print(msg, file=sys.stderr))
    if args.regenerate:
        with tempfile.TemporaryDirectory() as tmp:
            regenerate(Path(tmp))
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        section_best()
        section_mismatch(folder)
        if not args.quick:
            section_recovery(folder)
        section_scheduling()
    print(f"\n(total {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
