"""Small FMUs built with an independent tool, pythonfmu (PyPI), for the master tests: their sources and the
build step. The session fixtures lag_fmu, failer_fmu, warner_fmu and keeper_fmu (conftest.py) build each once."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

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


WARNER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Warner(Fmi2Slave):
    """Logs one warning at t = 0.02 s and keeps running."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if abs(current_time - 0.02) < 1e-9:
            self.log("deliberate warning: y is getting large", Fmi2Status.warning)
        self.y = current_time + step_size
        return True
'''


KEEPER = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real

# Instance name -> the live object of that name. pythonfmu's fmi2Reset makes a new object while the old one is
# still alive (it goes at fmi2FreeInstance), so a new object that finds a live one of its name is a reset.
LIVE = {}


class Keeper(Fmi2Slave):
    """Outputs y = u, m = n, c = b (inputs of start 0.25, 3, false); its fmi2Reset keeps the inputs the
    previous run set, as some third-party FMUs do (issue 25), while a new instance starts from the starts."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.n, self.b = 0.25, 3, False
        self.y, self.m, self.c = 0.0, 0, False
        for var in (Real("u", causality=Fmi2Causality.input), Integer("n", causality=Fmi2Causality.input),
                    Boolean("b", causality=Fmi2Causality.input), Real("y", causality=Fmi2Causality.output),
                    Integer("m", causality=Fmi2Causality.output), Boolean("c", causality=Fmi2Causality.output)):
            self.register_variable(var)
        before = LIVE.get(self.instance_name)
        if before is not None:  # a reset: keep what the previous run set
            self.u, self.n, self.b = before.u, before.n, before.b
        LIVE[self.instance_name] = self

    def __del__(self):
        if LIVE.get(self.instance_name) is self:
            del LIVE[self.instance_name]

    def do_step(self, current_time, step_size):
        self.y, self.m, self.c = self.u, self.n, self.b
        return True
'''


def build_pythonfmu(source: str, name: str, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    script = folder / f"{name}.py"
    script.write_text(textwrap.dedent(source))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(folder)],
                   check=True, capture_output=True, text=True)
    return folder / f"{name}.fmu"
