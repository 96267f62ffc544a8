"""VSJStiffnessController's model of the gear's backlash (adjGear.backlash; issue 23, docs/controller.md 7.8).

Open loop: the crank estimate theta_R_est is a play operator on the measured angle (re-implemented here, the
same double arithmetic, so equal bit for bit), K_est is Eq. 22/27 at that estimate (plant_oracle's own
closed forms), and the PID's set point leads the crank set point by b/2 in the demanded direction, smoothed
over ff.wSmooth. Closed loop on the joint as built (rated_sine_best with the plant's backlash): the estimate
follows the plant's true crank angle to within half an encoder count plus the motor's travel in one sample,
where the motor-side measurement is b/2 off; and the compensation takes away most of what the backlash
costs in tracking."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import plant_oracle as o
from test_controller_modes import MODES, drive, sine_inputs

ROOT = Path(__file__).resolve().parents[1]
TS = 1e-3
B = 1.0 * o.DEG  # backlash at the crank
W_SMOOTH = 0.05


def play(theta: np.ndarray, b: float) -> np.ndarray:
    """The crank behind a play of total width b, dragged by the motor-side angle theta, starting centred."""
    half, out = 0.5 * b, np.empty_like(theta)
    est = float(theta[0])
    for k, th in enumerate(theta):
        est = min(max(est, th - half), th + half)
        out[k] = est
    return out


def _open_loop(controller_dir: str, b: float, mode: str = "stiffnessFF") -> dict[str, np.ndarray]:
    return drive(controller_dir, sine_inputs, 600, mode=MODES[mode], corr__k=0.0, slewRate=0.0, ff__Tf=3e-3,
                 ff__wSmooth=W_SMOOTH, adjGear__backlash=b, _extra=("theta_R_est",))


def test_the_crank_estimate_is_a_play_operator_and_k_est_is_the_model_at_it(controller_dir: str) -> None:
    r = _open_loop(controller_dir, B)
    theta = np.array([sine_inputs(k)["theta_R"] for k in range(600)])
    assert np.array_equal(r["theta_R_est"], play(theta, B))
    assert np.max(np.abs(r["theta_R_est"] - theta)) == pytest.approx(0.5 * B, rel=1e-12)  # it does lag by b/2
    psi = np.array([sine_inputs(k)["psi"] for k in range(600)])
    k_model = np.array([o.stiffness(o.length(th), p) for th, p in zip(r["theta_R_est"], psi)])
    assert np.max(np.abs(r["K_est"] / k_model - 1.0)) < 1e-12  # Eq. 22 / 27 in closed form, two codings


def test_the_set_point_leads_by_half_the_backlash_in_the_demanded_direction(controller_dir: str) -> None:
    with_b, without = _open_loop(controller_dir, B), _open_loop(controller_dir, 0.0)
    assert np.array_equal(with_b["theta_R_ref"], without["theta_R_ref"])  # K_ref and psi alone set it
    direction = np.clip(with_b["w_ref"] / W_SMOOTH, -1.0, 1.0)
    lead = with_b["theta_R_set"] - without["theta_R_set"]
    assert np.max(np.abs(lead - 0.5 * B * direction)) < 1e-14
    assert lead.min() < -0.49 * B and lead.max() > 0.49 * B  # both directions occur in the input


def test_without_backlash_the_estimate_is_the_measurement(controller_dir: str) -> None:
    r = _open_loop(controller_dir, 0.0)
    assert np.array_equal(r["theta_R_est"], [sine_inputs(k)["theta_R"] for k in range(600)])


def test_the_paper_mode_keeps_its_set_point(controller_dir: str) -> None:
    # mode stiffness has no demanded speed: the set point is not shifted (the estimate is still used for K)
    with_b, without = _open_loop(controller_dir, B, "stiffness"), _open_loop(controller_dir, 0.0, "stiffness")
    assert np.array_equal(with_b["theta_R_set"], without["theta_R_set"])


def _closed_loop(plant_b: float, controller_b: float, estimate: bool = False):
    """rated_sine_best (its controller estimates the play) with the controller told controller_b and, unless
    `estimate`, the estimate off."""
    from vsj_cosim.master.run import run_scenario
    from vsj_cosim.study.metrics import tracking
    from vsj_cosim.system.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "rated_sine_best.toml",
                       [f"plant.adjGear.backlash={plant_b!r}", f"controller.adjGear.backlash={controller_b!r}",
                        f"controller.est.backlash={str(estimate).lower()}"])
    sc = sc.with_experiment(record=[*sc.experiment.record, "controller.theta_R_est", "controller.backlash_est"])
    r = run_scenario(sc, log=lambda _m: None)
    assert r.status == "complete", r.error
    return r, tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])["mean"]


def test_closed_loop_the_estimate_follows_the_true_crank_and_tracking_recovers() -> None:
    r, compensated = _closed_loop(B, B)
    # The sample at t_k reads the plant at t_k and reports at t_k+1 (docs/controller.md, timing).
    est, crank, meas = r.values["controller.theta_R_est"][1:], r.values["plant.theta_R"][:-1], r.values["plant.theta_R_meas"][:-1]
    counts, ratio = 2048, 19.0  # the scenario's encoder: counts per motor revolution, gear ratio
    half_count = math.pi / (counts * ratio)
    # Between two samples the motor may push the crank on and turn back into the play unseen: at most its
    # travel in one sample, max |w_Rm| Ts / N_R at the crank.
    unseen = np.max(np.abs(r.values["plant.w_Rm"])) * TS / ratio
    assert np.max(np.abs(est - crank)) <= half_count + unseen
    assert np.max(np.abs(meas - crank)) > 0.49 * B > 2 * (half_count + unseen)  # what the estimate corrects
    _, uncompensated = _closed_loop(B, 0.0)
    _, free = _closed_loop(0.0, 0.0)
    # a specification, not an oracle: at least three quarters of what the backlash costs is recovered
    assert compensated - free < 0.25 * (uncompensated - free), (free, compensated, uncompensated)


def _estimating(controller_dir: str, b_true: float, b0: float, n: int = 2000, **more: float) -> dict[str, np.ndarray]:
    """Open loop, mode stiffnessEst with est.backlash: the motor-side angle of sine_inputs, the crank behind a play
    of b_true, and the exact joint torque of the controller's own spring model at that crank (an ideal sensor, an
    ideal psi encoder: every sample is an event)."""
    theta = np.array([sine_inputs(k)["theta_R"] for k in range(n)])
    crank = play(theta, b_true)

    def inputs(k: int) -> dict[str, float]:
        u = sine_inputs(k)
        u["tau_J"] = o.spring_torque(o.length(crank[k]), u["psi"])
        return u

    return drive(controller_dir, inputs, n, mode=MODES["stiffnessEst"], adjGear__backlash=b0, est__backlash=True,
                 _extra=("theta_R_est", "backlash_est", "est_offset"), **more)


@pytest.mark.parametrize("b_true, b0", [(B, 0.0), (2 * B, 0.5 * B), (0.5 * B, 1.5 * B)])
def test_the_backlash_estimate_finds_the_play_from_exact_torques(controller_dir: str, b_true: float, b0: float) -> None:
    # Until the estimate has grown to the true play, the estimator guesses which side the motor touches and takes
    # some events of the first reversals while the crank is still crossing the play: those bias the sums until they
    # are forgotten. With est.T = 1 s and 6 s of data their weight is below e^-5 < 1 % of what they had.
    n, t_mem = 6000, 1.0
    r = _estimating(controller_dir, b_true, b0, n=n, est__T=t_mem)
    # The torques are exact, so what is left is the linearisation about the crank behind b0: the second-order
    # term of K(theta) over the first, (d2K/dtheta2 / dK/dtheta) |b - b0| / 4, under 1.5 % of |b - b0| for
    # |b - b0| <= 1.5 deg (K's relative slope changes by about 3 % per degree over the crank range); the priors'
    # weight against est.T / Ts = 1000 events of weight 1 / (est.sigma^2 / 2) is below 1e-4.
    assert abs(r["backlash_est"][-1] - b_true) <= 0.015 * abs(b_true - b0) + 1e-4 * b_true
    assert abs(r["K_scale"][-1] - 1.0) < 1e-3 and abs(r["est_offset"][-1]) < 1e-3
    # and with it the crank estimate: a play operator is off by at most half the error of its width since the
    # crank was last dragged (the last 2 s hold reversals of the 1.3 Hz input), where the measurement is b/2 off
    theta = np.array([sine_inputs(k)["theta_R"] for k in range(n)])
    late = slice(n - 2000, None)
    width_error = np.max(np.abs(r["backlash_est"][n - 3000:] - b_true))
    # 3 est.T after the start the early events weigh e^-3 = 5 % of what they did: of a bias of at most 0.25 |b - b0|
    # while they dominate (the side guessed wrong for the whole crossing of the play, a quarter of a reversal's
    # events at most), 1.3 % is left, on top of the 1.5 % of the linearisation
    assert width_error <= 0.03 * abs(b_true - b0)
    assert np.max(np.abs(r["theta_R_est"][late] - play(theta, b_true)[late])) <= 0.5 * width_error + 1e-12


def test_without_the_estimate_the_backlash_in_use_is_the_parameter(controller_dir: str) -> None:
    est = drive(controller_dir, sine_inputs, 200, mode=MODES["stiffnessEst"], adjGear__backlash=B,
                _extra=("backlash_est",))
    assert np.all(est["backlash_est"] == B)


def test_closed_loop_the_estimate_meets_the_backlash_bound_without_being_told() -> None:
    # issue 23's row "backlash": < 1 % of mean tracking error; here 1 deg, twice the issue's 0.5 deg, and the
    # controller starts from no backlash at all (adjGear.backlash = 0) and has only its torque sensor to go by
    r, told_nothing = _closed_loop(B, 0.0, estimate=True)
    assert told_nothing < 0.01
    assert abs(r.values["controller.backlash_est"][-1] - B) < 0.25 * B  # it is the estimate that does it
    _, uncompensated = _closed_loop(B, 0.0)
    assert uncompensated > 0.01
