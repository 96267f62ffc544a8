"""What `vsj-cosim freqresp` writes into its output folder:

- freqresp.json: the set-up, every point (amplitude, frequency, output, gain, gain in dB, phase in degrees
  unwrapped along frequency, thd, the output's mean, the analysed window, error) and the -3 dB bandwidth per
  amplitude (`bandwidth_hz`: of the first output; `bandwidth_hz_by_output`: of each);
- freqresp.csv: the points, one row each;
- bode.png: gain (dB) and phase against frequency, one curve per amplitude (and output), the -3 dB level of
  each amplitude, and with --rate-limit R the largest first-harmonic gain that an output whose rate of change
  stays within R can have at amplitude A (dashed): 4 R / (pi 2 pi f A). (The fundamental of y' is at most
  4 R / pi, reached by a square wave of +-R, i.e. y a triangle; a sine of the same rate reaches only R.)
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from ..output.atomic import write_png, write_text
from ..output.results import _clean
from .freqresp import FreqrespProblem, PointResult, bandwidth, unwrapped_phases_deg


def rows(problem: FreqrespProblem, results: list[PointResult]) -> list[dict]:
    out = []
    for key in problem.outputs:
        phases = unwrapped_phases_deg(results, key)
        for r in results:
            gain = r.gains.get(key, math.nan)
            out.append({"amplitude": r.point.amplitude, "frequency": r.point.frequency, "output": key,
                        "gain": gain, "gain_db": 20.0 * math.log10(gain) if gain > 0 else math.nan,
                        "phase_deg": phases.get(r.point, math.nan), "thd": r.thd.get(key, math.nan),
                        "mean": r.means.get(key, math.nan), "stop_time": r.stop_time, "window": list(r.window),
                        "harmonics": r.harmonics, "seconds": r.seconds, "error": r.error})
    return out


def bandwidths(problem: FreqrespProblem, results: list[PointResult]) -> dict[str, dict[str, float | None]]:
    """output -> {amplitude (as text, a JSON key): f_-3dB or None}."""
    out: dict[str, dict[str, float | None]] = {}
    for key in problem.outputs:
        per = {}
        for a in sorted({r.point.amplitude for r in results}):
            ok = [r for r in results if r.point.amplitude == a and not r.error]
            per[f"{a:g}"] = bandwidth([r.point.frequency for r in ok], [r.gains[key] for r in ok]) if ok else None
        out[key] = per
    return out


def freqresp_dict(problem: FreqrespProblem, results: list[PointResult], command: str, wall: float) -> dict:
    bw = bandwidths(problem, results)
    return {"command": command, "scenario": str(problem.scenario.path), "input": problem.input,
            "outputs": problem.outputs, "offset": problem.offset, "periods": problem.periods,
            "settle_s": problem.settle, "step": problem.scenario.experiment.step, "points": rows(problem, results),
            "bandwidth_hz": bw[problem.outputs[0]], "bandwidth_hz_by_output": bw,
            "wall_time_s": wall, "notes": problem.notes}


def freqresp_csv(table: list[dict]) -> str:
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    keys = ["amplitude", "frequency", "output", "gain", "gain_db", "phase_deg", "thd", "mean", "stop_time",
            "seconds", "error"]
    out.writerow(keys)
    for row in table:
        out.writerow([row[k] if isinstance(row[k], str) else repr(row[k]) for k in keys])
    return buf.getvalue()


def plot_bode(problem: FreqrespProblem, table: list[dict], path: Path, title: str,
              rate_limit: float | None = None) -> None:
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415

    fig, (ax_g, ax_p) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    amplitudes = sorted({r["amplitude"] for r in table})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ["-o", "-s", "-^", "-d"]
    for j, key in enumerate(problem.outputs):
        for i, a in enumerate(amplitudes):
            pts = sorted((r for r in table if r["output"] == key and r["amplitude"] == a and not r["error"]),
                         key=lambda r: r["frequency"])
            if not pts:
                continue
            f = [r["frequency"] for r in pts]
            color = colors[i % len(colors)]
            label = f"A = {a:g}" + (f" ({key})" if len(problem.outputs) > 1 else "")
            ax_g.semilogx(f, [r["gain_db"] for r in pts], styles[j % len(styles)], ms=3, color=color, label=label)
            ax_p.semilogx(f, [r["phase_deg"] for r in pts], styles[j % len(styles)], ms=3, color=color)
            ax_g.axhline(pts[0]["gain_db"] - 3.0103, color=color, lw=0.6, ls=":")
            if rate_limit and j == 0:
                fine = np.geomspace(f[0], f[-1], 200)
                bound = 20.0 * np.log10(4.0 * rate_limit / (math.pi * 2.0 * math.pi * fine * a))
                keep = bound < pts[0]["gain_db"] + 6.0
                ax_g.semilogx(fine[keep], bound[keep], "--", lw=1.0, color=color,
                              label=f"bound for a rate within {rate_limit:g}/s, A = {a:g}")
    ax_g.set_ylabel("gain [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    for ax in (ax_g, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_g.legend(fontsize=7)
    ax_g.set_title(title, fontsize=9)
    fig.tight_layout()
    write_png(fig, path)


def write_all(out: Path, problem: FreqrespProblem, results: list[PointResult], command: str, wall: float,
              rate_limit: float | None = None) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    data = freqresp_dict(problem, results, command, wall)
    write_text(out / "freqresp.json", json.dumps(_clean(data), indent=2) + "\n")
    write_text(out / "freqresp.csv", freqresp_csv(data["points"]))
    plot_bode(problem, data["points"], out / "bode.png",
              f"{problem.scenario.name}: {', '.join(problem.outputs)} / {problem.input} (offset {problem.offset:g}, "
              f"stepped sine, {problem.periods} periods analysed)", rate_limit)
    return ["freqresp.json", "freqresp.csv", "bode.png"]
