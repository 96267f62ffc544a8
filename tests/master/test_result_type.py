"""One result type for a run (issue 9): the master's runs (either backend, complete or failed) and the
third-party tool wrappers (vsj_cosim.interop.tools) return vsj_cosim.result.RunResult, so outputs and the
comparison work on one type."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim import interop
from vsj_cosim.errors import SimulationError
from vsj_cosim.interop.tools import EngineResult
from vsj_cosim.master.run import Result, run_scenario
from vsj_cosim.result import STATUSES, RunResult
from vsj_cosim.system.scenario import load_scenario


def test_master_and_tools_share_the_type():
    assert Result is RunResult and EngineResult is RunResult
    tools = Path(interop.__file__).parent / "tools"
    for name in ("ecos", "libcosim", "fmpy_ssp"):
        tree = ast.parse((tools / f"{name}.py").read_text())
        built = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        assert "RunResult" in built, name  # each wrapper constructs the one type


@pytest.mark.parametrize("engine", ["c", "python"])
def test_every_way_a_run_ends_is_a_run_result(tmp_path, probe, engine):
    ends = {}
    for label, params in (("complete", {}), ("terminated", {"terminate_time": 0.25}), ("error", {"fail_time": 0.25})):
        f = write_scenario(tmp_path / f"{label}.toml", experiment=dict(stop_time=0.5, step=0.1),
                           instances={"p": (probe, params)}, record=["p.ramp"])
        try:
            ends[label] = run_scenario(load_scenario(f), engine=engine, log=lambda _m: None)
        except SimulationError as exc:
            ends[label] = exc.partial
    assert all(isinstance(r, RunResult) and r.engine == engine for r in ends.values())
    assert {label: r.status for label, r in ends.items()} == {s: s for s in ("complete", "terminated", "error")}
    assert set(r.status for r in ends.values()) <= set(STATUSES)
    assert ends["error"].status_instance == "p" and ends["error"].error and not ends["error"].complete
    assert ends["terminated"].complete and ends["terminated"].status_time == 0.2


def test_ctrl_c_in_the_python_loop_keeps_the_rows_as_interrupted(tmp_path, probe):
    from vsj_cosim.master.run import Interrupted

    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=10.0, step=0.01),
                       instances={"p": (probe, {})}, record=["p.ramp"])

    def progress(fraction: float) -> None:
        if fraction >= 0.5:
            raise KeyboardInterrupt  # as Ctrl-C would, half-way

    with pytest.raises(Interrupted) as info:
        run_scenario(load_scenario(f), engine="python", progress=progress)
    part = info.value.partial
    assert part.status == "interrupted" and not part.complete and "interrupted at t = " in str(info.value)
    assert 400 < len(part.time) <= 501
    np.testing.assert_allclose(part.values["p.ramp"], part.time, rtol=1e-12)  # every kept row is complete
