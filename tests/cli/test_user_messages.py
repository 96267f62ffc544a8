"""What a user reads: "did you mean" for scenario names, errors in overrides named as overrides, the header with
the effective values and one line per note, and --quiet."""
from __future__ import annotations

import io
import tomllib

import pytest

from vsj_cosim.cli import main
from vsj_cosim.resources import shipped_scenarios


def test_a_mistyped_scenario_name_gets_suggestions(capsys):
    assert main(["run", "paper_sin"]) == 2
    err = capsys.readouterr().err
    assert "paper_sin: no such scenario" in err and "did you mean paper_sine" in err and "Traceback" not in err
    assert main(["validate", "nothing_like_it"]) == 2
    assert "shipped scenarios: paper_open_loop" in capsys.readouterr().err
    assert main(["validate", "scenarios/paper_sine.tom"]) == 2  # a path: not found, and the closest names
    assert "did you mean paper_sine" in capsys.readouterr().err


@pytest.mark.parametrize("args, blamed, not_said", [
    (["--set", "plant.tau_L=abc"],
     "--set plant.tau_L=abc: instances.plant.parameters.tau_L: 'tau_L' is Real: expected a number", "paper_sine.toml"),
    (["--set", "plant.spring.E=1.0"],
     '--set plant.spring.E=1.0: instances.plant.parameters."spring.E": 1.0 Pa is below the minimum', "paper_sine.toml"),
    (["--stop-time", "0.0005"], "--stop-time 0.0005 (--set experiment.stop_time=0.0005): experiment.step:",
     "paper_sine.toml"),
    (["--set", "plant.nonsense=1"], "--set plant.nonsense=1:", "paper_sine.toml"),
])
def test_an_invalid_override_is_named_as_the_override(capsys, args, blamed, not_said):
    assert main(["validate", "paper_sine", *args]) == 2
    err = capsys.readouterr().err
    assert blamed in err, err
    assert not_said not in err, err  # the file is not at fault


