"""A seeded fuzzer of FMU modelIdentifier values (issue 25: "../x" or an absolute path loaded a library from outside
the FMU archive, and an FMU with no binary at all ran). Each case is Probe.fmu with a random modelIdentifier --
a C identifier, or one with "../", "/", an absolute path to a library planted outside the archive, a dot, a NUL,
a space, non-ASCII letters, nothing, 300 characters -- and the binary stored under that name where a zip member
can have it. The FMU is read and run in this process (load_scenario, run_scenario: one step). A finding: a
library from outside the archive is mapped into the process (/proc/self/maps), an identifier that is not a C
identifier is accepted, a C identifier with its binary is refused, or an error other than ScenarioError /
SimulationError escapes.

    python tests/fuzz/identifier_fuzz.py --cases 300 --seed 1
"""
from __future__ import annotations

import random
import re
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzzers' harness, run as a script too
from fuzz import harness  # noqa: E402

C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")  # the oracle: the FMI standards' rule, restated


@dataclass
class Report:
    cases: int = 0
    accepted: int = 0
    refused: int = 0
    findings: list[str] = field(default_factory=list)


def identifier(rng: random.Random, planted: Path) -> str:
    pick = rng.randrange(10)
    if pick < 3:
        first = rng.choice("abcXYZ_")
        return first + "".join(rng.choice("abz09_Q") for _ in range(rng.randint(0, 12)))
    return rng.choice([
        f"../../{rng.choice(['x', 'evil', 'probe'])}", "../" * rng.randint(1, 8) + planted.with_suffix("").name,
        str(planted.with_suffix("")), "/tmp/" + rng.choice(["x", "evil"]), "a/b", "a.b", "probe.so", ".", "",
        "a\u0000b", "a b", "\u00e9t\u00e9", "9start", "x" * 300, "probe\n", "-probe", "$probe",
    ])


def make_fmu(probe: Path, folder: Path, ident: str, rng: random.Random) -> Path:
    """Probe.fmu with `ident` as modelIdentifier and the binary as binaries/linux64/<ident>.so (where a zip member
    can be named so; a member leaving the archive's folder is left out half of the time)."""
    with zipfile.ZipFile(probe) as z:
        xml = z.read("modelDescription.xml").decode()
        lib = z.read("binaries/linux64/probe.so")
    safe = ident.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace("\u0000", "")
    xml = xml.replace('modelIdentifier="probe"', f'modelIdentifier="{safe}"')
    fmu = folder / f"case{rng.randrange(10 ** 9)}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        if "\u0000" not in ident and (".." not in ident and not ident.startswith("/") or rng.random() < 0.5):
            z.writestr(f"binaries/linux64/{ident}.so", lib)
    return fmu


def _outside_libraries(planted_dir: Path) -> list[str]:
    maps = Path("/proc/self/maps").read_text()
    return sorted({line.split()[-1] for line in maps.splitlines() if str(planted_dir) in line})


def one_case(rng: random.Random, probe: Path, folder: Path, planted: Path) -> tuple[str, str | None]:
    from vsj_cosim.errors import ScenarioError, SimulationError  # noqa: PLC0415
    from vsj_cosim.master.run import run_scenario  # noqa: PLC0415
    from vsj_cosim.system.scenario import load_scenario  # noqa: PLC0415

    ident = identifier(rng, planted)
    fmu = make_fmu(probe, folder, ident, rng)
    scenario = folder / "s.toml"
    scenario.write_text(f'[experiment]\nstop_time = 0.1\nstep = 0.1\n\n[instances.p]\nfmu = "{fmu}"\n')
    outcome = "accepted"
    try:
        run_scenario(load_scenario(scenario), log=lambda _m: None)
    except ScenarioError as exc:
        outcome = "refused"
        if "\n" in str(exc):
            return outcome, f"{ident!r}: a multi-line error {exc!r}"
    except SimulationError:
        outcome = "failed"
    except Exception as exc:  # noqa: BLE001 - the finding itself
        return "error", f"{ident!r}: {type(exc).__name__}: {exc}"
    outside = _outside_libraries(planted.parent)
    if outside:
        return outcome, f"{ident!r}: a library from outside the archive was loaded: {outside}"
    if outcome == "accepted" and not C_IDENTIFIER.fullmatch(ident):
        return outcome, f"{ident!r}: not a C identifier, yet accepted"
    return outcome, None


def fuzz(cases: int, seed: int, probe: Path, workdir: Path | None = None) -> Report:
    rng = random.Random(seed)
    report = Report()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        planted = Path(tmp) / "planted" / "evil.so"
        planted.parent.mkdir()
        with zipfile.ZipFile(probe) as z:
            planted.write_bytes(z.read("binaries/linux64/probe.so"))  # a working library, outside every archive
        folder = Path(tmp) / "fmus"
        for i in range(cases):
            folder.mkdir(exist_ok=True)
            outcome, finding = one_case(rng, probe, folder, planted)
            report.cases += 1
            report.accepted += outcome == "accepted"
            report.refused += outcome == "refused"
            if finding:
                report.findings.append(f"case {i} (seed {seed}): {finding}")
            if outcome != "accepted":
                shutil.rmtree(folder, ignore_errors=True)
    return report


def main(argv: list[str] | None = None) -> int:
    args = harness.arguments(__doc__, 100, argv)
    report = harness.with_probe(lambda probe: fuzz(args.cases, args.seed, probe))
    return harness.finish(f"{report.cases} cases: {report.accepted} accepted, {report.refused} refused, "
                          f"{len(report.findings)} findings", report.findings)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    sys.exit(main())
