"""Requirements on a run beyond the fixed criteria: Signal Temporal Logic formulas (`stl`)."""
