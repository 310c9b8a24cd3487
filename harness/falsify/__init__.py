"""Falsification: search a scenario space for the run of least robustness of a requirement.

The package is also that search, called: `harness.falsify("falsification/x.yaml", budget=50)`
runs `harness.falsify.facade.falsify`, while `harness.falsify.search`, `.problem` and `.report`
import as ever.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from pathlib import Path

from harness.falsify.facade import falsify as _falsify
from harness.falsify.problem import Problem
from harness.falsify.search import Evaluation, Outcome


class _CallablePackage(types.ModuleType):
    """This package's type: a module that runs a search when called."""

    def __call__(
        self,
        spec: str | Path | Problem,
        *,
        seed: int | None = None,
        budget: int | None = None,
        optimizer: str | None = None,
        out: str | Path | None = None,
        progress: Callable[[Evaluation], None] | None = None,
    ) -> Outcome:
        return _falsify(spec, seed=seed, budget=budget, optimizer=optimizer, out=out, progress=progress)

    __call__.__doc__ = _falsify.__doc__


sys.modules[__name__].__class__ = _CallablePackage
