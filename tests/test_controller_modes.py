"""VSJStiffnessController's modes beyond the paper (docs/controller.md section 7): the feed-forward of the
reference motion against a re-implementation of its documented equations with the independent static model
(plant_oracle), the stiffness-scale estimate against a known scale, its hold when psi gives no information,
and the paper's mode untouched by the new parameters."""
from __future__ import annotations

import math

import numpy as np
import pytest

import plant_oracle as o
from controller_config import ideal_controller, on_top
from fmu_helpers import Slave

TS = 1e-3
DEG = o.DEG
MODES = {"stiffness": 1, "crankAngle": 2, "stiffnessFF": 3, "stiffnessEst": 4}
OUT = ["tau_R", "theta_R_ref", "theta_R_set", "w_ref", "tau_ff", "K_scale", "K_est", "e_K"]


def drive(controller_dir: str, inputs, n: int, _extra: tuple[str, ...] = (), **params) -> dict[str, np.ndarray]:
    """Open loop, h = Ts: inputs(k) -> dict of input values held over [t_k, t_k+1); outputs after each step
    (OUT and the Real outputs `_extra`). The equations are checked on exact inputs: the paper's idealised
    controller (ideal-fast gains, ideal sensors, no delay; the FMU's defaults are the rated joint's), with
    `params` on top."""
    ctl = Slave(controller_dir, "controller")
    ctl.initialize(0.0, **on_top(ideal_controller(), params))
    reals = OUT + list(_extra)
    rec: dict[str, list] = {name: [] for name in reals + ["est_events"]}
    for k in range(n):
        ctl.set(**inputs(k))
        ctl.fmu.doStep(k * TS, TS)
        for name, value in zip(reals, ctl.reals(*reals)):
            rec[name].append(value)
        rec["est_events"].append(int(ctl.get("est_events")))
    ctl.close()
    return {k: np.array(v) for k, v in rec.items()}


def sine_inputs(k: int) -> dict[str, float]:
    t = k * TS
    return dict(K_ref=2000.0 + 900.0 * math.sin(2 * math.pi * 1.3 * t), psi=1e-3 + 4e-4 * math.sin(2 * math.pi * 5 * t),
                theta_R=(133.0 + 4.0 * math.sin(2 * math.pi * 1.3 * t + 0.3)) * DEG, tau_J=2.0)


def test_feedforward_follows_its_documented_equations(controller_dir: str) -> None:
    p = dict(ff__Tf=3e-3, ff__lead=1.5e-3, ff__J=6e-5, ff__B=1.5e-3, ff__f=0.1, ff__eta=0.8, ff__wSmooth=0.05)
    n = 400
    r = drive(controller_dir, sine_inputs, n, mode=MODES["stiffnessFF"], pid__Kp=0.0, pid__Ki=0.0, pid__Kd=0.0,
              corr__k=0.0, **p)
    a = TS / (p["ff__Tf"] + TS)
    w = acc = 0.0
    for k in range(n):
        th_ref = r["theta_R_ref"][k]
        if k > 0:
            w_prev = w
            w += a * ((th_ref - r["theta_R_ref"][k - 1]) / TS - w)
            acc += a * ((w - w_prev) / TS - acc)
        u = sine_inputs(k)
        l = o.length(u["theta_R"])
        speed = w + p["ff__lead"] * acc
        friction = 2 * p["ff__f"] * o.clamp_force(o.spring_torque(l, u["psi"]), l) * o.P.L3 / (19.0 * p["ff__eta"])
        tau_ff = p["ff__J"] * acc + p["ff__B"] * speed + np.clip(speed / p["ff__wSmooth"], -1, 1) * friction
        assert r["w_ref"][k] == pytest.approx(w, rel=1e-9, abs=1e-9)
        assert r["tau_ff"][k] == pytest.approx(tau_ff, rel=1e-8, abs=1e-12)
        # the PID is off: the torque is the feed-forward alone (clipped at 0.2 N.m), the set point leads
        assert r["tau_R"][k] == pytest.approx(np.clip(tau_ff, -0.2, 0.2), rel=1e-12, abs=1e-15)
        assert r["theta_R_set"][k] == pytest.approx(th_ref + p["ff__lead"] * w, rel=1e-12)
    assert np.max(np.abs(r["w_ref"])) > 0.5  # the reference really moves (the oracle is not comparing zeros)
    assert np.max(np.abs(r["tau_ff"])) > 5e-3


