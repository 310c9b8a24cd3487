"""The pure core: path geometry, the TFL law and its supervisor, the metrics and the verdict.

Pure functions of numbers (numpy at most): nothing here imports plants, back-ends, the
FMU tooling, the loader, the command line or the output modules.
"""
