"""Falsification: search a scenario space for the run of least robustness of a requirement."""