def test_the_papers_mode_ignores_the_new_parameters(controller_dir: str) -> None:
    base = drive(controller_dir, sine_inputs, 300, mode=MODES["stiffness"])
    other = drive(controller_dir, sine_inputs, 300, mode=MODES["stiffness"], ff__lead=0.01, ff__Tf=0.1, ff__J=1e-3,
                  ff__f=0.5, est__T=0.01, est__tol=0.5)
    for name in ("tau_R", "theta_R_ref", "theta_R_set", "K_est", "e_K"):
        assert np.array_equal(base[name], other[name]), name
    assert not base["w_ref"].any() and not base["tau_ff"].any() and np.all(base["K_scale"] == 1.0)


def estimator_inputs(c_true: float, psi_of_k, theta: float = 135 * DEG):
    """A joint whose stiffness is c_true times the model's: tau_J = c_true T(l, psi) (plant_oracle, Eq. 20)."""
    l = o.length(theta)

    def inputs(k: int) -> dict[str, float]:
        psi = psi_of_k(k)
        return dict(K_ref=1500.0, psi=psi, theta_R=theta, tau_J=c_true * o.spring_torque(l, psi))
    return inputs


@pytest.mark.parametrize("counts", [16384, 0])
def test_the_estimate_recovers_a_wrong_model_and_holds_without_information(controller_dir: str, counts: int) -> None:
    """psi ramps slowly over many counts (1.0 -> 2.5 mrad in 1 s), then stays on one count for 0.5 s, then
    sits below est.psiMin: c converges to the true scale, then is held bit for bit."""
    c_true = 1.0 / 1.0614  # the controller's E +2 % and d_T +1 % over-estimate K by 1.02 * 1.01^4

    def psi_of_k(k: int) -> float:
        if k < 1000:
            return 1.0e-3 + 1.5e-3 * k / 1000
        if k < 1500:
            return 2.5e-3 + 1e-6 * math.sin(0.05 * k)  # far from a count edge: no event
        return 2e-5

    # a perfect torque sensor: no offset to estimate (est.offsetPrior = 0, the ratio; the offset's line is
    # test_torque_sensor.py's), so four edges of the 14-bit encoder fix the scale
    r = drive(controller_dir, estimator_inputs(c_true, psi_of_k), 2000, mode=MODES["stiffnessEst"],
              psiSensor__counts=counts, est__T=0.2, est__tol=0.01, est__psiMin=1e-4, est__offsetPrior=0.0)
    c = r["K_scale"]
    assert abs(c[999] / c_true - 1) < 2e-3, c[999]
    hold = 1000 if counts else 1500  # an ideal sensor informs at every sample: it holds only below psiMin
    assert np.all(c[hold:] == c[hold])  # held: psi steady on one count, then psi below est.psiMin
    assert abs(c[-1] / c_true - 1) < 2e-3
    events = r["est_events"]
    assert events[-1] == events[hold]
    if counts:
        # an edge of the 14-bit encoder every 0.38 mrad of psi: the 1.5 mrad ramp crosses about 4
        assert 3 <= events[999] <= 5
    # the controller uses the scale: its identified stiffness is c K_model at the measured crank angle
    assert r["K_est"][-1] == pytest.approx(c[-1] * o.stiffness(o.length(135 * DEG), 2e-5 if not counts else 0.0),
                                           rel=1e-9)


def test_edge_events_during_fast_torque_changes_are_ignored(controller_dir: str) -> None:
    """A joint ringing fast enough that tau_J changes by more than est.tol per sample gives no accepted event."""
    def psi_of_k(k: int) -> float:
        return 1.5e-3 + 1.2e-3 * math.sin(2 * math.pi * 40 * k * TS)

    r = drive(controller_dir, estimator_inputs(0.9, psi_of_k), 300, mode=MODES["stiffnessEst"],
              psiSensor__counts=16384, est__tol=0.01)
    assert r["est_events"][-1] == 0 and np.all(r["K_scale"] == 1.0)
    loose = drive(controller_dir, estimator_inputs(0.9, psi_of_k), 300, mode=MODES["stiffnessEst"],
                  psiSensor__counts=16384, est__tol=1.0)
    assert loose["est_events"][-1] > 10 and abs(loose["K_scale"][-1] - 0.9) < 0.05


