"""VSJStiffnessController in open loop: packaging, the feed-forward inversions against an independent
implementation of Eqs. 22 and 27, range limiting, the sample-instant convention, the PID difference
equations, saturation with anti-windup, the linear stability margins of the gain sets, and the FMU's defaults
being the joint as built (the `rated` configuration of scenarios/rated_sine.toml)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import plant_oracle as o
from controller_config import gain_set, ideal_controller, on_top
from fmu_helpers import Slave, fmpy_compiled_copy, unzip

TS = 1e-3
DEG = o.DEG
OUTPUTS = ["tau_R", "K_est", "l_ref", "theta_R_ref", "theta_R_set", "e_K", "e_theta"]
# The independent oracle of Eqs. 22 and 27 (MODEL_NOTES) is plant_oracle's static model.
TH_MIN, TH_MAX = o.P.theta_min, o.P.theta_max


def open_controller(controller_dir: str, start: float = 0.0, **params: float | int) -> Slave:
    """One initialized controller instance logging its warnings; inputs are set by name and held until
    changed, as a master does. The equations are checked on exact inputs: the paper's idealised controller
    (ideal-fast gains, ideal sensors, no delay, no slew limit; the FMU's defaults are the rated joint's), with
    `params` on top."""
    ctl = Slave(controller_dir, "controller")
    ctl.fmu.setDebugLogging(True, ["logStatusWarning"])
    ctl.initialize(start, **on_top(ideal_controller(), params))
    return ctl


def scripted_inputs(k: int) -> dict[str, float]:
    """A recorded input sequence, held over windows of 5 Ts so that every communication step size of
    the tests (Ts/4, Ts, 5 Ts) sees the same input value at every sample instant."""
    w = (k // 5) * 5 * TS
    return dict(K_ref=2000.0 + 900.0 * math.sin(2 * math.pi * 1.3 * w), psi=0.02 * math.sin(2 * math.pi * 7 * w),
                theta_R=(133.0 + 4.0 * math.sin(2 * math.pi * 2.1 * w + 0.3)) * DEG,
                theta_R_cmd=(135.0 + 3.0 * math.cos(2 * math.pi * 0.7 * w)) * DEG)


def run_scripted(controller_dir: str, h: float, t_end: float, accumulate: bool = False, **params: float | int) -> dict:
    """Drive the controller open loop with scripted_inputs(k) applied at each communication point
    (the value of the window that contains it); returns outputs after each step."""
    ctl = open_controller(controller_dir, **params)
    ctl.set(**scripted_inputs(0))
    out: dict[str, list[float]] = {"t": [], **{n: [] for n in OUTPUTS}}
    n = int(round(t_end / h))
    for i in range(n):
        t = ctl.time if accumulate else i * h
        ctl.set(**scripted_inputs(int(math.floor(t / TS + 1e-6))))
        ctl.fmu.doStep(t, h)
        ctl.time = t + h
        out["t"].append(t + h)
        for name, value in zip(OUTPUTS, ctl.reals(*OUTPUTS)):
            out[name].append(value)
    ctl.close()
    return {k: np.array(v) for k, v in out.items()}


# ---------------------------------------------------------------- packaging and structure

def test_validates(controller_fmu: Path) -> None:
    assert validate_fmu(str(controller_fmu)) == []


def test_declares_no_direct_feedthrough(controller_dir: str) -> None:
    md = read_model_description(controller_dir)
    names = {o.variable.name for o in md.outputs}
    assert {"tau_R", "K_est", "l_ref", "theta_R_ref", "e_K", "saturated", "K_ref_limited"} <= names
    assert all(o.dependencies == [] for o in md.outputs)


@pytest.mark.slow  # a cmake build of fmpy's own (about 10 s); test_build covers our build in the fast tier
def test_rebuilds_from_sources_with_fmpy_compile(controller_fmu: Path, controller_dir: str, tmp_path: Path) -> None:
    rebuilt = unzip(fmpy_compiled_copy(controller_fmu, tmp_path), tmp_path / "unzipped")
    for mode in (1, 2):
        ours = run_scripted(controller_dir, TS, 0.3, mode=mode)
        cmake = run_scripted(rebuilt, TS, 0.3, mode=mode)
        for name in OUTPUTS:
            np.testing.assert_array_equal(cmake[name], ours[name], err_msg=name)


# ---------------------------------------------------------------- feed-forward inversions (Eqs. 22, 27, 31)

def test_reachable_range_matches_the_model_notes(controller_dir: str) -> None:
    ctl = open_controller(controller_dir)
    K_min, K_max = ctl.reals("K_min", "K_max")
    assert K_min == pytest.approx(354.1, abs=0.05) and K_max == pytest.approx(3901.1, abs=0.05)
    for deg, K in ((120, 3901.1), (130, 2286.2), (150, 953.3), (170, 516.2), (190, 354.1)):
        ctl.set(theta_R=deg * DEG, psi=0.0)
        ctl.step(TS)
        assert ctl.get("K_est") == pytest.approx(K, abs=0.05)
    ctl.close()


@pytest.mark.parametrize("psi", [0.0, 0.05, -0.1, 0.139])
def test_stiffness_to_length_to_angle_round_trip(controller_dir: str, psi: float) -> None:
    """K -> l_ref -> theta_R_ref agrees with the scipy oracle, and K(l(theta_R_ref), psi) = K."""
    ctl = open_controller(controller_dir)
    K_lo, K_hi = o.stiffness(o.length(TH_MAX), psi), o.stiffness(o.length(TH_MIN), psi)
    for K in np.geomspace(K_lo * (1 + 1e-9), K_hi * (1 - 1e-9), 41):
        ctl.set(K_ref=K, psi=psi, theta_R=135 * DEG)
        ctl.step(TS)
        l_ref, th_ref = ctl.reals("l_ref", "theta_R_ref")
        assert l_ref == pytest.approx(o.length_for_stiffness(K, psi), rel=1e-12)
        assert th_ref == pytest.approx(o.angle_for_length(l_ref), abs=1e-12)
        assert o.stiffness(o.length(th_ref), psi) == pytest.approx(K, rel=1e-10)
        assert not ctl.flag("K_ref_limited")
    ctl.close()


@pytest.mark.parametrize("psi", [0.0, 0.07, -0.139])
def test_angle_to_stiffness_to_angle_round_trip(controller_dir: str, psi: float) -> None:
    """theta_R -> K_est (identification) -> K_ref = K_est -> theta_R_ref returns theta_R."""
    ctl = open_controller(controller_dir)
    for th in np.linspace(TH_MIN + 1e-9, TH_MAX - 1e-9, 36):
        ctl.set(theta_R=th, psi=psi)
        ctl.step(TS)
        K_est = ctl.get("K_est")
        assert K_est == pytest.approx(o.stiffness(o.length(th), psi), rel=1e-12)
        ctl.set(K_ref=K_est)
        ctl.step(TS)
        th_ref, e_K = ctl.reals("theta_R_ref", "e_K")
        assert th_ref == pytest.approx(th, abs=1e-10)
        assert abs(e_K) < 1e-9 * K_est
    ctl.close()


def test_unreachable_stiffness_is_limited_and_reported_once(controller_dir: str) -> None:
    ctl = open_controller(controller_dir)
    psi = 0.05
    for K_ref, th_expected in ((5000.0, TH_MIN), (6000.0, TH_MIN), (100.0, TH_MAX)):
        ctl.set(K_ref=K_ref, psi=psi, theta_R=150 * DEG)
        ctl.step(TS)
        assert ctl.flag("K_ref_limited")
        assert ctl.get("theta_R_ref") == pytest.approx(th_expected, abs=1e-12)
        assert ctl.get("l_ref") == pytest.approx(o.length(th_expected), rel=1e-12)
    ctl.set(K_ref=2000.0)
    ctl.step(TS)
    assert not ctl.flag("K_ref_limited")
    warnings = [m.message for m in ctl.messages if m.status == 1]
    assert len(warnings) == 1, ctl.messages
    assert "K_ref = 5000" in warnings[0] and "reachable range" in warnings[0]
    ctl.close()


# ---------------------------------------------------------------- sampling convention

def test_outputs_identical_for_steps_of_ts_quarter_ts_and_five_ts(controller_dir: str) -> None:
    """Same inputs at every sample instant -> bit-identical outputs at the sample instants, whatever
    the communication step; the Ts/4 master accumulates its time (t += h) to exercise the tolerance."""
    for mode in (1, 2):
        ref = run_scripted(controller_dir, TS, 0.5, mode=mode)
        quarter = run_scripted(controller_dir, TS / 4, 0.5, accumulate=True, mode=mode)
        five = run_scripted(controller_dir, 5 * TS, 0.5, mode=mode)
        for name in OUTPUTS:
            np.testing.assert_array_equal(quarter[name][3::4], ref[name], err_msg=name)
            np.testing.assert_array_equal(five[name], ref[name][4::5], err_msg=name)
            # held between sample instants: the four Ts/4 readings of each sample interval agree
            q = quarter[name].reshape(-1, 4)
            assert np.all(q == q[:, :1]), name
        assert np.ptp(ref["tau_R"]) > 0.01  # the sequence is not trivially constant


def test_non_commensurate_step_executes_exactly_the_sample_instants_before_it(controller_dir: str) -> None:
    """With held inputs, the output reported at t is that of the last sample instant t_k < t."""
    params = dict(mode=2, theta_R=130 * DEG, theta_R_cmd=130.5 * DEG, pid__Kp=0.1)  # unsaturated, integrating
    ref = open_controller(controller_dir, **params)
    per_sample = []
    for _ in range(400):
        ref.step(TS)
        per_sample.append(ref.get("tau_R"))
    ref.close()
    assert len(set(per_sample)) == len(per_sample)  # every sample changes the output
    ctl = open_controller(controller_dir, **params)
    for _ in range(500):
        ctl.step(0.7 * TS)
        k_last = math.ceil(ctl.time / TS - 1e-6) - 1  # index of the last instant t_k < t
        assert ctl.get("tau_R") == per_sample[k_last]
    ctl.close()


# ---------------------------------------------------------------- PID difference equations, saturation

def reference_pid(theta: np.ndarray, cmd: np.ndarray, Kp: float, Ki: float, Kd: float, Tf: float, c: float,
                  tau_max: float) -> np.ndarray:
    """docs/controller.md: P = Kp (r - y); D_k = (Tf D_{k-1} + Kd (ed_k - ed_{k-1})) / (Tf + Ts);
    u = P + I_k + D_k; I_{k+1} = I_k + Ki Ts e_k unless that deepens saturation; tau = clip(u)."""
    integ, deriv, ed_prev, out = 0.0, 0.0, c * cmd[0] - theta[0], []
    for y, r in zip(theta, cmd):
        e, ed = r - y, c * r - y
        deriv = (Tf * deriv + Kd * (ed - ed_prev)) / (Tf + TS)
        ed_prev = ed
        u = Kp * e + integ + deriv
        u_sat = min(max(u, -tau_max), tau_max)
        d_int = Ki * TS * e
        if not (u_sat != u and d_int * u > 0):
            integ = min(max(integ + d_int, -tau_max), tau_max)
        out.append(u_sat)
    return np.array(out)


def test_pid_follows_its_documented_difference_equations(controller_dir: str) -> None:
    rng = np.random.default_rng(3)
    n = 600
    theta = 135 * DEG + np.cumsum(rng.normal(0, 0.002, n))
    cmd = 135 * DEG + 0.2 * np.sin(np.arange(n) * 0.01)
    gains = dict(Kp=1.3, Ki=40.0, Kd=0.02, Tf=5e-4, c=0.4, tau_max=0.2)
    pid = {f"pid__{k}": v for k, v in gains.items() if k != "tau_max"}
    ctl = open_controller(controller_dir, mode=2, tauMax=0.2, **pid)
    got = []
    for k in range(n):
        ctl.set(theta_R=theta[k], theta_R_cmd=cmd[k])
        ctl.step(TS)
        got.append(ctl.get("tau_R"))
    ctl.close()
    expected = reference_pid(theta, cmd, **gains)
    assert np.any(np.abs(expected) == 0.2) and np.any(np.abs(expected) < 0.19)  # both regimes exercised
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_saturation_and_anti_windup(controller_dir: str) -> None:
    """1 s against a 20 deg error saturates; once the error vanishes the torque returns at once
    (conditional integration kept the integral from winding up to the limit)."""
    ctl = open_controller(controller_dir, mode=2, theta_R=130 * DEG, theta_R_cmd=150 * DEG)
    for _ in range(1000):
        ctl.step(TS)
    assert ctl.get("tau_R") == 0.2 and ctl.flag("saturated")
    ctl.set(theta_R=150 * DEG)
    for _ in range(10):
        ctl.step(TS)
    assert abs(ctl.get("tau_R")) < 0.01 and not ctl.flag("saturated")
    ctl.close()


# ---------------------------------------------------------------- linear design check of the gain sets

def default_gains(controller_dir: str) -> dict[str, float]:
    """The built FMU's start values of the PID gains, Ts and delaySamples."""
    md = read_model_description(controller_dir)
    return {v.name: float(v.start) for v in md.modelVariables
            if v.name.startswith("pid.") or v.name in ("Ts", "delaySamples")}


