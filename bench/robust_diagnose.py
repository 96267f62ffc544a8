"""Which of the joint-as-built effects costs the stiffness controller what (issue 23, the nominal miss).

    .venv/bin/python bench/robust_diagnose.py [--jobs 2] [--write-doc]

Two controller configurations, each on the sine and the random reference:

* the nominal-only tuning (scenarios/rated_*_best_nominal.toml, stiffnessFF), on the joint it was tuned on
  (torque-envelope drive, no spring reaction, Eq. 29's constant lever), with the effects of the joint as built
  added one at a time and then all together;
  and then the nominal-only gains carried over to the joint as built by the controller's model of the drive
  (docs/controller.md 7.7: the apparent inertia J_el of the back-EMF behind the current loop, the lag
  compensation, the reaction and lever of the feed-forward);
* the shipped configuration (scenarios/rated_*_best.toml) on the joint as built, with each effect idealised
  one at a time and then all.

Each cell is the mean of |K - K_ref| / K_ref over the 2 s run (one in-process master run). The rows name the
`--set` overrides, so any cell is `vsj-cosim run FILE --set ...`. With --write-doc the table replaces the
block robust-diagnosis of docs/controller.md.
"""
from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import robust_best  # noqa: E402
from doc_block import load_note, write_block  # noqa: E402

SCEN = ROOT / "scenarios"
DOC = ROOT / "docs" / "controller.md"

AS_BUILT = {"electrical drive": ("plant.adjMotor.drive=electrical",),
            "spring reaction": ("plant.clamp.springReaction=true",),
            "kinematic lever": ("plant.clamp.lever=kinematic",)}
IDEALISED = {"torque-envelope drive (no current loop, no armature)": ("plant.adjMotor.drive=rated",),
             "current loop 50 kHz": ("plant.adjMotor.currentLoopBandwidth=50000",),
             "no spring reaction": ("plant.clamp.springReaction=false",),
             "constant lever L3": ("plant.clamp.lever=eccentricity",)}


def scaled_gains() -> tuple[str, ...]:
    """The nominal-only gains and feed-forward inertia scaled by (J_R + J_el) / J_R (robust_best.SCALE)."""
    g = {**robust_best.NOMINAL_GAINS, "ff.J": robust_best.J_R * robust_best.N_R}
    return tuple(f"controller.{k}={v * robust_best.SCALE!r}" for k, v in g.items())


DRIVE_MODEL = ("controller.ff.currentLoopBandwidth=1000", "controller.ff.reaction=true", "controller.ff.lever=kinematic")


def rows() -> list[tuple[str, str, tuple[str, ...]]]:
    """(configuration, case label, overrides)."""
    all3 = sum(AS_BUILT.values(), ())
    out: list[tuple[str, str, tuple[str, ...]]] = [("rated_{ref}_best_nominal", "its own joint", ())]
    out += [("rated_{ref}_best_nominal", f"+ {k}", v) for k, v in AS_BUILT.items()]
    out.append(("rated_{ref}_best_nominal", "+ all three (the joint as built)", all3))
    out.append(("rated_{ref}_best_nominal", "+ the apparent inertia J_el alone (torque-envelope drive, J_R + J_el)",
                (f"plant.adjMotor.J={robust_best.J_R + robust_best.J_EL!r}",)))
    out.append(("rated_{ref}_best_nominal", "as built, current-loop lag compensated", all3 + DRIVE_MODEL[:1]))
    out.append(("rated_{ref}_best_nominal", "as built, gains and ff.J scaled by (J_R + J_el) / J_R", all3 + scaled_gains()))
    out.append(("rated_{ref}_best_nominal", "as built, scaled, and the drive model of 7.7 on (lag, reaction, lever)",
                all3 + scaled_gains() + DRIVE_MODEL))
    out.append(("rated_{ref}_best", "the joint as built", ()))
    out.append(("rated_{ref}_best", "the joint as built, mode stiffnessFF (what the estimate costs)",
                ("controller.mode=stiffnessFF",)))
    out += [("rated_{ref}_best", f"- {k}", v) for k, v in IDEALISED.items()]
    out.append(("rated_{ref}_best", "- drive, reaction, lever (all idealised)",
                IDEALISED["torque-envelope drive (no current loop, no armature)"] + IDEALISED["no spring reaction"]
                + IDEALISED["constant lever L3"]))
    return out


def mean_error(name: str, sets: tuple[str, ...]) -> float:
    from vsj_cosim.master.run import run_scenario
    from vsj_cosim.study.metrics import tracking
    from vsj_cosim.system.scenario import load_scenario
    sc = load_scenario(SCEN / f"{name}.toml", list(sets))
    r = run_scenario(sc, log=lambda _m: None)
    return tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])["mean"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write-doc", action="store_true")
    args = ap.parse_args()
    jobs = [(cfg, label, sets, ref) for cfg, label, sets in rows() for ref in ("sine", "random")]
    with ProcessPoolExecutor(args.jobs) as pool:
        values = list(pool.map(mean_error, [c.format(ref=r) for c, _l, _s, r in jobs], [s for _c, _l, s, _r in jobs]))
    got = {(c, l, r): v for (c, l, _s, r), v in zip(jobs, values)}
    lines = ["| configuration | joint | overrides | sine | random |", "|---|---|---|---|---|"]
    for cfg, label, sets in rows():
        cells = " | ".join(f"{100 * got[(cfg, label, r)]:.3g} %" for r in ("sine", "random"))
        lines.append(f"| {cfg.format(ref='*')} | {label} | {' '.join(f'`{s}`' for s in sets) or '-'} | {cells} |")
        print(lines[-1], flush=True)
    lines += ["", load_note() + "."]
    if args.write_doc:
        write_block("robust-diagnosis", "\n".join(lines), "python bench/robust_diagnose.py " + " ".join(sys.argv[1:]), DOC)
    return 0


if __name__ == "__main__":
    sys.exit(main())
