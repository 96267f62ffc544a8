"""A sweep's files do not depend on where its combinations ran: the local pool's workers write their
own sub-folders, and every file equals the serial run's byte for byte (metrics.json up to its wall time)."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from conftest import ROOT
from vsj_cosim.cli import main


def sweep_file(tmp_path: Path) -> Path:
    text = (ROOT / "scenarios" / "paper_sine.toml").read_text()
    path = tmp_path / "seeds.toml"
    path.write_text(text + '\n[sweep]\nparameters = { "dist.seed" = [1, 2, 3] }\n')
    return path


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def page_without_wall_time(data: bytes) -> bytes:
    """report.html without its wall-time row (the one figure that differs between two runs)."""
    return re.sub(rb"<tr><th>wall time</th><td>[^<]*</td></tr>", b"", data)


def without_wall_time(data: bytes) -> dict:
    d = json.loads(data)
    d.pop("wall_time_s", None)
    return d


@pytest.mark.slow
def test_pool_and_serial_sweeps_write_identical_files(tmp_path, capsys):
    scenario = sweep_file(tmp_path)
    common = ["--stop-time", "0.3", "--format", "csv,mat", "-q"]
    assert main(["run", str(scenario), "--jobs", "1", "--out", str(tmp_path / "serial"), *common]) == 0
    assert main(["run", str(scenario), "--jobs", "2", "--out", str(tmp_path / "pool"), *common]) == 0
    capsys.readouterr()
    serial, pool = files(tmp_path / "serial"), files(tmp_path / "pool")
    assert serial.keys() == pool.keys()
    assert sum(name.endswith("results.csv") for name in serial) == 3
    assert sum(name.endswith(".png") for name in serial) >= 4 * 5  # overlays and each combination's plots
    for name in serial:
        if name.endswith("metrics.json"):
            assert without_wall_time(serial[name]) == without_wall_time(pool[name]), name
        elif name.endswith("report.html"):
            assert page_without_wall_time(serial[name]) == page_without_wall_time(pool[name]), name
        else:
            assert serial[name] == pool[name], name


def test_fresh_instances_write_the_same_files(tmp_path, capsys):
    """--fresh-instances (experiment.reuse_instances = false): every combination on new instances, the same
    bytes as the default, which resets the previous combination's; the resolved scenario keeps the setting."""
    scenario = sweep_file(tmp_path)
    common = ["--stop-time", "0.3", "--no-plot", "--jobs", "1"]
    assert main(["run", str(scenario), "--out", str(tmp_path / "reused"), *common]) == 0
    assert "afresh" not in capsys.readouterr().out
    assert main(["run", str(scenario), "--out", str(tmp_path / "fresh"), "--fresh-instances", *common]) == 0
    assert "sweep runs on: local worker processes (1); every FMU instantiated afresh" in capsys.readouterr().out
    reused, fresh = files(tmp_path / "reused"), files(tmp_path / "fresh")
    assert reused.keys() == fresh.keys() and sum(name.endswith("results.csv") for name in reused) == 3
    for name in reused:
        if name.endswith("metrics.json"):
            assert without_wall_time(reused[name]) == without_wall_time(fresh[name]), name
        elif name.endswith("report.html"):
            assert page_without_wall_time(reused[name]) == page_without_wall_time(fresh[name]), name
        elif name.endswith("scenario.resolved.toml"):
            assert b"reuse_instances" not in reused[name]
            assert fresh[name] == reused[name].replace(b'algorithm = "gauss-seidel"\n',
                                                       b'algorithm = "gauss-seidel"\nreuse_instances = false\n')
        else:
            assert reused[name] == fresh[name], name
    assert main(["validate", str(tmp_path / "fresh" / "scenario.resolved.toml")]) == 0
    capsys.readouterr()
