"""The harness's version: one place, read by the package build (pyproject.toml), the CLI's
`--version`, the FMUs' model description and the wheel's cache folder."""

__version__ = "0.1.0"
