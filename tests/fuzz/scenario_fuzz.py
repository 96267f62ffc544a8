"""A seeded mutation fuzzer of scenario files: each mutation of a shipped scenario (a value replaced by a
hostile one, a key deleted or added, a table nested deep, the text itself cut or flipped, an override added)
goes through `vsj-cosim validate` in-process; every outcome must be exit 0 or 2 with, for 2, one message
line and no traceback. Anything else -- an exception escaping main(), another exit code, a traceback or a
multi-line error -- is a crash, kept with the seed and mutation that reproduce it.

    python tests/fuzz/scenario_fuzz.py --mutations 5000 --seed 1     # a longer run (about 60 mutations/s)

tests/test_reliability_fuzz.py runs a few hundred in CI. Figures: docs/reliability.md."""
from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math
import random
import shutil
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]

HOSTILE: list[Any] = [
    0, -1, 1, 2 ** 31, -2 ** 31 - 1, 2 ** 63, 10 ** 400, -10 ** 400, 0.0, -0.0, 1e-300, 1e-12, 1e308, -1e308,
    math.inf, -math.inf, math.nan, True, False, "", "a\u0000b", "..", "../../x", "/etc/passwd", "a/b", "x" * 5000,
    "a" * 3000 + ".fmu", "/bin/ls", "plant.tau_L", "plant.", ".x", "a.b.c", "ctl.*", "\u00e9\u4e2d\U0001f600", "VSJPlant", "nowhere.fmu",
    [], [1], [[1]], ["a", 1], [None], {}, {"a": 1}, {"kind": "step"}, [{"a": [1]}],
]


@dataclass
class Crash:
    scenario: str
    mutation: str
    detail: str


@dataclass
class Report:
    tried: int = 0
    exit_codes: dict[int, int] = field(default_factory=dict)
    crashes: list[Crash] = field(default_factory=list)
    seconds: float = 0.0


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (a tuple of keys / indices) to a node of the parsed TOML tree."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


def _get(tree: Any, path: tuple) -> Any:
    for key in path:
        tree = tree[key]
    return tree


def _hostile(rng: random.Random, old: Any) -> Any:
    choice = rng.random()
    if isinstance(old, (int, float)) and not isinstance(old, bool) and choice < 0.4:
        factor = rng.choice([-1, 0, 1e-12, 1e12, 1e300, 10 ** 30, 1 + 1e-9])
        try:
            return old * factor
        except OverflowError:
            return 10 ** 400
    if isinstance(old, str) and choice < 0.3:
        return rng.choice([old + ".x", old[:-1], old.upper(), old + "\u0000", "../" + old, old * 50])
    if choice < 0.45:
        depth = rng.choice([2, 10, 200, 5000, 100_000])
        nested: Any = rng.choice([1, "x"])
        for _ in range(min(depth, 60)):  # deeper nesting is a text mutation (_mutate_text)
            nested = [nested] if rng.random() < 0.5 else {"a": nested}
        return nested
    # a copy: HOSTILE's lists and tables are shared, and a later mutation of one in place would change the
    # constant (and a value set into itself made a cycle: RecursionError in toml_text)
    return copy.deepcopy(rng.choice(HOSTILE))


def _mutate_tree(rng: random.Random, tree: dict) -> str:
    paths = [p for p in _paths(tree) if p]
    path = rng.choice(paths)
    parent, key = _get(tree, path[:-1]), path[-1]
    op = rng.random()
    if op < 0.6:
        parent[key] = _hostile(rng, parent[key])
        return f"set {'.'.join(map(str, path))} = {_short(parent[key])}"
    if op < 0.75:
        del parent[key]
        return f"delete {'.'.join(map(str, path))}"
    if op < 0.9 and isinstance(parent, dict):
        new = rng.choice(["colour", "kind", "fmu", "parameters", "step", "x.y", ""])
        parent[new] = _hostile(rng, None)
        return f"add {'.'.join(map(str, path[:-1] + (new,)))} = {_short(parent[new])}"
    if isinstance(parent, list):
        parent.append(parent[key])
        return f"duplicate {'.'.join(map(str, path))}"
    parent[key] = [parent[key]]
    return f"wrap {'.'.join(map(str, path))} in an array"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) < 60 else text[:57] + "..."