def loop_gain(w: np.ndarray, g: dict[str, float], extra_delay: int = 0) -> np.ndarray:
    """Discrete loop C(z) P(z) of the crank at the nominal plant parameters, P(z) the exact zero-order-hold
    discretization of 1/(s (J s + B)), J = J_R N_R, B = B_R N_R (Eq. 30 without the clamp friction)."""
    J, B, ts = 3e-6 * 19, 7.4e-5 * 19, g["Ts"]
    a = B / J
    zi = np.exp(-1j * w * ts)
    plant = (1 - zi) / J * (ts * zi / (1 - zi) ** 2 / a - 1 / (1 - zi) / a ** 2 + 1 / (1 - np.exp(-a * ts) * zi) / a ** 2)
    pid = (g["pid.Kp"] + g["pid.Ki"] * ts * zi / (1 - zi)
           + g["pid.Kd"] * (1 - zi) / (g["pid.Tf"] + ts - g["pid.Tf"] * zi))
    return pid * plant * zi ** extra_delay


def peak_sensitivity_and_phase_margin(g: dict[str, float], delay: int) -> tuple[float, float]:
    w = np.logspace(0, math.log10(math.pi / g["Ts"]) - 1e-9, 40000)
    L_ = loop_gain(w, g, delay)
    i = np.nonzero(np.diff(np.sign(np.abs(L_) - 1.0)))[0][0]
    return float(np.max(1 / np.abs(1 + L_))), 180.0 + math.degrees(np.angle(L_[i]))


