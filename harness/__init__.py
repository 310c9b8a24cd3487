"""tfl-harness: validation harness for the TFL path-following controller of Cardoso et al. (2021).

The pure core (geometry, controller, supervisor, metrics) lives in `geometry`, `controller`
and `metrics`; plants (`plants`), controller back-ends (`backends`) and the run loop
(`runner`) adapt it; `cases` loads and validates the YAML test-case library.
"""

__version__ = "0.1.0"
