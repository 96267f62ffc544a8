"""Re-ranks the best candidates of the robust tuning by runs no measurement could tell apart (issue 23).

    .venv/bin/python bench/robust_rerank.py [--top 40] [--jitter 8] [--jobs 2] [--write]

The tuning ranks each candidate by one 2 s run per case, and those means are chaotic: the clamp's stick-slip
turns a change of the clamp friction by 1e-9 of itself into a different sequence of sticks, and the tracking
error of a row moves by up to a factor 2 (docs/controller.md 7.6, the robust table's last column). Picking the
best of 1600 such draws picks a lucky draw as much as a good controller. Here the `--top` candidates of
bench/data/robust_tune_history.json by their single-run worst ratio of error to issue 23's bounds
(robust_best.bound_ratios) are run again in the same cases, each with clamp.f x (1 + k 1e-9), k = 0 .. JITTER,
and ranked by the worst over cases and references of the median over k over the bound. With --write the ranking
goes to bench/data/robust_rerank.json, from which robust_best takes the shipped point (robust_best.pick).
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

import robust_best  # noqa: E402
import robust_figures as fig  # noqa: E402
from mc_attribution import mean_error  # noqa: E402  (a pool worker's summary: the tracking error)
from vsj_cosim.study.sweep import run_sweep  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

HISTORY = ROOT / "bench" / "data" / "robust_tune_history.json"
OUT = ROOT / "bench" / "data" / "robust_rerank.json"
BACKLASH_STAGES = (3, 4)  # the stages tuned with --set controller.est.backlash=true (the history's note)
# Stage 3 varied 11 of the settings; the other five (pid.Tf, ff.B, est.tol, est.cPrior, est.offsetPrior) were the
# files' then: those of stage 2's pick, this evaluation. Every row is laid over it (stages 1, 2 and 4 vary them all).
STAGE_3_BASE = 465


def candidate_sets(row: dict, base: dict) -> list[str]:
    """A history row as --set overrides of rated_*_best: its varied values over those of `base` (the files' when
    stage 3 ran), and the backlash estimate as its stage had it (the files now have it on)."""
    on = "true" if row["stage"] in BACKLASH_STAGES else "false"
    return [f"{k}={v!r}" for k, v in {**base, **row["params"]}.items()] + [f"controller.est.backlash={on}"]


def rerank(history: dict, top: int, jitter: int, jobs: int) -> list[dict]:
    rows = robust_best.ranked(history)
    (base,) = [r["params"] for r in history["history"] if r["eval"] == STAGE_3_BASE]
    cases = {c["name"]: [f"{k}={v!r}" for k, v in c["values"].items()] for c in history["cases"]}
    out = []
    for n, row in enumerate(rows[:top]):
        combos, keys = [], []
        for name, sets in cases.items():
            for ref in ("sine", "random"):
                for k in range(jitter + 1):
                    combos.append((f"{name} {ref} {k}", load_scenario(fig.SCEN / f"rated_{ref}_best.toml",
                                                                      [*candidate_sets(row, base), *sets,
                                                                       *fig.jittered(k)])))
                    keys.append((name, ref))
        runs: dict[tuple[str, str], list[float]] = {}
        for key, outcome in zip(keys, run_sweep(combos, jobs=jobs, finish=mean_error)):
            runs.setdefault(key, []).append(outcome.result)
        medians: dict[str, dict[str, float]] = {}
        for (name, ref), values in runs.items():
            medians.setdefault(name, {})[ref] = float(np.median(values))
        ratios = {name: max(m[ref] / robust_best.CASE_BOUNDS[name][ref] for ref in m) for name, m in medians.items()}
        single = robust_best.worst_ratio(row)
        out.append({"eval": row["eval"], "stage": row["stage"], "params": row["params"], "single_run_ratio": single,
                    "median_ratio": max(ratios.values()), "ratios": ratios, "medians": medians})
        print(f"{n + 1}/{top}: eval {row['eval']} (stage {row['stage']}): single run {single:.3f}, "
              f"median of {jitter + 1} {max(ratios.values()):.3f}", flush=True)
    return sorted(out, key=lambda r: r["median_ratio"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=40, help="candidates re-run (default 40)")
    ap.add_argument("--jitter", type=int, default=8, help="runs beside the candidate's own, k = 1 .. N (default 8)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write", action="store_true", help="write bench/data/robust_rerank.json")
    args = ap.parse_args()
    ranked = rerank(json.loads(HISTORY.read_text()), args.top, args.jitter, args.jobs)
    best = ranked[0]
    print(f"best: eval {best['eval']} (stage {best['stage']}), median ratio {best['median_ratio']:.3f} "
          f"(single run {best['single_run_ratio']:.3f}): " + ", ".join(f"{k} {v:.2f}" for k, v in best["ratios"].items()))
    if args.write:
        OUT.write_text(json.dumps({"command": "python bench/robust_rerank.py " + " ".join(sys.argv[1:]),
                                   "top": args.top, "jitter": args.jitter, "ranking": ranked}, indent=1) + "\n")
        print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