def test_ideal_fast_gains_have_robust_margins(controller_dir: str) -> None:
    """The `ideal-fast` set without delay (the paper's idealised controller): phase margin >= 45 deg and peak
    sensitivity <= 1.6 with the Gauss-Seidel coupling the gains were tuned for; still stable (Ms <= 2.5)
    with one extra step of delay (a Jacobi master)."""
    g = {"Ts": default_gains(controller_dir)["Ts"], **gain_set("ideal-fast")}
    for delay, ms_max in ((0, 1.6), (1, 2.5)):
        assert peak_sensitivity_and_phase_margin(g, delay)[0] <= ms_max
    assert peak_sensitivity_and_phase_margin(g, 0)[1] >= 45.0


def test_default_gains_have_the_margins_of_their_tuning(controller_dir: str) -> None:
    """The defaults (the `rated` set) with the default computation delay of one sample: phase margin >= 35 deg
    and Ms <= 2.5, and Ms <= 4 with one sample more (a Jacobi master): the constraints they were tuned
    under (docs/controller.md 5.3: 36.9 deg, Ms 2.06; 3.99)."""
    g = default_gains(controller_dir)
    delay = int(g["delaySamples"])
    assert delay == 1
    ms, pm = peak_sensitivity_and_phase_margin(g, delay)
    assert ms <= 2.5 and pm >= 35.0, (ms, pm)
    assert peak_sensitivity_and_phase_margin(g, delay + 1)[0] <= 4.0


