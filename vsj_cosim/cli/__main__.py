"""python -m vsj_cosim.cli: the same as the `vsj-cosim` command."""
from .app import entry

entry()
