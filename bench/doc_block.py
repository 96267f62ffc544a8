"""Rewrite one generated block of docs/performance.md (between <!-- NAME:begin --> and <!-- NAME:end -->)."""
from __future__ import annotations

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
