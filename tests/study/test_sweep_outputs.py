"""A sweep's files do not depend on where its combinations ran: the local pool's workers write their
own sub-folders, and every file equals the serial run's byte for byte (metrics.json up to its wall time)."""
from __future__ import annotations

import json
from pathlib import Path

from conftest import ROOT
from vsj_cosim.cli import main


def sweep_file(tmp_path: Path) -> Path:
    text = (ROOT / "scenarios" / "paper_sine.toml").read_text()
    path = tmp_path / "seeds.toml"
    path.write_text(text + '\n[sweep]\nparameters = { "dist.seed" = [1, 2, 3] }\n')
    return path


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def without_wall_time(data: bytes) -> dict:
    d = json.loads(data)
    d.pop("wall_time_s", None)
    return d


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
        else:
            assert serial[name] == pool[name], name
