"""The search: the scenario of least robustness of a requirement, within a budget of simulations.

The box of the problem is scaled to the unit cube; an optimizer proposes points u in [0, 1]^d,
each becomes a scenario through `cases.space.make_scenario` (the same space a campaign
sweeps), runs on the problem's level (`sim.engine.run`: the batch engine where it can), and
the robustness of the requirement (its criterion's margin) is the objective. The search
stops at the first negative robustness (falsified) or at the budget.

Each evaluated scenario is also checked for a requirement that cannot fail there (the
loader's `check_bounds` and `check_stl`, which `load_case` runs): `Evaluation.vacuous`. When
the first `VACUITY_PROBE` scenarios all are (or every scenario of a smaller budget), the search
stops with a CaseError on the file's `requirement` (exit 2, as a sweep whose every scenario is
refused) rather than spend its budget on a requirement that cannot fail (the signal
ranges are not monotone in every parameter of a space, a path's turn say, so no corner
proves it for the whole space: this is evidence, not a proof).

- `random`: uniform points, the baseline of the ARCH-COMP falsification competition.
- `cma`: CMA-ES (the `cma` package) from a uniform random start, step size `sigma0` of the
  cube, bounds [0, 1]; when it stops before the budget (a flat robustness, say: CMA-ES's
  `tolflatfitness`), it restarts from a new random point.

Both propose points in batches: CMA-ES a population, the random search `batch` points (one
by default). With an `executor` (a `sim.cluster.DaskRuns`: the MuJoCo levels' runs on Dask
workers) a batch's runs go out together; without, one by one, and the rest of a batch is not
run once one falsifies. Either way the history is the same: the points in order, up to the
first negative (a batch's runs after it are dropped). A `journal` (`Journal`, one JSON line
per evaluation, under the problem's fingerprint) makes a rerun resume: an evaluation it holds
(the same optimizer, seed, number and point) is not run again.
"""

from __future__ import annotations

import hashlib
import json
import os
import statistics
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from harness.atomic import append_whole
from harness.cases.loader import check_bounds, check_stl
from harness.cases.space import Scenario, make_scenario
from harness.errors import CaseError, HarnessError
from harness.falsify.problem import Problem, param_text
from harness.sim import engine

OPTIMIZERS = ("cma", "random")
#: The most simulations one search may spend (its budget), and the most searches a command runs
#: (`--repeat`): a kinematic simulation takes about 1 ms, a MuJoCo one about a second.
MAX_BUDGET = 100_000
MAX_REPEAT = 1_000
#: The search stops (CaseError) when this many first scenarios all have a requirement that cannot fail.
VACUITY_PROBE = 20


@dataclass(frozen=True)
class Evaluation:
    index: int  # 1-based: the number of simulations so far
    params: dict[str, Any]
    robustness: float
    scenario: Scenario | None  # None once another evaluation is less robust (Outcome.add)
    vacuous: str | None = None  # the loader's reason the requirement cannot fail on this scenario

    def as_dict(self) -> dict[str, Any]:
        return {"evaluation": self.index, "params": self.params, "robustness": self.robustness}


