"""No silent fallbacks (issue 23 item 3): a mode of our controller that reads a measurement nobody sets is an
error at `validate` and `run`, naming the instance, the mode, the missing input and what to connect; the needs
are declared once, per mode, in the FMU's model.toml (`needs` on the ControlMode items)."""
from __future__ import annotations

from pathlib import Path

import pytest

from scenario_files import scenario_text
from vsj_cosim.cli import main
from vsj_cosim.fmubuild import BuildError, builder, spec

# the measured signals of the closed loop of the rated scenarios, and the joint torque for stiffnessEst
LOOP = [("plant.psi", "ctl.psi"), ("plant.theta_R_meas", "ctl.theta_R"), ("ctl.tau_R", "plant.tau_R")]
TORQUE = ("plant.tau_J", "ctl.tau_J")


def text(mode: str | None, connections, extra: str = "") -> str:
    params = {"mode": mode} if mode else {}
    return scenario_text({"stop_time": 0.01, "step": 0.001},
                         {"ctl": ("VSJStiffnessController", params), "plant": ("VSJPlant", {"tau_M": 0.64})},
                         connections, name="needs") + extra


def cli(capsys, tmp_path: Path, body: str, command: str = "validate") -> tuple[int, str]:
    f = tmp_path / "s.toml"
    f.write_text(body)
    args = [command, str(f)] + (["--out", str(tmp_path / "out"), "--no-plot"] if command == "run" else [])
    code = main(args)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("command", ["validate", "run"])
def test_stiffness_estimate_without_the_joint_torque_is_an_error(capsys, tmp_path, command):
    code, err = cli(capsys, tmp_path, text("stiffnessEst", LOOP), command)
    assert code == 2, err
    for fragment in ("instances.ctl.parameters.mode", "instance 'ctl'", 'mode = "stiffnessEst"', "input 'tau_J'",
                     'add { from = "plant.tau_J", to = "ctl.tau_J" } to [[connections]]'):
        assert fragment in err, (fragment, err)
    assert not (tmp_path / "out").exists()  # nothing ran


def test_the_same_scenario_wired_passes_and_runs(capsys, tmp_path):
    assert cli(capsys, tmp_path, text("stiffnessEst", [*LOOP, TORQUE]))[0] == 0
    assert cli(capsys, tmp_path, text("stiffnessEst", [*LOOP, TORQUE]), "run")[0] == 0


@pytest.mark.parametrize("mode, connections, missing", [
    (None, LOOP[1:], "psi"),                   # the default mode (stiffness, Fig. 17) reads psi for Eq. 31
    ("stiffnessFF", LOOP[:1] + LOOP[2:], "theta_R"),
    ("crankAngle", LOOP[:1] + LOOP[2:], "theta_R"),
])
def test_every_mode_names_what_it_reads(capsys, tmp_path, mode, connections, missing):
    code, err = cli(capsys, tmp_path, text(mode, connections))
    assert code == 2 and f"input '{missing}'" in err, err
    if mode is None:
        assert 'mode = "stiffness" (the default)' in err, err


def test_crank_angle_mode_does_not_need_psi(capsys, tmp_path):
    assert cli(capsys, tmp_path, text("crankAngle", LOOP[1:]))[0] == 0


def test_a_swept_mode_is_checked_for_every_value(capsys, tmp_path):
    sweep = '[sweep]\nparameters = { "ctl.mode" = ["stiffnessFF", "stiffnessEst"] }\n'
    code, err = cli(capsys, tmp_path, text("stiffnessFF", LOOP, sweep))
    assert code == 2 and 'sweep.parameters."ctl.mode"' in err and "input 'tau_J'" in err, err


def test_an_input_table_column_provides_the_input(capsys, tmp_path):
    (tmp_path / "tau.csv").write_text("time,tau_J\n0,2.0\n0.01,2.1\n")
    body = text("stiffnessEst", LOOP).replace('fmu = "VSJStiffnessController"',
                                              'fmu = "VSJStiffnessController"\ninputs = "tau.csv"')
    assert cli(capsys, tmp_path, body)[0] == 0


def test_a_need_that_is_not_an_input_is_refused_at_build(tmp_path):
    src = (builder.model_folders(["VSJStiffnessController"])[0] / "model.toml").read_text()
    folder = tmp_path / "VSJStiffnessController"
    folder.mkdir()
    (folder / "model.toml").write_text(src.replace('needs = ["theta_R"]', 'needs = ["tau_R"]'))
    with pytest.raises(BuildError, match="item 'crankAngle': needs 'tau_R', which is not an input"):
        spec.load_model(folder, builder.common_dir())
