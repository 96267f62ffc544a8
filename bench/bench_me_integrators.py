#!/usr/bin/env python3
"""The integrator of Model Exchange instances (vsj_cosim.fmi.model_exchange), measured: fmpy's CVODE against
scipy's solve_ivp on a stiff Van der Pol oscillator (tests/fmus_src/VanDerPol2, mu = MU), both driving the same
FMU through fmi2SetContinuousStates / fmi2GetDerivatives and stopping at every communication point, as a
master's doStep must.

    python bench/bench_me_integrators.py            # medians of 3; prints one line per integrator

- cvode: the master's run of the instance (interface = "ME"), CVODE kept across communication points;
- solve_ivp BDF / Radau: one solve_ivp call per communication step (it cannot be resumed: every call restarts
  the method from scratch, as an integrator after an event would).
Reported: wall time, derivative evaluations, and the largest deviation of x0 from a reference solve_ivp
Radau run over the whole interval at rtol 1e-10 (dense output)."""
from __future__ import annotations

import ctypes
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import fmi2
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fmus_src.testfmus import build_test_fmu  # noqa: E402
from vsj_cosim.fmi import fmus  # noqa: E402
from vsj_cosim.master.run import run_scenario  # noqa: E402
from vsj_cosim.system.scenario import load_scenario  # noqa: E402

MU, STOP, STEP, RTOL, ATOL = 1000.0, 3000.0, 1.0, 1e-6, 1e-8


def reference() -> np.ndarray:
    def f(_t, x):
        return [x[1], MU * (1 - x[0] ** 2) * x[1] - x[0]]
    t = np.arange(0.0, STOP + STEP / 2, STEP)
    return solve_ivp(f, (0.0, STOP), [2.0, 0.0], method="Radau", rtol=1e-10, atol=1e-12, t_eval=t).y[0]


def run_cvode(fmu: Path, folder: Path) -> tuple[float, int, np.ndarray]:
    f = folder / "vdp.toml"
    f.write_text(f'[experiment]\nstop_time = {STOP}\nstep = {STEP}\n[instances.vdp]\nfmu = "{fmu}"\n'
                 f'interface = "ME"\nsolver = {{ rtol = {RTOL}, atol = {ATOL}, max_step = {STOP} }}\n'
                 f'parameters = {{ mu = {MU} }}\n')
    sc = load_scenario(f)
    start = time.perf_counter()
    res = run_scenario(sc, engine="python", log=lambda _m: None)
    return time.perf_counter() - start, -1, res.values["vdp.x0"]


def run_solve_ivp(fmu: Path, method: str) -> tuple[float, int, np.ndarray]:
    md = fmus.model_description(fmu)
    model = fmi2.FMU2Model(guid=md.guid, unzipDirectory=str(fmus.unzipped(fmu)),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName="vdp")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.setReal([5], [MU])
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    x, dx = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()
    model.getContinuousStates(x, 2)
    calls = [0]

    def f(t, state):
        calls[0] += 1
        x[0], x[1] = state
        model.setTime(t)
        model.setContinuousStates(x, 2)
        model.getDerivatives(dx, 2)
        return [dx[0], dx[1]]
    out = [x[0]]
    state = np.array([x[0], x[1]])
    start = time.perf_counter()
    for k in range(int(round(STOP / STEP))):
        sol = solve_ivp(f, (k * STEP, (k + 1) * STEP), state, method=method, rtol=RTOL, atol=ATOL)
        state = sol.y[:, -1]
        out.append(state[0])
    elapsed = time.perf_counter() - start
    model.terminate()
    model.freeInstance()
    return elapsed, calls[0], np.array(out)


def main() -> None:
    global RTOL, ATOL
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_test_fmu("VanDerPol2", Path(tmp))
        ref = reference()
        cases = [("cvode", 1e-6, 1e-8, lambda: run_cvode(fmu, Path(tmp))),
                 ("cvode", 1e-10, 1e-12, lambda: run_cvode(fmu, Path(tmp))),
                 ("solve_ivp BDF", 1e-6, 1e-8, lambda: run_solve_ivp(fmu, "BDF")),
                 ("solve_ivp Radau", 1e-6, 1e-8, lambda: run_solve_ivp(fmu, "Radau"))]
        for name, RTOL, ATOL, fn in cases:
            runs = [fn() for _ in range(3)]
            wall = statistics.median(r[0] for r in runs)
            err = float(np.max(np.abs(runs[0][2] - ref)))
            evals = f", {runs[0][1]} derivative evaluations" if runs[0][1] >= 0 else ""
            print(f"{name:16s} rtol {RTOL:g}, atol {ATOL:g}: {wall:7.3f} s{evals}, max |x0 - reference| {err:.2e}")
        print(f"(Van der Pol mu = {MU:g}, 0..{STOP:g} s, communication step {STEP:g} s)")


if __name__ == "__main__":
    main()
