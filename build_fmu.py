#!/usr/bin/env python3
"""Build the project's FMUs from fmu_src/ with the machine's C compiler (the builder is the package
module vsj_cosim.fmubuild; this is its entry point in a checkout, writing into build/fmus/).

    python build_fmu.py                 # build every FMU into build/fmus/
    python build_fmu.py VSJPlant --force
    python build_fmu.py --sanitize      # ASan + UBSan build into build/fmus-asan/
    python build_fmu.py --fmi-version 3 # FMI 3.0 co-simulation FMUs into build/fmus-fmi3/ (-asan likewise)
    python build_fmu.py --out DIR       # anywhere else
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))  # works from a checkout whether or not the package is installed

from vsj_cosim.fmubuild.builder import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(default_dir=ROOT / "build" / "fmus"))
