"""A long run's figures are drawn in two processes (output/run_folder.PARALLEL_PLOT_ROWS): the same files, byte for
byte, as drawn in one, and a child that fails leaves its figures to the parent."""
from __future__ import annotations

from pathlib import Path

import pytest

from vsj_cosim.cli import main, runner
from vsj_cosim.output import run_folder
from vsj_cosim.output.run_folder import RunFolder


def _figures_of_paper_sine() -> int:
    """paper_sine's figures: its [[plots]] and one tracking-error figure per tracking metric."""
    import tomllib

    from vsj_cosim.resources import shipped_scenarios
    data = tomllib.loads((shipped_scenarios() / "paper_sine.toml").read_text())
    return len(data["plots"]) + sum(m["kind"] == "tracking" for m in data["metrics"])


def _pngs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_figures_drawn_in_two_processes_equal_those_drawn_in_one(tmp_path, monkeypatch):
    args = ["run", "paper_sine", "--stop-time", "0.2", "-q"]
    assert main([*args, "--out", str(tmp_path / "one")]) == 0
    monkeypatch.setattr(run_folder, "PARALLEL_PLOT_ROWS", 0)
    assert main([*args, "--out", str(tmp_path / "two")]) == 0
    one, two = _pngs(tmp_path / "one"), _pngs(tmp_path / "two")
    assert len(one) == _figures_of_paper_sine() and one == two


def test_a_failing_child_leaves_its_figures_to_the_parent(tmp_path, monkeypatch):
    drawn: list[str] = []
    import os

    parent = os.getpid()

    def draw(spec, path: Path) -> None:
        if os.getpid() != parent:
            raise RuntimeError("the child fails")
        drawn.append(path.name)
        path.write_bytes(b"png")

    specs = [object()] * 4
    monkeypatch.setattr("vsj_cosim.output.plots.file_names", lambda s, taken=(): [f"fig{i}.png" for i in range(4)])
    names = runner.write_plots(lambda name: tmp_path / name, specs, [], draw, parallel=True)
    assert names == [f"fig{i}.png" for i in range(4)] and sorted(drawn) == names
    assert all((tmp_path / n).read_bytes() == b"png" for n in names)


def test_a_killed_child_leaves_the_figure_it_had_taken(tmp_path, monkeypatch):
    """The helper dies (SIGKILL) in the middle of its second figure: that one and the rest are drawn here,
    the one it finished is not drawn twice."""
    import os
    import signal

    parent = os.getpid()
    here: list[str] = []

    def draw(spec, path: Path) -> None:
        if os.getpid() != parent:
            if any(tmp_path.glob("*.png")):
                os.kill(os.getpid(), signal.SIGKILL)
            path.write_bytes(b"child")
            return
        here.append(path.name)
        path.write_bytes(b"parent")

    monkeypatch.setattr("vsj_cosim.output.plots.file_names", lambda s, taken=(): [f"fig{i}.png" for i in range(6)])
    names = runner.write_plots(lambda name: tmp_path / name, [object()] * 6, [], draw, parallel=True)
    contents = {n: (tmp_path / n).read_bytes() for n in names}
    assert sorted(contents) == sorted(names) and list(contents.values()).count(b"child") <= 1
    assert sorted(here) == sorted(n for n, c in contents.items() if c == b"parent")


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
@pytest.mark.parametrize("threshold, helper", [(10**9, False), (0, True)])
def test_only_long_runs_fork_a_helper(tmp_path, monkeypatch, threshold, helper):
    """A run of fewer rows than PARALLEL_PLOT_ROWS draws every figure in this process; a longer one also
    in the helper, which starts while this process writes the results."""
    import os
    import time

    parent = os.getpid()

    def plot_run(spec, result, name, path, combination=""):
        (path.parent / f"{path.name}.{os.getpid()}").write_bytes(b"")  # the helper's memory is its own
        time.sleep(0.3 if os.getpid() == parent else 0.01)  # so that the helper surely takes some
        path.write_bytes(b"png")

    monkeypatch.setattr("vsj_cosim.output.plots.plot_run", plot_run)
    monkeypatch.setattr(run_folder, "PARALLEL_PLOT_ROWS", threshold)
    assert main(["run", "paper_sine", "--stop-time", "0.05", "-q", "--out", str(tmp_path / "r")]) == 0
    drawers = {p.suffix for p in (tmp_path / "r").glob("*.png.*")}
    assert len(drawers) == (2 if helper else 1) and (helper or drawers == {f".{parent}"})
    assert len(list((tmp_path / "r").glob("*.png"))) == _figures_of_paper_sine()


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_figures_decimated_while_stepping_equal_those_decimated_after(tmp_path, monkeypatch):
    """A run long enough to be decimated for its figures (10 001 rows): the envelope found by the loop's
    watcher thread is used, and the PNGs are those of the decimation after the run, byte for byte."""
    used = []
    monkeypatch.setattr("vsj_cosim.master.step_compiled.PROGRESS_INTERVAL", 1e-3)  # fed while this short run steps
    real = RunFolder.write
    monkeypatch.setattr(RunFolder, "write", lambda self, result, plot_rows=None: used.append(plot_rows) or
                        real(self, result, plot_rows))
    args = ["run", "paper_sine", "--stop-time", "1.0", "--step", "1e-4", "-q"]
    assert main([*args, "--out", str(tmp_path / "streamed")]) == 0
    monkeypatch.setattr(run_folder, "_envelope", lambda sc, start: None)
    assert main([*args, "--out", str(tmp_path / "after")]) == 0
    assert used[0] is not None and 2 < len(used[0]) < 10_001 and used[1] is None
    streamed, after = _pngs(tmp_path / "streamed"), _pngs(tmp_path / "after")
    assert len(streamed) == _figures_of_paper_sine() and streamed == after
