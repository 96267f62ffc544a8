"""Reproduce the tuning of the stiffness controller's PID gain sets `ideal-fast` and `rated` (docs/controller.md,
section 5).

    python bench/tune_controller.py [--evaluate]            # the FMU's defaults (the `rated` set) on their drive
    python bench/tune_controller.py --gain-set ideal-fast   # a set of gain_sets.toml, on its drive
    python bench/tune_controller.py --optimize [--start Kp,Ki,Kd,Tf] [--max-evaluations 250] [--drive rated]

--optimize tunes `ideal-fast` on scenarios/paper_step.toml and paper_sine.toml (the paper's idealised joint:
ideal drive and sensors, no delay); with --drive rated the `rated` set on scenarios/rated_step.toml and
rated_sine.toml (rated drive, encoders, one sample of delay, set point slew-limited; see Drive below for its
limits). The `paper` set has its own script, bench/pid_tuner.py. An evaluation prints the step metrics next to
the paper's bounds, the sine tracking errors and the linear margins.

Both modes build the FMUs (fmubuild.build_all) and run the closed loop with the project's master on the drive's
step file (+-10 deg crank steps, controller mode 2) and sine file (stiffness tracking with R_e, mode 1), the
gains passed as `--set`-style overrides (the files set the rest of the controller: sensors, delay, slew limit). The coupling is the
one the gains were tuned with (tests/test_closed_loop.py): controller, then plant, then the signals, so
the controller and the plant see the signal values of the current communication point;
`--scenario-order` uses the scenario files' own order instead (signals first: one step of look-ahead).

Linear margins come from the exact zero-order-hold model of the crank, 1/(s (J s + B)) with
J = adjMotor.J * adjGear.ratio and B = adjMotor.d * adjGear.ratio (as the plant implements Eq. 30, clamp
friction left out), read from fmu_src/VSJPlant/model.toml, and the controller's discrete PID.

--optimize: Nelder-Mead (scipy) on log(Kp, Ki, Kd, Tf) minimizing the mean sine tracking error (%) plus
penalties for the linear constraints and for step metrics beyond the margins below (both directions).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from vsj_cosim import fmubuild  # noqa: E402
from vsj_cosim.errors import SimulationError  # noqa: E402
from vsj_cosim.master.run import Result, run_scenario  # noqa: E402
from vsj_cosim.study.metrics import step_response, tracking  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

SCENARIOS = ROOT / "scenarios"
CONTROLLER_TOML = ROOT / "fmu_src" / "VSJStiffnessController" / "model.toml"
PLANT_TOML = ROOT / "fmu_src" / "VSJPlant" / "model.toml"
GAIN_SETS = ROOT / "fmu_src" / "VSJStiffnessController" / "gain_sets.toml"
FMUS = ["VSJPlant", "VSJStiffnessController", "VSJSignal"]
TUNED = ("pid.Kp", "pid.Ki", "pid.Kd", "pid.Tf")
STEP_HEIGHT = math.radians(10.0)

PAPER_STEP = {"overshoot": 0.103, "rise_time": 0.0299, "settling_time": 0.329}  # Fig. 18 (PID Tuner)
# Linear constraints (docs/controller.md 5.1); the extra-delay one stands for a Jacobi master.
MIN_PHASE_MARGIN = 47.0       # deg
MAX_MS = 1.6
MAX_MS_EXTRA_DELAY = 2.4
# Step-metric limits and the weights of the penalties beyond them (per drive, see Drive).
W_OVERSHOOT, W_RISE, W_SETTLING = 0.5, 100.0, 10.0          # per %, per s, per s
W_MS, W_PM, W_MS_EXTRA_DELAY = 10.0, 0.2, 10.0               # per unit, per deg, per unit
LINEAR_REJECT = 2.0           # linear penalty above which the simulations are skipped (clearly bad gains)
REJECTED_COST = 10.0          # + the linear penalty: above any cost with simulations, still graded for the simplex
FAILED_COST = 100.0           # a run that failed or never reached 90 % of the step
POLE_PLACEMENT_W = 100.0      # rad/s: start point (s + w)^3
START_TF = 9e-4               # s: derivative filter of the start point


# ----------------------------------------------------------------------------------------- model data

@dataclass(frozen=True)
class Drive:
    """What a gain set is tuned for: its scenarios, the step limits of its cost and the computation delay
    (samples) of its controller, which the linear constraints include."""
    name: str
    step: Path
    sine: Path
    max_overshoot: float      # %
    max_rise: float           # s
    max_settling: float       # s
    delay: int
    scenario_order: bool      # couple in the files' own order (else controller, plant, signals)
    max_ms: float = MAX_MS                    # peak sensitivity with the controller's own delay ...
    max_ms_extra: float = MAX_MS_EXTRA_DELAY  # ... and with one sample more (a Jacobi master)
    min_pm: float = MIN_PHASE_MARGIN          # deg, with the controller's own delay


# ideal-fast: margins inside the paper's figures (docs/controller.md 5.1); tuned in the harness's order.
IDEAL = Drive("ideal", SCENARIOS / "paper_step.toml", SCENARIOS / "paper_sine.toml", 8.0, 0.025, 0.25, 0, False)
# rated: the shipped rated_* files (encoders, 1 sample delay). A 10 deg step cannot rise faster than
# about 55 ms at the 2.56 rad/s no-load speed of the crank, so only overshoot and settling are asked for.
# Its loop already has one sample of delay, which costs phase: PM >= 35 deg and Ms <= 2.5 with it, Ms <= 4
# with two samples (a Jacobi master). At 47 deg / 1.6 / 2.4 the best sine error is 1.18 %, at 40 deg / 2.2 /
# 3.2 it is 0.95 %: the 1 % requirement and the margins pull against each other.
RATED = Drive("rated", SCENARIOS / "rated_step.toml", SCENARIOS / "rated_sine.toml", 5.0, 0.07, 0.2, 1, True,
              max_ms=2.5, max_ms_extra=4.0, min_pm=35.0)
DRIVES = {d.name: d for d in (IDEAL, RATED)}

def gain_sets() -> dict[str, dict]:
    """The shipped gain sets (ideal-fast, paper, rated) by name, each with its `drive`."""
    return tomllib.loads(GAIN_SETS.read_text(encoding="utf-8"))


def toml_starts(path: Path) -> dict[str, float]:
    """name -> start value of every [[variable]] of a model.toml that has one."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return {v["name"]: v["start"] for v in data["variable"] if "start" in v}


