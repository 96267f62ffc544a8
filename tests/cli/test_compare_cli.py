"""`vsj-cosim compare` as a user meets it: a sweep needs --combination K; a disagreement beyond --rtol exits 1
naming the first variable and time, and the likely cause when it is a known one."""
from __future__ import annotations

import pytest

from conftest import ROOT
from vsj_cosim.cli import main


def test_compare_refuses_a_sweep_without_a_combination(tmp_path, capsys):
    assert main(["compare", "paper_open_loop", "--tool", "fmpy-ssp", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "[sweep]" in err and "--combination K" in err and not (tmp_path / "c").exists()
    assert main(["compare", "paper_open_loop", "--combination", "1", "--tool", "fmpy-ssp", "--stop-time", "0.05",
                 "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "combination 1 of 4 (K = 1000 N.m/rad)" in out
    assert "combination 1 of 4" in (tmp_path / "c" / "compare.md").read_text()


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_compare_exits_1_and_names_the_first_disagreement_and_its_likely_cause(tmp_path, capsys):
    # the user's own copy of paper_sine without the controller's input start values: fmpy.ssp exchanges
    # nothing during initialization, so its controller starts from its own theta_R = 135 deg
    text = (ROOT / "scenarios" / "paper_sine.toml").read_text()
    text = text.replace('mode = "stiffness", theta_R = 2.3161094530728743, K_ref = 2000.0 }', 'mode = "stiffness" }')
    assert 'slewRate = 0.0, mode = "stiffness" }' in text  # only the input start values went
    mine = tmp_path / "mine.toml"
    mine.write_text(text)
    code = main(["compare", str(mine), "--tool", "fmpy-ssp", "--stop-time", "0.2", "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "fmpy-ssp disagrees with vsj-cosim jacobi beyond --rtol 1e-06: first at t = " in err
    assert "Likely cause" in err and "controller.theta_R (FMU start value 2.356194490192345" in err
    assert "controller.K_ref" not in err  # its start value equals what its source gives: not a cause
    assert "FAILED: fmpy-ssp disagrees" in (tmp_path / "c" / "compare.md").read_text()
    # the shipped scenario sets them, and agrees
    assert main(["compare", "paper_sine", "--tool", "fmpy-ssp", "--stop-time", "0.2",
                 "--out", str(tmp_path / "ok")]) == 0
