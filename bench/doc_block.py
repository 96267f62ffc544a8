"""Rewrite one generated block of docs/performance.md (between <!-- NAME:begin --> and <!-- NAME:end -->)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"


def commit() -> str:
    """The checkout's commit, with '+changes' when the work tree differs from it: what a figure measured."""
    root = DOC.parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short=10", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown commit"
    return f"commit {head}{' +changes' if dirty else ''}"


def stamp() -> str:
    """When, at which commit and under which load a figure was made."""
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    return f"{when}, {commit()}, {load_note().lower()}"


def write_block(name: str, text: str, command: str, doc: Path = DOC) -> None:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    content = doc.read_text() if doc.is_file() else "# Performance\n"
    if begin not in content:
        content = content.rstrip("\n") + f"\n\n{begin}\n{end}\n"
    head, rest = content.split(begin, 1)
    _old, tail = rest.split(end, 1)
    doc.write_text(f"{head}{begin}\nLatest run ({stamp()}), made by `{command}`:\n\n{text}\n{end}{tail}")
    print(f"rewrote the block {name} of {doc.relative_to(DOC.parents[1]) if doc.is_relative_to(DOC.parents[1]) else doc}")


def verdict(value: float, target: float, better: str = "lower") -> str:
    """'met' or 'missed', computed from the figure and its target, never typed."""
    ok = value <= target if better == "lower" else value >= target
    return "met" if ok else "missed"


def verdict_of_two(median_ratio: float, min_ratio: float, target: float) -> str:
    """A verdict that a noisy machine cannot fake: 'met' when the ratio of the medians and the ratio of the
    minima are both within the target, 'missed' when both are beyond it, 'undecided (noise)' when they
    straddle it: the spread between them is the noise, and a figure inside it decides nothing."""
    a, b = median_ratio <= target, min_ratio <= target
    return "met" if a and b else ("missed" if not (a or b) else "undecided (noise)")


def load_note() -> str:
    """The machine's load when a benchmark ends (its figures depend on it), without a final period."""
    return f"Load average (1 min) at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"


def publish(name: str, lines: list[str], write_doc: bool, script: str) -> str:
    """Print a benchmark's report; with --write-doc also into its block `name` of docs/performance.md."""
    text = "\n".join(lines)
    print(text)
    if write_doc:
        write_block(name, text, f"python bench/{script} " + " ".join(sys.argv[1:]))
    return text
