"""Issue 25: a crash inside a third-party FMU in a single `vsj-cosim run` (SIGSEGV, abort, exit() in its doStep)
ended the process without a message and the rows were lost. A run with a third-party FMU now runs in a child
process (vsj_cosim.master.isolated): the crash is reported naming the instance and the time, the rows recorded
before it are written as a failed run's, exit status 1. The oracle of the rows is Probe itself: ramp = t."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from fmus_src.testfmus import probe  # noqa: F401 - a fixture
from scenario_files import write_scenario
from vsj_cosim.cli import main
from vsj_cosim.master import isolated
from vsj_cosim.system.scenario import load_scenario

STEP = 1e-4
CRASH_AT = 30.0  # s: 3e5 steps, well past the compiled loop's first hand-over of its record (0.1 s of wall time)
HOW = {0: "died of SIGSEGV", 1: "died of SIGABRT", 2: "exited with status 3: exit() was called inside the FMU",
       3: "died of SIG"}  # 3: a write through NULL, SIGSEGV (or SIGILL where the compiler made it a trap)


def crashing(tmp_path: Path, probe: Path, how: int = 0, stop: float = 60.0) -> Path:  # noqa: F811
    return write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=stop, step=STEP),
                          instances={"p": (probe, {"crash_time": CRASH_AT, "crash_how": how})})


def rows(out: Path) -> np.ndarray:
    return np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, ndmin=2)


@pytest.mark.parametrize("how", sorted(HOW))
def test_a_crash_inside_an_fmu_is_reported_and_its_rows_kept(tmp_path, probe, capsys, how):  # noqa: F811
    out = tmp_path / "out"
    assert main(["run", str(crashing(tmp_path, probe, how)), "--no-plot", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("vsj-cosim: error: instance 'p' crashed after t = 29.99"), err
    assert HOW[how] in err and "Traceback" not in err
    data = rows(out)
    # Every row up to the crash: the one being written when the step crashed, and the one before it that
    # rows_complete cannot tell from it (it keeps one row less than it saw written), may be missing.
    n = round(CRASH_AT / STEP)
    assert n - 2 <= len(data) <= n
    np.testing.assert_array_equal(data[:, 0], np.arange(len(data)) * STEP)  # time column, as written
    k = np.arange(len(data))
    # ramp: Probe's time after the step from t_(k-1) = (k-1) h, i.e. (k-1) h + h as the FMU adds it
    np.testing.assert_array_equal(data[:, 4], np.where(k == 0, 0.0, (k - 1) * STEP + STEP))
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["status"] == "failed" and meta["ended_by"] == "p" and "crashed" in meta["error"]


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_with_the_python_loop_the_rows_up_to_its_last_progress_report_are_kept(tmp_path, probe, capsys):  # noqa: F811
    """The Python loop hands no rows over while it steps: the child's guard is told its per-type record arrays
    when they are laid out, and the rows up to the last progress report (every 1 % of the steps) are kept."""
    out = tmp_path / "out"
    stop = 40.0
    assert main(["run", str(crashing(tmp_path, probe, stop=stop)), "--no-plot", "--engine", "python",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "instance 'p' crashed after t = " in err and "died of SIGSEGV" in err, err
    data = rows(out)
    n = round(CRASH_AT / STEP)  # the step from t_n crashed: rows 0 .. n are complete
    assert n + 1 - round(0.01 * stop / STEP) <= len(data) <= n + 1
    k = np.arange(len(data))
    np.testing.assert_array_equal(data[:, 0], k * STEP)
    np.testing.assert_array_equal(data[:, 4], np.where(k == 0, 0.0, (k - 1) * STEP + STEP))
    t = float(err.split("after t = ")[1].split(" s")[0])
    assert t == data[-1, 0]


def test_a_crash_in_the_compiled_loop_s_first_tenth_of_a_second_keeps_its_rows(tmp_path, probe, capsys):  # noqa: F811
    """Before, the guard learnt where the compiled loop's record is at the loop's first hand-over of rows (after
    0.1 s of wall time): a crash before it (here at t = 0.5 s of a 50-step run, milliseconds in) kept nothing."""
    out = tmp_path / "out"
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"p": (probe, {"crash_time": 0.5})})
    assert main(["run", str(f), "--no-plot", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "instance 'p' crashed after t = 0.49 s" in err, err
    data = rows(out)
    # rows 0 .. 49 (t = 0 .. 0.49): the crash is in the step from 0.5, the row being written then is not kept
    assert 48 <= len(data) <= 50, len(data)
    np.testing.assert_array_equal(data[:, 0], np.arange(len(data)) * 0.01)


def test_a_crash_that_recovers_no_rows_leaves_the_folder_as_it_was(tmp_path, probe, capsys):  # noqa: F811
    """A crash before any row is complete (Probe crashes at its first step: crash_time < 0): reported, nothing
    written, the previous set kept."""
    out = tmp_path / "out"
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"p": (probe, {"crash_time": 0.5})})
    assert main(["run", str(f), "--no-plot", "--stop-time", "0.2", "--out", str(out)]) == 0  # a previous set
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["run", str(f), "--no-plot", "--set", "p.crash_time=-1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "instance 'p' crashed" in err and "no rows could be recovered" in err and "is unchanged" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_an_isolated_run_writes_what_an_in_process_run_writes(tmp_path, probe):  # noqa: F811
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01), instances={"p": (probe, {})})
    assert main(["run", str(f), "--no-plot", "-q", "--isolate", "--out", str(tmp_path / "a")]) == 0
    assert main(["run", str(f), "--no-plot", "-q", "--no-isolate", "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_third_party_fmus_run_isolated_ours_in_process(tmp_path, probe):  # noqa: F811
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=0.01),
                       instances={"sig": ("VSJSignal", {}), "p": (probe, {})}, connections=[("sig.y", "p.u_real")])
    sc = load_scenario(f)
    assert isolated.foreign_instances(sc) == ["p"]
    assert isolated.wanted(sc, None) and not isolated.wanted(sc, False)
    ours = load_scenario(write_scenario(tmp_path / "o.toml", experiment=dict(stop_time=1.0, step=0.01),
                                        instances={"sig": ("VSJSignal", {})}))
    assert isolated.foreign_instances(ours) == [] and not isolated.wanted(ours, None) and isolated.wanted(ours, True)


def test_the_child_s_exception_and_status_reach_the_parent(tmp_path, probe):  # noqa: F811
    sc = load_scenario(crashing(tmp_path, probe))
    assert isolated.run_isolated(sc, lambda: 7) == 7

    def fails() -> int:
        raise ValueError("from the child")
    with pytest.raises(ValueError, match="from the child"):
        isolated.run_isolated(sc, fails)
    crash = isolated.run_isolated(sc, lambda: os.kill(os.getpid(), signal.SIGKILL) or 0)
    assert isinstance(crash, isolated.Crash) and crash.how == "died of SIGKILL" and crash.partial is None


def test_without_isolation_the_crash_ends_the_process(tmp_path, probe):  # noqa: F811
    """What --no-isolate keeps (and what every run did before): the process dies of the FMU's signal."""
    f = crashing(tmp_path, probe, stop=31.0)
    done = subprocess.run([sys.executable, "-m", "vsj_cosim.cli", "run", str(f), "--no-plot", "--no-isolate",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == -signal.SIGSEGV
    assert not (tmp_path / "out").exists()


def children(pid: int) -> list[str]:
    return [c for task in Path(f"/proc/{pid}/task").iterdir() for c in (task / "children").read_text().split()]


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_ctrl_c_reaches_the_isolated_run(tmp_path, probe):  # noqa: F811
    """SIGINT to the parent alone (the child is in a process group of its own) stops the run as in one process:
    the rows so far in <out>-interrupted/, exit 130."""
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=2000.0, step=1e-3), instances={"p": (probe, {})})
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", "run", str(f), "--no-plot", "--isolate",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 120
        while not children(proc.pid) and time.monotonic() < deadline:  # the run's child is stepping
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _stdout, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and not out.exists()
    assert json.loads((tmp_path / "out-interrupted" / "metrics.json").read_text())["status"] == "interrupted"