# ---------------------------------------------------------------- sensors and timing

@pytest.mark.parametrize("mount, ratio", [(1, 19.0), (2, 1.0)])  # EncoderMount motorShaft, crank
def test_encoders_report_the_nearest_count(controller_dir: str, mount: int, ratio: float) -> None:
    """K_est is identified from the encoder readings: the nearest count of theta_R (resolution at the
    crank 2 pi / (counts ratio)) and of psi (2 pi / counts), checked against the oracle's Eqs. 22, 27."""
    counts_R, counts_psi = 512, 4096
    res_R, res_psi = 2 * math.pi / (counts_R * ratio), 2 * math.pi / counts_psi
    ctl = open_controller(controller_dir, mode=2, thetaSensor__counts=counts_R, thetaSensor__mount=mount,
                          psiSensor__counts=counts_psi)
    rng = np.random.default_rng(11)
    seen_R, seen_psi = set(), set()
    for th, psi in zip(rng.uniform(TH_MIN + 0.01, TH_MAX - 0.01, 200), rng.uniform(-0.1, 0.1, 200)):
        ctl.set(theta_R=th, psi=psi)
        ctl.step(TS)
        q_th, q_psi = res_R * round(th / res_R), res_psi * round(psi / res_psi)
        assert abs(q_th - th) <= 0.5 * res_R * (1 + 1e-9) and abs(q_psi - psi) <= 0.5 * res_psi * (1 + 1e-9)
        assert ctl.get("K_est") == pytest.approx(o.stiffness(o.length(q_th), q_psi), rel=1e-12)
        seen_R.add(q_th != th)
        seen_psi.add(q_psi != psi)
    assert seen_R == {True} and seen_psi == {True}  # the quantization actually acted
    ctl.close()


