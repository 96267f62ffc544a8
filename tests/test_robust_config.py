"""The shipped robust stiffness-controller configuration (issue 23 item 2, docs/controller.md 7.6): one
configuration in rated_sine_best, rated_random_best and their _uncertain versions, written by
bench/robust_best.py; the files validate and run, and its mode's physics bounds hold."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
sys.path.insert(0, str(ROOT / "bench"))

import robust_best  # noqa: E402
import robust_figures  # noqa: E402
import robust_rerank  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.study.metrics import tracking  # noqa: E402
from vsj_cosim.study.montecarlo import draw_samples  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

ROBUST = ("rated_sine_best", "rated_random_best", "rated_sine_best_uncertain", "rated_random_best_uncertain")
MISMATCH = ["controller.spring.E=210.12e9", "controller.spring.d_T=3.03e-3"]  # +2 % E, +1 % d_T: K_model 6.1 % high


def controller(name: str) -> dict:
    return tomllib.loads((SCEN / f"{name}.toml").read_text())["instances"]["controller"]["parameters"]


def mean_error(name: str, sets: list[str] = ()) -> float:
    r = run_scenario(load_scenario(SCEN / f"{name}.toml", list(sets)), log=lambda _m: None)
    assert r.complete
    return tracking(r.time, r.values["plant.K"], r.values["kref.y"], r.time[0])["mean"]


def test_the_shipped_files_are_what_the_generator_writes() -> None:
    """Nobody edited one of the four by hand (the configuration would drift between them)."""
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "robust_best.py"), "--check"], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr


def test_one_configuration_in_every_robust_file() -> None:
    """Mode, gains and estimator settings: the same values in all four files, and the ones the generator holds;
    the rest of each controller (sensors, delay, slew limit, start values) is its source rated_*'s."""
    for name in ROBUST:
        ctl = controller(name)
        assert {k: ctl[k] for k in robust_best.CONTROLLER} == robust_best.CONTROLLER, name
        source = controller(name.replace("_best", ""))
        assert {k: v for k, v in ctl.items() if k not in robust_best.CONTROLLER} == \
            {k: v for k, v in source.items() if k not in robust_best.CONTROLLER}, name
    assert controller("rated_sine_best")["mode"] == "stiffnessEst"


@pytest.mark.parametrize("name", ROBUST)
def test_the_files_validate_with_the_torque_sensor_wired(name: str) -> None:
    """stiffnessEst needs tau_J (system/needs.py refuses it unwired): the files wire the sensor model's reading."""
    sc = load_scenario(SCEN / f"{name}.toml")
    assert ("plant.tau_J_meas", "controller.tau_J") in {(c.src, c.dst) for c in sc.system.connections}


@pytest.mark.parametrize("name", ["rated_sine_best", "rated_random_best"])
def test_a_wrong_stiffness_model_is_corrected(name: str) -> None:
    """The controller's model 6.1 % stiff (E +2 %, d_T +1 %: K ~ E d_T^4). Without an estimate the feed-forward
    inverts the wrong model and the error is about that 6.1 % (5.8 % measured for stiffnessFF, issue 23); the
    estimate's line through the edge events converges within the first ~0.2 s of the 2 s run (docs/controller.md
    7.2), so at most a tenth of the run carries the full model error: the mean stays below 0.1 x 6.1 % plus the
    nominal error of the same configuration, and far inside the paper's < 5 %."""
    nominal = mean_error(name)
    off = mean_error(name, MISMATCH)
    assert off < 0.1 * 0.061 + nominal < 0.05, (off, nominal)


def test_the_uncertain_file_samples_the_sensor() -> None:
    """rated_sine_best_uncertain is rated_sine_uncertain's section plus the torque sensor's offset and noise (the
    mode reads tau_J), and every sample runs."""
    sc = load_scenario(SCEN / "rated_sine_best_uncertain.toml")
    source = load_scenario(SCEN / "rated_sine_uncertain.toml")
    assert set(sc.study.uncertainty) == set(source.study.uncertainty) | {"plant.tauSensor.offset", "plant.tauSensor.noise"}
    samples = draw_samples(sc, 2, 3)
    for s in samples:
        assert s.scenario is not None
        assert run_scenario(s.scenario.with_experiment(stop_time=0.2), log=lambda _m: None).complete


def test_the_shipped_point_is_the_recorded_tunings_pick() -> None:
    """The shipped gains and estimator settings are, digit for digit, the candidate that robust_best.pick takes
    from the re-ranking (bench/data/robust_rerank.json) of the recorded robust tuning's best candidates
    (bench/data/robust_tune_history.json), a candidate of that history; and its recorded figures are the files'
    own: the nominal case, re-run now, gives the history's two single-run means and the re-ranking's two medians
    over the clamp-friction jitter (the runs are deterministic; the tuning ran the same files)."""
    import json
    history = json.loads((ROOT / "bench" / "data" / "robust_tune_history.json").read_text())
    row = robust_best.pick(json.loads(robust_best.RERANK.read_text()))
    (tuned,) = [r for r in history["history"] if r["eval"] == row["eval"]]
    assert tuned["params"] == row["params"]
    picked = {k.removeprefix("controller."): v for k, v in row["params"].items()}
    assert {k: robust_best.CONTROLLER[k] for k in picked} == picked
    assert robust_best.CONTROLLER["est.backlash"] is (row["stage"] in robust_rerank.BACKLASH_STAGES)
    recorded = tuned["cases"]["nominal"]["terms"]
    for ref in ("sine", "random"):
        (value,) = [v for label, v in recorded.items() if f"rated_{ref}_best:" in label]
        assert mean_error(f"rated_{ref}_best") == pytest.approx(value, rel=1e-9)
        jittered = [mean_error(f"rated_{ref}_best", list(robust_figures.jittered(k)))
                    for k in range(1, json.loads(robust_best.RERANK.read_text())["jitter"] + 1)]
        assert float(np.median([value, *jittered])) == pytest.approx(row["medians"]["nominal"][ref], rel=1e-9)