@dataclass(frozen=True)
class Gains:
    Kp: float
    Ki: float
    Kd: float
    Tf: float

    @classmethod
    def shipped(cls) -> "Gains":
        s = toml_starts(CONTROLLER_TOML)
        return cls(*(float(s[name]) for name in TUNED))

    @classmethod
    def shipped_set(cls) -> str:
        """The gain set model.toml's start values are (docs/controller.md 5: `rated`)."""
        names = [n for n in gain_sets() if cls.from_set(n) == cls.shipped()]
        if not names:
            raise SystemExit(f"the PID start values of {CONTROLLER_TOML.relative_to(ROOT)} are none of the sets "
                             f"of {GAIN_SETS.relative_to(ROOT)}")
        return names[0]

    @classmethod
    def from_set(cls, name: str) -> "Gains":
        s = gain_sets()[name]
        return cls(*(float(s[k]) for k in TUNED))

    def overrides(self) -> list[str]:
        return [f"controller.{name}={value!r}" for name, value in zip(TUNED, self.values())]

    def values(self) -> tuple[float, float, float, float]:
        return self.Kp, self.Ki, self.Kd, self.Tf


@dataclass(frozen=True)
class Crank:
    """The plant seen by the PID: J theta'' = tau - B theta' at the crank, sampled every Ts."""
    J: float
    B: float
    Ts: float

    @classmethod
    def nominal(cls) -> "Crank":
        p, c = toml_starts(PLANT_TOML), toml_starts(CONTROLLER_TOML)
        n = float(p["adjGear.ratio"])
        return cls(J=float(p["adjMotor.J"]) * n, B=float(p["adjMotor.d"]) * n, Ts=float(c["Ts"]))

    def pole_placement(self, w: float, tf: float) -> Gains:
        """PID putting the continuous closed loop J s^3 + (B + Kd) s^2 + Kp s + Ki at J (s + w)^3."""
        return Gains(Kp=3 * self.J * w ** 2, Ki=self.J * w ** 3, Kd=3 * self.J * w - self.B, Tf=tf)


# ------------------------------------------------------------------------------------- linear margins

@dataclass(frozen=True)
class Margins:
    crossover: float       # rad/s
    phase_margin: float    # deg
    gain_margin: float     # dB
    delay_margin: float    # samples
    Ms: float              # peak sensitivity max |1 / (1 + L)|


