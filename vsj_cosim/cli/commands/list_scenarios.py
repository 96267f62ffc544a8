"""vsj-cosim list: the shipped scenarios with one-line descriptions."""
from __future__ import annotations

import argparse
import tomllib

from .common import scenarios_dir


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="list the shipped scenarios with one-line descriptions",
                       description="List scenarios/*.toml: name, the paper's figures they reproduce, description.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rows = []
    for path in sorted(scenarios_dir().glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            rows.append((path.stem, "", f"(unreadable: {exc})"))
            continue
        rows.append((path.stem, str(data.get("paper", "")), str(data.get("description", ""))))
    if not rows:
        print(f"no scenarios in {scenarios_dir()}")
        return 0
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'scenario':<{w0}}  {'paper':<{w1}}  description")
    for name, paper, desc in rows:
        print(f"{name:<{w0}}  {paper:<{w1}}  {desc}")
    print(f"\nrun one with: vsj-cosim run scenarios/<scenario>.toml   (files in {scenarios_dir()})")
    return 0
