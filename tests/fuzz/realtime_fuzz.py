"""A seeded fuzzer of `vsj-cosim run --real-time FACTOR` (issue 25: at 1e-308 the compiled loop's wait overflowed
time_t, nanosleep failed with EINVAL and the loop spun at 100 % CPU forever, ignoring Ctrl-C; the Python loop raised
OverflowError). Each case runs a short run (a few steps) in a child process with an extreme or random factor
(5e-324, 1e-308, 1e-6 ... 1e308, inf, nan, 0, negative), either engine, our FMU or a third-party one (isolated or
not); a run still going after GRACE seconds gets SIGINT. A finding: a traceback; an exit status other than 0 (done),
2 (a factor refused, one line) or 130 (stopped by the SIGINT); a run that does not end within STOP_WITHIN seconds of
the SIGINT; or one that burnt more than half of its wall time in CPU while waiting (a busy wait).

    python tests/fuzz/realtime_fuzz.py --cases 30 --seed 1
"""
from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
GRACE = 2.0         # s of wall time before the SIGINT
STOP_WITHIN = 15.0  # s from the SIGINT to the end (the compiled loop checks its stop flag after every step)
FACTORS = [5e-324, 1e-308, 1e-300, 1e-12, 1e-6, 1e-3, 0.5, 1.0, 10.0, 1e6, 1e308, math.inf, math.nan, 0.0, -1.0,
           -math.inf]


Report = harness.ExitCodes


def _factor(rng: random.Random) -> float:
    return rng.choice(FACTORS) if rng.random() < 0.7 else 10 ** rng.uniform(-310, 310)


def one_case(rng: random.Random, folder: Path, probe: Path) -> tuple[int | None, str | None]:
    factor = _factor(rng)
    fmu = rng.choice(["VSJSignal", str(probe)])
    f = folder / "s.toml"
    f.write_text(f'[experiment]\nstop_time = 0.05\nstep = 0.01\n\n[instances.x]\nfmu = "{fmu}"\n')
    engine = rng.choice(["c", "python"])
    command = [sys.executable, "-m", "vsj_cosim.cli", "run", str(f), "--no-plot", "-q", "--engine", engine,
               "--real-time", repr(factor), "--out", str(folder / "out")]
    if rng.random() < 0.3:
        command.append("--no-isolate")
    where = f"--real-time {factor!r}, {Path(fmu).name}, engine {engine}"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=folder,
                            start_new_session=True)  # its own group: the SIGINT reaches it (and its child) only
    started, interrupted_at = time.monotonic(), None
    status = usage = None
    while status is None:
        pid, st, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            status, usage = st, ru
            break
        now = time.monotonic()
        if interrupted_at is None and now - started > GRACE:
            proc.send_signal(signal.SIGINT)  # to the program alone, as `kill -INT`: an isolated run passes it on
            interrupted_at = now
        if interrupted_at is not None and now - interrupted_at > STOP_WITHIN:
            os.killpg(proc.pid, signal.SIGKILL)
            os.wait4(proc.pid, 0)
            proc.returncode = -9
            return None, f"{where}: still running {STOP_WITHIN} s after SIGINT (killed)"
        time.sleep(0.05)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    wall = time.monotonic() - started
    code = proc.returncode
    if "Traceback" in err:
        return code, f"{where}: a traceback: {err[-600:]}"
    if code not in (0, 2, 130):
        return code, f"{where}: exit status {code}: {err[-300:]}"
    if code == 2 and len([line for line in err.splitlines() if line.startswith("vsj-cosim: error")]) != 1:
        return code, f"{where}: exit 2 without exactly one error line: {err[-300:]}"
    if code == 130 and interrupted_at is None:
        return code, f"{where}: exit 130 without a SIGINT"
    cpu = usage.ru_utime + usage.ru_stime
    if interrupted_at is not None and cpu > 0.5 * wall + 3.0:  # start-up (imports) costs about 1-3 s of CPU
        return code, f"{where}: {cpu:.1f} s of CPU in {wall:.1f} s of wall time: a busy wait"
    return code, None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            code, finding = one_case(rng, Path(tmp), probe)
            report.add(i, seed, code, finding)
    return report


def main(argv: list[str] | None = None) -> int:
    return harness.probe_main(__doc__, 20, fuzz, argv)


if __name__ == "__main__":
    sys.exit(main())
