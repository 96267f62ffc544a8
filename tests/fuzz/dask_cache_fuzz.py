"""A seeded fuzzer of the Dask workers' FMU cache (vsj_cosim.study.sweep_dask._with_local_fmus; issue 25: with
--ship-fmus a worker skipped writing when a file was at the predictable path, so a planted FMU was loaded; two
threads shared one temporary name, FileNotFoundError in 2 of 4 first runs). Each case ships random bytes under a
random FMU name after planting, at the path the copy will take: nothing, a file of other bytes, a truncated copy, the
right bytes, a link to a file outside the cache, leftover temporary files; then 1 to 4 threads of one worker ask for
it at once. A finding: a scenario handed back whose FMU path is a link or does not hold exactly the shipped bytes,
a file outside the cache changed, or an exception on a thread (none of these states should make one).

    python tests/fuzz/dask_cache_fuzz.py --cases 500 --seed 1
"""
from __future__ import annotations

import hashlib
import os
import random
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402


@dataclass
class Report:
    cases: int = 0
    findings: list[str] = field(default_factory=list)


def _scenario(fmu: str):
    """The least of a Scenario _with_local_fmus reads: its instances' fmu, parameters and logging."""
    from vsj_cosim.system.scenario import InstanceSpec  # noqa: PLC0415

    class Bare:  # a Scenario's system part and its copy-with-changes, nothing else
        def __init__(self, instances: dict) -> None:
            self.system = SimpleNamespace(instances=instances)

        def with_system(self, instances: dict) -> "Bare":
            return Bare(instances)
    return Bare({"x": InstanceSpec(fmu=Path(fmu), parameters={}, logging=[])})


def one_case(rng: random.Random, outside: Path) -> str | None:
    from vsj_cosim.resources import cache_dir  # noqa: PLC0415
    from vsj_cosim.study.sweep_dask import _with_local_fmus  # noqa: PLC0415

    name = rng.choice(["Probe.fmu", "a.fmu", "x y.fmu", "\u00e9.fmu"])
    key = f"/somewhere/{rng.randrange(10 ** 6)}/{name}"
    data = rng.randbytes(rng.randint(0, 5000))
    digest = hashlib.sha256(data).hexdigest()
    target = cache_dir("dask-fmus", digest[:32]) / name
    plant = rng.choice(["nothing", "other", "truncated", "right", "link", "tmp"])
    for p in (target, *target.parent.glob(f".{name}.*")):
        if p.is_symlink() or p.is_file():
            p.unlink()
    if plant == "other":
        target.write_bytes(rng.randbytes(len(data) or 1))
    elif plant == "truncated":
        target.write_bytes(data[: len(data) // 2])
    elif plant == "right":
        target.write_bytes(data)
    elif plant == "link":
        target.symlink_to(outside)
    elif plant == "tmp":
        (target.parent / f".{name}.{os.getpid()}.tmp").write_bytes(b"half")
    before = outside.read_bytes()
    results: list = []

    def ask() -> None:
        try:
            results.append(_with_local_fmus(_scenario(key), {key: data}).system.instances["x"].fmu)
        except Exception as exc:  # noqa: BLE001 - the finding itself
            results.append(exc)
    threads = [threading.Thread(target=ask) for _ in range(rng.randint(1, 4))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    where = f"{plant!r} planted, {len(threads)} thread(s), {len(data)} bytes"
    if outside.read_bytes() != before:
        return f"{where}: a file outside the cache was changed"
    for got in results:
        if isinstance(got, Exception):
            return f"{where}: {type(got).__name__}: {got}"
        path = Path(got)
        if path.is_symlink() or not path.is_file() or path.read_bytes() != data:
            return f"{where}: the FMU handed back ({path}) is not the shipped bytes"
    return None


def fuzz(cases: int, seed: int, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        outside = Path(tmp) / "outside.fmu"
        outside.write_bytes(b"a file of someone else's")
        for i in range(cases):
            finding = one_case(rng, outside)
            report.cases += 1
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 200, argv)
    report = fuzz(args.cases, args.seed)
    return harness.finish(f"{report.cases} cases, {len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    sys.exit(main())