# ---------------------------------------------------------------- closed loop on the rated joint (issue 11)

from conftest import ROOT  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.study.metrics import tracking  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

SCEN = ROOT / "scenarios"
MISMATCH = ["controller.spring.E=210.12e9", "controller.spring.d_T=3.03e-3"]  # +2 % E, +1 % d_T


def tracking_error(path, overrides=()) -> dict[str, float]:
    r = run_scenario(load_scenario(path, list(overrides)), log=lambda _m: None)
    return tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])


@pytest.mark.parametrize("name, bound", [("rated_sine_best_nominal", 0.002), ("rated_random_best_nominal", 0.005)])
def test_best_mode_tracks_the_rated_joint(name: str, bound: float) -> None:
    import tomllib
    data = tomllib.loads((SCEN / f"{name}.toml").read_text())
    assert data["instances"]["controller"]["parameters"]["mode"] == "stiffnessFF"
    assert "vsj-cosim tune" in data["notes"][-1] and data["instances"]["plant"]["parameters"]["adjMotor.drive"] == "rated"
    base = tracking_error(SCEN / f"{name.removesuffix('_best_nominal')}.toml")
    best = tracking_error(SCEN / f"{name}.toml")
    # the file is the tuner's output: running it gives the mean error its note reports (6 digits there)
    reported = data["notes"][-1].split(f"{name.removesuffix('_best_nominal')}:stiffness tracking |K - K_e|/K_e.mean = ")[1]
    assert best["mean"] == pytest.approx(float(reported.split(",")[0].split(")")[0]), rel=1e-5)
    assert best["mean"] < bound < base["mean"], (best, base)
    assert best["max"] < base["max"]


def test_estimating_mode_corrects_a_wrong_model(tmp_path) -> None:
    """+2 % E, +1 % d_T in the controller: the model structure shows the 6 % model error, the estimate does not."""
    import tomllib

    import tomli_w
    data = tomllib.loads((SCEN / "rated_sine_best_nominal.toml").read_text())
    data["connections"].append({"from": "plant.tau_J_meas", "to": "controller.tau_J"})  # the torque sensor
    f = tmp_path / "est.toml"
    f.write_text(tomli_w.dumps(data))
    paper = tracking_error(SCEN / "rated_sine.toml", MISMATCH)
    est = tracking_error(f, ['controller.mode="stiffnessEst"', *MISMATCH])
    assert paper["mean"] > 0.05 and est["mean"] < 0.01, (paper, est)


def test_an_unconnected_torque_input_is_reported_and_ignored(controller_dir: str) -> None:
    """tau_J left at its start value 0 while psi sweeps counts: one warning, no event, the model's scale kept."""
    ctl = Slave(controller_dir, "controller")
    ctl.fmu.setDebugLogging(True, ["logStatusWarning"])
    ctl.initialize(0.0, **on_top(ideal_controller(), dict(mode=MODES["stiffnessEst"], psiSensor__counts=16384,
                                                          K_ref=1500.0)))
    for k in range(600):
        ctl.set(psi=1e-3 + 1.5e-3 * k / 600, theta_R=135 * DEG)
        ctl.fmu.doStep(k * TS, TS)
    # two symptoms, each reported once: a torque of the wrong sign, and one that never changes while psi moves
    sign = [m.message for m in ctl.messages if "does not have the sign" in m.message]
    stuck = [m.message for m in ctl.messages if "has stayed exactly" in m.message]
    assert len(sign) == 1 and "is tau_J connected" in sign[0]
    assert len(stuck) == 1 and "is tau_J connected" in stuck[0]
    assert len([m for m in ctl.messages if "tau_J" in m.message]) == 2
    assert ctl.get("K_scale") == 1.0 and ctl.get("est_events") == 0.0
    ctl.close()
