"""Analysis across runs: fidelity levels compared side by side, and the benchmarks."""
