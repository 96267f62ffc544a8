"""Cross-tool proof. The paper's sine and random closed loops, exported as SSP, give the same trajectories in
ECOS, libcosim and fmpy's SSP simulator as in our master with the same (Jacobi) algorithm; every FMU we
ship runs alike in three independent importers (fmpy, ECOS, libcosim) and passes `fmpy validate` and
`fmutool -check` with no problem reported."""
from __future__ import annotations

import copy
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, built_fmu
from vsj_cosim.study.compare import compare
from vsj_cosim.interop.tools import get_engine
from vsj_cosim.master.run import run_scenario
from vsj_cosim.system.scenario import load_scenario, validate
from vsj_cosim.interop.ssp import write_ssp

SAME_ALGORITHM_RTOL = 1e-9  # relative to each variable's peak magnitude, see vsj_cosim/compare.py
OUR_FMUS = ["VSJPlant", "VSJStiffnessController", "VSJSignal"]


def quiet(_msg: str) -> None:
    pass


@pytest.fixture(scope="module", params=["paper_sine", "paper_random"])
def paper(request, fmu_dir, tmp_path_factory):
    for name in OUR_FMUS:
        built_fmu(fmu_dir, name)
    sc = load_scenario(ROOT / "scenarios" / f"{request.param}.toml")
    jac = copy.deepcopy(sc).with_experiment(algorithm="jacobi")
    ssp = write_ssp(sc, tmp_path_factory.mktemp(request.param) / f"{sc.name}.ssp")
    return sc, ssp, run_scenario(jac, log=quiet), run_scenario(sc, log=quiet)


def _diffs(sc, ours, result):
    return compare(ours.time, ours.values, result, t0=sc.experiment.start_time, h=sc.experiment.step,
                   connected_inputs={c.dst for c in sc.system.connections}, reference="ours", same_algorithm=True)


@pytest.mark.parametrize("engine", ["ecos", "libcosim"])
def test_paper_scenarios_agree_with_the_same_algorithm(paper, engine):
    sc, ssp, jacobi, gauss_seidel = paper
    result = get_engine(engine).run_ssp(ssp, record=sc.experiment.record)
    same = _diffs(sc, jacobi, result)
    assert len(same.rows) == len(sc.experiment.record)
    for row in same.rows:
        assert row.max_rel <= SAME_ALGORITHM_RTOL, (sc.name, engine, row)
        assert row.samples >= sc.experiment.n_steps, row
    # our default Gauss-Seidel ordering is a different algorithm, and the comparison can tell
    assert max(r.max_rel for r in _diffs(sc, gauss_seidel, result).rows) > 1e-3


def test_fmpy_ssp_agrees_once_its_initialization_is_accounted_for(paper):
    """fmpy.ssp exchanges nothing during initialization mode and starts every connector at 0.0; the
    wrapper seeds the connectors with the FMUs' initial outputs (test_engines covers the unseeded run).
    Our controller takes its first sample in the first doStep from the inputs held at t0, not from its
    bound start values, so with the seeding fmpy.ssp agrees like the other Jacobi engines, including
    paper_random, where the bound controller.K_ref (2000) differs from kref.y(0)."""
    sc, ssp, jacobi, _ = paper
    result = get_engine("fmpy-ssp").run_ssp(ssp, record=sc.experiment.record)
    worst = max(r.max_rel for r in _diffs(sc, jacobi, result).rows)
    assert worst <= SAME_ALGORITHM_RTOL


# ------------------------------------------------------------------ each FMU in three importers
STANDALONE = {
    "VSJPlant": {"tau_M": 0.64, "tau_L": 2.0},
    # close to its feed-forward set point, so the PID integrates instead of saturating at once
    "VSJStiffnessController": {"mode": 1, "K_ref": 2000.0, "theta_R": 2.32},
    "VSJSignal": {"mode": 4, "mean": 2000.0, "variance": 1e4, "bandwidth": 2.0, "seed": 11},
}


@pytest.fixture(scope="module", params=OUR_FMUS)
def standalone(request, fmu_dir, tmp_path_factory):
    name = request.param
    fmu = built_fmu(fmu_dir, name)
    tmp = tmp_path_factory.mktemp(name)
    data = {"name": f"standalone_{name}", "experiment": {"stop_time": 0.3, "step": 1e-3, "algorithm": "jacobi"},
            "instances": {"x": {"fmu": str(fmu), "parameters": dict(STANDALONE[name])}}}
    sc = validate(data, tmp / "standalone.toml")
    return fmu, sc, write_ssp(sc, tmp / "standalone.ssp")


