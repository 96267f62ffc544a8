"""A frozen copy of the FMUs for one benchmark run.

Other work may rebuild build/fmus/ while the benchmark runs (scenario loading builds on demand);
every contender, and the floor's sources, therefore come from one copy taken at the start."""
from __future__ import annotations

import shutil
from pathlib import Path

from vsj_cosim import fmubuild
from vsj_cosim.system.scenario import Scenario, load_scenario
from vsj_cosim.fmi.variables import variable_table


def snapshot_fmus(dest: Path) -> Path:
    """Build our FMUs (incrementally) and copy them into dest."""
    built = fmubuild.build_all(log=lambda _m: None)
    dest.mkdir(parents=True, exist_ok=True)
    for fmu in built:
        shutil.copy2(fmu, dest / fmu.name)
    return dest


def load_frozen(path: Path, overrides: list[str], fmu_dir: Path | None) -> Scenario:
    """load_scenario without building, our FMUs taken from fmu_dir (the snapshot) when given."""
    scenario = load_scenario(path, overrides)
    if fmu_dir is not None:
        for name, spec in scenario.system.instances.items():
            if not spec.fmu_ref.endswith(".fmu"):
                spec.fmu = (fmu_dir / spec.fmu.name).resolve()
                scenario.system.variables[name] = variable_table(spec.fmu)
    return scenario
