"""results.parquet (Apache Parquet, via pyarrow, the extra `parquet`): one column per signal.

Columns "time" and each recorded signal under its scenario name ("plant.psi"), Reals as float64,
Integers as int32, Booleans as bool; each field's metadata holds its unit ({"unit": "rad"}), the file's
metadata the scenario name. pandas, polars, DuckDB, Spark and MATLAB's parquetread read it.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .atomic import atomic_open

if TYPE_CHECKING:
    from ..master.run import Result

INSTALL = "pip install 'vsj-cosim[parquet]'  (or: pip install pyarrow)"


class ParquetUnavailable(ImportError):
    def __init__(self, detail: str):
        super().__init__(f"--format parquet needs pyarrow, from the extra 'parquet': {INSTALL} ({detail})")


def require_pyarrow() -> None:
    try:
        import pyarrow.parquet  # noqa: F401, PLC0415
    except ImportError as exc:
        raise ParquetUnavailable(str(exc)) from None


def write_parquet(path: Path, result: Result, scenario_name: str = "") -> None:
    require_pyarrow()
    import pyarrow as pa  # noqa: PLC0415 - optional dependency
    import pyarrow.parquet as pq  # noqa: PLC0415

    names = ["time", *result.values]
    arrays = [pa.array(np.asarray(result.time, dtype=np.float64))] + [pa.array(np.asarray(v)) for v in
                                                                      result.values.values()]
    units = ["s", *[result.units.get(n, "") for n in result.values]]
    schema = pa.schema([pa.field(n, a.type, metadata={"unit": u}) for n, a, u in zip(names, arrays, units)],
                       metadata={"scenario": scenario_name, "writer": "vsj-cosim"})
    with atomic_open(path, "wb") as fh:
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), fh)