def test_coarse_encoder_changes_the_identified_stiffness_by_the_count_step(controller_dir: str) -> None:
    """Guard against a vacuous quantizer: between two readings that fall within one coarse count the
    identified stiffness does not change at all, while the ideal sensor sees the difference."""
    res = 2 * math.pi / 360  # 360 counts per crank revolution: 1 deg steps
    th = (135.0 + 0.1) * DEG
    values = {}
    for counts in (0, 360):
        ctl = open_controller(controller_dir, mode=2, thetaSensor__counts=counts, thetaSensor__mount=2)
        ks = []
        for x in (th, th + 0.3 * DEG):
            ctl.set(theta_R=x)
            ctl.step(TS)
            ks.append(ctl.get("K_est"))
        values[counts] = ks
        ctl.close()
    assert values[360][0] == values[360][1] == pytest.approx(o.stiffness(o.length(135 * DEG), 0.0), rel=1e-12)
    assert abs(values[0][0] - values[0][1]) > 5.0
    assert abs(round(th / res) * res - 135 * DEG) < 1e-12


@pytest.mark.parametrize("delay", [1, 3])
def test_computation_delay_shifts_the_torque_by_whole_samples(controller_dir: str, delay: int) -> None:
    """Open loop the controller's computation does not depend on what it outputs, so with a delay of d
    samples tau_R at sample k is the undelayed tau_R of sample k - d, and 0 for k < d; the monitoring
    outputs (e_theta, ...) are those of the computation at k, undelayed."""
    for mode in (1, 2):
        ref = run_scripted(controller_dir, TS, 0.3, mode=mode)
        late = run_scripted(controller_dir, TS, 0.3, mode=mode, delaySamples=delay)
        np.testing.assert_array_equal(late["tau_R"][delay:], ref["tau_R"][:-delay])
        assert np.all(late["tau_R"][:delay] == 0.0)
        np.testing.assert_array_equal(late["e_theta"], ref["e_theta"])
        assert np.ptp(ref["tau_R"]) > 0.01


def test_slew_rate_limits_the_set_point_and_nothing_else(controller_dir: str) -> None:
    """A 10 deg command step: the set point ramps by exactly slewRate Ts per sample until it reaches the
    command; with slewRate = 0 it jumps at once."""
    rate, th0, cmd = 2.0, 135 * DEG, 145 * DEG
    for slew in (0.0, rate):
        ctl = open_controller(controller_dir, mode=2, theta_R=th0, theta_R_cmd=th0, slewRate=slew)
        sets = []
        for k in range(120):
            ctl.set(theta_R_cmd=th0 if k < 10 else cmd)
            ctl.step(TS)
            sets.append(ctl.get("theta_R_set"))
        ctl.close()
        sets = np.array(sets)
        assert np.all(sets[:10] == th0)
        if slew == 0.0:
            assert np.all(sets[10:] == cmd)
        else:
            n_ramp = int(math.ceil((cmd - th0) / (rate * TS)))  # 88 samples
            np.testing.assert_allclose(np.diff(sets[9:10 + n_ramp - 1]), rate * TS, rtol=1e-9)
            assert np.all(sets[10 + n_ramp:] == cmd) and sets[10 + n_ramp - 2] < cmd
