"""vsj-cosim list: the shipped scenarios with one-line descriptions."""
from __future__ import annotations

import argparse
import tomllib

from .common import scenarios_dir, shipped_names


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="list the shipped scenarios with one-line descriptions",
                       description="List the shipped scenarios (scenarios/*.toml and its sub-folders, by the name run "
                                   "takes): name, the paper's figures they reproduce, description.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rows = []
    for name in shipped_names():  # sub-folders too: robustness/mismatch_sine
        path = scenarios_dir() / f"{name}.toml"
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            rows.append((name, "", f"(unreadable: {exc})"))
            continue
        rows.append((name, str(data.get("paper", "")), str(data.get("description", ""))))
    if not rows:
        print(f"no scenarios in {scenarios_dir()}")
        return 0
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'scenario':<{w0}}  {'paper':<{w1}}  description")
    for name, paper, desc in rows:
        print(f"{name:<{w0}}  {paper:<{w1}}  {desc}")
    # by name: a path like scenarios/x.toml works only from the checkout's top folder
    print(f"\nrun one by its name, from any folder: vsj-cosim run <scenario>   (e.g. vsj-cosim run {rows[0][0]}; "
          f"the files are in {scenarios_dir()})")
    return 0
