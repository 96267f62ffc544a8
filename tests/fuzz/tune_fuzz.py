"""A seeded fuzzer of `vsj-cosim tune`'s options and signals (issue 25: `--popsize 1e8` used 24 GB, `--suffix
"/../../../evil"` wrote outside --out, an --out that is a file was found after the whole search, `--seed -1` was a
traceback, kill -9 of the parent left its pool workers alive). Each case runs `vsj-cosim tune` on a tiny Probe
scenario (its y_real tuned towards 1 by u_real) in a child process with hostile values for a few options
(--popsize, --max-evals, --seed, --suffix, --out, --penalty, --ftol, --jobs, --vary, --method), and sometimes
SIGINT or SIGKILL while it searches. A finding: a traceback; an exit status other than 0, 1, 2 (or 130 after a
SIGINT); exit 2 without exactly one error line; a file written outside the case's folder or, besides the
scenario, outside --out; a process of the tune alive 5 s after its parent was killed; a run over 120 s.

    python tests/fuzz/tune_fuzz.py --cases 40 --seed 1
"""
from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
HOSTILE = {
    "--popsize": ["0", "-1", "1", "100000000", "3", "2.5", "x"],
    "--max-evals": ["0", "-1", "1", "3", "20", "nan"],  # a large budget is a long run as asked, not a finding
    "--seed": ["-1", "0", "18446744073709551616", "7", "x"],
    "--suffix": ["/../../../evil", "", "a/b", "..", "_t\u0001", "x" * 300, "_tuned", "\n"],
    "--penalty": ["nan", "inf", "-1", "0", "10"],
    "--ftol": ["nan", "0", "-1", "inf", "1e-300"],
    "--jobs": ["0", "-1", "1", "2"],
    "--method": ["local", "powell", "global"],
}
VARY = ["p.u_real=0:2", "p.u_real=2:0", "p.u_real=nan:1", "p.u_real=-inf:inf", "p.nowhere=0:1", ":", "p.u_real=0:2:log",
        "p.u_real=1e-300:1e300:log", "p.y_real=0:1"]


Report = harness.ExitCodes


def _files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def _descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = list(Path(f"/proc/{p}/task").iterdir())
        except OSError:
            continue
        for task in tasks:
            try:
                kids = [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
            for c in kids:
                if c not in out:
                    out.add(c)
                    todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def one_case(rng: random.Random, root: Path, probe: Path) -> tuple[int | None, str | None]:
    case = root / "case"
    case.mkdir(parents=True, exist_ok=True)
    scenario = case / "s.toml"
    scenario.write_text(f'name = "p_tune"\nrecord = ["p.y_real"]\n[experiment]\nstop_time = 0.05\nstep = 0.01\n\n'
                        f'[instances.p]\nfmu = "{probe}"\n\n[[metrics]]\nkind = "final_value"\nname = "end"\n'
                        'signal = "p.y_real"\ntarget = 1.0\n')
    out = case / "out"
    argv = ["tune", str(scenario), "--vary", rng.choice(VARY) if rng.random() < 0.3 else "p.u_real=0:2",
            "--objective", rng.choice(["end.relative_error", "end.abs_error", "nope.x", "end"])
            if rng.random() < 0.2 else "end.relative_error", "--max-evals", "3"]
    sig = rng.choice([None, None, None, signal.SIGINT, signal.SIGKILL])
    if sig is None:
        for option in rng.sample(sorted(HOSTILE), rng.randint(1, 3)):
            argv += [option, rng.choice(HOSTILE[option])]
    else:  # a search long enough to be signalled, with pool workers to outlive it
        argv = ["tune", str(scenario), "--vary", "p.u_real=0:2", "--objective", "end.relative_error", "--max-evals", "400", "--method", "global",
                           "--popsize", "4", "--jobs", "2"]
    kind = rng.random() if sig is None else 1.0
    if kind < 0.1:
        out.write_text("a file, not a folder")
    elif kind < 0.2:
        out.mkdir(exist_ok=True)
        (out / "thesis.tex").write_text("mine")
    argv += ["--out", str(out)]
    before_root = _files(root)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "vsj_cosim.cli", *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env, cwd=case, start_new_session=True)
    where = f"{' '.join(argv[2:])!r}" + (f", {signal.Signals(sig).name}" if sig else "")
    family: set[int] = set()
    started = time.monotonic()
    sent = False
    while proc.poll() is None:
        family |= _descendants(proc.pid)
        if sig is not None and not sent and time.monotonic() - started > 2.5:
            proc.send_signal(sig)
            sent = True
        if time.monotonic() - started > 120:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return None, f"{where}: still running after 120 s"
        time.sleep(0.05)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    code = proc.returncode
    if sent and sig == signal.SIGKILL:
        deadline = time.monotonic() + 5
        while any(_alive(p) for p in family) and time.monotonic() < deadline:
            time.sleep(0.1)
        alive = [p for p in family if _alive(p)]
        for p in alive:
            os.kill(p, signal.SIGKILL)
        if alive:
            return code, f"{where}: {len(alive)} process(es) of the tune alive 5 s after its parent was killed"
        return code, None
    if "Traceback" in err:
        return code, f"{where}: a traceback: {err[-600:]}"
    allowed = (0, 1, 2, 130) if sent else (0, 1, 2)
    if code not in allowed:
        return code, f"{where}: exit status {code}: {err[-300:]}"
    # exit 2: one error line, ours ("vsj-cosim: error: ...") or argparse's for an option of the wrong type
    # ("vsj-cosim tune: error: argument --seed: invalid int value: 'x'", after its usage lines)
    if code == 2 and len([line for line in err.splitlines() if re.match(r"vsj-cosim( tune)?: error", line)]) != 1:
        return code, f"{where}: exit 2 without exactly one error line: {err[-300:]}"
    written = _files(root) - before_root
    stray = sorted(w for w in written if not w.startswith(("case/out/", "case/out-", "case/.out")))
    if stray:
        return code, f"{where}: files written outside --out: {stray[:5]}"
    outside = sorted(p.name for p in root.parent.iterdir() if "evil" in p.name)
    if outside:
        return code, f"{where}: files written beside the case's folder: {outside}"
    return code, None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            root = Path(tmp) / f"c{i}"
            root.mkdir()
            code, finding = one_case(rng, root, probe)
            report.add(i, seed, code, finding)
    return report


def main(argv: list[str] | None = None) -> int:
    return harness.probe_main(__doc__, 20, fuzz, argv)


if __name__ == "__main__":
    sys.exit(main())
