"""Issue 14, defect 2 and the checks of item 10: every bad input exits 2 with one line naming the file and the
key, never a traceback; validate runs the FMUs' cross-parameter checks and the metric and experiment checks;
a scenario too large for the machine is refused before it runs unless --allow-large."""
from __future__ import annotations

from pathlib import Path

import pytest

from scenario_files import scenario_text
from vsj_cosim.cli import main

BASE = scenario_text({"stop_time": 0.01, "step": 0.001}, {"plant": ("VSJPlant", {"tau_M": 0.64})}, name="v")
BIG = "1" + "0" * 400
DEEP_ARRAY = "[" * 100_000 + "]" * 100_000
DEEP_TABLE = "{a = " * 100_000 + "}" * 100_000


def sub(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


def cli(capsys, tmp_path: Path, text: str, *extra: str, command: str = "validate") -> tuple[int, str, str]:
    f = tmp_path / "s.toml"
    f.write_text(text)
    code = main([command, str(f), *extra])
    out, err = capsys.readouterr()
    return code, out, err


CASES = [
    ("400-digit start_time", sub("step = 0.001", f"step = 0.001\nstart_time = {BIG}"),
     (), ["experiment.start_time", "too large"]),
    ("400-digit Real parameter", sub("tau_M = 0.64", f"tau_M = {BIG}"), (), ["parameters.tau_M", "too large"]),
    ("400-digit Enumeration parameter", sub("tau_M = 0.64", f"springLaw = {BIG}"), (),
     ["parameters.springLaw", "outside its range"]),
    ("400-digit --set", BASE, ("--set", f"plant.tau_M={BIG}"), ["tau_M", "too large"]),
    ("400-digit record_interval", sub("step = 0.001", f"step = 0.001\nrecord_interval = {BIG}"), (),
     ["experiment.record_interval"]),
    ("400-digit metric option", BASE + f'[[metrics]]\nkind = "value_at"\nsignal = "plant.K"\ntime = {BIG}\n', (),
     ["metrics[0].time", "too large"]),
    ("400-digit subtract_ramp", BASE + f'[[plots]]\ntitle = "x"\nseries = ["plant.K"]\nsubtract_ramp = {BIG}\n', (),
     ["plots[0].subtract_ramp", "too large"]),
    ("NUL in the FMU path", sub('fmu = "VSJPlant"', 'fmu = "a\\u0000b.fmu"'), (), ["instances.plant.fmu", "NUL"]),
    ("NUL in the inputs path", sub('fmu = "VSJPlant"', 'fmu = "VSJPlant"\ninputs = "a\\u0000b.csv"'), (),
     ["instances.plant.inputs", "NUL"]),
    ("an FMU path too long for the file system", sub('fmu = "VSJPlant"', f'fmu = "{"a" * 3000}.fmu"'), (),
     ["instances.plant.fmu", "too long"]),
    ("metric kind an array", BASE + '[[metrics]]\nkind = [1]\nsignal = "plant.K"\n', (), ["metrics[0].kind", "array"]),
    ("metric kind a table", BASE + '[[metrics]]\nkind = { a = 1 }\nsignal = "plant.K"\n', (),
     ["metrics[0].kind", "table"]),
    ("logging an array of arrays", sub('fmu = "VSJPlant"', 'fmu = "VSJPlant"\nlogging = [[1]]'), (),
     ["instances.plant.logging[0]"]),
    ("plot labels not strings", BASE + '[[plots]]\ntitle = "x"\nseries = ["plant.K"]\nlabels = [[1]]\n', (),
     ["plots[0].labels"]),
    ("arrays nested 1e5 deep", BASE + f"x = {DEEP_ARRAY}\n", (), ["nested too deeply"]),
    ("tables nested 1e5 deep", BASE + f"x = {DEEP_TABLE}\n", (), ["nested too deeply"]),
    ("--set onto an experiment that is a number", sub("[experiment]\n", "experiment = 1\n[x]\n"),
     ("--set", "experiment.step=0.001"), ["experiment", "expected a table"]),
    ("--set onto an instance that is a number", sub("[instances.plant]\n", "[instances]\nplant = 3\n[x]\n"),
     ("--set", "plant.tau_M=1"), ["instances.plant", "expected a table"]),
    ("--set onto parameters that are a number", sub("parameters = { tau_M = 0.64 }", "parameters = 3"),
     ("--set", "plant.tau_M=1"), ["instances.plant.parameters", "expected a table"]),
    ("a run of too many steps to count", sub("step = 0.001", "step = 1e-300\nstart_time = -1e308")
     .replace("stop_time = 0.01", "stop_time = 1e308"), (), ["experiment.step", "too many steps"]),
    ("step 1e-12 over 1000 s (71 PiB)", sub("step = 0.001", "step = 1e-12").replace("stop_time = 0.01",
                                                                                   "stop_time = 1000.0"),
     (), ["experiment.step", "PiB of memory", "--allow-large"]),
    ("tolerance 0", sub("step = 0.001", "step = 0.001\ntolerance = 0.0"), (), ["experiment.tolerance", "positive"]),
    ("tolerance negative", sub("step = 0.001", "step = 0.001\ntolerance = -1e-6"), (), ["experiment.tolerance"]),
    ("value_at outside the run", BASE + '[[metrics]]\nkind = "value_at"\nsignal = "plant.K"\ntime = 5.0\n', (),
     ["metrics[0].time", "outside the run"]),
    ("rise_low > rise_high", BASE + '[[metrics]]\nkind = "step"\nsignal = "plant.K"\nreference = "plant.K"\n'
     "rise_low = 0.9\nrise_high = 0.1\n", (), ["metrics[0].rise_low", "rise_low < rise_high"]),
    ("crank range (the plant's cross-parameter check)", sub("tau_M = 0.64", "theta_R_start = 4.0"), (),
     ["instances.plant.parameters", "crank end stops"]),
    ("bandwidth * Ts (the signal's cross-parameter check)",
     BASE + '[instances.sig]\nfmu = "VSJSignal"\nparameters = { mode = "random", bandwidth = 100.0, Ts = 0.001 }\n',
     (), ["instances.sig.parameters", "bandwidth * Ts"]),
]


@pytest.mark.parametrize("text, extra, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, text, extra, fragments):
    code, _out, err = cli(capsys, tmp_path, text, *extra)
    assert code == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith("vsj-cosim: error: ")
    assert str(tmp_path / "s.toml") in err or "--set" in err, err
    for frag in fragments:
        assert frag in err, f"{frag!r} not in {err!r}"


def test_allow_large_lifts_the_size_limit(capsys, tmp_path):
    text = sub("step = 0.001", "step = 1e-12").replace("stop_time = 0.01", "stop_time = 1000.0")
    code, out, err = cli(capsys, tmp_path, text, "--allow-large")
    assert code == 0, err
    assert "PiB of memory per run" in out and "valid" in out
    code, _out, err = cli(capsys, tmp_path, text, command="run")  # run refuses it before anything runs
    assert code == 2 and "--allow-large" in err and not (tmp_path / "results").exists()


def test_a_sweep_with_too_many_combinations_is_refused_before_it_runs(capsys, tmp_path):
    values = "[" + ", ".join(str(0.001 * i) for i in range(150)) + "]"  # 150^2 = 22500 combinations
    params = f'"plant.tau_M" = {values}\n"plant.tau_L" = {values}'
    code, _out, err = cli(capsys, tmp_path, BASE + "[sweep.parameters]\n" + params + "\n", command="run")
    assert code == 2, err
    assert "sweep" in err and "--allow-large" in err and "Traceback" not in err


def test_the_probe_leaves_a_valid_scenario_valid(capsys, tmp_path):
    code, out, err = cli(capsys, tmp_path, BASE)
    assert code == 0 and "valid" in out and not err


def test_a_binary_or_unnameable_input_table_exits_2(capsys, tmp_path):
    """Input-table errors name the table's file (and the instance), as every other input-table error does."""
    (tmp_path / "in.csv").write_bytes(bytes(range(256)) * 4)
    for name, fragments in (("in.csv", ["in.csv", "UTF-8", "plant"]), ("a" * 3000, ["too long", "plant"])):
        code, _out, err = cli(capsys, tmp_path, sub('fmu = "VSJPlant"', f'fmu = "VSJPlant"\ninputs = "{name}"'))
        assert code == 2 and "Traceback" not in err and err.count("\n") == 1, err
        for frag in fragments:
            assert frag in err, err
