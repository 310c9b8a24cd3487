"""tfl-harness: validation harness for the TFL path-following controller of Cardoso et al. (2021).

Layers, each a subpackage, imports running downwards only (`tests/test_layers.py`; the rules
and the names are in docs/architecture.md), bottom to top:
`core` (geometry, the TFL law and supervisor, metrics: pure numbers), `requirements` (STL),
`cases` (the YAML loader and schema, the fidelity levels' table, scenario spaces), `plants`
(the fidelity levels' models), `fmu` (the FMUs' variable table and build), `backends`
(controller back-ends), `sim` (the simulation API: the scalar and batch engines), `analysis`
(level comparison, benchmarks), `fmu_tools` (back-to-back, fuzzing, SSP and Cross-Check),
`output` (tables, plots, videos), `campaign` and `falsify` (peers), `uncertainty` (the sensitivity of
verdicts to what the model does not know, run as a campaign), `cli`, and the pytest plugin.
"""

__version__ = "0.1.0"
