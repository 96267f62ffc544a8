"""vsj-cosim export-ssp SCENARIO -o FILE.ssp: write the scenario as an SSP 1.0 package."""
from __future__ import annotations

from pathlib import Path

from ..ssp import read_ssp, write_ssp
from .common import add_scenario_options, load, overrides_of


def add_parser(sub) -> None:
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
    p.set_defaults(func=run)


def run(args) -> int:
    sc = load(args.scenario, overrides_of(args))
    out = args.output or Path(f"{sc.name}.ssp")
    if out.suffix != ".ssp":
        out = out.with_suffix(out.suffix + ".ssp") if out.suffix else out.with_suffix(".ssp")
    write_ssp(sc, out)
    system = read_ssp(out)  # read back: what a tool will see
    print(f"wrote {out}: {len(system.components)} components, {len(system.connections)} connections, "
          f"t = {system.start_time:g} .. {system.stop_time:g} s, step {system.step:g} s "
          f"(our master's algorithm: {sc.algorithm}; ECOS, libcosim and fmpy.ssp step Jacobi)")
    return 0
