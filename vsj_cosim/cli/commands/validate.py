"""vsj-cosim validate SCENARIO: check a scenario against the FMUs without running it."""
from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ...errors import ScenarioError
from .common import add_scenario_options, load, overrides_of

if TYPE_CHECKING:
    from ...errors import SimulationError
    from ...system.scenario import Scenario

PROBED_COMBINATIONS = 64  # a larger sweep probes its first combinations only (each is a few milliseconds)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check a scenario file without running it (exit status 2 if invalid)",
                       description="Check keys, types, FMUs, variables, value ranges, connections (type and "
                                   "unit), step sizes, metrics and the estimated size; then instantiate and "
                                   "initialize the FMUs with the scenario's parameters, so that their own "
                                   "cross-parameter checks run too. Prints what would run.")
    p.add_argument("scenario", help="scenario file, or the name of a shipped one")
    add_scenario_options(p)
    p.set_defaults(func=run)


def check_initialization(sc: "Scenario") -> None:
    """Instantiate and initialize every FMU with the scenario's (each combination's) parameters; a failure
    there (an FMU's cross-parameter check: crank range, bandwidth x Ts, ...) is a ScenarioError naming the
    instance and quoting the FMU's logged reason. Failures later in a run are not the file's to answer for."""
    from ...errors import SimulationError  # noqa: PLC0415
    from ...master.run import run_scenario  # noqa: PLC0415

    for label, combo in sc.combinations()[:PROBED_COMBINATIONS]:
        probe = combo.with_experiment(stop_time=combo.experiment.start_time + combo.experiment.step)
        probe = probe.with_options(real_time=None)
        try:
            run_scenario(probe, log=lambda _msg: None, engine="python")
        except SimulationError as exc:
            if exc.partial is not None:  # it failed while stepping, after initialization succeeded
                continue
            raise initialization_refusal(sc, exc, label) from None


def initialization_refusal(sc: "Scenario", exc: "SimulationError", label: str = "") -> ScenarioError:
    """The ScenarioError of a run that failed before its first sample (instantiation or initialization):
    the FMU refused the file's parameters. `validate` and `run` word it the same."""
    reason = " | ".join(exc.log) or str(exc)
    where = f"instances.{exc.instance}.parameters" if exc.instance else "instances"
    combo_text = f" (sweep combination {label})" if label else ""
    return ScenarioError(sc.path, where, f"the FMU refuses these parameters in initialization{combo_text}: {reason}")


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ...output import report  # noqa: PLC0415
    from ...system.limits import count_combinations, estimate, size  # noqa: PLC0415
    sc = load(args.scenario, overrides_of(args), allow_large=args.allow_large)
    check_initialization(sc)
    for line in report.header(sc, len(sc.combinations())):
        print(line)
    from ...master.loops import algebraic_loops  # noqa: PLC0415

    for loop in algebraic_loops(sc):
        print(f"  {loop.warning()}" if sc.experiment.iterate is None else
              f"  algebraic loop through instances {', '.join(loop.instances)}: iterated ([experiment.iterate])")
    print(f"  instances: {', '.join(f'{n} ({i.fmu.name})' for n, i in sc.system.instances.items())}")
    print(f"  connections: {len(sc.system.connections)}, recorded variables: {len(sc.experiment.record)}, "
          f"metrics: {len(sc.study.metrics)}, plots: {len(sc.study.plots)}")
    if sc.study.uncertainty:
        print(f"  uncertainty: {', '.join(f'{k} ({u.dist})' for k, u in sc.study.uncertainty.items())}; "
              "`run --monte-carlo N` samples it")
    est = estimate(sc, count_combinations(sc))
    print(f"  estimated size: {size(est.memory(1))} of memory per run, {size(est.disk)} of results on disk")
    print(f"{sc.path}: valid")
    return 0
