"""The [uncertainty] section: every entry checked at load against the FMU's model description, one clear
message naming the file and the key path (exit status 2); relative spreads resolved about the nominal value."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from scenario_files import scenario_text
from vsj_cosim.cli import main
from vsj_cosim.system.scenario import load_scenario

BASE = scenario_text({"stop_time": 0.01, "step": 0.001},
                     {"plant": ("VSJPlant", {"tau_M": 0.64, "clamp.f": 0.2}), "sig": ("VSJSignal", {})}, name="u")


def section(*entries: str) -> str:
    return BASE + "[uncertainty]\n" + "".join(f"{e}\n" for e in entries)


def validate(tmp_path: Path, capsys, text: str) -> tuple[int, str]:
    f = tmp_path / "s.toml"
    f.write_text(text)
    code = main(["validate", str(f)])
    return code, capsys.readouterr().err


CASES = [
    ("not a table", "uncertainty = 3\n" + BASE, ["s.toml: uncertainty", "expected a table"]),
    ("empty", section(), ["uncertainty", "lists no parameter"]),
    ("no dot", section('clampf = { dist = "uniform", rel = 0.1 }'), ['uncertainty.clampf', '"instance.variable"']),
    ("unknown instance", section('"ghost.f" = { dist = "uniform", rel = 0.1 }'),
     ['uncertainty."ghost.f"', "unknown instance 'ghost'"]),
    ("unknown variable", section('"plant.clamp.ff" = { dist = "uniform", rel = 0.1 }'),
     ['uncertainty."plant.clamp.ff"', "unknown variable", "did you mean clamp.f"]),
    ("an output", section('"plant.K" = { dist = "uniform", lo = 1.0, hi = 2.0 }'),
     ['uncertainty."plant.K"', "output", "only parameters and input start values"]),
    ("entry not a table", section('"plant.clamp.f" = 0.1'), ['"plant.clamp.f"', "expected a table"]),
    ("missing dist", section('"plant.clamp.f" = { rel = 0.1 }'),
     ['"plant.clamp.f".dist', "uniform, normal, lognormal, choice", "missing"]),
    ("unknown dist", section('"plant.clamp.f" = { dist = "gauss", std = 0.1 }'),
     ['"plant.clamp.f".dist', "string 'gauss'"]),
    ("key of another distribution", section('"plant.clamp.f" = { dist = "uniform", std = 0.1 }'),
     ['"plant.clamp.f".std', "unknown key for a 'uniform'", "lo, hi, rel"]),
    ("uniform with only lo", section('"plant.clamp.f" = { dist = "uniform", lo = 0.1 }'),
     ['"plant.clamp.f".hi', "needs lo and hi, or rel"]),
    ("uniform with bounds and rel", section('"plant.clamp.f" = { dist = "uniform", lo = 0.1, hi = 0.2, rel = 0.1 }'),
     ['"plant.clamp.f".rel', "either lo and hi or rel"]),
    ("uniform hi below lo", section('"plant.clamp.f" = { dist = "uniform", lo = 0.2, hi = 0.1 }'),
     ['"plant.clamp.f".hi', "must be above lo"]),
    ("uniform outside the range", section('"plant.clamp.f" = { dist = "uniform", lo = 0.5, hi = 1.5 }'),
     ['"plant.clamp.f".hi', "above the maximum"]),
    ("relative spread out of range", section('"plant.clamp.f" = { dist = "uniform", rel = 6.0 }'),
     ['"plant.clamp.f".rel', "below the minimum"]),
    ("relative spread of a zero nominal", section('"plant.tau_L" = { dist = "uniform", rel = 0.1 }'),
     ['"plant.tau_L".rel', "nonzero nominal", "give lo and hi"]),
    ("spread not positive", section('"plant.clamp.f" = { dist = "normal", std = 0.0 }'),
     ['"plant.clamp.f".std', "spread > 0"]),
    ("spread not a number", section('"plant.clamp.f" = { dist = "normal", std = "wide" }'),
     ['"plant.clamp.f".std', "expected a number", "string 'wide'"]),
    ("normal without a spread", section('"plant.clamp.f" = { dist = "normal", mean = 0.2 }'),
     ['"plant.clamp.f".std', "exactly one of std and rel_std"]),
    ("normal with both spreads", section('"plant.clamp.f" = { dist = "normal", std = 0.01, rel_std = 0.1 }'),
     ['"plant.clamp.f".std', "both are given"]),
    ("normal beyond the range", section('"plant.clamp.f" = { dist = "normal", rel_std = 0.2 }'),
     ['"plant.clamp.f"', "at 6 standard deviations", "below the minimum 0", "lognormal"]),
    ("lognormal of a zero nominal", section('"plant.tau_L" = { dist = "lognormal", sigma = 0.1 }'),
     ['"plant.tau_L".median', "positive median"]),
    ("lognormal beyond the range", section('"plant.clamp.f" = { dist = "lognormal", sigma = 0.5 }'),
     ['"plant.clamp.f"', "above the maximum 1"]),
    ("lognormal too wide for a double", section('"plant.adjMotor.J" = { dist = "lognormal", sigma = 200.0 }'),
     ['"plant.adjMotor.J"', "the lognormal reaches 0 kg.m2", "below the minimum"]),
    ("lognormal relative spread too wide for a double",
     section('"plant.adjMotor.J" = { dist = "lognormal", rel_std = 1e308 }'),
     ['"plant.adjMotor.J"', "the lognormal reaches", "below the minimum"]),
    ("normal too wide for a double", section('"plant.spring.E" = { dist = "normal", std = 1e308 }'),
     ['"plant.spring.E"', "the normal reaches -inf Pa", "below the minimum"]),
    ("continuous on an Enumeration", section('"plant.adjMotor.ratingAt" = { dist = "uniform", lo = 1.0, hi = 2.0 }'),
     ['"plant.adjMotor.ratingAt".dist', "Enumeration", 'dist = "choice"']),
    ("continuous on an Integer", section('"sig.seed" = { dist = "normal", std = 2.0 }'),
     ['"sig.seed".dist', "Integer", "choice"]),
    ("choice without values", section('"plant.adjMotor.ratingAt" = { dist = "choice" }'),
     ['"plant.adjMotor.ratingAt".values', "non-empty array", "missing"]),
    ("choice of an unknown item",
     section('"plant.adjMotor.ratingAt" = { dist = "choice", values = ["motorShaft", "crank"] }'),
     ['"plant.adjMotor.ratingAt".values[1]', "'crank' is not an item", '"gearboxOutput" (2)']),
    ("choice with a value twice",
     section('"plant.adjMotor.ratingAt" = { dist = "choice", values = [1, "motorShaft"] }'),
     ['"plant.adjMotor.ratingAt".values', "twice"]),
    ("choice weights of another length", section('"sig.seed" = { dist = "choice", values = [1, 2], weights = [1] }'),
     ['"sig.seed".weights', "array of 2 numbers"]),
    ("choice with a negative weight", section('"sig.seed" = { dist = "choice", values = [1, 2], weights = [1, -1] }'),
     ['"sig.seed".weights[1]', "number >= 0"]),
    ("choice with zero weights", section('"sig.seed" = { dist = "choice", values = [1, 2], weights = [0, 0] }'),
     ['"sig.seed".weights', "not all be 0"]),
    ("note not a string", section('"plant.clamp.f" = { dist = "uniform", rel = 0.1, note = 1 }'),
     ['"plant.clamp.f".note', "expected a string"]),
    ("swept and uncertain", BASE + '[sweep]\nparameters = { "plant.clamp.f" = [0.1, 0.2] }\n'
     '[uncertainty]\n"plant.clamp.f" = { dist = "uniform", rel = 0.1 }\n', ['"plant.clamp.f"', "also swept"]),
]


@pytest.mark.parametrize("text,fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_entry_is_refused_with_its_key(tmp_path, capsys, text, fragments):
    code, err = validate(tmp_path, capsys, text)
    assert code == 2, err
    assert "s.toml" in err and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def test_spreads_resolve_about_the_nominal(tmp_path):
    """Relative spreads about the scenario's value (clamp.f = 0.2 here, not the FMU's 0.1) or, when the file
    leaves the value out, the FMU's start value (adjMotor.J = 3e-6); choice weights normalised."""
    f = tmp_path / "s.toml"
    f.write_text(section('"plant.clamp.f" = { dist = "uniform", rel = 0.25, note = "why" }',
                         '"plant.adjMotor.J" = { dist = "lognormal", rel_std = 0.5 }',
                         '"plant.spring.E" = { dist = "normal", rel_std = 0.02 }',
                         '"plant.module.d" = { dist = "normal", mean = 0.1, std = 0.01 }',
                         '"plant.adjMotor.ratingAt" = { dist = "choice", values = ["motorShaft", "gearboxOutput"], '
                         'weights = [3, 1] }'))
    u = load_scenario(f).study.uncertainty
    assert (u["plant.clamp.f"].lo, u["plant.clamp.f"].hi) == (0.2 * 0.75, 0.2 * 1.25)
    assert u["plant.clamp.f"].note == "why"
    j = u["plant.adjMotor.J"]
    assert j.median == 3e-6
    # rel_std of a lognormal is its coefficient of variation: sqrt(exp(sigma^2) - 1) = 0.5
    assert math.isclose(math.sqrt(math.expm1(j.sigma ** 2)), 0.5, rel_tol=1e-12)
    assert (u["plant.spring.E"].mean, u["plant.spring.E"].std) == (206e9, 0.02 * 206e9)
    assert (u["plant.module.d"].mean, u["plant.module.d"].std) == (0.1, 0.01)
    r = u["plant.adjMotor.ratingAt"]
    assert r.values == (1, 2) and r.weights == (0.75, 0.25) and r.labels == ("motorShaft", "gearboxOutput")
    assert r.nominal_text == "motorShaft"