def test_the_crashing_instance_is_told_from_the_others(tmp_path, probe, capsys):  # noqa: F811
    """Our VSJSignal feeds two Probes and the second crashes. The call stack holds the Probe binary, which both Probes
    load: both are named (the binary cannot tell them apart), VSJSignal is not."""
    f = write_scenario(tmp_path / "s.toml", experiment=dict(stop_time=1.0, step=1e-3),
                       instances={"sig": ("VSJSignal", {}), "a": (probe, {}), "b": (probe, {"crash_time": 0.5})},
                       connections=[("sig.y", "a.u_real"), ("a.y_real", "b.u_real")])
    assert main(["run", str(f), "--no-plot", "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "instance 'a' or 'b' (the same FMU) crashed after t = " in err and "died of SIGSEGV" in err, err


# An exit handler of a library the parent loaded before the run that aborts when it runs in a forked child (as
# C++ static destructors joining threads the fork did not copy do: seen with the full suite's libraries loaded).
ABORTING_EXIT_HANDLER = r"""
#include <stdlib.h>
#include <unistd.h>
static pid_t loader;
static void at_exit(void) { if (getpid() != loader) abort(); }
__attribute__((constructor)) static void init(void) { loader = getpid(); atexit(at_exit); }
"""


@pytest.mark.slow  # the fast tier keeps a shorter test of the same layer
def test_exit_inside_the_fmu_is_named_although_an_older_exit_handler_aborts(tmp_path, probe):  # noqa: F811
    """Before, the guard wrote its report from an atexit handler and let the others run: the aborting one made
    the child die of SIGABRT and the message said so, not that exit() was called."""
    from vsj_cosim.fmubuild.toolchain import any_compiler  # noqa: PLC0415

    cc = any_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    src, lib = tmp_path / "aborting.c", tmp_path / "libaborting.so"
    src.write_text(ABORTING_EXIT_HANDLER)
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    out = tmp_path / "out"
    code = ("import ctypes, sys; ctypes.CDLL(sys.argv[1]); from vsj_cosim.cli import main; "
            "sys.exit(main(['run', sys.argv[2], '--no-plot', '--isolate', '--out', sys.argv[3]]))")
    done = subprocess.run([sys.executable, "-c", code, str(lib), str(crashing(tmp_path, probe, 2, stop=31.0)),
                           str(out)], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 1, done.stderr
    assert HOW[2] in done.stderr and "Traceback" not in done.stderr, done.stderr
