"""results.csv: every double reads back bit for bit, the compiled formatter writes exactly what the
Python reference (repr) writes, and a real run's file equals its recorded arrays."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from vsj_cosim.master.run import Result, run_scenario
from vsj_cosim.output import csv_writer, csvfmt
from vsj_cosim.output.csv_writer import format_value, read_csv, write_csv
from vsj_cosim.system.scenario import load_scenario


@pytest.fixture(scope="module")
def lib():
    lib = csvfmt.load()
    assert lib is not None, f"the compiled CSV formatter did not build: {csvfmt.why_not()}"
    return lib


def awkward_doubles(n: int = 200_000) -> np.ndarray:
    """Random bit patterns (every exponent, subnormals, NaN payloads), powers of two and their
    neighbours (lopsided rounding intervals), decimal-looking values, signed zeros and infinities."""
    rng = np.random.default_rng(12)
    bits = rng.integers(0, 2**64, n, dtype=np.uint64).view(np.float64)
    scaled = rng.standard_normal(n // 2) * 10.0 ** rng.integers(-20, 21, n // 2)
    pow2 = np.ldexp(1.0, np.arange(-1074, 1024))
    near = np.concatenate([np.nextafter(pow2, 0), np.nextafter(pow2, np.inf)])
    decimal = np.arange(20001) * 1e-4
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 1.7976931348623157e308, 0.1, 0.3, 1e16,
                        1e15, 9007199254740993.0, 123456789012345678.0, 1e-5, 1e-4, 2000.0])
    return np.concatenate([bits, scaled, pow2, -pow2[::7], near, decimal, special])


@pytest.mark.slow
def test_compiled_formatter_writes_what_repr_writes(lib):
    values = awkward_doubles()
    mismatches = [(v, csvfmt.format_double(lib, v), format_value(v)) for v in values.tolist()
                  if csvfmt.format_double(lib, v) != format_value(v)]
    assert not mismatches, mismatches[:5]


def test_compiled_formatter_writes_integers_as_str_does(lib):
    """Every digit count and its edges (0 has one digit), both signs, the int32 and int64 extremes."""
    import io

    from vsj_cosim.output.csv_writer import _write_compiled

    edges = [0, 1, 2**31 - 1, -2**31, 2**63 - 1, -2**63] + [s * (10**k + d) for k in range(19)
                                                            for d in (-1, 0, 1) for s in (1, -1)]
    ints = np.array([v for v in edges if -2**63 <= v < 2**63], dtype=np.int64)
    small = ints[(ints >= -2**31) & (ints < 2**31)].astype(np.int32)
    for column in (ints, small):
        buf = io.BytesIO()
        _write_compiled(buf, lib, [column, column[::-1].copy()], None)
        assert buf.getvalue().decode().splitlines() == [f"{a},{b}" for a, b in zip(column.tolist(),
                                                                                 column[::-1].tolist())]


def test_format_value_is_repr_without_the_trailing_dot_zero():
    assert [format_value(v) for v in (2000.0, -0.0, 0.0001, 1e-5, 1e16, 0.1 + 0.2, math.inf, math.nan)] == \
        ["2000", "-0", "0.0001", "1e-05", "1e+16", "0.30000000000000004", "inf", "nan"]
    assert [format_value(v) for v in (np.int32(-7), np.bool_(True), False, 'a "b", c')] == \
        ["-7", "1", "0", '"a ""b"", c"']


def table(n_rows: int) -> Result:
    values = awkward_doubles()
    rng = np.random.default_rng(3)
    cols = {f"x.r{j}": values[j * n_rows:(j + 1) * n_rows] for j in range(3)}
    cols["x.i"] = rng.integers(-2**31, 2**31, n_rows, dtype=np.int64).astype(np.int32)
    cols["x.b"] = rng.integers(0, 2, n_rows).astype(bool)
    units = {"x.r0": "rad", "x.r1": "N.m", "x.r2": "", "x.i": "", "x.b": ""}
    return Result(time=np.arange(n_rows) * 1e-4, values=cols, units=units)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit, except that any NaN equals any NaN (the text "nan" keeps no payload)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b)) and np.array_equal(a[~nan].view(np.uint64),
                                                                    b[~nan].view(np.uint64)))


@pytest.mark.slow
def test_every_value_reads_back_bit_for_bit(tmp_path, lib):
    result = table(20_000)
    write_csv(tmp_path / "r.csv", result)
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert lines[0] == "time [s],x.r0 [rad],x.r1 [N.m],x.r2 [-],x.i [-],x.b [-]"
    fields = [line.split(",") for line in lines[1:]]
    assert len(fields) == 20_000
    back = {name: np.array([float(f[j]) for f in fields]) for j, name in enumerate(["time", *result.values])}
    assert same_bits(back["time"], result.time)
    for name, values in result.values.items():
        assert same_bits(back[name], values), name
    assert all(f[4].lstrip("-").isdigit() and f[5] in ("0", "1") for f in fields[:100])


def test_python_fallback_writes_the_same_bytes(tmp_path, lib, monkeypatch):
    result = table(5_000)
    write_csv(tmp_path / "compiled.csv", result)
    monkeypatch.setattr(csvfmt, "load", lambda: None)
    write_csv(tmp_path / "python.csv", result)
    assert (tmp_path / "compiled.csv").read_bytes() == (tmp_path / "python.csv").read_bytes()


def test_progress_reports_every_chunk(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_writer, "CHUNK_ROWS", 1000)
    seen: list[float] = []
    write_csv(tmp_path / "r.csv", table(4_500), progress=seen.append)
    assert seen == [1000 / 4500, 2000 / 4500, 3000 / 4500, 4000 / 4500, 1.0]


def test_a_run_reads_back_as_recorded(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "paper_sine.toml", ["experiment.stop_time=0.5"])
    result = run_scenario(sc, log=lambda _m: None)
    write_csv(tmp_path / "results.csv", result)
    t, values, units = read_csv(tmp_path / "results.csv")
    assert same_bits(t, result.time)
    assert list(values) == list(result.values) and units == result.units
    for name, recorded in result.values.items():
        assert same_bits(values[name], recorded), name
    assert any(len(field) > 14 for field in (tmp_path / "results.csv").read_text().splitlines()[5].split(","))


def test_streamed_while_stepping_equals_written_after(tmp_path, monkeypatch):
    import os

    from vsj_cosim.master import step_compiled
    from vsj_cosim.output import csv_writer
    from vsj_cosim.output.csv_writer import StreamingCsv

    monkeypatch.setattr(step_compiled, "PROGRESS_INTERVAL", 0.002)
    synced = []
    monkeypatch.setattr(csv_writer, "SYNC_BYTES", 1)  # the part written so far synced at every call
    monkeypatch.setattr(csv_writer.os, "fdatasync", lambda fd: synced.append(fd) or os.fsync(fd))
    sc = load_scenario(ROOT / "scenarios" / "paper_sine.toml", ["experiment.step=1e-4"])
    stream = StreamingCsv(tmp_path / "streamed.csv", list(sc.experiment.record), {r: sc.system.unit(r) for r in sc.experiment.record},
                          sc.experiment.start_time, sc.experiment.step)
    result = run_scenario(sc, log=lambda _m: None, stream=stream.feed)
    assert stream.rows > 0 and synced  # some rows were written and synced while stepping
    assert any(v.dtype == bool for v in result.values.values())  # Boolean columns: same digits as doubles
    stream.finish(result)
    write_csv(tmp_path / "after.csv", result)
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "after.csv").read_bytes()


def test_a_stream_that_disagrees_with_the_result_is_rewritten_and_an_abandoned_one_leaves_nothing(tmp_path):
    from vsj_cosim.output.csv_writer import StreamingCsv

    result = table(3_000)
    names = list(result.values)
    record = np.column_stack([np.asarray(v, dtype=np.float64) for v in result.values.values()])
    record[5, 0] += 1.0  # not what the run recorded
    stream = StreamingCsv(tmp_path / "r.csv", names, result.units, 0.0, 1e-4)
    stream.feed(record, 1_000)
    stream.finish(result)
    write_csv(tmp_path / "direct.csv", result)
    assert (tmp_path / "r.csv").read_bytes() == (tmp_path / "direct.csv").read_bytes()
    stream = StreamingCsv(tmp_path / "gone.csv", names, result.units, 0.0, 1e-4)
    stream.feed(record, 10)
    stream.abort()
    assert not (tmp_path / "gone.csv").exists() and not list(tmp_path.glob(".gone.csv*"))


def test_other_numeric_types_and_strings(tmp_path):
    n = 4
    values = {"a.f32": np.array([0.1, 1.5, -2.0, 3e38], dtype=np.float32),
              "a.u8": np.array([0, 1, 200, 255], dtype=np.uint8),
              "a.u64": np.array([0, 1, 2**63, 2**64 - 1], dtype=np.uint64),
              "a.s": np.array(["x", "a,b", 'say "hi"', ""], dtype=object)}
    write_csv(tmp_path / "r.csv", Result(time=np.arange(n) * 0.5, values=values, units={}))
    lines = (tmp_path / "r.csv").read_text().splitlines()[1:]
    assert lines[2] == '1,-2,200,9223372036854775808,"say ""hi"""'
    assert lines[3] == f"1.5,{float(np.float32(3e38))!r},255,18446744073709551615,"
    assert float(lines[0].split(",")[1]) == float(np.float32(0.1))  # the float32's exact value
