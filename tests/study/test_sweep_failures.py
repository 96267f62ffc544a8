"""Issue 25: one failing combination costs only itself. A combination whose FMU crashes the worker process
(SIGSEGV) broke the whole pool, every unfinished combination reported "worker died"; an exception while a
combination's files were written escaped run_sweep as a traceback and the finished ones were lost."""
from __future__ import annotations

import json

import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.cli import main
from vsj_cosim.study.sweep import run_sweep
from vsj_cosim.system.scenario import load_scenario

CRASH_AT = 0.05  # s: inside the 0.1 s run
N = 6


def crash_sweep(tmp_path, probe, crashing: int = 3):  # noqa: F811
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=0.1, step=0.01), instances={"p": (probe, {})})
    times = [CRASH_AT if i == crashing else 1e300 for i in range(N)]
    f.write_text(f.read_text() + f'\n[sweep]\nmode = "zip"\n[sweep.parameters]\n"p.crash_time" = {times}\n')
    return f


@pytest.mark.parametrize("jobs", [2, 3])
def test_a_crashing_combination_costs_only_itself(tmp_path, probe, jobs):  # noqa: F811
    sc = load_scenario(crash_sweep(tmp_path, probe))
    out = run_sweep(sc.combinations(), jobs=jobs)
    errors = [err for _label, _res, err in out]
    assert "died" in errors[3], errors  # with its signal (SIGSEGV) where the pool's worker could be asked
    assert all(err == "" for i, err in enumerate(errors) if i != 3), errors
    assert all(res is not None and len(res.time) == 11 for i, (_l, res, _e) in enumerate(out) if i != 3)


def test_a_sweep_with_a_crash_through_the_cli_keeps_the_others(tmp_path, probe, capsys):  # noqa: F811
    out = tmp_path / "out"
    assert main(["run", str(crash_sweep(tmp_path, probe, crashing=0)), "--jobs", "2", "--no-plot",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "died" in err and "Traceback" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    combos = summary["combinations"]
    assert combos[0]["folder"] is None and "died" in combos[0]["error"]
    for c in combos[1:]:
        assert c["error"] == "" and (out / c["folder"] / "results.csv").is_file()
    assert not list(out.rglob(".*.part")) and not list(tmp_path.glob(".out.tmp-*"))


def test_an_exception_while_writing_a_combination_is_its_error(tmp_path, probe, monkeypatch):  # noqa: F811
    """A writer's exception (a full disk, a format's error) in one combination: recorded as its error."""
    sc = load_scenario(crash_sweep(tmp_path, probe, crashing=-1))

    def finish(index, label, scenario, result, error):
        if index == 2:
            raise OSError(28, "No space left on device")
        return len(result.time)

    for jobs in (1, 2):
        out = run_sweep(sc.combinations(), jobs=jobs, finish=finish)
        assert "No space left on device" in out[2][2] and out[2][1] is None
        assert [res for i, (_l, res, _e) in enumerate(out) if i != 2] == [11] * (N - 1)
