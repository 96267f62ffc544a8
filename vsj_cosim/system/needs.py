"""No silent fallbacks: an FMU of ours declares, per item of an Enumeration parameter (a controller mode), the
inputs that item reads as measurements (`needs` in its model.toml). An input nobody sets holds its start value,
so a mode that needs it would run on a constant and degrade without a word (stiffnessEst without the joint
torque ran as stiffnessFF). A scenario whose instance runs such a setting (its value, or any value a sweep
gives it) without connecting every needed input, or driving it from the instance's input table, is an error
naming the instance, the setting and the input, with what to connect."""
from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError
from ..fmi import fmus
from ..fmi.variables import VariableInfo
from .checks import Value, Variables, join_key
from .sections import Connection, InstanceSpec


def check_needed_inputs(instances: dict[str, InstanceSpec], connections: list[Connection], variables: Variables,
                        sweep: dict[str, list[Value]], path: Path) -> None:
    own = set(fmus.own_fmu_names())
    for name, spec in instances.items():
        if spec.fmu_ref not in own:  # another's FMU (or ours given by a path): nothing declared to check
            continue
        provided = {c.dst_variable for c in connections if c.dst_instance == name}
        if spec.input_table is not None:
            provided |= set(spec.input_table.columns)
        for param, needs in fmus.own_fmu_needs(spec.fmu_ref).items():
            info = variables[name][param]
            swept = sweep.get(f"{name}.{param}")
            values = swept if swept is not None else [spec.parameters.get(param, info.start)]
            where = f"sweep.parameters.\"{name}.{param}\"" if swept is not None else \
                join_key(f"instances.{name}.parameters", param)
            for value in values:
                item = value if isinstance(value, int) and not isinstance(value, bool) else None
                missing = [i for i in needs.get(item, ()) if i not in provided] if item is not None else []
                if missing:
                    raise ScenarioError(path, where, _message(name, param, info, item, missing, variables,
                                                              spec.parameters.get(param) is None))


def _message(inst: str, param: str, info: VariableInfo, value: int, missing: list[str], variables: Variables,
             by_default: bool) -> str:
    item = next((n for n, v in info.items if v == value), str(value))
    need = missing[0]
    about = variables[inst][need].description
    # a source of the same name elsewhere in the scenario (plant.tau_J for controller.tau_J) is the likely one
    sources = [f"{other}.{need}" for other, table in variables.items()
               if other != inst and need in table and table[need].causality == "output"]
    hint = (f'add {{ from = "{sources[0]}", to = "{inst}.{need}" }} to [[connections]]' if sources else
            f'connect an output to "{inst}.{need}" in [[connections]]') + " or give it a column of the input table"
    default = " (the default)" if by_default else ""
    more = f" (also unconnected: {', '.join(missing[1:])})" if len(missing) > 1 else ""
    return (f"instance '{inst}' runs {param} = \"{item}\"{default}, which needs the input '{need}' ({about}), but "
            f"nothing sets it: it would hold its start value and the mode would silently run without it{more}; "
            f"{hint}")
