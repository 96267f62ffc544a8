"""The VSJPlant C code under AddressSanitizer + UndefinedBehaviorSanitizer: `build_fmu.py --sanitize`
builds build/fmus-asan/, and a child pytest drives that build through the FMI/misuse cases
(test_plant_fmi.py) and crank dynamics against the oracle; likewise the FMI 3.0 layer
(`--fmi-version 3 --sanitize`, test_fmi3.py) and the FMU state cases of both versions
(test_plant_state.py). The ASan runtime must be preloaded into the (uninstrumented) Python process;
libubsan is a NEEDED dependency of the sanitized binary. Leak detection is off: CPython itself does
not free everything at exit. UBSan does not recover (-fno-sanitize-recover=all), so any finding
aborts the child and fails this test."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from vsj_cosim import fmubuild
from conftest import ROOT


def sanitizer_runtime(name: str) -> Path | None:
    try:
        cc = fmubuild.find_compiler()
    except fmubuild.BuildError:
        return None
    out = subprocess.run([cc, f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()
    path = Path(out)
    return path.resolve() if path.is_absolute() and path.exists() else None


@pytest.fixture(scope="module")
def asan_build() -> Path:
    if os.environ.get("VSJ_FMU_DIR"):
        pytest.skip("already running against a prebuilt FMU folder (VSJ_FMU_DIR)")
    missing = [n for n in ("libasan.so", "libubsan.so") if sanitizer_runtime(n) is None]
    if missing:
        pytest.skip(f"sanitizer runtime {missing} not found by the C compiler (install libasan/libubsan, "
                    "e.g. apt-get install gcc)")
    fmubuild.build_all(["VSJPlant"], sanitize=True, log=lambda _m: None)
    return fmubuild.default_out(sanitize=True)


@pytest.fixture(scope="module")
def asan_build_fmi3(asan_build) -> Path:
    """All three FMUs sanitized, FMI 3.0 and FMI 2.0 (test_fmi3.py compares the two builds)."""
    names = ["VSJPlant", "VSJSignal", "VSJStiffnessController"]
    fmubuild.build_all(names, sanitize=True, log=lambda _m: None)
    fmubuild.build_all(names, sanitize=True, log=lambda _m: None, fmi_version=3)
    return fmubuild.default_out(sanitize=True, fmi_version=3)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_sanitized_binary_is_instrumented(asan_build, asan_build_fmi3, fmi_version):
    folder, binary = (asan_build, "linux64") if fmi_version == 2 else (asan_build_fmi3, "x86_64-linux")
    with zipfile.ZipFile(folder / "VSJPlant.fmu") as z:
        names = z.namelist()
        binary = z.read(f"binaries/{binary}/VSJPlant.so")
    assert b"__asan_init" in binary and b"__ubsan_handle_" in binary
    assert f"sources/fmi{fmi_version}_layer.c" in names


def sanitizer_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update({
        "LD_PRELOAD": str(sanitizer_runtime("libasan.so")),
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1:detect_stack_use_after_return=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
    } | extra)
    return env


BROKEN_C = """
#include <stdlib.h>
#define API __attribute__((visibility("default")))
API int heap_overflow(int i) { int *p = malloc(4 * sizeof *p); int v = p[i]; free(p); return v; }
API int signed_overflow(int i) { return i + 2147483647; }
"""


@pytest.mark.parametrize("call, findings", [
    # UBSan's object-size check may report the overflow before ASan does: either counts.
    ("heap_overflow(4)", ["AddressSanitizer: heap-buffer-overflow", "runtime error: load of address"]),
    ("signed_overflow(1)", ["runtime error: signed integer overflow"])])
def test_the_harness_catches_a_deliberate_bug(asan_build, tmp_path, call, findings):
    """Same flags and runtime setup as below on a throwaway library with a bug: the child must
    die with the sanitizer's report (so a clean run of the FMU means something)."""
    (tmp_path / "broken.c").write_text(BROKEN_C)
    cc = fmubuild.find_compiler()
    subprocess.run([cc, *fmubuild.SANITIZE_FLAGS, "-o", str(tmp_path / "broken.so"), str(tmp_path / "broken.c")],
                   check=True)
    code = f"import ctypes; lib = ctypes.CDLL({str(tmp_path / 'broken.so')!r}); print(lib.{call})"
    result = subprocess.run([sys.executable, "-c", code], env=sanitizer_env(), capture_output=True, text=True)
    assert result.returncode != 0 and any(f in result.stderr for f in findings), result.stderr[-2000:]


@pytest.mark.slow
def test_fmi_cases_and_dynamics_under_asan_and_ubsan(asan_build):
    env = sanitizer_env(VSJ_FMU_DIR=str(asan_build))
    tests = ["tests/test_plant_fmi.py", "tests/test_plant_dynamics.py::test_crank_under_load_matches_oracle",
             "tests/test_plant_dynamics.py::test_deflection_stop_limits_psi",
             "tests/test_plant_energy.py::test_energy_balance"]
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    report = result.stdout[-3000:] + result.stderr[-3000:]
    assert result.returncode == 0, report
    assert "AddressSanitizer" not in result.stderr and "runtime error" not in result.stderr, report
    assert " passed" in result.stdout and "skipped" not in result.stdout.split("\n")[-2], report


@pytest.mark.slow
def test_fmi3_cases_and_dynamics_under_asan_and_ubsan(asan_build, asan_build_fmi3):
    """test_fmi3.py whole (misuse of every kind, closed loop, simulate_fmu) against the sanitized FMI 3.0
    build, compared with the sanitized FMI 2.0 build, test_plant_state.py (FMU states, reset,
    logging) and test_plant_me.py (the Model Exchange interface, its misuse and random call sequences)
    against both."""
    env = sanitizer_env(VSJ_FMU_DIR=str(asan_build), VSJ_FMU3_DIR=str(asan_build_fmi3))
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_fmi3.py",
                             "tests/test_plant_state.py", "tests/test_plant_me.py"],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    report = result.stdout[-3000:] + result.stderr[-3000:]
    assert result.returncode == 0, report
    assert "AddressSanitizer" not in result.stderr and "runtime error" not in result.stderr, report
    assert " passed" in result.stdout and "skipped" not in result.stdout.split("\n")[-2], report
