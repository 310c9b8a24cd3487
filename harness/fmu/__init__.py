"""The FMUs themselves: their variable table (`model`, the one source of the model
descriptions and the C value references) and their build (`build`). The controller back-ends
use this package; the tools that drive the FMUs live in `harness.fmu_tools`."""
