"""Building the project's FMUs from fmu_src/: model.toml is the one source of truth for each FMU's
variables; from it come the C storage and value references (model_vars.h), modelDescription.xml and
the FMU's documentation page. FMI 2.0 (default) or FMI 3.0 co-simulation (`fmi_version=3`: the same
sources through fmi3_layer.c, xml_fmi3.py). An explicit, cached step: nothing here runs when a scenario is parsed."""
from __future__ import annotations

from .builder import build_all, default_out, load_model, model_folders, model_names
from .spec import BuildError
from .toolchain import RELEASE_FLAGS, SANITIZE_FLAGS, WARN_FLAGS, find_compiler, fmpy_include_dir

__all__ = ["BuildError", "RELEASE_FLAGS", "SANITIZE_FLAGS", "WARN_FLAGS", "build_all", "default_out",
           "find_compiler", "fmpy_include_dir", "load_model", "model_folders", "model_names"]
