"""Nominal against worst-case tracking for the candidates of the robust tuning: docs/img/controller_pareto.png.

    .venv/bin/python bench/robust_pareto.py HISTORY.json [--out docs/img/controller_pareto.png]

HISTORY.json is bench/data/robust_tune_history.json: the history.json files of the two stages of the `vsj-cosim
tune --robust worst --case nominal: --case ...` run recorded in bench/robust_best.py (TUNE_COMMAND), compacted
into one (a plain history.json of one run works too): every evaluation ran rated_sine_best and rated_random_best (2 s, the joint as
built) in issue 23's corner cases and at the nominal joint, and the history holds each case's objective (the
sum of the two mean errors). x is a candidate's nominal case, y its worst case: no run is needed for them. The
nominal-only tuning (rated_*_best_nominal's stiffnessFF gains on the joint as built) and the shipped robust
configuration are run in the same cases (bench/robust_figures.py ROWS) and marked, and so are the nominal-only
gains carried over to the joint as built by the controller's drive model (docs/controller.md 7.7). The front (no candidate
better in both) is printed.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402

import robust_figures as fig  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

CORNERS = [r for r in fig.ROWS if r.refs == ("sine", "random")]  # the corner rows: run on both references


def figures(sets: list[str]) -> tuple[float, float]:
    """(nominal, worst corner) of the sum of the sine and random mean errors, as the tuning's case objectives."""
    def total(extra: tuple[str, ...]) -> float:
        return sum(fig.mean_error(load_scenario(fig.SCEN / f"rated_{ref}_best.toml", [*sets, *extra]))
                   for ref in ("sine", "random"))
    nominal = total(())
    return nominal, max([nominal, *(total(c.sets) for c in CORNERS)])


def nominal_tuned_sets() -> list[str]:
    ctl = load_scenario(fig.SCEN / "rated_sine_best_nominal.toml").system.instances["controller"].parameters
    keys = ("pid.Kp", "pid.Ki", "pid.Kd", "pid.Tf", "ff.lead", "ff.Tf", "ff.wSmooth", "ff.f", "corr.k")
    # the feed-forward's drive model as those gains had it: the FMU's defaults (J_R N_R, B_R N_R, no drive model)
    return [f"controller.{k}={float(ctl[k])!r}" for k in keys] + [
        "controller.mode=3", "controller.ff.J=5.7e-05", "controller.ff.B=0.001406",
        "controller.ff.currentLoopBandwidth=0", "controller.ff.reaction=false", "controller.ff.lever=eccentricity"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("history", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "controller_pareto.png")
    args = ap.parse_args()
    history = json.loads(args.history.read_text())
    rows = [r for r in history["history"] if not r["error"] and np.isfinite(r["objective"]) and r.get("cases")]
    points = [(r["eval"], r["cases"]["nominal"]["objective"], max(c["objective"] for c in r["cases"].values()))
              for r in rows]
    ff = figures(nominal_tuned_sets())
    carried = figures(list(fig.carried_over()))
    shipped = figures([])
    print(f"  {len(points)} candidates of {args.history}")
    print(f"  nominal-only tuning (stiffnessFF, rated_*_best_nominal's gains) on the joint as built: "
          f"nominal {100 * ff[0]:.3f} %, worst corner {100 * ff[1]:.3f} % (sine + random)")
    print(f"  nominal-only gains carried over by the drive model (docs/controller.md 7.7, stiffnessFF): "
          f"nominal {100 * carried[0]:.3f} %, worst corner {100 * carried[1]:.3f} % (sine + random)")
    print(f"  shipped robust configuration (rated_*_best): nominal {100 * shipped[0]:.3f} %, "
          f"worst corner {100 * shipped[1]:.3f} % (sine + random)")
    xy = np.array([(p[1], p[2]) for p in points])
    front = [i for i in range(len(xy)) if not any((xy[j] <= xy[i]).all() and (xy[j] < xy[i]).any()
                                                  for j in range(len(xy)))]
    print("  front (evals): " + ", ".join(str(points[i][0]) for i in sorted(front, key=lambda i: xy[i, 0])))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figr, ax = plt.subplots(figsize=(6.8, 5.4), dpi=100)
    ax.scatter(100 * xy[:, 0], 100 * xy[:, 1], s=14, color="0.55", label="candidates of the robust tuning (its history)")
    f = sorted(front, key=lambda i: xy[i, 0])
    ax.plot(100 * xy[f, 0], 100 * xy[f, 1], "-o", ms=4, color="C0", label="their front (none better in both)")
    ax.scatter([100 * ff[0]], [100 * ff[1]], marker="s", s=40, color="C3",
               label="nominal-only tuning (stiffnessFF), joint as built")
    ax.scatter([100 * carried[0]], [100 * carried[1]], marker="D", s=36, color="C4",
               label="nominal-only gains carried over by the drive model (7.7), stiffnessFF")
    ax.scatter([100 * shipped[0]], [100 * shipped[1]], marker="*", s=120, color="C2", label="shipped: rated_*_best")
    ax.axvline(0.40, color="C1", ls="--", lw=0.8, label="issue 23's nominal bounds: 0.15 + 0.25 %")
    ax.axhline(1.0, color="C1", ls=":", lw=0.8, label="issue 23's tightest corner bounds: 0.5 + 0.5 %")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("nominal joint: mean |K - K_e| / K_e, sine + random [%]")
    ax.set_ylabel("worst of nominal and issue 23's corner cases [%]")
    ax.set_title("Stiffness tracking on the joint as built: nominal against worst case (2 s runs)", fontsize=9)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax.grid(True, which="both", lw=0.3)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figr.tight_layout()
    figr.savefig(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
