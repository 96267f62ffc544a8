"""Issue 14: the scenario-file mutation fuzzer (tests/fuzz/scenario_fuzz.py), short and seeded: every mutation
of a shipped scenario exits 0 or 2 through `vsj-cosim validate`, never with a traceback or another code.
Longer runs: `python tests/fuzz/scenario_fuzz.py --mutations 5000 --seed N` (docs/reliability.md)."""
from __future__ import annotations

import tomllib

import pytest

from fuzz.scenario_fuzz import check, document, fuzz


@pytest.mark.slow
def test_mutated_scenarios_exit_0_or_2_without_a_traceback(tmp_path):
    report = fuzz(150, seed=14, workdir=tmp_path)
    assert report.tried == 150
    assert not report.crashes, "\n".join(f"{c.scenario} {c.mutation}: {c.detail}" for c in report.crashes[:10])
    assert report.exit_codes.get(2, 0) > 50 and report.exit_codes.get(0, 0) > 0  # it does reach both outcomes


def test_the_fuzzer_sees_a_crash():
    """The oracle itself: an escaped exception, another exit code, a traceback or two lines are crashes."""
    assert check(None, "Traceback ...\nOverflowError: int too large\n")
    assert check(1, "vsj-cosim: error: x\n")
    assert check(2, "Traceback (most recent call last):\n")
    assert check(2, "vsj-cosim: error: a\nand more\n")
    assert not check(2, "vsj-cosim: error: s.toml: experiment.step: must be positive\n") and not check(0, "")


def test_the_toml_writer_round_trips():
    tree = {"a": {"b": [1, 2.5, "x\u0000", True, {"c": 10 ** 400}]}, "d": float("inf")}
    assert tomllib.loads(document(tree)) == tree
