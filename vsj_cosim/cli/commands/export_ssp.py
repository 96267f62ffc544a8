"""vsj-cosim export-ssp SCENARIO -o FILE.ssp: write the scenario as an SSP 1.0 package."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ...errors import ScenarioError

if TYPE_CHECKING:
    from ...system.scenario import Scenario

from .common import add_scenario_options, load, overrides_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export-ssp", help="export a scenario as an SSP 1.0 package (.ssp) for other tools",
                       description="Write SystemStructure.ssd, the FMUs under resources/ and one .ssv parameter "
                                   "file per instance. Start/stop time go in ssd:DefaultExperiment, the "
                                   "communication step in the com.opensimulationplatform annotation (read by "
                                   "libcosim) and in vsj-cosim's own annotation (with the algorithm and the "
                                   "recorded variables). See docs/interop.md for other tools.")
    p.add_argument("scenario", help="scenario file (.toml or .ssp), or the name of a shipped one")
    p.add_argument("-o", "--output", type=Path, metavar="FILE.ssp",
                   help="package to write (default: <scenario name>.ssp in the current folder)")
    add_scenario_options(p)
    p.add_argument("--combination", type=int, metavar="K",
                   help="for a scenario with a [sweep]: export its combination K (0-based, in the order of "
                        "`vsj-cosim run`'s sub-folders); an SSP package holds one parameter set per instance")
    p.add_argument("--keep-enumerations", action="store_true",
                   help="package the FMUs unchanged; by default their Enumeration variables are declared as "
                        "Integer in the package's copies, because ECOS and libcosim ignore FMI 2.0 Enumerations")
    p.set_defaults(func=run)


def chosen_combination(sc: Scenario, k: int | None, source: str) -> tuple[Scenario, str]:
    """The scenario to export and a description of the chosen combination ("" without a sweep).
    A sweep without --combination is an error: exporting the defaults silently would mislead."""
    combos = sc.combinations()
    keys = ", ".join(sc.study.sweep)
    if not sc.study.sweep:
        if k not in (None, 0):
            raise ScenarioError(source, "", f"--combination {k}: the scenario has no [sweep] (only combination 0)")
        return sc, ""
    if k is None:
        raise ScenarioError(source, "sweep", f"the [sweep] varies {keys} over {len(combos)} combinations and an "
                                             f"SSP package holds one parameter set: choose one with --combination K "
                                             f"(K = 0..{len(combos) - 1})")
    if not 0 <= k < len(combos):
        raise ScenarioError(source, "sweep", f"--combination {k} is out of range: the [sweep] over {keys} has "
                                             f"{len(combos)} combinations (K = 0..{len(combos) - 1})")
    label, combo = combos[k]
    values = ", ".join(f"{key} = {combo.system.instances[key.split('.', 1)[0]].parameters[key.split('.', 1)[1]]!r}"
                       for key in sc.study.sweep)
    return combo, f"combination {k} of {len(combos)} ({label}): {values}"


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: `vsj-cosim --help` and `list` load no simulation code.
    from ...interop.ssp import read_ssp, write_ssp  # noqa: PLC0415
    sc = load(args.scenario, overrides_of(args), allow_large=args.allow_large)
    sc, chosen = chosen_combination(sc, args.combination, str(sc.path))
    out = args.output or Path(f"{sc.name}.ssp")
    if args.output is not None and (not str(args.output).strip() or not out.name or out.is_dir()):
        from ...errors import ScenarioError  # noqa: PLC0415
        raise ScenarioError(None, "-o", f"{str(args.output)!r} is not a file name: give the package to write, "
                                        "e.g. -o sine.ssp")
    if out.suffix != ".ssp":
        out = out.with_suffix(out.suffix + ".ssp") if out.suffix else out.with_suffix(".ssp")
    write_ssp(sc, out, enumerations_as_integer=not args.keep_enumerations)
    system = read_ssp(out)  # read back: what a tool will see
    print(f"wrote {out}: {len(system.components)} components, {len(system.connections)} connections, "
          f"t = {system.start_time:g} .. {system.stop_time:g} s, step {system.step:g} s "
          f"(our master's algorithm: {sc.experiment.algorithm}; ECOS, libcosim and fmpy.ssp step Jacobi)")
    if chosen:
        print(f"  exported the [sweep]'s {chosen}")
    if not args.keep_enumerations:
        print("  note: Enumeration variables are declared as Integer in the packaged FMUs (ECOS and libcosim "
              "ignore FMI 2.0 Enumerations); --keep-enumerations packages them unchanged")
    return 0
