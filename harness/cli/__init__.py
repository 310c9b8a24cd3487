"""The command line `tfl-harness` (entry point `harness.cli.main:main`): parses arguments and
calls the modules that do the work; one module per command (`register` adds its parser)."""
