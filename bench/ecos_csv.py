"""ECOS's side of bench/bench_whole.py, as one process: run an SSP with ECOS's own CSV writer.

    python bench/ecos_csv.py PACKAGE.ssp STEP N_STEPS OUT.csv inst.var [inst.var ...]
"""
from __future__ import annotations

import sys

from ecospy import EcosLib, EcosSimulation


def main() -> None:
    ssp, step, n_steps, out, *names = sys.argv[1:]
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(ssp_path=ssp, step_size=float(step))
    sim.add_csv_writer(out, identifiers=[n.replace(".", "::", 1) for n in names])
    if not sim.init(0.0, None):
        raise SystemExit(f"ECOS init failed: {EcosLib.get_last_error()}")
    sim.step(int(n_steps))
    sim.terminate()
    sim.free()


if __name__ == "__main__":
    main()