def test_huge_weights_are_normalised(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(section('"sig.seed" = { dist = "choice", values = [1, 2], weights = [1e308, 1e308] }'))
    assert load_scenario(f).study.uncertainty["sig.seed"].weights == (0.5, 0.5)


def test_resolved_scenario_keeps_the_distributions(tmp_path):
    """scenario.resolved.toml writes the section with absolute spreads: loading it gives the same distributions."""
    from vsj_cosim.output.results import write_resolved

    f = tmp_path / "s.toml"
    f.write_text(section('"plant.clamp.f" = { dist = "uniform", rel = 0.25 }',
                         '"plant.adjMotor.J" = { dist = "lognormal", rel_std = 0.5, note = "n" }',
                         '"plant.adjMotor.ratingAt" = { dist = "choice", values = ["gearboxOutput", "motorShaft"] }'))
    sc = load_scenario(f)
    write_resolved(tmp_path / "r.toml", sc)
    again = load_scenario(tmp_path / "r.toml")
    assert again.study.uncertainty == sc.study.uncertainty


def test_validate_lists_the_uncertain_values(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(section('"plant.clamp.f" = { dist = "uniform", rel = 0.25 }',
                         '"plant.adjMotor.ratingAt" = { dist = "choice", values = ["motorShaft", "gearboxOutput"] }'))
    assert main(["validate", str(f)]) == 0
    out = capsys.readouterr().out
    assert "uncertainty: plant.clamp.f (uniform), plant.adjMotor.ratingAt (choice)" in out