@dataclass
class Outcome:
    """One search: every evaluation in order, and the least robust one."""

    problem: Problem
    seed: int
    optimizer: str
    budget: int
    history: list[Evaluation] = field(default_factory=list)
    restarts: int = 0
    _best: int | None = None  # the index in `history` of the least robust evaluation (the first of equals)

    def add(self, evaluation: Evaluation) -> None:
        """Append `evaluation`; only the least robust one so far keeps its scenario (memory stays
        flat in the budget: the report needs the best one's case alone)."""
        best = None if self._best is None else self.history[self._best]
        self.history.append(evaluation)
        if best is None or evaluation.robustness < best.robustness:
            if best is not None:
                self.history[self._best] = replace(best, scenario=None)
            self._best = len(self.history) - 1
        else:
            self.history[-1] = replace(evaluation, scenario=None)

    @property
    def best(self) -> Evaluation:
        if self._best is not None and len(self.history) > self._best:
            return self.history[self._best]
        return min(self.history, key=lambda e: e.robustness)

    @property
    def falsified(self) -> bool:
        return bool(self.history) and self.best.robustness < 0.0

    @property
    def evaluations(self) -> int:
        return len(self.history)

    @property
    def vacuous(self) -> str | None:
        """The loader's reason the requirement cannot fail on the least robust scenario, or None."""
        return self.best.vacuous if self.history else None

    @property
    def vacuous_evaluations(self) -> int:
        return sum(e.vacuous is not None for e in self.history)

    def to_dataframe(self):
        """One row per simulation, in order: `evaluation` (1-based), each searched parameter,
        `robustness` (negative: a counterexample) and `vacuous` (why the requirement cannot fail
        on that scenario, or None). pandas."""
        import pandas as pd  # heavy (about 1 s after numpy): only a DataFrame needs it

        names = self.problem.names
        rows = [
            {"evaluation": e.index, **{n: e.params[n] for n in names}, "robustness": e.robustness, "vacuous": e.vacuous}
            for e in self.history
        ]
        return pd.DataFrame(rows, columns=["evaluation", *names, "robustness", "vacuous"])

    def __repr__(self) -> str:
        p = self.problem
        head = f"Outcome({p.name}: {p.requirement.key} on {p.fidelity}, {self.optimizer}, seed {self.seed}: "
        if not self.history:
            return head + "no simulation)"
        best = self.best
        at = ", ".join(f"{n} = {param_text(best.params[n], 6)}" for n in p.names)
        if self.falsified:
            return head + f"falsified at simulation {best.index} of {self.budget}, robustness {best.robustness:.4g} at {at})"
        return head + f"not falsified in {self.evaluations} simulations, least robustness {best.robustness:.4g} at {at})"


def vacuity(case) -> str | None:
    """The loader's reason (`field: message`) why the requirement of `case` cannot fail, or None:
    its checks of bounds and STL formulas that can never fail, as `load_case` runs them."""
    try:
        check_bounds(case)
        check_stl(case)
    except CaseError as exc:
        return f"{exc.field}: {exc.message}"
    return None


class Objective:
    """u in [0, 1]^d -> (scenario, robustness of the requirement on the problem's level)."""

    def __init__(self, problem: Problem, seed: int) -> None:
        self.problem = problem
        self.seed = seed
        self.count = 0

    def scenario(self, params: dict[str, Any], index: int | str) -> Scenario:
        p = self.problem
        return make_scenario(
            p.base,
            params,
            path=p.path,
            name=f"{p.name}_seed{self.seed}",
            expect=p.requirement.expect,
            fidelity=[p.fidelity],
            source=f"{p.source}[{index}]",
        )

    def robustness(self, scenario: Scenario) -> float:
        p = self.problem
        return self.margin_of(engine.run(scenario.case, p.fidelity, p.controller))

    def margin_of(self, result) -> float:
        """The requirement's robustness in a run (its criterion's margin)."""
        for c in result.criteria:
            if c.name == self.problem.requirement.criterion:
                return float(c.margin)
        raise CaseError(self.problem.source, "requirement", f"no criterion {self.problem.requirement.criterion!r} in the run")

    def prepare(self, u) -> tuple[int, dict[str, Any], Scenario]:
        """The next evaluation's number, parameters and scenario at point `u` (clipped to the box)."""
        self.count += 1
        params = self.problem.params(np.clip(np.asarray(u, dtype=float), 0.0, 1.0))
        scenario = self.scenario(params, self.count)
        if not scenario.ok:
            raise HarnessError(f"{scenario.error} (a point of the space the case loader refuses: narrow the space)")
        return self.count, params, scenario

    def __call__(self, u) -> Evaluation:
        index, params, scenario = self.prepare(u)
        return Evaluation(index, params, self.robustness(scenario), scenario, vacuity(scenario.case))


