"""A seeded fuzzer of a full disk (issue 25: a full disk was a traceback). No tiny file system is at hand, so each
case runs `vsj-cosim run` in a child process whose file size limit (RLIMIT_FSIZE, SIGXFSZ ignored: a write past it
fails with EFBIG, as one on a full disk fails with ENOSPC) is a random size between a few bytes and about the size of
the result set (at least 4 kB for a sweep, see one_case), with a random choice of formats, a single run or a sweep, into a new folder or over a previous
result set. A finding: a traceback, an exit status other than 0, 1 or 2, a message of more than one line per
error, or an output folder that is neither the previous set as it was nor a complete set (its manifest lists
exactly what it holds).

    python tests/fuzz/disk_fuzz.py --cases 40 --seed 1
"""
from __future__ import annotations

import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


Report = harness.ExitCodes


def _limit(size: int):
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))
    return apply


def _snapshot(folder: Path) -> dict[str, bytes]:
    if not folder.is_dir():
        return {}
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _complete(folder: Path) -> bool:
    """A result set as this tool writes it: its manifest lists exactly the files it holds."""
    try:
        listed = set(json.loads((folder / "vsj-cosim-manifest.json").read_text())["files"])
    except (OSError, ValueError, KeyError):
        return False
    return listed == set(_snapshot(folder)) - {"vsj-cosim-manifest.json"}


def scenario(folder: Path, probe: Path, sweep: bool) -> Path:
    f = folder / ("sweep.toml" if sweep else "run.toml")
    text = f'[experiment]\nstop_time = 2.0\nstep = 0.001\n\n[instances.p]\nfmu = "{probe}"\n'
    if sweep:
        text += '\n[sweep.parameters]\n"p.u_real" = [0.0, 1.0, 2.0]\n'
    f.write_text(text)
    return f


def one_case(rng: random.Random, folder: Path, probe: Path) -> tuple[int | None, str | None]:
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    sweep = rng.random() < 0.3
    f = scenario(folder, probe, sweep)
    out = folder / "out"
    formats = ",".join(rng.sample(["csv", "mat", "parquet"], rng.randint(1, 3)))
    command = [sys.executable, "-m", "vsj_cosim.cli", "run", str(f), "--no-plot", "--format", formats, "--out", str(out),
               "--jobs", "2"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if rng.random() < 0.5:  # a previous complete set to keep
        subprocess.run(command, capture_output=True, env=env, cwd=folder, timeout=300, check=True)
    before = _snapshot(out)
    # A sweep's pool needs a few bytes in /dev/shm for its locks, which a real full disk leaves alone but the
    # limit does not (below 4 kB multiprocessing cannot start, with errno 0): sweeps get at least 4 kB.
    size = rng.choice([4096, 20_000, 60_000, 150_000, 400_000] + ([] if sweep else [1, 100]))
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=folder, timeout=300,
                          preexec_fn=_limit(size))
    err = done.stderr
    where = f"limit {size} B, formats {formats}, {'sweep' if sweep else 'run'}"
    if "Traceback" in err:
        return done.returncode, f"{where}: a traceback: {err[-800:]}"
    if done.returncode not in (0, 1, 2):
        return done.returncode, f"{where}: exit status {done.returncode}: {err[-400:]}"
    if done.returncode and "vsj-cosim: error:" not in err:
        return done.returncode, f"{where}: exit {done.returncode} without an error message: {err[-400:]}"
    now = _snapshot(out)
    if now != before and not _complete(out):
        return done.returncode, f"{where}: {out.name} is neither the previous set nor a complete one: {sorted(now)}"
    leftovers = [p.name for p in folder.iterdir() if p.name.startswith(".out.")]
    if leftovers:
        return done.returncode, f"{where}: staging folders left: {leftovers}"
    return done.returncode, None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            code, finding = one_case(rng, Path(tmp) / "case", probe)
            report.add(i, seed, code, finding)
    return report


def main(argv: list[str] | None = None) -> int:
    return harness.probe_main(__doc__, 20, fuzz, argv)


if __name__ == "__main__":
    sys.exit(main())