def test_header_shows_effective_values_and_one_line_per_note(tmp_path, capsys):
    assert main(["run", "paper_sine", "--stop-time", "0.05", "--no-plot", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "time: 0 .. 0.05 s" in out and "(2 s)" not in out
    assert "overridden: experiment.stop_time = 0.05 (file: 2.0)" in out
    notes = [line for line in out.splitlines() if line.startswith("  NOTE: ")]
    in_file = tomllib.loads((shipped_scenarios() / "paper_sine.toml").read_text())["notes"]
    assert len(notes) == len(in_file) and all(len(line) <= 120 for line in notes)
    assert "docs/model.md" in out


def test_quiet_leaves_out_header_and_notes(tmp_path, capsys):
    assert main(["run", "paper_sine", "--stop-time", "0.05", "--no-plot", "--out", str(tmp_path / "o"), "-q"]) == 0
    out = capsys.readouterr().out
    assert "NOTE" not in out and "algorithm:" not in out and "engine:" not in out
    assert "stiffness tracking" in out and "wrote " in out  # the results remain


class _Terminal(io.StringIO):
    def isatty(self) -> bool:  # progress is drawn only on a terminal
        return True


def test_quiet_sweep_draws_no_progress(tmp_path, capsys, monkeypatch):
    import vsj_cosim.output.progress as progress

    common = ["run", "paper_open_loop", "--stop-time", "0.02", "--no-plot", "--jobs", "1"]
    loud = _Terminal()
    monkeypatch.setattr(progress.sys, "stderr", loud)
    assert main([*common, "--out", str(tmp_path / "loud")]) == 0
    assert "sweep paper_open_loop" in loud.getvalue()  # what -q leaves out
    quiet = _Terminal()
    monkeypatch.setattr(progress.sys, "stderr", quiet)
    assert main([*common, "--out", str(tmp_path / "quiet"), "-q"]) == 0
    captured = capsys.readouterr()
    assert quiet.getvalue() == "" and "metrics per combination" in captured.out


def test_quiet_prints_metrics_and_files_only(tmp_path, capsys):
    """Issue 25's probe: -q still printed the `run:` timing line."""
    assert main(["run", "paper_sine", "--stop-time", "0.05", "--no-plot", "-q", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "  run: " not in out and "engine:" not in out
    assert "stiffness tracking" in out and "wrote " in out


def test_a_metric_beyond_its_bound_says_fail(tmp_path, capsys):
    """Issue 25's probe: "this project's bound is < 1 %" was printed beside a failing 1.06 % without saying it
    fails. A metric's `bound` is checked: pass/FAIL in the table, `bound` and `pass` in metrics.json."""
    import json

    out = tmp_path / "o"
    assert main(["run", "paper_sine", "--no-plot", "-q", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())["metrics"][0]
    assert m["bound"] == {"mean": 0.01} and m["pass"] == {"mean": m["values"]["mean"] <= 0.01}
    assert ("pass (<= 1 %)" if m["pass"]["mean"] else "FAIL (> 1 %)") in text
    strict = tmp_path / "strict.toml"  # the same run held to a bound below what it achieves
    resolved = (out / "scenario.resolved.toml").read_text()
    strict.write_text(resolved.replace("[metrics.bound]\nmean = 0.01", f"[metrics.bound]\nmean = {m['values']['mean'] / 2!r}"))
    assert main(["run", str(strict), "--no-plot", "-q", "--out", str(tmp_path / "s")]) == 0
    assert "FAIL (> " in capsys.readouterr().out
    assert json.loads((tmp_path / "s" / "metrics.json").read_text())["metrics"][0]["pass"] == {"mean": False}


def test_the_model_settings_that_decide_the_figures_are_stated(tmp_path, capsys):
    """Issue 21: the drive's reading decided the tracking tenfold, silently. VSJPlant's model.toml names the
    settings every run states ([model].summary): in the header and in metrics.json, with the values run."""
    import json

    out = tmp_path / "o"
    assert main(["run", "rated_sine", "--stop-time", "0.05", "--no-plot", "--set",
                 "plant.adjMotor.ratingAt=gearboxOutput", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "plant: adjMotor.drive = electrical, adjMotor.ratingAt = gearboxOutput" in text
    settings = json.loads((out / "metrics.json").read_text())["model_settings"]["plant"]
    assert settings["adjMotor.ratingAt"] == "gearboxOutput" and settings["adjMotor.drive"] == "electrical"
    assert set(settings) == {"adjMotor.drive", "adjMotor.ratingAt", "clamp.springReaction", "clamp.lever"}


def test_list_shows_the_sub_folders_and_a_hint_that_works_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # not the checkout: a path like scenarios/x.toml would not be found here
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    names = [p.relative_to(shipped_scenarios()).with_suffix("").as_posix()
             for p in shipped_scenarios().rglob("*.toml")]
    assert any("/" in n for n in names)  # robustness/...: the case the list used to leave out
    rows = {line.split()[0] for line in out.splitlines() if line.strip()}
    assert set(names) <= rows, set(names) - rows
    hint = next(line for line in out.splitlines() if line.startswith("run one"))
    assert "scenarios/<scenario>.toml" not in hint and "vsj-cosim run <scenario>" in hint
    example = hint.split("e.g. vsj-cosim run ", 1)[1].split(";")[0]
    assert main(["validate", example]) == 0  # the hint's own example, from this folder
    sub = next(n for n in names if "/" in n)
    assert main(["validate", sub]) == 0, sub  # a sub-folder's scenario by the name the list shows
    capsys.readouterr()
    assert main(["validate", sub[:-1]]) == 2
    assert f"did you mean {sub}" in capsys.readouterr().err


def test_help_names_every_fmi_version_the_master_runs(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "FMI 1.0, 2.0 and 3.0" in out and "(FMI 2.0 FMUs" not in out
    assert "vsj-cosim run paper_sine" in out and "vsj-cosim info" in out


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_show_opens_the_report_where_a_display_exists(tmp_path, monkeypatch, capsys):
    import webbrowser
    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    monkeypatch.setenv("DISPLAY", ":0")
    args = ["run", "paper_sine", "--stop-time", "0.02", "-q", "--show", "--out", str(tmp_path / "a")]
    assert main(args) == 0
    assert opened == [(tmp_path / "a" / "report.html").resolve().as_uri()]
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capsys.readouterr()
    assert main([*args[:-1], str(tmp_path / "b")]) == 0
    assert len(opened) == 1  # no display: nothing opened, and the path said instead
    assert f"the page is {(tmp_path / 'b' / 'report.html').resolve()}" in capsys.readouterr().err
    assert main(["run", "paper_sine", "--show", "--no-plot"]) == 2
    assert "--show opens report.html, which --no-plot leaves out" in capsys.readouterr().err


def test_a_name_with_a_newline_is_escaped_on_one_line(capsys, tmp_path):
    """issue 25: a variable name holding a newline split the one-line error in two. Names are shown with
    repr-style escapes, in an override and in a scenario file alike."""
    assert main(["validate", "paper_sine", "--set", "plant.a\nb=1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown variable 'a\\nb'" in err and "--set plant.a\\nb=1" in err, err
    f = tmp_path / "nl.toml"
    f.write_text('[experiment]\nstop_time = 1\nstep = 0.1\n[instances.s]\nfmu = "VSJSignal"\n'
                 '[[connections]]\nfrom = "s.y"\nto = "s.a\\tb\\u2028c"\n')
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'a\\tb\\u2028c'" in err, err


def test_an_fmu_without_a_binary_for_this_platform_is_one_line_naming_it(capsys, tmp_path, signal_fmu):
    """issue 25: an FMU whose archive has no binary for this platform was a traceback of fmpy's
    ('Cannot find shared library') when instantiated; now validate and run refuse it, naming the file and the
    member that is missing."""
    import zipfile

    bare = tmp_path / "bare.fmu"
    with zipfile.ZipFile(signal_fmu) as zin, zipfile.ZipFile(bare, "w") as zout:
        for item in zin.namelist():
            if not item.startswith("binaries/"):
                zout.writestr(item, zin.read(item))
    for command in ("validate", "run"):
        assert main([command, str(bare), "--out", str(tmp_path / "out"), "--no-plot"][:2 if command == "validate"
                                                                                      else 5]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and err.count("\n") == 1, err
        assert "bare.fmu: no binary for this platform: the archive has no binaries/" in err and "VSJSignal" in err
    assert not (tmp_path / "out").exists()


def test_the_size_limit_blames_the_override_that_made_the_run_large(capsys):
    """issue 25: `--stop-time 100000` gave a memory-limit error on the file's experiment.step."""
    assert main(["validate", "paper_sine", "--stop-time", "100000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vsj-cosim: error: --stop-time 100000.0 (--set experiment.stop_time=100000.0): "
                          "the run needs about"), err
    assert "experiment.step" not in err and "paper_sine.toml" not in err, err
    assert main(["validate", "paper_sine"]) == 0  # the file alone is within the limits
    capsys.readouterr()


def test_a_foreign_fmu_without_a_default_step_is_told_to_use_step(capsys, tmp_path, signal_fmu):
    """issue 25: an FMU whose DefaultExperiment has no stepSize, run alone, was told to set experiment.step,
    a key of a scenario file it does not have."""
    import re
    import zipfile

    nostep = tmp_path / "nostep.fmu"
    with zipfile.ZipFile(signal_fmu) as zin, zipfile.ZipFile(nostep, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "modelDescription.xml":
                data = re.sub(rb' stepSize="[^"]*"', b"", data)
            zout.writestr(item, data)
    assert main(["validate", str(nostep)]) == 2
    err = capsys.readouterr().err
    assert "--step (experiment.step): the FMU's DefaultExperiment declares no stepSize: give it with --step" in err
    assert main(["validate", str(nostep), "--step", "0.01"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("value, said", [
    ("4.0", "theta_R_start must lie within the crank end stops"),  # 229 deg: within 75-235 deg, beyond 190 deg
    ("4.2", "4.2 rad is above the maximum 4.10152 rad of 'theta_R_start'"),  # beyond the declared half-turn
])
def test_run_refuses_a_crank_start_beyond_the_stops_as_validate_does(tmp_path, capsys, value, said):
    """Issue 25: before, theta_R_start = 4 rad passed the declared [0, 2 pi]; validate refused it (the FMU's
    initialization check) while run failed with a two-line `fmi2GetReal returned fmi2Error`. Now the range is the
    crank geometry's and run words an initialization refusal as validate does (exit 2, the folder untouched)."""
    args = ["paper_sine", "--set", f"plant.theta_R_start={value}"]
    assert main(["validate", *args]) == 2
    validate_err = capsys.readouterr().err
    out = tmp_path / "o"
    assert main(["run", *args, "--no-plot", "--out", str(out), "-q"]) == 2
    run_err = capsys.readouterr().err
    assert said in validate_err and said in run_err, (validate_err, run_err)
    assert validate_err.splitlines()[0] == run_err.splitlines()[0]
    assert "fmi2GetReal" not in run_err and "Traceback" not in run_err and not out.exists()
