"""The snippets of docs/interop.md ("Using one FMU on its own") run as printed, each in its own process (the
engines' native libraries stay out of the test process), and the three importers print the same values."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from conftest import ROOT

DOC = ROOT / "docs" / "interop.md"
LINE = re.compile(r"^(.+?) at t = ([0-9.]+) s: (\S+)$")


def snippets() -> dict[str, str]:
    text = DOC.read_text(encoding="utf-8")
    return dict(re.findall(r"<!-- snippet: (\S+) -->\n```python\n(.*?)```", text, flags=re.S))


def run_snippet(name: str, fmu_dir) -> dict[str, float]:
    env = dict(os.environ, FMU_DIR=str(fmu_dir))
    proc = subprocess.run([sys.executable, "-c", snippets()[name]], capture_output=True, text=True, env=env,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    found = {}
    for line in proc.stdout.splitlines():
        m = LINE.match(line)
        if m:
            found[m.group(1)] = float(m.group(3))
            assert float(m.group(2)) == pytest.approx(0.25 if "(sine)" in line else 0.5, abs=1e-9), line
    return found


def test_the_doc_has_the_three_snippets():
    assert sorted(snippets()) == ["ecos", "fmpy", "libcosim"]


@pytest.fixture(scope="module")
def by_fmpy(fmu_dir):
    return run_snippet("fmpy", fmu_dir)


def test_fmpy_snippet(by_fmpy):
    assert set(by_fmpy) == {"VSJPlant.w_2", "VSJStiffnessController.tau_R", "VSJSignal.y", "VSJSignal.y (sine)"}
    assert by_fmpy["VSJSignal.y"] == 2000.0
    assert by_fmpy["VSJSignal.y (sine)"] == pytest.approx(3000.0, rel=1e-12)  # 2000 + 1000 sin(2 pi 0.25)
    assert 1.0 < by_fmpy["VSJPlant.w_2"] < 1.586  # spinning up towards the 1.586 rad/s of Eq. 30


@pytest.mark.parametrize("engine", ["ecos", "libcosim"])  # skipped where the engine cannot run (conftest)
def test_engine_snippet_agrees_with_fmpy(fmu_dir, by_fmpy, engine):
    got = run_snippet(engine, fmu_dir)
    assert len(got) == 3
    for key, value in got.items():
        assert value == pytest.approx(by_fmpy[key], rel=1e-9, abs=1e-12), key
