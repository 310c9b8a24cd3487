"""tfl-harness: validation harness for the TFL path-following controller of Cardoso et al. (2021).

Layers, each a subpackage, imports running downwards only:
`core` (geometry, the TFL law and supervisor, metrics: pure numbers), `cases` (the YAML
loader and schema), `plants` (fidelity levels), `backends` (controller back-ends),
`sim` (the run loop), `fmu` (the FMUs' table, build, checks and exports), `analysis`
(level comparison, benchmarks), `output` (tables, plots, videos) and `cli`.
"""

__version__ = "0.1.0"
