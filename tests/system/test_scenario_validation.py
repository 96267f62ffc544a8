"""Every validation error: one clear message naming the file and key path, exit status 2, no traceback."""
from __future__ import annotations

from pathlib import Path

import pytest

from scenario_files import scenario_text
from vsj_cosim.cli import main

BASE = scenario_text({"stop_time": 0.01, "step": 0.001},
                     {"plant": ("VSJPlant", {"tau_M": 0.64}), "other": ("VSJPlant", {})}, name="v")


def run_cli(capsys, tmp_path: Path, text: str, *extra: str, command: str = "validate") -> tuple[int, str]:
    f = tmp_path / "s.toml"
    f.write_text(text)
    code = main([command, str(f), *extra])
    err = capsys.readouterr().err
    return code, err


CASES = [
    # (id, scenario text, expected fragments of the message)
    ("unknown top key", 'colour = "red"\n' + BASE, ["s.toml: colour: unknown key"]),
    ("unknown nested key", BASE.replace("step = 0.001", "step = 0.001\nstopp = 1"),
     ["experiment.stopp", "unknown key"]),
    ("unknown instance key", BASE.replace('fmu = "VSJPlant"\nparameters', 'fmu = "VSJPlant"\nparams = 1\nparameters', 1),
     ["instances.plant.params", "unknown key"]),
    ("wrong type", BASE.replace("stop_time = 0.01", 'stop_time = "0.01"'),
     ["experiment.stop_time", "expected a number", "string"]),
    ("wrong parameter type", BASE.replace("tau_M = 0.64", 'tau_M = "high"'),
     ["instances.plant.parameters.tau_M", "Real", "expected a number"]),
    ("enumeration parameter given a float", BASE.replace("tau_M = 0.64", "springLaw = 1.5"),
     ["instances.plant.parameters.springLaw", "Enumeration"]),
    ("enumeration parameter given an unknown item name", BASE.replace("tau_M = 0.64", 'springLaw = "cubic"'),
     ["instances.plant.parameters.springLaw", "'cubic' is not an item", '"nonlinear" (1)', '"linear" (2)']),
    ("missing FMU path", BASE.replace('[instances.other]\nfmu = "VSJPlant"', '[instances.other]\nfmu = "nowhere/X.fmu"'),
     ["instances.other.fmu", "missing FMU", "X.fmu", "does not exist"]),
    ("unknown FMU name", BASE.replace('[instances.other]\nfmu = "VSJPlant"', '[instances.other]\nfmu = "VSJPlantt"'),
     ["instances.other.fmu", "missing FMU", "VSJPlantt"]),
    ("unknown parameter", BASE.replace("tau_M = 0.64", "tau_MM = 0.64"),
     ["instances.plant.parameters.tau_MM", "unknown variable", "did you mean tau_M"]),
    # issue 25's probe: suggestions were case-sensitive (plant.k got no "did you mean K")
    ("a name in the wrong case", BASE.replace("tau_M = 0.64", "tau_M = 0.64, k = 1.0"),
     ["instances.plant.parameters.k", "unknown variable", "did you mean K"]),
    ("unknown recorded variable", 'record = ["plant.Kx"]\n' + BASE, ["record[0]", "unknown variable 'Kx'"]),
    ("unknown connection end", BASE + '[[connections]]\nfrom = "plant.tau_J"\nto = "ghost.tau_L"\n',
     ["connections[0].to", "unknown instance 'ghost'"]),
    ("below min", BASE.replace("tau_M = 0.64", '"spring.E" = 1.0'),
     ['instances.plant.parameters."spring.E"', "below the minimum", "1e+09 Pa"]),
    ("above max", BASE.replace("tau_M = 0.64", '"clamp.f" = 1.5'),
     ['"clamp.f"', "above the maximum"]),
    ("output given a value", BASE.replace("tau_M = 0.64", "K = 1000.0"),
     ["instances.plant.parameters.K", "output", "only parameters and inputs"]),
    ("zero step", BASE.replace("step = 0.001", "step = 0.0"), ["experiment.step", "must be positive"]),
    ("negative step", BASE.replace("step = 0.001", "step = -0.001"), ["experiment.step", "must be positive"]),
    ("inconsistent step", BASE.replace("step = 0.001", "step = 0.003"),
     ["experiment.step", "inconsistent step", "not a whole number"]),
    ("step longer than run", BASE.replace("step = 0.001", "step = 0.02"), ["experiment.step", "longer than the run"]),
    ("stop before start", BASE.replace("stop_time = 0.01", "stop_time = 0.01\nstart_time = 0.5"),
     ["experiment.stop_time", "must be after start_time"]),
    ("bad connection type", BASE + '[[connections]]\nfrom = "plant.crank_stuck"\nto = "other.tau_L"\n',
     ["connections[0]", "plant.crank_stuck -> other.tau_L", "type mismatch", "Boolean", "Real"]),
    ("bad connection unit", BASE + '[[connections]]\nfrom = "plant.K"\nto = "other.tau_L"\n',
     ["connections[0]", "plant.K -> other.tau_L", "unit mismatch", "N.m/rad", "'N.m'"]),
    ("connection from an input", BASE + '[[connections]]\nfrom = "plant.tau_L"\nto = "other.tau_L"\n',
     ["plant.tau_L -> other.tau_L", "not an output"]),
    ("connection into an output", BASE + '[[connections]]\nfrom = "plant.tau_J"\nto = "other.K"\n',
     ["plant.tau_J -> other.K", "not an input"]),
    ("input driven twice", BASE + '[[connections]]\nfrom = "plant.tau_J"\nto = "other.tau_L"\n'
     '[[connections]]\nfrom = "plant.tau_spring"\nto = "other.tau_L"\n', ["connections[1]", "already driven"]),
    ("unknown algorithm", BASE.replace("step = 0.001", 'step = 0.001\nalgorithm = "newton"'),
     ["experiment.algorithm", "newton"]),
    ("bad order", BASE.replace("step = 0.001", 'step = 0.001\norder = ["plant"]'), ["experiment.order", "every instance"]),
    ("reuse_instances not a boolean", BASE.replace("step = 0.001", "step = 0.001\nreuse_instances = 0"),
     ["experiment.reuse_instances", "expected true or false", "number 0"]),
    ("a number key given a boolean", BASE.replace("stop_time = 0.01", "stop_time = true"),
     ["experiment.stop_time", "expected a number", "boolean true"]),
    ("not TOML", "name = = 1\n", ["not valid TOML"]),
    ("missing experiment", '[instances.plant]\nfmu = "VSJPlant"\n', ["experiment", "required key is missing"]),
    ("metric on unknown signal", BASE + '[[metrics]]\nkind = "final_value"\nsignal = "plant.nope"\n',
     ["metrics[0].signal", "unknown variable 'nope'"]),
    ("bound on a quantity the kind lacks", BASE + '[[metrics]]\nkind = "final_value"\nsignal = "plant.K"\n'
                                              'bound = { mean = 0.01 }\n',
     ["metrics[0].bound.mean", "a final_value metric has no quantity 'mean'"]),
    ("bound not a number", BASE + '[[metrics]]\nkind = "final_value"\nsignal = "plant.K"\nbound = { value = "x" }\n',
     ["metrics[0].bound.value", "expected a finite number"]),
    ("sweep value outside range", BASE + '[sweep.parameters]\n"plant.clamp.f" = [0.1, 2.0]\n',
     ['sweep.parameters."plant.clamp.f"[1]', "above the maximum"]),
]