def loop_gain(w: np.ndarray, g: Gains, crank: Crank, extra_delay: int = 0) -> np.ndarray:
    """C(z) P(z) on z = exp(j w Ts): P the exact ZOH discretization of 1/(s (J s + B)) (partial fractions
    of P(s)/s), C the controller's PID with backward-Euler filtered derivative (docs/controller.md 3)."""
    ts, a = crank.Ts, crank.B / crank.J
    zi = np.exp(-1j * w * ts)
    plant = (1 - zi) / crank.J * (ts * zi / (1 - zi) ** 2 / a - 1 / (1 - zi) / a ** 2
                                  + 1 / (1 - math.exp(-a * ts) * zi) / a ** 2)
    pid = g.Kp + g.Ki * ts * zi / (1 - zi) + g.Kd * (1 - zi) / (g.Tf + ts - g.Tf * zi)
    return pid * plant * zi ** extra_delay


def _first_crossing(x: np.ndarray, y: np.ndarray, level: float) -> tuple[float, int] | None:
    """First x where y crosses `level` downwards (linear interpolation) and the index before it."""
    i = np.nonzero((y[:-1] >= level) & (y[1:] < level))[0]
    if not len(i):
        return None
    k = int(i[0])
    return float(x[k] + (level - y[k]) * (x[k + 1] - x[k]) / (y[k + 1] - y[k])), k


def margins(g: Gains, crank: Crank, extra_delay: int = 0) -> Margins:
    w = np.logspace(0.0, math.log10(math.pi / crank.Ts) - 1e-9, 40000)
    L = loop_gain(w, g, crank, extra_delay)
    log_w, mag_db = np.log10(w), 20 * np.log10(np.abs(L))
    # At low frequency L is a double integrator (PID integral times the crank's integrator), phase near
    # -180 deg: unwrap from there, anchored so that the first point lies within +-180 deg of -180.
    phase = np.degrees(np.unwrap(np.angle(L)))
    phase -= 360.0 * round((phase[0] + 180.0) / 360.0)
    nan = float("nan")
    gc = _first_crossing(log_w, mag_db, 0.0)
    if gc is None:
        wc = pm = dm = nan
    else:
        wc = 10 ** gc[0]
        pm = 180.0 + float(np.interp(gc[0], log_w, phase))
        dm = math.radians(pm) / (wc * crank.Ts)
    pc = _first_crossing(log_w, phase, -180.0)
    gm = -float(np.interp(pc[0], log_w, mag_db)) if pc else float("inf")
    return Margins(wc, pm, gm, dm, float(np.max(1 / np.abs(1 + L))))


def linear_penalty(m: Margins, m_delay: Margins, max_ms: float = MAX_MS,
                   max_ms_extra: float = MAX_MS_EXTRA_DELAY, min_pm: float = MIN_PHASE_MARGIN) -> float:
    pm = m.phase_margin if m.phase_margin == m.phase_margin else 0.0  # no crossover: no margin
    return (W_MS * max(0.0, m.Ms - max_ms) + W_PM * max(0.0, min_pm - pm)
            + W_MS_EXTRA_DELAY * max(0.0, m_delay.Ms - max_ms_extra))


# --------------------------------------------------------------------------------- closed-loop runs

@dataclass
class Runner:
    """Runs the two scenarios with given gains; `scenario_order` keeps the files' own Gauss-Seidel order."""
    scenario_order: bool = False
    warnings: int = 0
    drive: Drive = IDEAL

    def _run(self, path: Path, overrides: list[str]) -> Result:
        probe = load_scenario(path)  # only for its instance names
        if not self.scenario_order:
            signals = [n for n in probe.system.instances if n not in ("controller", "plant")]
            order = ", ".join(f'"{n}"' for n in ["controller", "plant", *signals])
            overrides = [f"experiment.order=[{order}]", *overrides]
        return run_scenario(load_scenario(path, overrides), log=self._count)

    def _count(self, _message: str) -> None:
        self.warnings += 1  # anything the master logs (FMU warnings, fallbacks); none are expected here

    def step(self, g: Gains, height: float) -> dict[str, float]:
        r = self._run(self.drive.step, [*g.overrides(), f"cmd.stepHeight={height!r}"])
        return step_response(r.time, r.values["plant.theta_R"], r.values["cmd.y"], band=0.02)

    def sine(self, g: Gains) -> dict[str, float]:
        r = self._run(self.drive.sine, g.overrides())
        return tracking(r.time, r.values["plant.K"], r.values["kref.y"], from_time=r.time[0])


# --------------------------------------------------------------------------------------------- cost

