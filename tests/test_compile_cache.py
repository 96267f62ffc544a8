"""The one compile-and-cache step of the run-time C libraries (fmubuild.toolchain.cached_library: the compiled
stepping loop and the CSV formatter): compiled once per inputs, reused, recompiled when an input changes, a
compiler error reported with its command and output, nothing half-written left in place."""
from __future__ import annotations

import ctypes

import pytest

from vsj_cosim.fmubuild.toolchain import CompileFailed, any_compiler, cached_library

FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]


@pytest.fixture
def cc():
    found = any_compiler()
    if found is None:
        pytest.skip("no C compiler")
    return found


def test_a_library_is_compiled_once_per_inputs(tmp_path, cc):
    src = tmp_path / "twice.c"
    src.write_text("int twice(int x) { return 2 * x; }\n")
    out = tmp_path / "cache"
    lib = cached_library(out, "twice", cc, FLAGS, src, [], [src.read_bytes()])
    assert ctypes.CDLL(str(lib)).twice(21) == 42
    built = lib.stat().st_mtime_ns
    assert cached_library(out, "twice", cc, FLAGS, src, [], [src.read_bytes()]) == lib
    assert lib.stat().st_mtime_ns == built  # reused, not compiled again
    src.write_text("int twice(int x) { return x + x; }\n")
    changed = cached_library(out, "twice", cc, FLAGS, src, [], [src.read_bytes()])
    assert changed != lib and changed.is_file()


def test_a_compile_error_names_the_command_and_leaves_no_library(tmp_path, cc):
    src = tmp_path / "broken.c"
    src.write_text("int broken(void) { return undeclared; }\n")
    with pytest.raises(CompileFailed) as info:
        cached_library(tmp_path / "cache", "broken", cc, FLAGS, src, [], [src.read_bytes()])
    assert "undeclared" in info.value.output and str(src) in " ".join(info.value.command)
    assert not list((tmp_path / "cache").glob("*.so"))