@pytest.mark.parametrize("text, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_validation_error(capsys, tmp_path, text, fragments):
    code, err = run_cli(capsys, tmp_path, text)
    assert code == 2, err
    assert "Traceback" not in err
    assert err.count("\n") == 1, f"expected one message line, got: {err!r}"
    assert str(tmp_path / "s.toml") in err
    for frag in fragments:
        assert frag in err, f"{frag!r} not in {err!r}"


def test_run_gives_the_same_validation_errors(capsys, tmp_path):
    code, err = run_cli(capsys, tmp_path, BASE.replace("step = 0.001", "step = 0.0"), command="run")
    assert code == 2 and "experiment.step" in err and "Traceback" not in err
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("override, fragments", [
    ("ghost.x=1", ["--set ghost.x", "unknown instance 'ghost'"]),
    ("plant.tau_L=abc", ["instances.plant.parameters.tau_L", "expected a number", "'abc'"]),
    ('plant."spring.d_T"=1', ["above the maximum"]),
    ("noequals", ["--set noequals", "expected inst.var=value"]),
])
def test_override_errors(capsys, tmp_path, override, fragments):
    code, err = run_cli(capsys, tmp_path, BASE, "--set", override.replace('"', ""))
    assert code == 2 and "Traceback" not in err
    for frag in fragments:
        assert frag in err, err


def test_stop_time_and_step_options_are_validated(capsys, tmp_path):
    code, err = run_cli(capsys, tmp_path, BASE, "--step", "0.0007")
    assert code == 2 and "inconsistent step" in err
    code, err = run_cli(capsys, tmp_path, BASE, "--stop-time", "-1")
    assert code == 2 and "stop_time" in err


def test_sampled_controller_step_must_divide_its_period(capsys, tmp_path):
    text = BASE + '[instances.ctl]\nfmu = "VSJStiffnessController"\nparameters = { Ts = 0.001 }\n'
    code, err = run_cli(capsys, tmp_path, text.replace("step = 0.001", "step = 0.002"))
    assert code == 2 and "ctl.Ts" in err and "whole multiple" in err


def test_valid_scenario_passes(capsys, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(BASE)
    assert main(["validate", str(f)]) == 0
    assert "valid" in capsys.readouterr().out


def test_enumeration_items_are_accepted_by_name_as_well_as_by_value(tmp_path):
    """`springLaw = "linear"` and `springLaw = 2` are the same parameter value, in a file and in --set."""
    from vsj_cosim.system.scenario import load_scenario

    by_name, by_value = tmp_path / "name.toml", tmp_path / "value.toml"
    by_name.write_text(BASE.replace("tau_M = 0.64", 'tau_M = 0.64, springLaw = "linear"'))
    by_value.write_text(BASE.replace("tau_M = 0.64", "tau_M = 0.64, springLaw = 2"))
    assert load_scenario(by_name).system.instances["plant"].parameters["springLaw"] == 2
    assert load_scenario(by_value).system.instances["plant"].parameters["springLaw"] == 2
    overridden = load_scenario(by_value, ["plant.springLaw=nonlinear"])
    assert overridden.system.instances["plant"].parameters["springLaw"] == 1

