"""tfl-harness: a validation harness for the TFL path-following controller of a Kobuki
(Cardoso et al. 2021), on a kinematic model, on MuJoCo, and as an FMU.

The Python API is these names, each imported on first use (so `import harness` alone
loads nothing else; `import harness.cases.loader` loads no simulation):

    import harness

    case = harness.load_case("test_cases/turn_060_left.yaml")
    result = harness.run_case(case, "kinematic")        # a RunResult (a path does too)
    result.passed, result.to_dataframe()                  # the trajectory and its STL signals
    harness.run_suite("test_cases", fidelity="kinematic", keyword="turn and not 095")
    harness.run_campaign("campaigns/corner_map.yaml").to_dataframe()
    harness.falsify("falsification/corner_reaches_goal.yaml", budget=50)
    harness.sensitivity("paper_fig7_kobuki_obtuse", method="morris", samples=4)
    harness.write_report("report", result)              # the HTML report of runs

`harness.falsify` is also the subpackage of the search (`harness.falsify.search`); called,
it runs one search. The layers under this facade are described in docs/architecture.md.
"""

from __future__ import annotations

import importlib
from typing import Any

from harness._version import __version__

#: The public names: "module:attribute", or a module (the callable package `harness.falsify`).
_EXPORTS = {
    "load_case": "harness.cases.loader:load_case",
    "run_case": "harness.api:run_case",
    "run_suite": "harness.api:run_suite",
    "run_campaign": "harness.api:run_campaign",
    "falsify": "harness.falsify",
    "sensitivity": "harness.api:sensitivity",
    "write_report": "harness.api:write_report",
    "load_campaign": "harness.campaign.spec:load_campaign",
    "load_falsification": "harness.falsify.problem:load_problem",
    "Case": "harness.cases.loader:Case",
    "RunResult": "harness.sim.runner:RunResult",
    "SuiteResult": "harness.sim.suite:SuiteResult",
    "SweepResult": "harness.campaign.sweep:SweepResult",
    "Outcome": "harness.falsify.search:Outcome",
    "FIDELITY_LEVELS": "harness.cases.levels:FIDELITY_LEVELS",
    "CONTROLLERS": "harness.backends:CONTROLLER_BACKENDS",
    "HarnessError": "harness.errors:HarnessError",
    "CaseError": "harness.errors:CaseError",
    "ArgumentError": "harness.errors:ArgumentError",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    """The public name `name`, imported now (PEP 562): the facade costs nothing until used."""
    target = _EXPORTS.get(name)
    if target is None:
        raise AttributeError(f"module 'harness' has no attribute {name!r}")
    module, _, attribute = target.partition(":")
    value = importlib.import_module(module)
    if attribute:
        value = getattr(value, attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
