"""`vsj-cosim run` imports what a run needs before it runs: no matplotlib (plots), scipy (MAT files,
some metrics), pyarrow (Parquet) or tqdm (only on a terminal) until they are used."""
from __future__ import annotations

import json
import subprocess
import sys

LATE = ["matplotlib", "scipy", "pyarrow", "tqdm", "dask", "distributed", "vsj_cosim.output.plots",
        "vsj_cosim.output.mat_writer", "vsj_cosim.output.parquet_writer"]


def test_the_run_command_imports_its_heavy_parts_when_used():
    code = ("import json, sys; import vsj_cosim.cli.runner, vsj_cosim.cli.commands.run; "
            f"print(json.dumps([m for m in {LATE!r} if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert json.loads(out) == []