class Journal:
    """A search's evaluations, one JSON line each, in `folder/<name>.<fingerprint>.jsonl`: a rerun
    of the same problem into the same folder finds them (another problem's are another file).

    Each line carries a checksum (`check`) of the rest of it and of the problem's fingerprint: a
    line edited by hand, corrupted or copied from another search is refused (one line naming the
    file and the line), as a campaign folder's row is. The one exception is a last line without
    its newline, an evaluation cut short by an interruption: dropped, and run again."""

    def __init__(self, problem: Problem, folder: str | Path) -> None:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / self.file_name(problem)
        self.fingerprint = problem.fingerprint()
        self.rows: dict[tuple[str, int, int], dict[str, Any]] = {}
        self._file = None
        if os.path.lexists(self.path) and not self.path.is_file():
            # a folder, a FIFO (which would block the read), a socket, a dangling link: not a journal
            raise CaseError(str(self.path), None, "is not a file (a search's journal goes there); choose another --out")
        if self.path.is_file():
            self._read()

    def _checksum(self, text: str) -> str:
        return hashlib.sha256(f"{self.fingerprint}\n{text}".encode()).hexdigest()[:16]

    def _read(self) -> None:
        data = self.path.read_bytes()
        whole, _, cut = data.rpartition(b"\n")
        if cut:  # the last line lacks its newline: cut short by an interruption
            with open(self.path, "r+b") as handle:
                handle.truncate(len(whole) + 1 if whole else 0)
        for number, raw in enumerate(whole.split(b"\n") if data != cut else [], start=1):  # an empty line too
            row = self._row(raw)
            if row is None:
                raise CaseError(
                    str(self.path),
                    f"line {number}",
                    "is not an evaluation of this search (edited, corrupted, or another search's); "
                    "remove the file to search afresh",
                )
            self.rows[(row["optimizer"], row["seed"], row["evaluation"])] = row

    def _row(self, raw: bytes) -> dict[str, Any] | None:
        """The evaluation a journal line holds, or None when it is not one of this journal's."""
        try:
            row = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            return None
        if not isinstance(row, dict) or not isinstance(check := row.pop("check", None), str):
            return None
        if check != self._checksum(json.dumps(row, sort_keys=True)):
            return None
        whole = all(isinstance(row.get(k), int) and not isinstance(row.get(k), bool) for k in ("seed", "evaluation"))
        number = isinstance(row.get("robustness"), (int, float)) and not isinstance(row.get("robustness"), bool)
        if not (whole and number and isinstance(row.get("optimizer"), str) and isinstance(row.get("params"), dict)):
            return None
        return row

    @staticmethod
    def file_name(problem: Problem) -> str:
        """The journal's name in the output folder: the problem's name and fingerprint."""
        return f"{problem.name}.{problem.fingerprint()}.jsonl"

    def get(self, optimizer: str, seed: int, index: int, params: dict[str, Any]) -> float | None:
        """The robustness journalled for this evaluation at exactly `params`, or None."""
        row = self.rows.get((optimizer, seed, index))
        if row is None or row.get("params") != json.loads(json.dumps(params)):
            return None
        return float(row["robustness"])

    def add(self, optimizer: str, seed: int, evaluation: Evaluation) -> None:
        """Journal `evaluation`: a line written whole or not at all (a full disk: CaseError
        naming the journal; the evaluations before are kept)."""
        key = (optimizer, seed, evaluation.index)
        if key in self.rows:
            return
        row = {"optimizer": optimizer, "seed": seed, **evaluation.as_dict()}
        line = json.dumps({"check": self._checksum(json.dumps(row, sort_keys=True)), **row}) + "\n"
        if self._file is None:
            self._file = open(self.path, "ab", buffering=0)
        try:
            append_whole(self._file.fileno(), line.encode("utf-8"))
        except OSError as exc:
            raise CaseError(
                str(self.path), None, f"cannot write: {exc.strerror or exc}; the evaluations before are kept: rerun to resume"
            ) from None
        self.rows[key] = row

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def check_space(problem: Problem) -> None:
    """CaseError when the centre or a corner of the box is a scenario the loader refuses."""
    objective = Objective(problem, problem.seed)
    d = len(problem.space)
    for label, u in (("centre", [0.5] * d), ("low corner", [0.0] * d), ("high corner", [1.0] * d)):
        sc = objective.scenario(problem.params(u), label)
        if not sc.ok:
            raise CaseError(problem.source, "space", f"its {label} is not a valid case: {sc.error}")


def _random_points(problem: Problem, rng: np.random.Generator, size: int = 1) -> Iterator[list[np.ndarray]]:
    """Batches of `size` uniform points (the same points, in the same order, whatever the size)."""
    while True:
        yield [rng.random(len(problem.space)) for _ in range(size)]


def _cma_points(problem: Problem, rng: np.random.Generator, outcome: Outcome, robustness: list) -> Iterator[list[np.ndarray]]:
    """The populations CMA-ES asks for; it is told each one's robustness (from `robustness`,
    filled by the caller) before it asks again, and restarted when it stops."""
    import cma  # imported only by a CMA-ES search (the random one needs none of it)

    d = len(problem.space)
    if d == 1:
        raise CaseError(problem.source, "space", "CMA-ES needs at least 2 axes (use optimizer: random for one)")
    while True:
        opts = {
            "bounds": [0.0, 1.0],
            "seed": int(rng.integers(1, 2**31 - 1)),  # cma takes 0 or None as "seed from the clock"
            "verbose": -9,
        }
        es = cma.CMAEvolutionStrategy(rng.random(d), problem.sigma0, opts)
        while not es.stop():
            population = es.ask()
            del robustness[:]
            yield [np.asarray(x) for x in population]
            es.tell(population, list(robustness))
        outcome.restarts += 1


