"""The `paper` gain set: a PID-Tuner style design of the crank-angle loop (docs/controller.md, section 5.2).

    python bench/pid_tuner.py              # design, then evaluate the shipped `paper` set (about 2 min)
    python bench/pid_tuner.py --evaluate   # only evaluate the shipped set (gain_sets.toml)

Simulink's PID Tuner (the paper's tool, Section 4) designs on the linearised plant: its two sliders,
response time and transient behaviour, set the loop's crossover frequency wc and phase margin PM, and it
places the PID zeros by a rule of its own. Here the rule is explicit: the parallel PID with filtered
derivative of the controller (docs/controller.md, section 3) written as K (1 + 1/(Ti s) + Td s/(Td/N s + 1)),
Ti = alpha Td; for given (wc, PM, alpha, N) the phase condition arg L(wc) = PM - 180 deg fixes Td and
|L(wc)| = 1 fixes K, on the exact zero-order-hold loop of the crank 1/(s (J s + B)) at Ts (Eq. 30,
J = J_R N_R, B = B_R N_R, no friction: what a linearisation sees).

Stage 1 (linear, what PID Tuner shows): (wc, PM, alpha) chosen so that the linear closed loop's step has
Fig. 18's 10.3 % / 29.9 ms / 329 ms. Its gains are much too weak against the clamp's Coulomb friction,
which a linearisation drops: on scenarios/paper_step.toml (nonlinear plant, ideal drive) they give no
overshoot and twice the rise time. Stage 2 (the shipped set): the same four design knobs chosen by
Nelder-Mead on the nonlinear scenario so that the 10 deg step shows Fig. 18's figures within 6 %,
minimising the paper_sine mean tracking error among those (the one knob the three figures leave free).
"""
from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq, minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tune_controller as tc  # noqa: E402

GAIN_SETS = tc.ROOT / "fmu_src" / "VSJStiffnessController" / "gain_sets.toml"
TARGET = np.array([10.3, 29.9, 329.0])   # Fig. 18: overshoot %, rise ms, settling ms
TOLERANCE = 0.06                          # stage 2 aims inside 6 % of each (the requirement is 10 %)
W_OUTSIDE = 1000.0                        # penalty weight per squared relative excess
STARTS = ([132.2, 66.3, 2.2, 24.5], [84.1, 62.4, 2.27, 40.3], [100.0, 55.0, 3.0, 20.0])
LINEAR_START = (90.0, 60.0, 12.0)
LINEAR_N = 10.0


def design(crank: tc.Crank, wc: float, pm: float, alpha: float, n: float) -> tc.Gains | None:
    """PID with crossover wc (rad/s) and phase margin pm (deg) on the discrete loop; None if no Td fits."""
    w = np.array([wc])

    def unit(td: float) -> tc.Gains:
        return tc.Gains(1.0, float(1.0 / (alpha * td)), float(td), float(td / n))

    def phase_error(td: float) -> float:
        return math.degrees(np.angle(-tc.loop_gain(w, unit(td), crank)[0])) - pm

    grid = np.geomspace(1e-4 / wc, 100.0 / wc, 400)
    errors = [phase_error(td) for td in grid]
    for i in range(len(grid) - 1):
        if errors[i] * errors[i + 1] < 0 and abs(errors[i] - errors[i + 1]) < 90.0:  # a root, not a wrap
            td = brentq(phase_error, grid[i], grid[i + 1])
            break
    else:
        return None
    g = unit(td)
    k = 1.0 / abs(tc.loop_gain(w, g, crank)[0])
    return tc.Gains(float(k * g.Kp), float(k * g.Ki), float(k * g.Kd), float(g.Tf))


