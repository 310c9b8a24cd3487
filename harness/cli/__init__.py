"""The command line `tfl-harness`: parses arguments and calls the modules that do the work."""

from harness.cli.main import main

__all__ = ["main"]