@dataclass
class Objective:
    runner: Runner
    crank: Crank
    evaluations: int = 0
    best: tuple[float, Gains] | None = None

    def __call__(self, q: np.ndarray) -> float:
        self.evaluations += 1
        g = Gains(*np.exp(q).tolist())
        cost = self.cost(g)
        if self.best is None or cost < self.best[0]:
            self.best = (cost, g)
            print(f"  eval {self.evaluations:4d}: cost {cost:.4f}  Kp {g.Kp:.4g} Ki {g.Ki:.4g} Kd {g.Kd:.4g} "
                  f"Tf {g.Tf:.3g}", flush=True)
        return cost

    def cost(self, g: Gains) -> float:
        d = self.runner.drive
        pen = linear_penalty(margins(g, self.crank, d.delay), margins(g, self.crank, d.delay + 1), d.max_ms,
                             d.max_ms_extra, d.min_pm)
        if pen > LINEAR_REJECT:
            return REJECTED_COST + pen
        try:
            steps = [self.runner.step(g, h) for h in (STEP_HEIGHT, -STEP_HEIGHT)]
            mean = 100.0 * self.runner.sine(g)["mean"]
        except SimulationError:
            return FAILED_COST
        ov = 100.0 * max(s["overshoot"] for s in steps)
        rise = max(s["rise_time"] for s in steps)
        settle = max(1.0 if math.isnan(s["settling_time"]) else min(s["settling_time"], 1.0) for s in steps)
        if math.isnan(rise):
            return FAILED_COST
        return (mean + pen + W_OVERSHOOT * max(0.0, ov - d.max_overshoot) + W_RISE * max(0.0, rise - d.max_rise)
                + W_SETTLING * max(0.0, settle - d.max_settling))


def optimize(start: Gains, runner: Runner, crank: Crank, max_evaluations: int) -> Gains:
    objective = Objective(runner, crank)
    print(f"Nelder-Mead on log(Kp, Ki, Kd, Tf) from Kp {start.Kp:.4g} Ki {start.Ki:.4g} Kd {start.Kd:.4g} "
          f"Tf {start.Tf:.3g}, at most {max_evaluations} evaluations")
    minimize(objective, np.log(start.values()), method="Nelder-Mead",
             options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-3})
    assert objective.best is not None
    cost, best = objective.best
    print(f"best cost {cost:.4f} after {objective.evaluations} evaluations")
    return best


# -------------------------------------------------------------------------------------------- output

def ms(x: float) -> str:
    return f"{1e3 * x:.1f} ms"


def report(g: Gains, runner: Runner, crank: Crank) -> None:
    up, down = runner.step(g, STEP_HEIGHT), runner.step(g, -STEP_HEIGHT)
    sine = runner.sine(g)
    delay = runner.drive.delay
    m, md = margins(g, crank, delay), margins(g, crank, delay + 1)
    coupling = "scenario files' order" if runner.scenario_order else "controller, plant, signals (as tuned)"
    print(f"gains: pid.Kp = {g.Kp:g}, pid.Ki = {g.Ki:g}, pid.Kd = {g.Kd:g}, pid.Tf = {g.Tf:g} "
          f"(pid.c, corr.* as in model.toml)")
    print(f"closed loop: VSJPlant + VSJStiffnessController + VSJSignal, Gauss-Seidel {coupling}, h = 1 ms\n")
    print(f"{f'crank step from 135 deg ({runner.drive.step.stem})':40s}{'+10 deg':>10s}{'-10 deg':>10s}{'paper Fig. 18':>15s}")
    for key, label, show in (("overshoot", "overshoot", lambda x: f"{100 * x:.2f} %"),
                             ("rise_time", "rise time 10-90 %", ms), ("settling_time", "settling time 2 %", ms)):
        print(f"  {label:38s}{show(up[key]):>10s}{show(down[key]):>10s}{show(PAPER_STEP[key]):>15s}")
    print(f"\n{f'stiffness tracking ({runner.drive.sine.stem}, R_e seed 7)':40s}{'mean':>10s}{'RMS':>10s}{'max':>10s}")
    errors = "".join(f"{100 * sine[k]:>8.3f} %" for k in ("mean", "rms", "max"))
    print(f"  {'|K - K_ref| / K_ref over 2 s':38s}{errors}")
    print(f"\nlinear margins (ZOH crank J = {crank.J:.3g} kg.m2, B = {crank.B:.4g} N.m.s/rad, Ts = {crank.Ts:g} s)")
    print(f"{'':42s}{'value':>10s}{'constraint':>18s}")
    rows = (("crossover", f"{m.crossover:.0f} rad/s", ""),
            ("phase margin", f"{m.phase_margin:.1f} deg", check(m.phase_margin >= runner.drive.min_pm,
                                                               f">= {runner.drive.min_pm:g}")),
            ("gain margin", f"{m.gain_margin:.1f} dB", ""),
            ("delay margin", f"{m.delay_margin:.2f} smp", ""),
            ("Ms", f"{m.Ms:.4f}", check(m.Ms <= runner.drive.max_ms, f"<= {runner.drive.max_ms:g}")),
            ("phase margin, one extra sample of delay", f"{md.phase_margin:.1f} deg", ""),
            ("Ms, one extra sample of delay", f"{md.Ms:.4f}", check(md.Ms <= runner.drive.max_ms_extra,
                                                                    f"<= {runner.drive.max_ms_extra:g}")))
    for label, value, constraint in rows:
        print(f"  {label:40s}{value:>10s}{constraint:>18s}")
    print(f"\ncost (the objective of --optimize): {Objective(runner, crank).cost(g):.4f}")
    if runner.warnings:
        print(f"\nnote: the master reported {runner.warnings} warning message(s) during the runs")