def toml_text(value: Any) -> str:
    """TOML for a value (inline tables and arrays, so any tree is one `key = value` per top-level key)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_text(v)}" for k, v in value.items()) + "}"
    return json.dumps(str(value))


def document(tree: dict) -> str:
    return "".join(f"{json.dumps(str(k))} = {toml_text(v)}\n" for k, v in tree.items())


def _mutate_text(rng: random.Random, text: str) -> tuple[str, str]:
    op = rng.random()
    if op < 0.3:
        cut = rng.randrange(len(text))
        return text[:cut], f"truncate at {cut}"
    if op < 0.6:
        i = rng.randrange(len(text))
        ch = rng.choice(["[", "]", "{", "=", '"', "\\", "\u0000", "\n", "#", ".", "'", "\udcff"])
        return text[:i] + ch + text[i + 1:], f"replace char {i} by {ch!r}"
    if op < 0.8:
        depth = rng.choice([1000, 100_000])
        return text + f"\ndeep = {'[' * depth}{']' * depth}\n", f"append an array nested {depth} deep"
    i = rng.randrange(len(text))
    return text[:i] + text[i:][::-1][: rng.randrange(1, 40)] + text[i:], f"insert reversed text at {i}"


def _override(rng: random.Random, tree: dict) -> list[str]:
    instances = list(tree.get("instances", {})) if isinstance(tree.get("instances"), dict) else []
    head = rng.choice(instances + ["experiment", "ghost"]) if instances else "experiment"
    key = rng.choice(["step", "stop_time", "start_time", "tau_L", "Ts", "mode", "parameters.x", "x.y"])
    value = rng.choice(["1e-12", "0", "-1", "1" + "0" * 400, "nan", "inf", '"a"', "[1]", "{a=1}", "true", "abc",
                        "[" * 3000 + "]" * 3000])
    return ["--set", f"{head}.{key}={value}"]


def run_validate(path: Path, extra: list[str]) -> tuple[int | None, str, str]:
    from vsj_cosim.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: int | None = main(["validate", str(path), *extra])
        except SystemExit as exc:  # argparse on a bad option: a usage message and exit 2
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:  # noqa: BLE001 - exactly what the fuzzer looks for
            import traceback

            return None, out.getvalue(), err.getvalue() + "".join(traceback.format_exception(exc))
    return code, out.getvalue(), err.getvalue()


def check(code: int | None, err: str) -> str:
    """'' for an acceptable outcome, else what is wrong with it."""
    if code is None:
        return "an exception escaped main(): " + err.strip().splitlines()[-1]
    if code not in (0, 2):
        return f"exit status {code}: {err.strip()[-300:]}"
    if "Traceback" in err:
        return "a traceback on stderr"
    if code == 2 and err.count("\n") != 1 and not err.startswith("usage:"):
        return f"{err.count(chr(10))} lines of error: {err[:300]!r}"
    return ""


def fuzz(mutations: int, seed: int, workdir: Path | None = None) -> Report:
    """`mutations` mutations of the shipped scenarios, reproducible from `seed`."""
    report = Report()
    sources = sorted((ROOT / "scenarios").glob("*.toml"))
    texts = {p.name: p.read_text(encoding="utf-8") for p in sources}
    trees = {name: tomllib.loads(text) for name, text in texts.items()}
    rng = random.Random(seed)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="scenario-fuzz-", dir=workdir) as tmp:
        folder = Path(tmp) / "scenarios"
        shutil.copytree(ROOT / "scenarios", folder)  # relative paths in the files (input tables) still resolve
        target = folder / "mutant.toml"
        for n in range(mutations):
            name = rng.choice(sorted(texts))
            extra: list[str] = []
            kind = rng.random()
            if kind < 0.7:
                tree = copy.deepcopy(trees[name])
                what = "; ".join(_mutate_tree(rng, tree) for _ in range(rng.choice([1, 1, 2, 3])))
                text = document(tree)
            elif kind < 0.9:
                text, what = _mutate_text(rng, texts[name])
            else:
                text, extra = texts[name], _override(rng, trees[name])
                what = " ".join(extra)[:80]
            target.write_bytes(text.encode("utf-8", errors="surrogateescape"))
            code, _out, err = run_validate(target, extra)
            report.tried += 1
            report.exit_codes[code if code is not None else -1] = report.exit_codes.get(
                code if code is not None else -1, 0) + 1
            problem = check(code, err)
            if problem:
                report.crashes.append(Crash(name, f"#{n} {what}", problem))
    report.seconds = time.perf_counter() - t0
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mutations", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    report = fuzz(args.mutations, args.seed)
    print(f"{report.tried} mutations (seed {args.seed}) in {report.seconds:.1f} s; exit codes "
          f"{dict(sorted(report.exit_codes.items()))}; {len(report.crashes)} crash(es)")
    for c in report.crashes[:50]:
        print(f"  {c.scenario} {c.mutation}: {c.detail}")
    return 1 if report.crashes else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
