"""Issue 25: the fuzzers of the new finding classes (tests/fuzz/), CI-sized and seeded. Each runs a few seconds and
asserts no finding; each is also shown able to fail: run against the rule the fix replaced (monkeypatched back in
here) it finds the old defect. Longer runs: `python tests/fuzz/<name>_fuzz.py --cases N --seed S`."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from fuzz import (dask_cache_fuzz, disk_fuzz, folder_fuzz, identifier_fuzz, inputs_fuzz, realtime_fuzz,
                  sweep_crash_fuzz, tune_fuzz, writers_fuzz)


def test_result_folder_recognition_never_deletes_an_unlisted_file(tmp_path):
    report = folder_fuzz.fuzz(120, seed=25, workdir=tmp_path)
    assert not report.findings, report.findings[:5]
    assert report.refused > 20 and report.replaced > 20  # both outcomes reached


def test_the_folder_fuzzer_finds_the_old_metrics_json_rule(tmp_path, monkeypatch):
    """Before: any folder holding a metrics.json was a result folder, swapped whole (thesis.tex deleted)."""
    from vsj_cosim.output import resultset  # noqa: PLC0415

    new_rule = resultset.not_ours
    monkeypatch.setattr(resultset, "not_ours", lambda folder: None if (folder / "metrics.json").exists()
                        else new_rule(folder))
    report = folder_fuzz.fuzz(120, seed=25, workdir=tmp_path)
    assert any("not listed in a manifest" in f for f in report.findings)


def test_model_identifiers_never_load_a_library_from_outside_the_archive(tmp_path, probe):  # noqa: F811
    report = identifier_fuzz.fuzz(60, seed=25, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:5]
    assert report.accepted > 5 and report.refused > 20


def test_the_identifier_fuzzer_finds_the_old_unchecked_identifier(tmp_path, probe, monkeypatch):  # noqa: F811
    """Before: the modelIdentifier was joined to the binaries folder as it stood, and an FMU without its binary
    was not refused when read (fmpy then loaded whatever the joined path named)."""
    from vsj_cosim.fmi import fmus  # noqa: PLC0415

    monkeypatch.setattr(fmus, "_MODEL_IDENTIFIER", re.compile(r".*", re.S))
    monkeypatch.setattr(fmus, "missing_binary", lambda _fmu, _interface="CS": "")
    monkeypatch.setattr(fmus, "NAME_MAX", 10 ** 6)
    report = identifier_fuzz.fuzz(60, seed=25, probe=probe, workdir=tmp_path)
    assert any("from outside the archive was loaded" in f for f in report.findings), report.findings[:5]
    assert any("not a C identifier, yet accepted" in f for f in report.findings)


def test_every_writer_reads_back_every_type(tmp_path):
    report = writers_fuzz.fuzz(150, seed=25, workdir=tmp_path)
    assert not report.findings, report.findings[:5]


def test_the_writers_fuzzer_finds_an_unquoted_line_break(tmp_path, monkeypatch):
    """Before this round a String value holding a line break was written unquoted into results.csv (a row split in
    two) and a unit with a comma split its header column; found by this fuzzer, fixed in output/csv_writer.py."""
    from vsj_cosim.output import csv_writer  # noqa: PLC0415

    monkeypatch.setattr(csv_writer, "_quoted", lambda text: f'"{text}"' if "," in text or '"' in text else text)
    report = writers_fuzz.fuzz(80, seed=25, workdir=tmp_path)
    assert any("rows" in f and "written" in f for f in report.findings), report.findings[:5]


def test_the_writers_fuzzer_compares_bit_for_bit():
    """Its oracle: -0.0 is not 0.0, NaN is NaN, an integer off by one differs."""
    assert writers_fuzz._same(np.array([float("nan"), 1.0]), np.array([float("nan"), 1.0]))
    assert not writers_fuzz._same(np.array([-0.0]), np.array([0.0]))
    assert not writers_fuzz._same(np.array([2 ** 63 - 1], dtype=np.int64), np.array([2 ** 63 - 2], dtype=object))


@pytest.mark.slow
def test_a_full_disk_is_one_line_and_the_previous_set_is_kept(tmp_path, probe):  # noqa: F811
    """RLIMIT_FSIZE in the child stands for a full disk. Before the fix (DISK_ERRORS in cli/runner.py) 4 of the
    first 6 cases of seed 1 were an `OSError: [Errno 27] File too large` traceback (checked by hand)."""
    report = disk_fuzz.fuzz(5, seed=25, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:3]
    assert report.exit_codes.get(1, 0) >= 1  # some limit was hit


def test_the_disk_fuzzer_judges_a_folder_by_its_manifest(tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    (folder / "results.csv").write_text("x")
    (folder / "vsj-cosim-manifest.json").write_text('{"files": ["results.csv"]}')
    assert disk_fuzz._complete(folder)
    (folder / "results.mat").write_text("half")
    assert not disk_fuzz._complete(folder)


@pytest.mark.slow
def test_extreme_real_time_factors_end_or_stop_on_sigint(tmp_path, probe):  # noqa: F811
    """The fix of the busy wait is in the compiled loop (fastloop.c) and was not reverted here; the fuzzer's oracle
    (CPU time against wall time, the end within 15 s of SIGINT) is what saw it: 100 % CPU forever before."""
    report = realtime_fuzz.fuzz(5, seed=25, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:3]


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_crashing_combinations_cost_only_themselves(tmp_path, probe):  # noqa: F811
    report = sweep_crash_fuzz.fuzz(8, seed=25, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:3]
    assert report.crashed >= 3


def test_the_sweep_fuzzer_finds_the_old_broken_pool(tmp_path, probe, monkeypatch):  # noqa: F811
    """Before: the combinations a broken pool lost were all recorded as "worker died", innocent ones too."""
    from vsj_cosim.study import sweep  # noqa: PLC0415

    real_round = sweep._pool_round

    def one_round(combos, indices, jobs, engine, finish, token, record):
        lost, died = real_round(combos, indices, jobs, engine, finish, token, record)
        for i in lost:
            record(i, None, died or sweep.WORKER_DIED)
        return [], ""
    monkeypatch.setattr(sweep, "_pool_round", one_round)
    report = sweep_crash_fuzz.fuzz(8, seed=25, probe=probe, workdir=tmp_path)
    assert any("should have run" in f for f in report.findings), report.findings[:3]


def test_input_tables_keep_their_values_and_units(tmp_path, probe):  # noqa: F811
    report = inputs_fuzz.fuzz(250, seed=25, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:3]
    assert report.accepted > 20 and report.refused > 100


def test_the_inputs_fuzzer_finds_the_old_unchecked_integer(tmp_path, probe, monkeypatch):  # noqa: F811
    """Before: an Integer cell was not checked against the 32-bit store: 2147483648 became -2147483648 (or a
    traceback in the first row)."""
    from vsj_cosim.system import inputs  # noqa: PLC0415

    monkeypatch.setattr(inputs, "int_range", lambda _t: (-2 ** 70, 2 ** 70))
    monkeypatch.setattr(inputs, "INT_STORE_RANGE", (-2 ** 70, 2 ** 70))
    report = inputs_fuzz.fuzz(250, seed=25, probe=probe, workdir=tmp_path)
    assert any("not a value of the table" in f or "Error" in f for f in report.findings), report.findings[:3]


def test_the_dask_fmu_cache_hands_back_only_the_shipped_bytes(tmp_path):
    report = dask_cache_fuzz.fuzz(150, seed=25, workdir=tmp_path)
    assert not report.findings, report.findings[:3]


def test_the_dask_cache_fuzzer_finds_the_old_file_is_there_rule(tmp_path, monkeypatch):
    """Before: a worker skipped writing when any file was at the cache path: a planted one was loaded."""
    from vsj_cosim.study import sweep_dask  # noqa: PLC0415

    class AnyDigest:  # what the old rule amounted to: a file there was taken for the right one
        def __ne__(self, _other) -> bool:
            return False
    monkeypatch.setattr(sweep_dask, "_sha256_of_file", lambda path: AnyDigest() if Path(path).exists() else None)
    report = dask_cache_fuzz.fuzz(150, seed=25, workdir=tmp_path)
    assert any("is not the shipped bytes" in f for f in report.findings), report.findings[:3]


@pytest.mark.slow
def test_tune_options_and_signals(tmp_path, probe):  # noqa: F811
    """Before the --suffix length check, case 9 of seed 1 was an OSError traceback after the search (a 300-character
    suffix: the tuned file's name too long; checked by hand); --penalty nan and --ftol nan were accepted."""
    report = tune_fuzz.fuzz(6, seed=2, probe=probe, workdir=tmp_path)
    assert not report.findings, report.findings[:3]
    assert report.exit_codes.get(0, 0) + report.exit_codes.get(130, 0) + report.exit_codes.get(-9, 0) >= 1
