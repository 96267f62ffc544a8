"""What an interrupted `vsj-cosim run` of a sweep must leave: exit 130 with one message, summary.json saying
"interrupted", and exactly the folders of the combinations that finished, each complete."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

from vsj_cosim.output.resultset import MANIFEST


def check_interrupted_sweep(proc: subprocess.Popen, out: Path, rows: int) -> list[dict]:
    """After SIGINT to `proc` running into `out`: the checks above, on <out>-interrupted/ (each finished combination's results.csv has `rows` lines);
    returns summary.json's combinations."""
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err, err
    assert f"{out} was left as it was" in err, err
    out = out.with_name(out.name + "-interrupted")  # what finished never takes the output folder's place
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    ran = [c for c in summary["combinations"] if c["ran"]]
    assert ran, summary["combinations"]
    for c in ran:
        assert json.loads((out / c["folder"] / "metrics.json").read_text())["status"] == "complete"
        assert len((out / c["folder"] / "results.csv").read_text().splitlines()) == rows
    assert all(c["folder"] is None for c in summary["combinations"] if not c["ran"])
    assert sorted(p.name for p in out.iterdir()) == sorted(["summary.json", "summary.txt", "scenario.resolved.toml",
                                                             MANIFEST, *(c["folder"] for c in ran)])
    return summary["combinations"]