def falsify(
    problem: Problem,
    seed: int | None = None,
    budget: int | None = None,
    optimizer: str | None = None,
    progress: Callable[[Evaluation], None] | None = None,
    executor: Any | None = None,
    journal: Journal | None = None,
    batch: int = 1,
) -> Outcome:
    """Search `problem`'s space for a negative robustness of its requirement.

    `executor` (runs a batch's cases elsewhere: `sim.cluster.DaskRuns`), `journal` (resume) and
    `batch` (the random search's points per batch) change how the runs are made, not the
    outcome (see the module's docstring)."""
    seed = problem.seed if seed is None else seed
    budget = problem.budget if budget is None else budget
    optimizer = optimizer or problem.optimizer
    if optimizer not in OPTIMIZERS:
        raise HarnessError(f"unknown optimizer {optimizer!r}; expected one of: {', '.join(OPTIMIZERS)}")
    if not 1 <= budget <= MAX_BUDGET:
        raise HarnessError(f"budget {budget}: must be 1 to {MAX_BUDGET:,} simulations")
    rng = np.random.default_rng(seed)
    outcome = Outcome(problem, seed, optimizer, budget)
    objective = Objective(problem, seed)
    told: list[float] = []
    if optimizer == "random":
        batches = _random_points(problem, rng, max(1, batch))
    else:
        batches = _cma_points(problem, rng, outcome, told)
    for points in batches:
        points = points[: budget - len(outcome.history)]
        prepared = [objective.prepare(u) for u in points]
        known = [journal.get(optimizer, seed, i, params) if journal else None for i, params, _ in prepared]
        ran: dict[int, float] = {}
        missing = [j for j, r in enumerate(known) if r is None]
        if executor is not None and missing:
            results = executor([prepared[j][2].case for j in missing], problem.fidelity, problem.controller)
            ran = {j: objective.margin_of(r) for j, r in zip(missing, results)}
        for j, (index, params, scenario) in enumerate(prepared):
            robustness = known[j] if known[j] is not None else ran.get(j)
            if robustness is None:
                robustness = objective.robustness(scenario)  # one by one: a batch stops at its first negative
            evaluation = Evaluation(index, params, robustness, scenario, vacuity(scenario.case))
            outcome.add(evaluation)
            told.append(evaluation.robustness)
            if journal is not None:
                journal.add(optimizer, seed, evaluation)
            if progress:
                progress(evaluation)
            tried = len(outcome.history)
            # every scenario tried cannot fail: at the probe, or at a smaller budget's end (as a
            # sweep whose every scenario is refused exits 2, so does this search)
            if outcome.vacuous_evaluations == tried and (tried == VACUITY_PROBE or tried >= budget):
                raise CaseError(
                    problem.source,
                    "requirement",
                    f"cannot fail on any of the {tried} scenarios tried (seed {seed}); the first: {outcome.history[0].vacuous}",
                )
            if evaluation.robustness < 0.0 or len(outcome.history) >= budget:
                return outcome
    return outcome


@dataclass(frozen=True)
class Summary:
    """The ARCH-COMP figures of R searches: falsification rate, mean and median simulations
    to falsify (over the falsified searches)."""

    runs: int
    falsified: int
    mean_simulations: float | None
    median_simulations: float | None
    min_robustness: float

    @property
    def rate(self) -> float:
        return self.falsified / self.runs

    def as_dict(self) -> dict[str, Any]:
        return {
            "searches": self.runs,
            "falsified_searches": self.falsified,
            "falsification_rate": self.rate,
            "mean_simulations": self.mean_simulations,
            "median_simulations": self.median_simulations,
            "min_robustness": self.min_robustness,
        }


def summarize(outcomes: list[Outcome]) -> Summary:
    sims = [o.evaluations for o in outcomes if o.falsified]
    return Summary(
        runs=len(outcomes),
        falsified=len(sims),
        mean_simulations=statistics.fmean(sims) if sims else None,
        median_simulations=statistics.median(sims) if sims else None,
        min_robustness=min(o.best.robustness for o in outcomes),
    )
