"""Result folders (issue 14, items 1, 3, 5): nothing is written outside --out, a killed run leaves the folder
holding one complete set (the old or the new), --out is checked before anything runs, and files follow the
user's umask."""
from __future__ import annotations

import json
import os
import random
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from scenario_files import scenario_text
from vsj_cosim.cli import main
from vsj_cosim.output import resultset

# a short open-loop sweep whose labels and figure name try to leave the output folder
OPEN_LOOP = scenario_text({"stop_time": 0.01, "step": 0.001},
                          {"plant": ("VSJPlant", {"tau_M": 0.64, "theta_R_start": 3.0})}, name="escape")
SWEEP_AND_PLOTS = '''[sweep]
mode = "zip"
labels = {labels}
[sweep.parameters]
"plant.tau_L" = {values}
[[plots]]
figure = "{figure}"
title = "speed"
series = ["plant.w_2"]
[[plots]]
figure = "{figure}"
title = "speed"
series = ["plant.phi_2"]
'''


def escaping(labels: str, values: list[float], figure: str) -> str:
    return OPEN_LOOP + SWEEP_AND_PLOTS.format(labels=labels, values=values, figure=figure)


def tree(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_sweep_labels_and_figure_names_cannot_leave_the_output_folder(tmp_path, capsys):
    labels = ["..", "a/b", "summary.json", "../../x", "a_b"]
    scen = tmp_path / "escape.toml"
    scen.write_text(escaping(labels=json.dumps(labels), values=[1.0, 1.5, 2.0, 2.5, 3.0],
                             figure="../../../evil"))
    work = tmp_path / "work"
    out = work / "out"
    work.mkdir()
    (work / "results.csv").write_text("the parent's own file\n")
    assert main(["run", str(scen), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    # the parent holds only what it held, plus the output folder
    assert sorted(p.name for p in work.iterdir()) == ["out", "results.csv"]
    assert (work / "results.csv").read_text() == "the parent's own file\n"
    assert not list(tmp_path.glob("*.png")) and not list(tmp_path.parent.glob("evil*"))
    summary = json.loads((out / "summary.json").read_text())
    folders = [c["folder"] for c in summary["combinations"]]
    assert len(set(f.lower() for f in folders)) == len(labels)  # no two combinations share a folder
    for folder in folders:
        assert "/" not in folder and not folder.startswith(".") and (out / folder / "results.csv").is_file()
    assert "summary.json" not in folders  # the sweep's own file is not shadowed by a label
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 2 and all(p.startswith("figevil_speed") for p in pngs), pngs  # sanitised, no clash


def test_result_set_paths_are_checked(tmp_path):
    rs = resultset.ResultSet(tmp_path / "out")
    for bad in ("../x", "/etc/passwd", "a/../../x", "."):
        with pytest.raises(ValueError):
            rs.path(bad)
    rs.path("a/b.csv").write_text("x")
    with pytest.raises(ValueError, match="twice"):
        rs.path("A/B.csv")
    rs.commit()
    assert (tmp_path / "out" / "a" / "b.csv").read_text() == "x"
    assert resultset.safe_name("..") == "run" and resultset.safe_name("a/b") == "a_b"
    assert resultset.safe_name(".hidden") == "hidden"
    assert resultset.unique_names(["x.png", "x.png", "X.png"]) == ["x.png", "x_2.png", "X_3.png"]


def test_bad_output_folders_fail_before_any_simulation(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("not a folder")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("a user's own work")
    cases = [str(a_file), str(foreign), "/proc/vsj-cosim-test/out", "/proc/x", "/sys/x"]  # the last two: issue 25
    if os.geteuid() != 0:  # root writes anywhere: the permission case needs an ordinary user
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        cases.append(str(locked / "out"))
    for out in cases:
        t0 = time.perf_counter()
        assert main(["run", "paper_sine", "--out", out]) == 2, out
        captured = capsys.readouterr()
        assert "--out" in captured.err and "Traceback" not in captured.err
        assert "run:" not in captured.out and "engine:" not in captured.out  # nothing ran
        assert time.perf_counter() - t0 < 5
    for command in (["design"], ["compare", "paper_sine", "--tool", "fmpy-ssp"]):  # the other writers too
        for out in (str(a_file), str(foreign)):
            assert main([*command, "--out", out]) == 2, (command, out)
            captured = capsys.readouterr()
            assert "--out" in captured.err and "exported" not in captured.out and "quantity" not in captured.out
    assert (foreign / "thesis.tex").read_text() == "a user's own work" and len(list(foreign.iterdir())) == 1
    assert a_file.read_text() == "not a folder"


def test_a_folder_of_the_users_own_files_is_never_replaced(tmp_path, capsys):
    """Issue 25's probe: a folder holding a file named metrics.json beside the user's own work was taken for a
    result folder and swapped whole (thesis.tex and data/ deleted, exit 0). Only the manifest vsj-cosim writes,
    matching the folder's contents exactly, makes a folder replaceable; a file added to a real result folder,
    or a link put there, makes it the user's again."""
    thesis = tmp_path / "thesis"
    (thesis / "data").mkdir(parents=True)
    (thesis / "thesis.tex").write_text("a user's own work")
    (thesis / "data" / "x.csv").write_text("1,2\n")
    (thesis / "metrics.json").write_text("{}")
    assert main(["run", "paper_sine", "--no-plot", "--stop-time", "0.01", "--out", str(thesis)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and resultset.MANIFEST in err and "Traceback" not in err
    assert sorted(p.relative_to(thesis).as_posix() for p in thesis.rglob("*")) == \
        ["data", "data/x.csv", "metrics.json", "thesis.tex"]

    out = tmp_path / "run"
    run = ["run", "paper_sine", "--no-plot", "--stop-time", "0.01", "--out", str(out)]
    assert main(run) == 0 and (out / resultset.MANIFEST).is_file()
    assert main(run) == 0  # an unchanged result folder is ours: replaced
    (out / "notes.txt").write_text("mine")
    assert main(run) == 2 and "notes.txt" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    (out / "link").symlink_to(thesis)  # not a file vsj-cosim writes
    assert main(run) == 2 and "link" in capsys.readouterr().err
    assert (thesis / "thesis.tex").is_file()


def test_the_swap_without_an_atomic_exchange(tmp_path, monkeypatch):
    """Where renameat2 is missing (old kernels, some network file systems) two renames do the swap; a kill
    between them leaves the old set aside, and the next run puts it back before anything else."""
    out = tmp_path / "out"
    first = resultset.ResultSet(out)
    first.path("metrics.json").write_text("old")
    first.commit()

    def no_exchange(_a, _b):
        raise OSError(38, "renameat2 is not available")

    monkeypatch.setattr(resultset, "_exchange", no_exchange)
    second = resultset.ResultSet(out)
    second.path("metrics.json").write_text("new")
    second.commit()
    assert (out / "metrics.json").read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    # killed between the two renames: the old set lies aside, the folder is missing
    out.rename(tmp_path / ".out.old-999999")
    resultset.ResultSet(out).discard()
    assert (out / "metrics.json").read_text() == "new"


def test_an_interrupted_run_leaves_the_previous_set(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    assert main(["run", "paper_step", "--stop-time", "0.6", "--out", str(out)]) == 0
    before = {p: (out / p).read_bytes() for p in tree(out)}
    from vsj_cosim.output import plots

    def interrupted(*_args, **_kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_run", interrupted)  # Ctrl-C while the new plots are drawn
    assert main(["run", "paper_step", "--stop-time", "0.8", "--out", str(out)]) == 130
    assert "left as it was" in capsys.readouterr().err
    assert {p: (out / p).read_bytes() for p in tree(out)} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the staging folder is gone too


def _run(out: Path, tau_l: float, umask: int = 0o022) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", "paper_step", "--stop-time", "0.6",
                             "--set", f"plant.tau_L={tau_l}", "--out", str(out), "-q"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=lambda: os.umask(umask))


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file's bytes; metrics.json without the wall time (the one value that differs between runs)."""
    snap = {}
    for rel in sorted(tree(folder)):
        data = (folder / rel).read_bytes()
        if rel == "metrics.json":
            d = json.loads(data)
            d.pop("wall_time_s")
            data = json.dumps(d).encode()
        elif rel == "report.html":  # its wall-time row, likewise
            data = re.sub(rb"<tr><th>wall time</th><td>[^<]*</td></tr>", b"", data)
        snap[rel] = data
    return snap


@pytest.mark.slow
def test_a_run_killed_at_random_moments_leaves_one_complete_set(tmp_path):
    refs = {}
    for tau in (2.0, 1.0):
        ref = tmp_path / f"ref{tau}"
        assert _run(ref, tau).wait() == 0
        refs[tau] = _snapshot(ref)
    assert refs[2.0] != refs[1.0] and set(refs[2.0]) == set(refs[1.0])
    out = tmp_path / "runs" / "out"
    assert _run(out, 2.0).wait() == 0
    rng = random.Random(1234)
    current = 2.0
    for trial in range(4):
        new = 1.0 if current == 2.0 else 2.0
        proc = _run(out, new)
        time.sleep(rng.uniform(0.5, 3.5))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        snap = _snapshot(out)
        assert snap in (refs[current], refs[new]), f"trial {trial}: a mixed or incomplete set"
        current = new if snap == refs[new] else current
    # a later complete run clears what the killed ones left beside the folder
    assert _run(out, 2.0).wait() == 0
    assert _snapshot(out) == refs[2.0]
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"]


@pytest.mark.slow
@pytest.mark.parametrize("umask, file_mode, dir_mode", [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)])
def test_files_follow_the_umask(tmp_path, umask, file_mode, dir_mode):
    out = tmp_path / "out"
    scen = tmp_path / "small.toml"  # a two-combination sweep: files in sub-folders too
    scen.write_text(escaping(labels='["a", "b"]', values=[1.0, 2.0], figure="1").split("[[plots]]")[0]
                    + '[[plots]]\ntitle = "w"\nseries = ["plant.w_2"]\n')
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "vsj_cosim.cli", "run", str(scen), "--out", str(out), "--jobs", "1",
                           "-q"], env=env, capture_output=True, text=True, preexec_fn=lambda: os.umask(umask))
    assert proc.returncode == 0, proc.stderr
    paths = [out, *out.rglob("*")]
    assert any(p.suffix == ".png" for p in paths) and any(p.is_dir() for p in paths[1:])
    for p in paths:
        mode = stat.S_IMODE(p.stat().st_mode)
        assert mode == (dir_mode if p.is_dir() else file_mode), (p, oct(mode))


def test_paths_the_system_refuses_are_errors_not_tracebacks(tmp_path, capsys):
    """Issue 25's probes: an --out link loop, an over-long name and export-ssp -o "" were tracebacks."""
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for out in (str(tmp_path / "a"), str(tmp_path / ("x" * 300))):
        assert main(["run", "paper_sine", "--no-plot", "--stop-time", "0.01", "--out", out]) == 2, out
        err = capsys.readouterr().err
        assert "--out" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for target in ("", str(tmp_path)):
        assert main(["export-ssp", "paper_sine", "-o", target]) == 2
        err = capsys.readouterr().err
        assert "-o" in err and "not a file name" in err and "Traceback" not in err, err
