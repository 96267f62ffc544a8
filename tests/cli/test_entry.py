"""The console script (cli/app.entry) ends the process without tearing the interpreter down: its output
must still be complete, its exit status main()'s, and the exit handlers must still run."""
from __future__ import annotations

import os
import subprocess
import sys

from conftest import ROOT

SCRIPT = ("import atexit, sys\n"
          "from vsj_cosim.cli.app import entry\n"
          "atexit.register(lambda: print('exit handler ran', file=sys.stderr))\n"
          "sys.argv = ['vsj-cosim', *sys.argv[1:]]\n"
          "entry()\n")


def _entry(*args: str, stdout=subprocess.PIPE) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # buffered, as usual
    return subprocess.run([sys.executable, "-c", SCRIPT, *args], cwd=ROOT, stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=120, env=env)


def test_output_to_a_file_is_complete_and_the_exit_handlers_run(tmp_path):
    for args, status, expected in ((["list"], 0, "rated_sine"), ([], 2, "usage: vsj-cosim")):
        with open(tmp_path / "out.txt", "w") as fh:  # a file is block-buffered: lost without the flush
            done = _entry(*args, stdout=fh)  # (no command: the help, printed without a flush of its own)
        text = (tmp_path / "out.txt").read_text()
        assert done.returncode == status, done.stderr
        assert expected in text and text.endswith("\n")
        assert "exit handler ran" in done.stderr


def test_the_exit_status_is_mains():
    done = _entry("run", "no_such_scenario")
    assert done.returncode == 2 and "no_such_scenario" in done.stderr and "exit handler ran" in done.stderr
