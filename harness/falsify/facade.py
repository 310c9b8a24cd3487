"""`harness.falsify(spec, ...)`: one search of a falsification spec, as `tfl-harness falsify` makes it.

The package `harness.falsify` is callable (see its `__init__`): calling it calls `falsify`
here, while `harness.falsify.search`, `.problem` and `.report` import as modules.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from harness.errors import ArgumentError, check_callable, check_name, check_output_folder, check_path, check_whole
from harness.falsify.problem import Problem, load_problem
from harness.falsify.report import write_outputs
from harness.falsify.search import MAX_BUDGET, OPTIMIZERS, Evaluation, Outcome, check_space
from harness.falsify.search import falsify as search


def falsify(
    spec: str | Path | Problem,
    *,
    seed: int | None = None,
    budget: int | None = None,
    optimizer: str | None = None,
    out: str | Path | None = None,
    progress: Callable[[Evaluation], None] | None = None,
) -> Outcome:
    """Search the scenario space of `spec` (a falsification file, or a `Problem` from
    `harness.load_falsification`) for a run that violates its requirement.

    `seed`, `budget` (simulations at most) and `optimizer` (`cma` or `random`) override the
    file's. The search stops at the first negative robustness or at the budget. With `out`, the
    least robust scenario is written there as a ready case file with a convergence plot (as
    `tfl-harness falsify --out`). `progress(evaluation)` is called after each simulation.

    Returns the `Outcome`: `falsified`, `best` (the least robust evaluation: its `params`,
    `robustness`, and `scenario.case`, a Case `harness.run_case` runs again), `history` and
    `to_dataframe()`. A spec or space that is not valid raises CaseError (one line naming the
    file and the field); an argument of the wrong type or value (a negative `seed`,
    `budget=True`, an `optimizer` not in `cma`, `random`, `out` an existing file) raises
    ArgumentError, before anything runs."""
    f = "falsify"
    if not isinstance(spec, Problem):
        if not isinstance(spec, (str, Path)) and not hasattr(spec, "__fspath__"):
            raise ArgumentError(
                f,
                "spec",
                f"expected a Problem (harness.load_falsification) or a falsification file's path, got {type(spec).__name__}",
            )
        check_path(f, "spec", spec, "falsification file")
    check_whole(f, "seed", seed, 0)
    check_whole(f, "budget", budget, 1, MAX_BUDGET)
    check_name(f, "optimizer", optimizer, OPTIMIZERS, optional=True)
    if out is not None:
        check_output_folder(f, "out", out)
    check_callable(f, "progress", progress)
    problem = spec if isinstance(spec, Problem) else load_problem(spec)
    check_space(problem)
    outcome = search(problem, seed, budget, optimizer, progress)
    if out is not None:
        write_outputs([outcome], Path(out))
    return outcome
