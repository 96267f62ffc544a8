"""The master runs FMUs made by an independent tool (pythonfmu, from PyPI), compared with fmpy.simulate_fmu."""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import fmpy
import numpy as np
import pytest

from vsj_cosim.master import run_scenario
from vsj_cosim.scenario import load_scenario

pytest.importorskip("pythonfmu", reason="pythonfmu (PyPI) is needed to build an FMU with an independent tool")

LAG = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Lag(Fmi2Slave):
    """First-order lag dy/dt = (u - y) / tau, discretized exactly over each step (u held)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.tau = 0.5
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("tau", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        a = math.exp(-step_size / self.tau)
        self.y = a * self.y + (1.0 - a) * self.u
        return True
'''

FAILER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Failer(Fmi2Slave):
    """Output y = t; at t >= fail_time it logs a message and reports failure."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.fail_time = 0.05
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.fail_time + 1e-12:
            self.log(f"deliberate failure: fail_time {self.fail_time} reached", Fmi2Status.error)
            return False
        self.y = current_time + step_size
        return True
'''


def build_pythonfmu(source: str, name: str, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    script = folder / f"{name}.py"
    script.write_text(textwrap.dedent(source))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(folder)],
                   check=True, capture_output=True, text=True)
    return folder / f"{name}.fmu"


@pytest.fixture(scope="session")
def lag_fmu(tmp_path_factory) -> Path:
    return build_pythonfmu(LAG, "Lag", tmp_path_factory.mktemp("pythonfmu_lag"))


@pytest.fixture(scope="session")
def failer_fmu(tmp_path_factory) -> Path:
    return build_pythonfmu(FAILER, "Failer", tmp_path_factory.mktemp("pythonfmu_failer"))


def test_pythonfmu_alone_matches_fmpy_simulate(lag_fmu: Path, tmp_path: Path):
    sc_file = tmp_path / "lag.toml"
    sc_file.write_text(f'''
name = "lag"
record = ["lag.y", "lag.u"]
[experiment]
stop_time = 1.0
step = 0.01
[instances.lag]
fmu = "{lag_fmu}"
parameters = {{ u = 2.0, tau = 0.25 }}
''')
    result = run_scenario(load_scenario(sc_file))
    ref = fmpy.simulate_fmu(str(lag_fmu), stop_time=1.0, step_size=0.01, output_interval=0.01,
                            start_values={"u": 2.0, "tau": 0.25}, output=["y"])
    assert len(result.time) == len(ref) == 101
    np.testing.assert_allclose(result.time, ref["time"], atol=1e-12)
    np.testing.assert_allclose(result.values["lag.y"], ref["y"], rtol=1e-12, atol=1e-14)
    # and both follow the closed form of the lag with a held input
    np.testing.assert_allclose(result.values["lag.y"], 2.0 * (1.0 - np.exp(-result.time / 0.25)), rtol=1e-9)


def test_pythonfmu_wired_to_our_signal_fmu(lag_fmu: Path, tmp_path: Path):
    """VSJSignal (ours, C) -> Lag (pythonfmu): the wired input equals fmpy's run with that input as a start value."""
    sc_file = tmp_path / "wired.toml"
    sc_file.write_text(f'''
name = "wired"
record = ["lag.y", "src.y"]
[experiment]
stop_time = 0.5
step = 0.005
[instances.src]
fmu = "VSJSignal"
parameters = {{ mode = 1, offset = -1.5 }}
[instances.lag]
fmu = "{lag_fmu}"
parameters = {{ tau = 0.1 }}
[[connections]]
from = "src.y"
to = "lag.u"
''')
    pytest.importorskip("vsj_cosim")
    if not (Path(__file__).resolve().parents[1] / "fmu_src" / "VSJSignal").is_dir():
        pytest.skip("VSJSignal FMU (fmu_src/VSJSignal) not available yet")
    result = run_scenario(load_scenario(sc_file))
    ref = fmpy.simulate_fmu(str(lag_fmu), stop_time=0.5, step_size=0.005, output_interval=0.005,
                            start_values={"u": -1.5, "tau": 0.1}, output=["y"])
    np.testing.assert_allclose(result.values["src.y"], -1.5)
    np.testing.assert_allclose(result.values["lag.y"], ref["y"], rtol=1e-12, atol=1e-14)
    assert math.isclose(result.values["lag.y"][-1], -1.5 * (1 - math.exp(-5.0)), rel_tol=1e-9)
