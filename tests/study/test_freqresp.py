"""`vsj-cosim freqresp`: on a third-party FMU (pythonfmu Lag) the gain and phase are its exact discrete
transfer function's, the distortion nil and the bandwidth its -3 dB frequency; on the joint (rated_sine,
K / K_ref) the low-frequency gain is 1 within 2 %, the bandwidth falls with the amplitude, and a point
agrees with a plain run of the same sine within 3 %."""
from __future__ import annotations

import cmath
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from vsj_cosim.cli.app import main
from vsj_cosim.cli.commands.common import load
from vsj_cosim.master.run import run_scenario
from vsj_cosim.study.freqresp import bandwidth, first_harmonic

H, TAU = 0.002, 0.05


def lag_scenario(path: Path, lag_fmu: Path) -> Path:
    path.write_text(f"""
name = "lag_bode"
record = ["lag.y"]
[experiment]
stop_time = 1.0
step = {H!r}
[instances.lag]
fmu = "{lag_fmu}"
parameters = {{ u = 0.0, tau = {TAU!r} }}
""")
    return path


def lag_response(f: float) -> complex:
    """The lag's exact discretization y_{k+1} = a y_k + (1 - a) u_k (pythonfmu_models.LAG), recorded at row k+1
    for the input set at t_k: H(z) = (1 - a) z^-1 / (1 - a z^-1) at z = exp(j 2 pi f h)."""
    a = math.exp(-H / TAU)
    z = cmath.exp(2j * math.pi * f * H)
    return (1 - a) / (z - a)


def points(out: Path) -> tuple[dict, list[dict]]:
    data = json.loads((out / "freqresp.json").read_text())
    return data, data["points"]


