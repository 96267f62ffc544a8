"""Capture what native code writes to the process's stdout/stderr (file descriptors 1 and 2).

ECOS and libcosim log through spdlog/boost straight to the C file descriptors, so Python-level
redirection cannot see an FMU's fmi2Error message; a temporary file behind fd 1 and 2 can.
"""
from __future__ import annotations

import os
import sys
import tempfile
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def native_output(lines: list[str]) -> Iterator[None]:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            try:
                libc_flush()
            finally:
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                os.close(saved[0])
                os.close(saved[1])
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", "replace").splitlines())


def libc_flush() -> None:
    """Flush C stdio buffers so that buffered native output lands in the capture file."""
    import ctypes
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