def linear_step(g: tc.Gains, crank: tc.Crank, t_end: float = 1.5) -> np.ndarray:
    """Unit step of the linear sampled loop: exact ZOH crank, the controller's PID difference equations
    (derivative on the error, c = 1; no kick at k = 0, as the FMU). Returns theta at the sample instants."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, -crank.B / crank.J, 1.0 / crank.J], [0.0, 0.0, 0.0]])
    m = expm(a * crank.Ts)
    ad, bd = m[:2, :2], m[:2, 2]
    x, integ, deriv, e_prev, out = np.zeros(2), 0.0, 0.0, 1.0, []
    for _ in range(int(round(t_end / crank.Ts)) + 1):
        out.append(x[0])
        e = 1.0 - x[0]
        deriv = (g.Tf * deriv + g.Kd * (e - e_prev)) / (g.Tf + crank.Ts)
        e_prev = e
        u = g.Kp * e + integ + deriv
        integ += g.Ki * crank.Ts * e
        x = ad @ x + bd * u
    return np.array(out)


def linear_metrics(g: tc.Gains, crank: tc.Crank) -> np.ndarray:
    """Overshoot %, 10-90 % rise ms, 2 % settling ms of linear_step (crossings interpolated)."""
    y = linear_step(g, crank)
    t = np.arange(len(y)) * crank.Ts

    def crossing(level: float) -> float:
        i = int(np.argmax(y >= level))
        return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * crank.Ts)

    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    settling = t[outside[-1] + 1] if outside[-1] + 1 < len(t) else math.nan
    return np.array([100 * max(0.0, y.max() - 1.0), 1e3 * (crossing(0.9) - crossing(0.1)), 1e3 * settling])


def step_figures(runner: tc.Runner, g: tc.Gains) -> np.ndarray:
    s = runner.step(g, tc.STEP_HEIGHT)
    return np.array([100 * s["overshoot"], 1e3 * s["rise_time"], 1e3 * s["settling_time"]])


def rounded_design(crank: tc.Crank, q: np.ndarray) -> tc.Gains | None:
    g = design(crank, *(float(v) for v in q))
    return None if g is None else tc.rounded(g)


def stage1(crank: tc.Crank) -> tuple[np.ndarray, tc.Gains]:
    def cost(q: np.ndarray) -> float:
        g = design(crank, *q, LINEAR_N)
        if g is None:
            return 1e3
        m = linear_metrics(g, crank)
        return 1e3 if np.any(np.isnan(m)) else float(np.sum(((m - TARGET) / TARGET) ** 2))
    res = minimize(cost, LINEAR_START, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-8, "maxfev": 400})
    g = design(crank, *res.x, LINEAR_N)
    assert g is not None
    return res.x, g


def stage2(crank: tc.Crank, runner: tc.Runner) -> tuple[np.ndarray, tc.Gains]:
    def cost(q: np.ndarray) -> float:
        if q[2] < 0.5 or q[3] < 1.0:
            return 1e3
        g = rounded_design(crank, q)
        if g is None:
            return 1e3
        m = step_figures(runner, g)
        if np.any(np.isnan(m)):
            return 1e3
        excess = np.maximum(0.0, np.abs(m - TARGET) / TARGET - TOLERANCE)
        return float(100 * runner.sine(g)["mean"] + W_OUTSIDE * np.sum(excess ** 2))
    best: tuple[float, np.ndarray] | None = None
    for start in STARTS:
        res = minimize(cost, start, method="Nelder-Mead", options={"xatol": 1e-2, "fatol": 1e-4, "maxfev": 150})
        print(f"  from wc, PM, alpha, N = {start}: cost {res.fun:.4f} at {np.round(res.x, 3).tolist()}", flush=True)
        if best is None or res.fun < best[0]:
            best = (float(res.fun), res.x)
    assert best is not None
    g = rounded_design(crank, best[1])
    assert g is not None
    return best[1], g


def shipped(name: str) -> tc.Gains:
    s = tomllib.loads(GAIN_SETS.read_text(encoding="utf-8"))[name]
    return tc.Gains(*(float(s[k]) for k in tc.TUNED))


def evaluate(g: tc.Gains, crank: tc.Crank, runner: tc.Runner) -> None:
    m, md = tc.margins(g, crank), tc.margins(g, crank, 1)
    lin, nl = linear_metrics(g, crank), step_figures(runner, g)
    print(f"gains: Kp {g.Kp:g}, Ki {g.Ki:g}, Kd {g.Kd:g}, Tf {g.Tf:g}")
    print(f"linear loop: crossover {m.crossover:.1f} rad/s, phase margin {m.phase_margin:.1f} deg, gain margin "
          f"{m.gain_margin:.1f} dB, Ms {m.Ms:.3f}; one extra sample: PM {md.phase_margin:.1f} deg, Ms {md.Ms:.3f}")
    for label, v in (("Fig. 18 (paper)", TARGET), ("linear loop", lin), ("paper_step.toml (nonlinear)", nl)):
        print(f"  {label:30s} overshoot {v[0]:6.2f} %  rise {v[1]:6.2f} ms  settling {v[2]:7.1f} ms")
    print(f"  within 10 % of Fig. 18 on paper_step.toml: {bool(np.all(np.abs(nl - TARGET) <= 0.1 * TARGET))}")
    sine = runner.sine(g)
    print(f"paper_sine with these gains: mean {100 * sine['mean']:.3f} %, max {100 * sine['max']:.2f} %")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluate", action="store_true", help="only evaluate the shipped `paper` set")
    args = parser.parse_args(argv)
    tc.fmubuild.build_all(tc.FMUS, log=lambda msg: print(msg, file=sys.stderr))
    crank, runner = tc.Crank.nominal(), tc.Runner(scenario_order=True)
    if not args.evaluate:
        q, g = stage1(crank)
        print(f"stage 1, linear design: wc {q[0]:.1f} rad/s, PM {q[1]:.1f} deg, Ti/Td {q[2]:.2f}, N {LINEAR_N:g}")
        evaluate(g, crank, runner)
        print("\nstage 2, the same design knobs on the nonlinear scenario (Nelder-Mead):")
        q, g = stage2(crank, runner)
        print(f"stage 2: wc {q[0]:.1f} rad/s, PM {q[1]:.1f} deg, Ti/Td {q[2]:.3f}, N {q[3]:.1f}; 4-digit gains:")
        evaluate(g, crank, runner)
        print(f"\n(shipped set in {GAIN_SETS.relative_to(tc.ROOT)}:)")
    evaluate(shipped("paper"), crank, runner)
    return 0


if __name__ == "__main__":
    sys.exit(main())
