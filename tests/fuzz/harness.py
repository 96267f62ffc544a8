"""What the seeded fuzzers of issue 25 share: their command line (--cases, --seed), the Probe FMU most of them
drive, the count of exit codes the command-line ones keep, and the closing summary (exit 1 on any finding).

A fuzzer is run as a script (`python tests/fuzz/NAME_fuzz.py --cases N --seed S`) or imported by the tests
(`from fuzz import NAME_fuzz`); either way it reaches this module as `fuzz.harness`, tests/ on the path."""
from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TypeVar

TESTS = Path(__file__).resolve().parents[1]
R = TypeVar("R")


@dataclass
class ExitCodes:
    """The report of a fuzzer of commands: how many cases, the exit status of each, and what was found."""
    cases: int = 0
    exit_codes: dict[int, int] = field(default_factory=dict)
    findings: list[str] = field(default_factory=list)

    def add(self, case: int, seed: int, code: int, finding: str) -> None:
        self.cases += 1
        self.exit_codes[code] = self.exit_codes.get(code, 0) + 1
        if finding:
            self.findings.append(f"case {case} (seed {seed}): {finding}")


def arguments(doc: str, cases: int, argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--cases", type=int, default=cases)
    ap.add_argument("--seed", type=int, default=1)
    return ap.parse_args(argv)


def with_probe(run: Callable[[Path], R]) -> R:
    """run(Probe.fmu), the FMU built into a temporary folder for the length of the call."""
    sys.path.insert(0, str(TESTS))
    from fmus_src.testfmus import build_test_fmu  # noqa: PLC0415

    with tempfile.TemporaryDirectory() as tmp:
        return run(build_test_fmu("Probe", Path(tmp)))


def probe_main(doc: str, cases: int, fuzz: Callable[[int, int, Path], ExitCodes], argv: list[str] | None) -> int:
    """The whole main of a fuzzer of commands on Probe that counts exit codes (disk, realtime, tune)."""
    args = arguments(doc, cases, argv)
    report = with_probe(lambda probe: fuzz(args.cases, args.seed, probe))
    return finish(f"{report.cases} cases, exit codes {report.exit_codes}, {len(report.findings)} findings",
                  report.findings)


def finish(summary: str, findings: list[str]) -> int:
    """Print the summary and the first 20 findings; the script's exit status."""
    print(summary)
    for line in findings[:20]:
        print("  " + line)
    return 1 if findings else 0
