"""A long run's figures are drawn in two processes (cli/runner.PARALLEL_PLOT_ROWS): the same files, byte for
byte, as drawn in one, and a child that fails leaves its figures to the parent."""
from __future__ import annotations

from pathlib import Path

import pytest

from vsj_cosim.cli import main, runner


def _pngs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


def test_figures_drawn_in_two_processes_equal_those_drawn_in_one(tmp_path, monkeypatch):
    args = ["run", "paper_sine", "--stop-time", "0.2", "-q"]
    assert main([*args, "--out", str(tmp_path / "one")]) == 0
    monkeypatch.setattr(runner, "PARALLEL_PLOT_ROWS", 0)
    assert main([*args, "--out", str(tmp_path / "two")]) == 0
    one, two = _pngs(tmp_path / "one"), _pngs(tmp_path / "two")
    assert len(one) == 5 and one == two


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
    names = runner.write_plots(lambda name: tmp_path / name, specs, [], draw, rows=runner.PARALLEL_PLOT_ROWS)
    assert names == [f"fig{i}.png" for i in range(4)] and sorted(drawn) == names
    assert all((tmp_path / n).read_bytes() == b"png" for n in names)


@pytest.mark.parametrize("rows", [0, runner.PARALLEL_PLOT_ROWS - 1])
def test_short_runs_draw_in_this_process(tmp_path, monkeypatch, rows):
    import os

    pids: set[int] = set()
    monkeypatch.setattr("vsj_cosim.output.plots.file_names", lambda s, taken=(): ["a.png", "b.png"])
    runner.write_plots(lambda name: tmp_path / name, [object(), object()], [],
                       lambda spec, path: pids.add(os.getpid()), rows=rows)
    assert pids == {os.getpid()}
