"""Simulation: the one run loop (plant + controller + case -> trajectory, metrics, verdict)."""
