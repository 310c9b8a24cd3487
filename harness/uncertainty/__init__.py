"""Verdicts across what the model does not know: the sensitivity of each criterion to each uncertain plant parameter."""