def test_freqresp_of_a_pythonfmu_lag_is_its_transfer_function(lag_fmu, tmp_path, capsys):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    out = tmp_path / "out"
    code = main(["freqresp", str(sc), "--input", "lag.u", "--output", "lag.y", "--offset", "0.5", "--amplitudes",
                 "0.2,1", "--frequencies", "0.5:50:9:log", "--periods", "4", "--jobs", "2", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    data, pts = points(out)
    assert len(pts) == 18 and not any(p["error"] for p in pts)
    for p in pts:
        exact = lag_response(p["frequency"])
        # What is left of the start transient after --settle 0.5 s (at least) is exp(-0.5 / 0.05) = 4.5e-5 of the
        # offset step: 1e-3 relative on the gain and 0.1 deg on the phase bound it with room.
        assert p["gain"] == pytest.approx(abs(exact), rel=1e-3), p
        assert p["phase_deg"] == pytest.approx(math.degrees(cmath.phase(exact)), abs=0.1), p
        assert p["thd"] < 1e-3 and p["mean"] == pytest.approx(0.5 * abs(lag_response(0.0 + 1e-12)), abs=1e-3)
    # A linear system: the same gain at both amplitudes (to the tolerance above).
    by = {(p["amplitude"], p["frequency"]): p["gain"] for p in pts}
    for (a, f), g in by.items():
        assert g == pytest.approx(by[(1.0, f)], rel=2e-3)
    # Bandwidth: where |H(f)| = |H(0.5 Hz)| / sqrt(2), solved exactly; the tool interpolates dB linearly in log f
    # between points a factor 1.78 apart, around the corner where the curve bends: within 5 %.
    g0 = abs(lag_response(0.5))
    exact_bw = brentq(lambda f: abs(lag_response(f)) - g0 / math.sqrt(2), 0.5, 50)
    for a in ("0.2", "1"):
        assert data["bandwidth_hz"][a] == pytest.approx(exact_bw, rel=0.05)
    assert (out / "bode.png").stat().st_size > 1000
    header = (out / "freqresp.csv").read_text().splitlines()[0]
    assert header.startswith("amplitude,frequency,output,gain,gain_db,phase_deg,thd")


def test_first_harmonic_and_bandwidth_on_known_signals():
    """A sampled 3 sin(wt + 0.4) + 0.3 sin(2wt) + 1 over a window that is not whole periods: the fit with the
    harmonics recovers each to rounding (1e-9); thd = 0.1. bandwidth: a gain falling 1 -> 0.5 between 1 and 10 Hz
    in dB linear in log f crosses -3.01 dB at 10^(3.0103 / 6.0206) Hz."""
    t = np.arange(0, 1.2345, 1e-3)
    w = 2 * math.pi * 3.0
    c, y1, thd = first_harmonic(t, 3 * np.sin(w * t + 0.4) + 0.3 * np.sin(2 * w * t) + 1.0, 3.0, 5)
    assert c == pytest.approx(1.0, abs=1e-9) and abs(y1) == pytest.approx(3.0, rel=1e-9)
    assert cmath.phase(y1) == pytest.approx(0.4, abs=1e-9) and thd == pytest.approx(0.1, rel=1e-9)
    assert bandwidth([1.0, 10.0], [1.0, 0.5]) == pytest.approx(10 ** (3.0103 / 6.0206), rel=1e-4)
    assert bandwidth([1.0, 10.0], [1.0, 0.9]) is None


@pytest.fixture(scope="module")
def joint_bode(tmp_path_factory) -> tuple[dict, list[dict]]:
    out = tmp_path_factory.mktemp("bode") / "out"
    code = main(["freqresp", "rated_sine", "--input", "controller.K_ref", "--output", "plant.K", "--offset", "2000",
                 "--amplitudes", "100,1000", "--frequencies", "0.5:8:5:log", "--periods", "4", "--jobs", "2",
                 "--out", str(out)])
    assert code == 0
    return points(out)


def test_joint_stiffness_tracking_has_unit_low_frequency_gain_and_a_bandwidth_falling_with_amplitude(joint_bode):
    data, pts = joint_bode
    assert not any(p["error"] for p in pts)
    for a in (100.0, 1000.0):
        low = min((p for p in pts if p["amplitude"] == a), key=lambda p: p["frequency"])
        assert low["gain"] == pytest.approx(1.0, abs=0.02), low  # the criterion: within 2 %
    bw = data["bandwidth_hz"]
    # A = 100 stays within the drive's speed limit up to 8 Hz (no -3 dB point: None); A = 1000 needs the crank
    # to move 10 times as fast and does not: its bandwidth is below 8 Hz.
    assert bw["1000"] is not None and (bw["100"] is None or bw["100"] > bw["1000"]), bw


def test_a_joint_point_agrees_with_a_plain_run_of_the_same_sine(joint_bode):
    """The 2 Hz, A = 1000 point against rated_sine itself with kref = 2000 + 1000 sin(2 pi 2 t), run as long,
    its first harmonic taken independently (a DFT over the same whole periods: 500 samples a period at 1 ms)."""
    data, pts = joint_bode
    p = next(p for p in pts if p["amplitude"] == 1000.0 and abs(p["frequency"] - 2.0) < 1e-9)
    sc = load("rated_sine", ["kref.amplitude=1000.0", f"kref.frequency={p['frequency']!r}",
                             f"experiment.stop_time={p['stop_time']!r}"], quiet=True)
    sc = sc.with_experiment(record=["plant.K"])
    res = run_scenario(sc, log=lambda _m: None)
    n = int(round(4 / (2.0 * sc.experiment.step)))                      # the last 4 periods
    t, k = res.time[-n:], res.values["plant.K"][-n:]
    a = 2.0 / n * float(np.sum(k * np.sin(2 * math.pi * 2.0 * t)))
    b = 2.0 / n * float(np.sum(k * np.cos(2 * math.pi * 2.0 * t)))
    plain_gain = math.hypot(a, b) / 1000.0
    assert p["gain"] == pytest.approx(plain_gain, rel=0.03)  # the criterion
    assert p["phase_deg"] == pytest.approx(math.degrees(math.atan2(b, a)), abs=3.0)


def test_bad_options_exit_2_with_one_line(lag_fmu, tmp_path, capsys):
    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    base = ["freqresp", str(sc), "--offset", "0", "--out", str(tmp_path / "o")]
    for extra, message in [
        (["--input", "lag.y", "--output", "lag.y", "--amplitudes", "1", "--frequencies", "1:2:3"],
         "only Real inputs can be driven"),
        (["--input", "lag.u", "--output", "lag.nope", "--amplitudes", "1", "--frequencies", "1:2:3"],
         "'lag.nope': no such variable"),
        (["--input", "lag.u", "--output", "lag.y", "--amplitudes", "1,-1", "--frequencies", "1:2:3"],
         "distinct positive amplitudes"),
        (["--input", "lag.u", "--output", "lag.y", "--amplitudes", "1", "--frequencies", "1:300:3"],
         "Nyquist frequency 250 Hz"),
        (["--input", "lag.u", "--output", "lag.y", "--amplitudes", "1", "--frequencies", "2:1"],
         "expected LO:HI:N"),
    ]:
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, (extra, err)


def test_both_commands_have_help(capsys):
    for cmd in ("fit", "freqresp"):
        with pytest.raises(SystemExit) as info:
            main([cmd, "--help"])
        assert info.value.code == 0
        assert f"usage: vsj-cosim {cmd}" in capsys.readouterr().out


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_both_commands_on_a_dask_cluster_equal_the_local_pool(lag_fmu, tmp_path):
    """Every evaluation depends only on its point: the Dask workers give the same numbers bit for bit."""
    distributed = pytest.importorskip("distributed")
    from test_fit import lag_recording, lag_scenario as fit_lag_scenario  # noqa: PLC0415 - the fit test's lag

    sc = lag_scenario(tmp_path / "lag.toml", lag_fmu)
    bode = ["freqresp", str(sc), "--input", "lag.u", "--output", "lag.y", "--offset", "0", "--amplitudes", "1",
            "--frequencies", "1:20:3:log", "--periods", "2"]
    fit_sc = fit_lag_scenario(tmp_path / "fit.toml", lag_fmu)
    fit = ["fit", str(fit_sc), "--data", str(lag_recording(tmp_path / "rec.csv")), "--estimate",
           "lag.tau=0.01:10:log", "--drive", "lag.u", "--match", "lag.y=y_meas", "--noise", "y_meas=0.01"]
    assert main([*bode, "--jobs", "2", "--out", str(tmp_path / "bl")]) == 0
    assert main([*fit, "--jobs", "2", "--out", str(tmp_path / "fl")]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        assert main([*bode, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "bd")]) == 0
        assert main([*fit, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "fd")]) == 0
    local, remote = points(tmp_path / "bl")[1], points(tmp_path / "bd")[1]
    assert [(p["gain"], p["phase_deg"]) for p in local] == [(p["gain"], p["phase_deg"]) for p in remote]
    fl, fd = (json.loads((tmp_path / k / "fit.json").read_text()) for k in ("fl", "fd"))
    assert fl["estimates"] == fd["estimates"] and fl["evaluations"] == fd["evaluations"]
