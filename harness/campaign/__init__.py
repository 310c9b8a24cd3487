"""Campaigns: sweep case parameters over many scenarios and map where the controller works.

`space` builds one scenario's case from a base case, a path family and parameter values.
"""
