"""A seeded fuzzer of result-folder recognition (vsj_cosim.output.resultset, issue 25: `--out` deleted a user's
thesis because the folder held a file named metrics.json). Each case builds a random tree where --out (and its
`-interrupted` sibling) will be -- files with the names a result set has and with others, sub-folders, hidden
files, links out of the tree, and a manifest that is missing, valid, listing a subset or files that are not there,
of another tool, or not JSON -- then writes a result set there as a run does (ResultSet, a file, commit; or a
diverted, interrupted one). A finding: a file that was there and is not listed in the manifest found there is
gone or changed, a file outside the tree was touched, the set was refused yet something changed, or an error
other than the one-line ScenarioError escaped.

    python tests/fuzz/folder_fuzz.py --cases 2000 --seed 1
"""
from __future__ import annotations

import json
import os
import random
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

NAMES = ["metrics.json", "results.csv", "summary.json", "summary.txt", "scenario.resolved.toml", "report.html",
         "thesis.tex", "notes.txt", ".hidden", "data/raw.bin", "data/metrics.json", "a/b/c.csv", "results.mat",
         "plot.png", "vsj-cosim-manifest.json.bak", "RESULTS.CSV"]
MANIFEST = "vsj-cosim-manifest.json"


@dataclass
class Report:
    cases: int = 0
    refused: int = 0
    replaced: int = 0
    findings: list[str] = field(default_factory=list)


def _tree(rng: random.Random, folder: Path, outside: Path) -> set[str]:
    """A random tree in `folder` (perhaps none at all); returns the names its manifest lists (empty: none valid)."""
    if rng.random() < 0.15:
        return set()  # no folder: a new set
    folder.mkdir(parents=True, exist_ok=True)
    names = rng.sample(NAMES, rng.randint(0, 6))
    for name in names:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(rng.randbytes(rng.randint(0, 40)))
    if rng.random() < 0.2:
        (folder / "link").symlink_to(outside)
    if rng.random() < 0.1:
        (folder / "empty_dir").mkdir(exist_ok=True)
    mode = rng.choice(["none", "all", "subset", "extra", "other tool", "not json", "not a list"])
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() and not p.is_symlink())
    listed: list = {"none": [], "all": files, "subset": files[: len(files) // 2], "extra": files + ["ghost.csv"],
                    "other tool": files, "not json": files, "not a list": files}[mode]
    if mode == "none":
        return set()
    text = json.dumps({"tool": "other" if mode == "other tool" else "vsj-cosim", "format": 1,
                       "files": "x" if mode == "not a list" else listed})
    (folder / MANIFEST).write_text(text[: len(text) // 2] if mode == "not json" else text)
    return set(listed) if mode in ("all", "subset", "extra") else set()


def _snapshot(folder: Path) -> dict[str, bytes]:
    if not folder.is_dir():
        return {}
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and not p.is_symlink()}


def one_case(rng: random.Random, root: Path) -> tuple[str, str | None]:
    """('refused' | 'replaced', a finding or None) for one random tree under root (emptied first)."""
    from vsj_cosim.errors import ScenarioError  # noqa: PLC0415
    from vsj_cosim.output.resultset import ResultSet  # noqa: PLC0415

    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    outside = root / "outside.txt"
    outside.write_text("not yours")
    out, sibling = root / "out", root / "out-interrupted"
    listed = {out: _tree(rng, out, outside), sibling: _tree(rng, sibling, outside)}
    before = {out: _snapshot(out), sibling: _snapshot(sibling)}
    interrupted = rng.random() < 0.4
    outcome = "replaced"
    try:
        rs = ResultSet(out)
        try:
            rs.path("results.csv").write_text("time [s]\n0\n")
            if interrupted:
                rs.divert("-interrupted")
            rs.commit()
        finally:
            rs.discard()
    except ScenarioError as exc:
        outcome = "refused"
        if "\n" in str(exc):
            return outcome, f"a multi-line error: {exc!r}"
        if {f: _snapshot(f) for f in before} != before:
            return outcome, "refused, yet the folders changed"
    except Exception as exc:  # noqa: BLE001 - the finding itself
        return "error", f"{type(exc).__name__}: {exc}"
    if outside.read_text() != "not yours":
        return outcome, "a file outside the output folder was changed"
    for folder, files in before.items():
        now = _snapshot(folder)
        for name, data in files.items():
            if name not in listed[folder] | {MANIFEST} and now.get(name) != data:  # the manifest is the set's
                return outcome, f"{folder.name}/{name} was deleted or changed but not listed in a manifest"
    return outcome, None


def fuzz(cases: int, seed: int, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for i in range(cases):
            outcome, finding = one_case(rng, Path(tmp) / "case")
            report.cases += 1
            report.refused += outcome == "refused"
            report.replaced += outcome == "replaced"
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 500, argv)
    report = fuzz(args.cases, args.seed)
    return harness.finish(f"{report.cases} cases: {report.replaced} replaced, {report.refused} refused, "
                          f"{len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
