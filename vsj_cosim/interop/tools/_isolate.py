"""Run an engine in a child Python process.

libcosim 0.11.2 (libcosimpy 0.0.6) lets a C++ exception escape a worker thread when an FMU returns
fmi2Error during initialization: std::terminate aborts the whole process. Running it in a child
keeps that from killing the caller and turns the abort into an EngineError with the engine's output.
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

from . import EngineError

ROOT = Path(__file__).resolve().parents[2]


def run_in_child(module: str, function: str, kwargs: dict, timeout: float = 600.0):
    with tempfile.TemporaryDirectory(prefix="vsj-engine-") as tmp:
        inp, out = Path(tmp) / "in.pkl", Path(tmp) / "out.pkl"
        inp.write_bytes(pickle.dumps((module, function, kwargs)))
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
        proc = subprocess.run([sys.executable, "-m", __name__, str(inp), str(out)], env=env,
                              capture_output=True, text=True, timeout=timeout)
        output = (proc.stdout + proc.stderr).splitlines()
        if proc.returncode != 0 or not out.is_file():
            tail = "\n  ".join(output[-25:])
            how = f"was killed by signal {-proc.returncode}" if proc.returncode < 0 else \
                f"exited with status {proc.returncode}"
            raise EngineError(f"{module} run {how}; its output:\n  {tail}")
        ok, payload = pickle.loads(out.read_bytes())
        if not ok:
            raise payload
        payload.log = output + payload.log
        return payload


def _child(inp: Path, out: Path) -> None:
    import importlib
    module, function, kwargs = pickle.loads(inp.read_bytes())
    try:
        result = (True, getattr(importlib.import_module(module), function)(**kwargs))
    except Exception as exc:  # sent back and re-raised in the parent
        result = (False, exc)
    out.write_bytes(pickle.dumps(result))


if __name__ == "__main__":
    _child(Path(sys.argv[1]), Path(sys.argv[2]))
