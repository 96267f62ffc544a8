"""The `vsj-cosim` command line: app.py parses and dispatches, commands/ holds one module per subcommand,
runner.py what `run` does."""
from .app import build_parser, entry, main

__all__ = ["build_parser", "entry", "main"]
