"""python -m vsj_cosim.cli: the same as the `vsj-cosim` command."""
import sys

from .app import main

sys.exit(main())