def check(ok: bool, text: str) -> str:
    return f"{text} {'ok' if ok else 'NOT MET'}"


def rounded(g: Gains, digits: int = 4) -> Gains:
    """Gains as they would be written into model.toml. The step overshoot reacts to small gain changes
    (stick-slip of the clamp friction near the peak), so the rounded gains are what gets evaluated."""
    return Gains(*(float(f"{v:.{digits}g}") for v in g.values()))


def model_toml_lines(g: Gains) -> str:
    """The gains as gain_sets.toml's keys (and, for the `rated` set, model.toml's start values)."""
    return "\n".join(f'name = "{name}"  ->  start = {value!r}' for name, value in zip(TUNED, g.values()))


def parse_start(text: str) -> Gains:
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"--start expects Kp,Ki,Kd,Tf (4 numbers), got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--start expects 4 numbers, got {text!r}") from None
    if min(values) <= 0:
        raise argparse.ArgumentTypeError(f"--start gains must be > 0 (the search is on their logarithms): {text!r}")
    return Gains(*values)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--evaluate", action="store_true",
                        help="evaluate the gains in model.toml, the FMU's defaults (default), on their set's drive")
    action.add_argument("--gain-set", choices=sorted(gain_sets()), help="evaluate a set of gain_sets.toml on its drive")
    action.add_argument("--optimize", action="store_true", help="Nelder-Mead from --start, then evaluate the best")
    parser.add_argument("--start", type=parse_start, help="Kp,Ki,Kd,Tf to start from (default: pole placement "
                        f"(s + {POLE_PLACEMENT_W:g})^3, Tf = {START_TF:g} s)")
    parser.add_argument("--max-evaluations", type=int, default=250, help="bound on cost evaluations (default 250)")
    parser.add_argument("--scenario-order", action="store_true",
                        help="couple in the scenario files' own order (signals stepped first) instead of the tuning's")
    parser.add_argument("--drive", choices=sorted(DRIVES),
                        help="what --optimize tunes for: ideal (the default; paper_step/paper_sine, the ideal-fast set) "
                        "or rated (rated_step/rated_sine: rated drive, encoders, 1 sample delay); what --evaluate "
                        "runs on (default: the drive of the set the gains are)")
    args = parser.parse_args(argv)
    if args.gain_set:
        args.drive = gain_sets()[args.gain_set]["drive"]
    elif args.drive is None:
        args.drive = "ideal" if args.optimize else gain_sets()[Gains.shipped_set()]["drive"]
    drive = DRIVES[args.drive]
    started = time.perf_counter()
    fmubuild.build_all(FMUS, log=lambda msg: print(msg, file=sys.stderr))
    runner = Runner(scenario_order=args.scenario_order or drive.scenario_order, drive=drive)
    crank = Crank.nominal()
    if args.optimize:
        best = optimize(args.start or crank.pole_placement(POLE_PLACEMENT_W, START_TF), runner, crank,
                        args.max_evaluations)
        ship = rounded(best)
        print(f"cost of the best gains rounded to 4 digits: {Objective(runner, crank).cost(ship):.4f}")
        target = ("gain_sets.toml [ideal-fast]" if drive is IDEAL
                  else "gain_sets.toml [rated] and the start values of model.toml (the FMU's defaults)")
        print(f"\nbest gains (4 digits) for {target}:\n{model_toml_lines(ship)}\n")
        report(ship, runner, crank)
    else:
        report(Gains.from_set(args.gain_set) if args.gain_set else Gains.shipped(), runner, crank)
    print(f"\n(build check and runs: {time.perf_counter() - started:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
