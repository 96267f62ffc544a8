"""Plant + controller + signals in closed loop, stepped with fmpy directly (the project's master comes
later): the paper's sine and random stiffness scenarios (Section 4, tau_L = 2 N.m, tau_M = 0.64 N.m,
random disturbance R_e on the adjustment motor) and the crank-angle step response of Fig. 18.

Coupling, at every communication point t (step h = 1 ms = Ts):
  1. read the plant outputs and the signal outputs at t;
  2. set the controller inputs (K_ref(t), psi(t), theta_R(t), theta_R_cmd(t)), doStep the controller: it
     executes the sample instant t and returns tau_R_k, which holds over [t, t + Ts) (docs/controller.md);
  3. set the plant inputs tau_R = tau_R_k and tau_R_dist = R_e(t), doStep the plant; doStep the signals.
The controller is thus stepped before the plant (Gauss-Seidel on that link), which is what a digital
controller with negligible computation time does; everything else is Jacobi. The joint is the paper's
idealised one, as in the paper_*.toml files: the ideal adjustment drive (LOAD) and the idealised controller
(IDEAL_CONTROLLER: ideal-fast gains, ideal sensors, no delay), set explicitly over the FMUs' defaults."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

import plant_oracle as o
from controller_config import ideal_controller, on_top
from fmu_helpers import Slave

TS = 1e-3
DEG = math.pi / 180.0
LOAD = {"tau_M": 0.64, "tau_L": 2.0, "adjMotor.drive": 1}  # the paper's ideal adjustment drive, as paper_*.toml
# the paper's idealised controller, as paper_sine.toml: ideal-fast gains, ideal sensors, no delay, no slew limit
# (the FMU's defaults are the joint as built)
IDEAL_CONTROLLER = ideal_controller("ideal-fast")
R_E = dict(mode=4, mean=0.0, variance=0.005 ** 2, bandwidth=10.0, seed=7)  # docs/signal.md
SINE_K = dict(mode=3, offset=2000.0, amplitude=1000.0, frequency=1.0)
RANDOM_K = dict(mode=4, mean=2000.0, variance=1e4, bandwidth=2.0, seed=1)
PAPER_STEP = dict(overshoot=10.3, rise=0.0299, settling=0.329)  # Fig. 18


def open_slave(unzipdir: str, name: str, start: float, stop: float, params: dict) -> Slave:
    """An instance left in initialization mode with `params` set: closed_loop exits them all together."""
    slave = Slave(unzipdir, name)
    slave.enter_initialization(start, stop, **params)
    return slave


@dataclass
class Trace:
    t: np.ndarray
    theta_R: np.ndarray
    K: np.ndarray
    K_ref: np.ndarray
    tau_R: np.ndarray  # the torque applied over [t, t + h)
    cmd: np.ndarray


def closed_loop(fmus: dict[str, str], t_end: float, h: float = TS, kref: dict | None = None, cmd: dict | None = None,
                dist: dict | None = None, ctrl: dict | None = None, plant: dict | None = None) -> Trace:
    stop = t_end + 1.0
    P = open_slave(fmus["VSJPlant"], "plant", 0.0, stop, {**LOAD, **(plant or {})})
    C = open_slave(fmus["VSJStiffnessController"], "controller", 0.0, stop, on_top(IDEAL_CONTROLLER, ctrl or {}))
    sources = {k: open_slave(fmus["VSJSignal"], k, 0.0, stop, p)
               for k, p in (("kref", kref), ("cmd", cmd), ("dist", dist)) if p is not None}
    units = [P, C, *sources.values()]
    try:
        for u in units:
            u.fmu.exitInitializationMode()
        p_out = P.refs("theta_R", "psi", "K")
        c_in = C.refs("theta_R", "psi")
        c_ref, c_cmd, c_tau = C.refs("K_ref")[0], C.refs("theta_R_cmd")[0], C.refs("tau_R")
        p_in = P.refs("tau_R", "tau_R_dist")
        y = {k: s.refs("y") for k, s in sources.items()}
        n = int(round(t_end / h))
        rec = np.full((n + 1, 6), np.nan)
        for i in range(n + 1):
            t = i * h
            theta, psi, K = P.fmu.getReal(p_out)
            sig = {k: sources[k].fmu.getReal(y[k])[0] for k in sources}
            rec[i, :4] = t, theta, K, sig.get("kref", np.nan)
            rec[i, 5] = sig.get("cmd", np.nan)
            if i == n:
                break
            C.fmu.setReal(c_in, [theta, psi])
            if "kref" in sig:
                C.fmu.setReal([c_ref], [sig["kref"]])
            if "cmd" in sig:
                C.fmu.setReal([c_cmd], [sig["cmd"]])
            C.fmu.doStep(t, h)
            tau = C.fmu.getReal(c_tau)[0]
            rec[i, 4] = tau
            P.fmu.setReal(p_in, [tau, sig.get("dist", 0.0)])
            P.fmu.doStep(t, h)
            for s in sources.values():
                s.fmu.doStep(t, h)
    finally:
        for u in units:
            u.close()
    return Trace(*rec.T)


def tracking_errors(tr: Trace) -> tuple[float, float, float]:
    """mean, RMS and max of |K - K_ref| / K_ref in %, over the whole run (no transient excluded: the crank
    starts at the angle of K_ref(0))."""
    e = np.abs(tr.K - tr.K_ref) / tr.K_ref * 100.0
    return float(e.mean()), float(np.sqrt(np.mean(e ** 2))), float(e.max())


def step_metrics(t: np.ndarray, y: np.ndarray, y0: float, y1: float, t_step: float) -> tuple[float, float, float]:
    """Overshoot (%), 10-90 % rise time and 2 % settling time (s) of y after a step y0 -> y1 at t_step;
    crossing times are interpolated linearly between the 1 ms samples."""
    m = t >= t_step - 1e-12
    t, x = t[m] - t_step, (y[m] - y0) / (y1 - y0)

    def crossing(level: float) -> float:
        i = int(np.argmax(x >= level))
        return float(t[i - 1] + (level - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1]))

    outside = np.nonzero(np.abs(x - 1.0) > 0.02)[0]
    assert outside[-1] + 1 < len(t), "did not settle within the run"
    settling = float(t[outside[-1] + 1])
    return max(0.0, float(x.max()) - 1.0) * 100.0, crossing(0.9) - crossing(0.1), settling


@pytest.fixture(scope="module")
def fmus(plant_dir: str, controller_dir: str, signal_dir: str) -> dict[str, str]:
    """The extracted FMUs by model name; every instance of one model runs from the same folder."""
    return {"VSJPlant": plant_dir, "VSJStiffnessController": controller_dir, "VSJSignal": signal_dir}


def start_angle(K: float) -> float:
    """Crank angle of stiffness K at psi = 0 (independent oracle), so the run starts on the reference."""
    return o.angle_for_stiffness(K)


def first_value(fmus: dict[str, str], params: dict) -> float:
    s = open_slave(fmus["VSJSignal"], "probe", 0.0, 1.0, params)
    s.fmu.exitInitializationMode()
    value = s.fmu.getReal(s.refs("y"))[0]
    s.close()
    return value


def stiffness_run(fmus: dict[str, str], kref: dict, dist: dict | None = R_E, ctrl: dict | None = None) -> Trace:
    """2 s of stiffness control (mode 1), the crank starting at the angle of K_ref(0)."""
    theta0 = start_angle(first_value(fmus, kref))
    return closed_loop(fmus, 2.0, kref=kref, dist=dist, ctrl=dict(mode=1, theta_R=theta0, **(ctrl or {})),
                       plant=dict(theta_R_start=theta0))


# ---------------------------------------------------------------- the paper's scenarios (Fig. 19)

@pytest.mark.parametrize("dist_seed", [7, 8])
def test_tracks_the_sine_reference_within_one_percent(fmus: dict[str, str], dist_seed: int) -> None:
    tr = stiffness_run(fmus, SINE_K, dist={**R_E, "seed": dist_seed})
    mean, rms, worst = tracking_errors(tr)
    assert np.ptp(tr.K_ref) > 1999.0  # the full 1000 +- 2000 sine was run
    assert mean < 1.0, (mean, rms, worst)
    assert np.max(np.abs(tr.tau_R[:-1])) < 0.2  # tracking never needs the torque limit


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_tracks_the_random_reference_within_two_percent(fmus: dict[str, str], seed: int) -> None:
    tr = stiffness_run(fmus, {**RANDOM_K, "seed": seed})
    mean, rms, worst = tracking_errors(tr)
    assert np.std(tr.K_ref) > 40.0  # a reference that actually moves (sigma 100 over ~8 correlation times)
    assert mean < 2.0, (mean, rms, worst)


def test_tracking_is_much_worse_without_feedback(fmus: dict[str, str]) -> None:
    """Guard against a vacuous pass: with the PID gains zeroed the crank stays put and the error is large."""
    tr = stiffness_run(fmus, SINE_K, ctrl=dict(pid__Kp=0.0, pid__Ki=0.0, pid__Kd=0.0))
    assert tracking_errors(tr)[0] > 10.0


# ---------------------------------------------------------------- crank angle step (mode 2, Fig. 18)

@pytest.mark.parametrize("height_deg", [10.0, -10.0])
def test_crank_step_meets_the_paper_tuned_response(fmus: dict[str, str], height_deg: float) -> None:
    """Step of theta_R_cmd at 0.5 s, after the joint's start-up transient, from 135 deg."""
    theta0, height, t_step = 135.0 * DEG, height_deg * DEG, 0.5
    tr = closed_loop(fmus, 1.2, cmd=dict(mode=2, offset=theta0, stepHeight=height, stepTime=t_step),
                     ctrl=dict(mode=2, theta_R=theta0, theta_R_cmd=theta0), plant=dict(theta_R_start=theta0))
    overshoot, rise, settling = step_metrics(tr.t, tr.theta_R, theta0, theta0 + height, t_step)
    assert abs(tr.theta_R[tr.t < t_step] - theta0).max() < 0.002 * abs(height)  # at rest before the step
    assert overshoot <= PAPER_STEP["overshoot"], overshoot
    assert rise <= PAPER_STEP["rise"], rise
    assert settling <= PAPER_STEP["settling"], settling


