"""fmpy's own SSP simulator (fmpy.ssp.simulation.simulate_ssp) running an exported SSP package.

Semantics, from fmpy/ssp/simulation.py (fmpy 0.3.x): every connector starts at 0.0; each step, every
component sets its *declared* input connectors, steps and reads its output connectors, and only then
are connections applied: a Jacobi scheme, except that during the FIRST step every connected input is
0.0 instead of the source's initial output (no initial propagation). Rows are labelled with the
time at the start of the step but hold the values after it; there is no row for t0, and the loop
`while time < stop_time: time += step` may run one step past the stop time. simulate_ssp ignores
the SSP's ParameterBindings, its DefaultExperiment and its step annotations: this wrapper reads the
.ssv files and passes them as `parameter_set`, and passes start, stop and step.
"""
from __future__ import annotations

import io
import math
from contextlib import contextmanager, redirect_stdout
from pathlib import Path
from typing import Iterator

import numpy as np

from . import EngineError, EngineNotInstalled, EngineResult, RunResult, experiment, split_name, step_count
from ._isolate import run_in_child
from ..ssp import SspSystem

INSTALL = "pip install fmpy"


def _import():
    try:
        import fmpy
        from fmpy.ssp.simulation import simulate_ssp
        from fmpy.ssp.ssd import Parameter, ParameterSet
    except ImportError as exc:
        raise EngineNotInstalled("fmpy.ssp", INSTALL, str(exc)) from None
    return fmpy, simulate_ssp, Parameter, ParameterSet


def version() -> str:
    fmpy, *_ = _import()
    return f"fmpy {fmpy.__version__} (fmpy.ssp.simulation)"


def run_ssp(ssp_path: Path, *, record: list[str], start_time: float | None = None,
            stop_time: float | None = None, step: float | None = None,
            seed_initial_outputs: bool = True) -> EngineResult:
    """Run in a child process: after our master ran FMUs in the same process, an FMU's log message
    from inside fmpy.ssp's doStep crashed the interpreter (segfault in fmi2DoStep, fmpy 0.3.32)."""
    _import()
    return run_in_child(__name__, "run_here", dict(
        ssp_path=Path(ssp_path), record=list(record), start_time=start_time, stop_time=stop_time,
        step=step, seed_initial_outputs=seed_initial_outputs))


def run_here(ssp_path: Path, *, record: list[str], start_time: float | None = None,
             stop_time: float | None = None, step: float | None = None,
             seed_initial_outputs: bool = True) -> EngineResult:
    """seed_initial_outputs: fmpy.ssp starts every connector at 0.0, so during the first step each
    connected input is 0.0 -- our controller rejects theta_R = 0 rad (outside Eq. 27's domain) with
    fmi2Error. With seeding (default), the wrapper hooks fmpy.ssp's instantiate_fmu to copy each
    FMU's initial outputs into its output connectors and along the connections, which is the
    initial propagation every other engine does; without it, fmpy.ssp runs exactly as shipped."""
    fmpy, simulate_ssp, Parameter, ParameterSet = _import()
    system, start, stop, h = experiment(ssp_path, start_time, stop_time, step)
    notes = ["fmpy.ssp as shipped feeds 0.0 to every connected input during the first step; "
             + ("vsj-cosim seeded its connectors with the FMUs' initial outputs"
                if seed_initial_outputs else "run unseeded, as shipped")]
    n = step_count(start, stop, h, "fmpy.ssp", notes)
    names = list(system.components)
    for a in names:
        for b in names:
            # set_parameters() matches parameters by `name.startswith(component)`.
            if a != b and b.startswith(a):
                raise EngineError(f"fmpy.ssp cannot tell instances '{a}' and '{b}' apart: it assigns "
                                  "parameters by instance-name prefix; rename one of them")
    pset = ParameterSet(name="bound")
    for comp in system.components.values():
        for values in list(comp.parameter_sets.values())[:1]:
            for var, value in values.items():
                p = Parameter(name=f"{comp.name}.{var}")
                p.value = value  # typed: fmpy's own .ssv reading passes strings ("false" != 0)
                pset.parameters.append(p)
    columns = {}
    constants: dict[str, float] = {}
    unrecorded: list[str] = []
    for name in record:
        inst, var = split_name(name)
        comp = system.components.get(inst)
        if comp is None:
            raise ValueError(f"recorded variable '{name}': no component '{inst}' in {ssp_path}")
        conn = comp.connectors.get(var)
        if conn is not None and conn.kind in ("input", "output"):
            columns[name] = name
            continue
        bound = next(iter(comp.parameter_sets.values()), {})
        if var in bound:
            # not a connector (unconnected input or parameter): constant, so its bound value
            constants[name] = float(bound[var])
        else:
            constants[name] = math.nan
            unrecorded.append(name)
    # Stop half a step early so that the `while time < stop` loop takes exactly n steps even with
    # the rounding of its accumulated `time += step`.
    chatter = io.StringIO()  # fmpy's default logger prints the FMUs' messages
    with redirect_stdout(chatter), _seeding(system, seed_initial_outputs):
        try:
            rows = simulate_ssp(str(Path(ssp_path).resolve()), start_time=start,
                                stop_time=start + (n - 0.5) * h, step_size=h, parameter_set=pset)
        except Exception as exc:
            raise EngineError(f"fmpy.ssp failed: {exc}; FMU log:\n  "
                              + "\n  ".join(chatter.getvalue().splitlines()[-20:])) from exc
    if len(rows) != n:
        raise EngineError(f"fmpy.ssp returned {len(rows)} rows, expected {n}")
    times = np.concatenate([[start], rows["time"] + h])  # a row holds the values after its step
    values: dict[str, np.ndarray] = {}
    for name, col in columns.items():
        # no t0 row: the t0 sample is unknown (NaN), compare skips it
        values[name] = np.concatenate([[np.nan], rows[col].astype(float)])
    for name, value in constants.items():
        values[name] = np.full(n + 1, value)
    if unrecorded:
        notes.append("fmpy.ssp records input/output connectors only; not recorded: " + ", ".join(unrecorded))
    notes.append("rows are labelled with the step's start time; shifted by one step here. "
                 "No t0 sample")
    return RunResult(time=times, values=values, engine="fmpy-ssp", version=version(), notes=notes,
                     input_sampling="after-transfer", log=chatter.getvalue().splitlines())


@contextmanager
def _seeding(system: SspSystem, enabled: bool) -> Iterator[None]:
    """Temporarily wrap fmpy.ssp.simulation.instantiate_fmu (looked up at call time by
    simulate_ssp) so that, once the last component is initialized, every output connector holds its
    FMU's initial output and every connected input connector its source's value."""
    if not enabled:
        yield
        return
    import fmpy.ssp.simulation as sim
    original = sim.instantiate_fmu
    done: dict[str, object] = {}

    def instantiate(component, *args, **kwargs):
        original(component, *args, **kwargs)
        for connector in component.connectors:
            if connector.kind == "output":
                connector.value = sim.get_value(component, connector.name)
        done[component.name] = component
        if len(done) == len(system.components):
            for src, src_var, dst, dst_var in system.connections:
                value = next(c.value for c in done[src].connectors if c.name == src_var)
                for c in done[dst].connectors:
                    if c.name == dst_var:
                        c.value = value

    sim.instantiate_fmu = instantiate
    try:
        yield
    finally:
        sim.instantiate_fmu = original