@pytest.mark.needs_engine("ecos", "libcosim")
def test_fmu_runs_alike_in_three_independent_importers(standalone):
    """fmpy (simulate_fmu), ECOS (its own FMI 2 loader) and libcosim (FMI Library) run the FMU with
    the same start values and agree on every output."""
    import fmpy
    fmu, sc, ssp = standalone
    names = [r.split(".", 1)[1] for r in sc.experiment.record]
    ref = fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=sc.experiment.stop_time, step_size=sc.experiment.step,
                            output_interval=sc.experiment.step, start_values=sc.system.instances["x"].parameters, output=names,
                            fmi_type="CoSimulation")
    assert len(ref) == sc.experiment.n_steps + 1
    ref_values = {f"x.{n}": np.asarray(ref[n], dtype=float) for n in names}
    moving = [n for n, v in ref_values.items() if np.ptp(v) > 0]
    assert moving, "the standalone run should exercise the FMU"
    for engine in ("ecos", "libcosim"):
        result = get_engine(engine).run_ssp(ssp, record=sc.experiment.record)
        rows = compare(ref["time"], ref_values, result, t0=0.0, h=sc.experiment.step, connected_inputs=set(),
                       reference="fmpy", same_algorithm=True).rows
        assert len(rows) == len(names)
        for row in rows:
            assert row.max_rel <= SAME_ALGORITHM_RTOL, (fmu.name, engine, row)


def _tool(name: str) -> str:
    path = shutil.which(name) or str(Path(sys.executable).parent / name)
    if not Path(path).exists():
        pytest.fail(f"{name} is not installed: pip install 'vsj-cosim[interop]'")
    return path


@pytest.mark.parametrize("name", OUR_FMUS)
def test_fmpy_validate_reports_no_problem(fmu_dir, name):
    out = subprocess.run([_tool("fmpy"), "validate", str(built_fmu(fmu_dir, name))], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and "No problems found" in out.stdout, out.stdout + out.stderr


@pytest.mark.parametrize("name", OUR_FMUS)
def test_fmutool_check_reports_no_problem(fmu_dir, name):
    out = subprocess.run([_tool("fmutool"), "-input", str(built_fmu(fmu_dir, name)), "-check"],
                         capture_output=True, text=True, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "This FMU seems to be compliant with FMI-2.0" in text, text
    assert "No semantic error against the FMI-2 standard" in text, text
    problems = [line for line in text.splitlines() if line.startswith(("ERROR", "WARNING", "CRITICAL"))]
    assert not problems, text


# ------------------------------------------------------------------ the command line
@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
@pytest.mark.needs_engine("ecos", "libcosim")
def test_cli_export_and_compare(tmp_path, fmu_dir):
    from vsj_cosim.cli import main
    for name in OUR_FMUS:
        built_fmu(fmu_dir, name)
    assert main(["export-ssp", "paper_sine", "--stop-time", "0.1", "-o", str(tmp_path / "x.ssp")]) == 0
    assert (tmp_path / "x.ssp").is_file()
    out = tmp_path / "cmp"
    args = ["compare", "paper_sine", "--stop-time", "0.2", "--tool", "ecos,libcosim", "--tool", "fmpy-ssp",
            "--out", str(out)]
    assert main(args + ["--rtol", "1e-9"]) == 0
    for f in ("compare.md", "compare.csv", "compare.png", "paper_sine.ssp"):
        assert (out / f).is_file(), f
    text = (out / "compare.md").read_text()
    for engine in ("ecos", "libcosim", "fmpy-ssp"):
        assert f"| {engine} | vsj-cosim jacobi | plant.K |" in text
        assert f"| {engine} | vsj-cosim gauss-seidel | plant.K |" in text
    # the tolerance gate can fail: the ~1e-12 rounding differences exceed 1e-20
    assert main(args[:4] + ["--tool", "ecos", "--out", str(out), "--rtol", "1e-20"]) == 1
    assert main(["compare", "paper_sine", "--tool", "omsimulator"]) == 2


def test_cli_compare_names_a_missing_engine(tmp_path, monkeypatch, capsys):
    from vsj_cosim.cli import main
    monkeypatch.setitem(sys.modules, "ecospy", None)
    assert main(["compare", "paper_sine", "--stop-time", "0.05", "--tool", "ecos", "--out", str(tmp_path)]) == 3
    assert "pip install ecospy" in capsys.readouterr().err