# ---------------------------------------------------------------- the stiffness-error path and step-size behaviour

def test_stiffness_correction_removes_the_offset_of_a_proportional_loop(fmus: dict[str, str]) -> None:
    """Integral action removed from the PID and a constant 0.02 N.m disturbance: the angle loop alone
    keeps a steady offset (e_theta = 0.02 / Kp), the integrating e_K / (dK/dtheta_R) correction removes it.
    This checks the sign and the slope conversion of the stiffness-error path."""
    errors = {}
    for k in (0.0, 10.0):
        tr = stiffness_run(fmus, dict(mode=1, offset=2000.0), dist=dict(mode=1, offset=0.02),
                           ctrl=dict(pid__Ki=0.0, corr__k=k))
        errors[k] = np.abs(tr.K - tr.K_ref)[tr.t > 1.5].mean()
    assert errors[0.0] > 20.0, errors  # about slope * 0.02 / Kp ~ 50 N.m/rad
    assert errors[10.0] < 0.05 * errors[0.0], errors


def test_closed_loop_barely_depends_on_a_finer_communication_step(fmus: dict[str, str]) -> None:
    """At h = Ts/4 the controller still acts only at the instants k Ts with the inputs at k Ts, so the
    loop is the same sampled system; only the plant's integrator restarts more often (tolerance 1e-6).
    Without R_e: a disturbance signal is itself held over each communication step, so a finer step
    feeds the plant a finer staircase of R_e, a genuine difference of the coupled system."""
    kw = dict(kref=SINE_K, dist=None)
    theta0 = start_angle(2000.0)
    base = closed_loop(fmus, 1.0, ctrl=dict(mode=1, theta_R=theta0), plant=dict(theta_R_start=theta0), **kw)
    fine = closed_loop(fmus, 1.0, h=TS / 4, ctrl=dict(mode=1, theta_R=theta0), plant=dict(theta_R_start=theta0), **kw)
    np.testing.assert_allclose(fine.theta_R[::4], base.theta_R, rtol=0, atol=1e-5)
    # tau_R of the fine run over [k Ts, (k+1) Ts) is the sample-k torque: compare at the sample instants
    np.testing.assert_allclose(fine.tau_R[:-1:4], base.tau_R[:-1], rtol=0, atol=1e-4)
    assert tracking_errors(fine)[0] == pytest.approx(tracking_errors(base)[0], abs=0.01)


# ---------------------------------------------------------------- Fig. 18 with the `paper` gain set, through the CLI

def test_paper_step_reproduces_fig_18(tmp_path) -> None:
    """scenarios/paper_step.toml (the `paper` gain set, ideal drive) shows Fig. 18's overshoot, rise and
    settling time within 10 % each, as `vsj-cosim run` reports them in metrics.json."""
    import json

    from conftest import ROOT
    from vsj_cosim.cli import main
    assert main(["run", str(ROOT / "scenarios" / "paper_step.toml"), "--out", str(tmp_path), "--no-plot"]) == 0
    data = json.loads((tmp_path / "metrics.json").read_text())
    m = next(x["values"] for x in data["metrics"] if x["kind"] == "step")
    for key, paper in (("overshoot", 0.103), ("rise_time", 0.0299), ("settling_time", 0.329)):
        assert abs(m[key] - paper) <= 0.1 * paper, (key, m[key], paper)
