"""Rewrite one generated block of docs/performance.md (between <!-- NAME:begin --> and <!-- NAME:end -->)."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"


def write_block(name: str, text: str, command: str, doc: Path = DOC) -> None:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    content = doc.read_text() if doc.is_file() else "# Performance\n"
    if begin not in content:
        content = content.rstrip("\n") + f"\n\n{begin}\n{end}\n"
    head, rest = content.split(begin, 1)
    _old, tail = rest.split(end, 1)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    doc.write_text(f"{head}{begin}\nLatest run ({stamp}), made by `{command}`:\n\n{text}\n{end}{tail}")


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
