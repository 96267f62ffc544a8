"""The `vsj-cosim` command line: main.py parses, commands/ holds one module per subcommand."""
