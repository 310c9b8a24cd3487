"""Global sensitivity of a case's verdicts to its uncertain plant parameters (SALib).

For a case with `plant.uncertain`, every criterion's margin (an STL formula's: its robustness)
is a function of the uncertain parameters. This module draws a design over them, runs each
point as one robot of the case, and decomposes each margin's variance (and each verdict's,
holds = 1, fails = 0) among the parameters:

- `sobol` (the default): Sobol' indices from Saltelli's scheme (SALib's `sample.sobol`,
  scrambled Sobol' points, second order off), N (d + 2) runs for d parameters and a base
  sample of N (a power of two); first-order S1 (the share of the variance a parameter
  explains alone) and total ST (with all its interactions), each with a 95 % bootstrap
  confidence interval. Variance-based, so a margin that jumps where the outcome changes
  (a direction's) is fine, and a categorical parameter (the smoother) is a step function of
  its unit coordinate.
- `morris`: Morris's elementary effects (`sample.morris`, 4 levels), r (d + 1) runs for r
  trajectories: mu* (the mean absolute effect of moving one parameter, in the margin's unit)
  with its 95 % interval, and sigma (how much that effect changes with the others: interactions
  or curvature). A screening for a small budget: it ranks the parameters but splits no variance.

How far the indices can be trusted is part of the answer:

- the design grows: a Sobol' design starts at a base of `START_SAMPLES` and doubles (the first
  N (d + 2) points of a larger design are the smaller design's, so a run made is never made
  again) until every total index's 95 % interval is narrower than `target_width`, or the budget
  `samples` is reached; each stage's widest interval is the convergence table;
- an output that takes two values (a verdict, a waypoint count) or has a heavy tail is said in
  words: the share of runs it holds on and, per parameter, the share within each quarter of its
  range (each value of a categorical one), with a first-order estimate from those binned means
  and the largest such estimate a parameter that does not act would show (a permutation null);
- a ranking is `resolved` only where the top parameter's interval lies above the next one's;
  `tentative` where they overlap; `not resolved` where the top's interval is wider than its value.

Every point runs with the same noise seed (`NOISE_SEED`: common random numbers), so the
indices are those of the parameters, not of the gyro's noise; a population (`run` on the case)
shows the spread over seeds. A case with `plant.seeds_per_robot: K` runs every point on the
same K seeds 0 .. K - 1 (`noise_seeds`; common random numbers again), judged as a robot of the
case's population is (`expect.seed_fraction` of its seeds): a criterion's margin is that of the
seed ranked at the share, and its verdict the share of the seeds it holds on (the robot's
probability of holding it), so the indices are those of what the robot is, over what varies.
Each parameter is drawn on [0, 1) and mapped as a population maps it
(`cases.uncertainty.Parameter.value`): the indices do not depend on the scale.

The runs are a campaign (`campaign.engine.run_campaign`): on Dask workers, journalled in the
output folder, resumed by a rerun with the same folder; the design is in its rows.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.campaign.engine import run_campaign
from harness.campaign.spec import MAX_RUNS, Axis, Campaign
from harness.cases.levels import MUJOCO_LEVELS, without_effect
from harness.cases.loader import Case, load_case, read_yaml
from harness.cases.overrides import Override, check_not_varied
from harness.cases.overrides import apply as apply_overrides
from harness.cases.uncertainty import Parameter, Uncertainty, robot_data, uncertainty_of
from harness.errors import CaseError, HarnessError
from harness.sim.cluster import DaskSession

METHODS = ("sobol", "morris")
#: The default budget: Sobol' base sample N (N (d + 2) runs), or Morris trajectories r (r (d + 1) runs).
DEFAULT_SAMPLES = {"sobol": 64, "morris": 10}
#: A Sobol' design's first stage: base sample 16 (or the budget, if smaller); each stage doubles it.
START_SAMPLES = 16
#: The design stops growing once every total index's 95 % interval is narrower than this (a share
#: of the variance: +-0.1 tells a parameter that explains 30 % from one that explains 10 %).
TARGET_WIDTH = 0.2
#: An output whose standardised fourth moment (kurtosis) exceeds this has a heavy tail: a few runs
#: hold most of its variance (a normal's is 3, a uniform's 1.8, a 95:5 two-valued output's 18).
HEAVY_TAIL_KURTOSIS = 10.0
#: Quarters of a number parameter's range, for the conditional tables.
BINS = 4
#: Output kinds: what an output's values allow to be said of it.
KINDS = ("constant", "two-valued", "heavy-tailed", "continuous")
#: Morris's grid: levels of each parameter's unit interval.
MORRIS_LEVELS = 4
#: Bootstrap resamples of the confidence intervals, and their level.
RESAMPLES = 1000
CONFIDENCE = 0.95
#: The noise seed of every run of a design (common random numbers).
NOISE_SEED = 0


def noise_seeds(case: Case) -> tuple[int, ...]:
    """The seeds every point of a design runs on: NOISE_SEED, or 0 .. K - 1 for `plant.seeds_per_robot: K`."""
    k = int(case.plant.get("seeds_per_robot", 1))
    return (NOISE_SEED,) if k == 1 else tuple(range(k))


#: The quantities analysed per criterion: its margin, and its verdict (1 holds, 0 fails; with
#: several seeds per point, the share of them it holds on).
QUANTITIES = ("margin", "verdict")


def _problem(parameters: Sequence[Parameter]) -> dict[str, Any]:
    return {
        "num_vars": len(parameters),
        "names": [p.name for p in parameters],
        "bounds": [[0.0, 1.0]] * len(parameters),
    }


#: The largest --samples: a Sobol' base of 2^15 over one parameter is 98,304 runs (a campaign holds 200,000).
MAX_SAMPLES = 2**15


def runs_needed(method: str, samples: int, d: int) -> int:
    """The runs of a design: N (d + 2) for Sobol' (second order off), r (d + 1) for Morris."""
    return samples * (d + 2) if method == "sobol" else samples * (d + 1)


def check_budget(method: str, samples: int) -> None:
    """HarnessError for a budget the method cannot use: Sobol' needs a power of two >= 4, Morris r >= 2."""
    if method not in METHODS:
        raise HarnessError(f"unknown method {method!r}; expected one of: {', '.join(METHODS)}")
    if method == "sobol" and (samples < 4 or samples & (samples - 1)):
        raise HarnessError(f"--samples {samples}: Sobol' (Saltelli) needs a power of two, at least 4 (e.g. 32, 64)")
    if method == "morris" and samples < 2:
        raise HarnessError(f"--samples {samples}: Morris needs at least 2 trajectories")


def unit_design(method: str, d: int, samples: int, seed: int) -> np.ndarray:
    """The design's points in [0, 1]^d: Saltelli's (A, AB_1 .. AB_d, B per base point) or Morris's trajectories."""
    check_budget(method, samples)
    problem = _problem([Parameter(f"x{i}", 0.0, 1.0) for i in range(d)])
    if method == "sobol":
        from SALib.sample import sobol  # heavy (SALib and pandas, about 0.5 s): only a sensitivity analysis needs it

        return sobol.sample(problem, samples, calc_second_order=False, scramble=True, seed=seed)
    from SALib.sample import morris  # see above

    return morris.sample(problem, samples, num_levels=MORRIS_LEVELS, seed=seed)


@dataclass(frozen=True)
class Indices:
    """The sensitivity of one quantity (a criterion's margin or verdict) to each parameter.

    sobol: `first`, `total` and their confidence half-widths; morris: `mu_star`, its half-width,
    `sigma`. `constant`: the quantity never changed over the design (no index exists)."""

    method: str
    names: tuple[str, ...]
    mean: float
    std: float
    constant: bool = False
    first: tuple[float, ...] = ()
    first_conf: tuple[float, ...] = ()
    total: tuple[float, ...] = ()
    total_conf: tuple[float, ...] = ()
    mu_star: tuple[float, ...] = ()
    mu_star_conf: tuple[float, ...] = ()
    sigma: tuple[float, ...] = ()

    def ranking(self) -> list[str]:
        """The parameters, most influential first (by ST, or by mu*)."""
        if self.constant:
            return []
        key = self.total if self.method == "sobol" else self.mu_star
        return [n for _, n in sorted(zip(key, self.names), key=lambda kv: -kv[0])]

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"mean": self.mean, "std": self.std, "constant": self.constant}
        if self.constant:
            return out
        rows = {}
        for i, name in enumerate(self.names):
            if self.method == "sobol":
                rows[name] = {
                    "S1": self.first[i],
                    "S1_conf": self.first_conf[i],
                    "ST": self.total[i],
                    "ST_conf": self.total_conf[i],
                }
            else:
                rows[name] = {"mu_star": self.mu_star[i], "mu_star_conf": self.mu_star_conf[i], "sigma": self.sigma[i]}
        out["parameters"] = rows
        out["ranking"] = self.ranking()
        return out


def _floats(values) -> tuple[float, ...]:
    return tuple(float(v) if math.isfinite(float(v)) else 0.0 for v in values)


def analyze(method: str, names: Sequence[str], unit: np.ndarray, y: Sequence[float], seed: int = 0) -> Indices:
    """The indices of outputs `y` at the design `unit` (from `unit_design`, in its order)."""
    y = np.asarray(y, dtype=float)
    if y.shape != (unit.shape[0],) or not np.isfinite(y).all():
        raise ValueError(f"need one finite output per design point ({unit.shape[0]}), got {y.shape}")
    mean, std = float(y.mean()), float(y.std())
    if std <= 1e-12 * max(1.0, abs(mean)):
        return Indices(method, tuple(names), mean, std, constant=True)
    problem = _problem([Parameter(n, 0.0, 1.0) for n in names])
    seed += 1  # SALib seeds its bootstrap only with a seed that is true: 0 would draw a new interval each time
    if method == "sobol":
        from SALib.analyze import sobol  # see unit_design

        r = sobol.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=RESAMPLES,
            conf_level=CONFIDENCE,
            seed=seed,
            print_to_console=False,
        )
        return Indices(
            method,
            tuple(names),
            mean,
            std,
            first=_floats(r["S1"]),
            first_conf=_floats(r["S1_conf"]),
            total=_floats(r["ST"]),
            total_conf=_floats(r["ST_conf"]),
        )
    from SALib.analyze import morris  # see unit_design

    r = morris.analyze(
        problem,
        unit,
        y,
        num_resamples=RESAMPLES,
        conf_level=CONFIDENCE,
        num_levels=MORRIS_LEVELS,
        seed=seed,
        print_to_console=False,
    )
    return Indices(
        method,
        tuple(names),
        mean,
        std,
        mu_star=_floats(r["mu_star"]),
        mu_star_conf=_floats(r["mu_star_conf"]),
        sigma=_floats(r["sigma"]),
    )


def output_kind(y: Sequence[float]) -> str:
    """What an output's values allow to be said of it (`KINDS`): `constant`; `two-valued` (at most
    two distinct values: a verdict, a count that moves once); `heavy-tailed` (kurtosis above
    HEAVY_TAIL_KURTOSIS); else `continuous`, the only kind whose indices are given as findings."""
    y = np.asarray(y, dtype=float)
    mean, std = float(y.mean()), float(y.std())
    if std <= 1e-12 * max(1.0, abs(mean)):
        return "constant"
    if len(np.unique(y)) <= 2:
        return "two-valued"
    if float(np.mean(((y - mean) / std) ** 4)) > HEAVY_TAIL_KURTOSIS:
        return "heavy-tailed"
    return "continuous"


def independent_rows(method: str, n_rows: int, d: int) -> np.ndarray:
    """The design's rows whose points are independent draws: Saltelli's A and B of each base point
    (the others copy all but one coordinate of them); every row of a Morris design."""
    if method != "sobol":
        return np.arange(n_rows)
    starts = np.arange(0, n_rows, d + 2)
    return np.sort(np.concatenate([starts, starts + d + 1]))


def _binned_share(bins: np.ndarray, y: np.ndarray, k: int) -> float:
    """Var(E[y | bin]) / Var(y): the share of y's variance the bins' means explain."""
    total = float(((y - y.mean()) ** 2).sum())
    if total <= 0.0:
        return 0.0
    counts = np.bincount(bins, minlength=k).astype(float)
    sums = np.bincount(bins, weights=y, minlength=k)
    means = np.divide(sums, counts, out=np.zeros(k), where=counts > 0)
    return float((counts * (means - y.mean()) ** 2).sum() / total)


def parameter_bins(parameter: Parameter, u: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Each point's bin of `parameter` (a value of a categorical one, else a quarter of its range)
    from its unit coordinates `u`, and the bins' labels in the parameter's own values."""
    if parameter.values is not None:
        k = len(parameter.values)
        return np.minimum((u * k).astype(int), k - 1), [str(v) for v in parameter.values]
    edges = [parameter.value(i / BINS) for i in range(BINS)] + [parameter.high]
    labels = [f"{edges[i]:.4g} to {edges[i + 1]:.4g}" for i in range(BINS)]
    return np.minimum((u * BINS).astype(int), BINS - 1), labels


def conditional(
    parameters: Sequence[Parameter], unit: np.ndarray, y: Sequence[float], rows: np.ndarray, seed: int = 0
) -> dict[str, Any]:
    """Per parameter, the output's mean within each of its bins (for a verdict: the share of runs
    it holds on), a first-order estimate from those binned means with a 95 % bootstrap interval,
    and the null: the 95th percentile of the same estimate with the outputs shuffled (what a
    parameter that does not act would show). Over the design's independent `rows` only; empty
    when the output does not change over them."""
    y = np.asarray(y, dtype=float)[rows]
    unit = unit[rows]
    rng = np.random.default_rng(seed)
    n = len(y)
    draws = rng.integers(0, n, size=(RESAMPLES, n))
    shuffles = np.array([rng.permutation(n) for _ in range(RESAMPLES)])
    out: dict[str, Any] = {}
    if n < 2 or float(y.std()) <= 1e-12 * max(1.0, abs(float(y.mean()))):
        return out  # the independent points never change it: no binned estimate
    for i, parameter in enumerate(parameters):
        bins, labels = parameter_bins(parameter, unit[:, i])
        k = len(labels)
        counts = np.bincount(bins, minlength=k)
        sums = np.bincount(bins, weights=y, minlength=k)
        first = _binned_share(bins, y, k)
        boot = np.array([_binned_share(bins[d], y[d], k) for d in draws])
        null = np.array([_binned_share(bins, y[p], k) for p in shuffles])
        low, high = np.quantile(boot, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2])
        out[parameter.name] = {
            "bins": [
                {"bin": label, "runs": int(c), "mean": (float(s / c) if c else None)} for label, c, s in zip(labels, counts, sums)
            ],
            "first_order": first,
            "interval": [float(low), float(high)],
            "null": float(np.quantile(null, CONFIDENCE)),
        }
    return out


#: What a ranking of indices supports: see `ranking_status`.
STATUSES = ("resolved", "tentative", "not resolved")


def ranking_status(values: Sequence[float], halves: Sequence[float]) -> str:
    """`not resolved` where the largest value's interval is wider than the value itself (its
    estimate has not settled: it may be half or double; an interval reaching 0 is such a one);
    `tentative` where it overlaps the next one's (the order of the two is not known); else
    `resolved`."""
    order = sorted(range(len(values)), key=lambda i: -values[i])
    top = order[0]
    if 2.0 * halves[top] >= values[top]:
        return "not resolved"
    if len(order) > 1:
        second = order[1]
        if values[top] - halves[top] <= values[second] + halves[second]:
            return "tentative"
    return "resolved"


@dataclass(frozen=True)
class DesignCampaign(Campaign):
    """A campaign whose points are given (a sensitivity design), not swept from its axes."""

    explicit: tuple[Mapping[str, Any], ...] = ()
    design: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n_scenarios(self) -> int:
        return len(self.explicit)

    def iter_points(self) -> Iterator[dict[str, Any]]:
        for point in self.explicit:
            yield dict(point)

    def decides_rows(self) -> dict[str, Any]:
        """The base, the points, the design and the expectation (the points replace the axes).

        A Sobol' design's point i is the same at every base sample (`unit_design` draws a prefix of
        one sequence), so its size is left out: a larger design resumes a smaller one's folder."""
        design = dict(self.design)
        if design.get("method") == "sobol":
            design.pop("samples", None)
            return {"name": self.name, "base": self.base, "points": "saltelli prefix", "design": design, "expect": self.expect}
        return {
            "name": self.name,
            "base": self.base,
            "points": list(self.explicit),
            "design": design,
            "expect": self.expect,
        }


@dataclass(frozen=True)
class Stage:
    """One stage of a growing design: its base sample, its runs, and per criterion and quantity the
    half-width of its widest total-index interval (only the outputs whose indices are given)."""

    samples: int
    runs: int
    widest: Mapping[str, Mapping[str, float]]

    @property
    def width(self) -> float:
        """The widest total-index interval of the stage (its full width); 0 when none is given."""
        return 2.0 * max((w for per in self.widest.values() for w in per.values()), default=0.0)

    def as_dict(self) -> dict[str, Any]:
        return {
            "samples": self.samples,
            "runs": self.runs,
            "widest_interval": self.width,
            "half_widths": {c: dict(per) for c, per in self.widest.items()},
        }


@dataclass(frozen=True)
class Analysis:
    """A sensitivity analysis: the case, its design, every run's row, and the indices of each
    criterion's margin and verdict, what kind of output each is, and how far they can be trusted."""

    case: Case
    fidelity: str
    controller: str
    method: str
    samples: int
    seed: int
    uncertainty: Uncertainty
    unit: np.ndarray
    rows: list[dict[str, Any]]
    #: criterion -> quantity ("margin", "verdict") -> Indices
    indices: Mapping[str, Mapping[str, Indices]]
    #: criterion -> the share of the design's runs it holds on
    holding: Mapping[str, float]
    #: criterion -> quantity -> its kind (`KINDS`)
    kinds: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    #: criterion -> quantity -> `conditional`'s table (outputs that are not constant)
    conditional: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    #: the stages the design grew through, the last one the analysis's
    stages: tuple[Stage, ...] = ()
    #: the largest base sample allowed, and the interval width the growth aimed at
    budget: int = 0
    target_width: float = TARGET_WIDTH

    @property
    def names(self) -> tuple[str, ...]:
        return self.uncertainty.names

    @property
    def converged(self) -> bool:
        """Every given total index's interval is narrower than the target (Sobol')."""
        return bool(self.stages) and self.stages[-1].width < self.target_width

    def given(self, criterion: str, quantity: str) -> bool:
        """Whether the indices of this output are findings (module function `given`)."""
        return given(self.kinds[criterion][quantity], quantity, self.holding[criterion], len(self.rows))

    def decision(self, criterion: str) -> dict[str, Any] | None:
        """What decides the criterion's verdict, as far as the design can tell: the verdict's indices
        ranked with their intervals and `ranking_status`; None for a verdict that never changes."""
        ind = self.indices[criterion]["verdict"]
        if ind.constant:
            return None
        if not self.given(criterion, "verdict"):
            return {"status": "not resolved", "reason": "too few runs on one side", "ranking": []}
        return self._ranked(ind)

    def _ranked(self, ind: Indices) -> dict[str, Any]:
        """`ind`'s parameters ranked by ST (or mu*) with their intervals, and `ranking_status`."""
        values = ind.total if self.method == "sobol" else ind.mu_star
        halves = ind.total_conf if self.method == "sobol" else ind.mu_star_conf
        order = sorted(range(len(values)), key=lambda i: -values[i])
        return {
            "status": ranking_status(values, halves),
            "index": "ST" if self.method == "sobol" else "mu_star",
            "ranking": [
                {"parameter": self.names[i], "value": values[i], "interval": [values[i] - halves[i], values[i] + halves[i]]}
                for i in order
            ],
        }

    def margin_decision(self, criterion: str) -> dict[str, Any] | None:
        """The margin's indices ranked with their intervals and `ranking_status`; None where they
        are not given (a margin that is constant, two-valued or heavy-tailed)."""
        if not self.given(criterion, "margin"):
            return None
        ind = self.indices[criterion]["margin"]
        return self._ranked(ind)

    def as_dict(self) -> dict[str, Any]:
        uncertainty = {**self.uncertainty.as_dict(), "samples": len(self.rows)}  # the design's robots, not the case's
        return {
            "scenario": self.case.name,
            "source": self.case.source,
            "fidelity": self.fidelity,
            "controller": self.controller,
            "method": self.method,
            "samples": self.samples,
            "runs": len(self.rows),
            "design_seed": self.seed,
            "noise_seed": NOISE_SEED,
            "noise_seeds": list(noise_seeds(self.case)),
            "confidence": CONFIDENCE,
            "design": {
                "samples": self.samples,
                "runs": len(self.rows),
                "budget": self.budget,
                "target_width": self.target_width,
                "converged": self.converged,
            },
            "convergence": [stage.as_dict() for stage in self.stages],
            "uncertainty": uncertainty,
            "criteria": {
                name: {
                    "holding": self.holding[name],
                    **{
                        q: {
                            **ind.as_dict(),
                            "kind": self.kinds[name][q],
                            "given": self.given(name, q),
                            **({"conditional": self.conditional[name][q]} if q in self.conditional.get(name, {}) else {}),
                        }
                        for q, ind in per.items()
                    },
                    "decision": self.decision(name),
                    "margin_decision": self.margin_decision(name),
                }
                for name, per in self.indices.items()
            },
        }


#: Fewer runs than this on either side of a verdict, and its indices say little (an indicator's
#: variance rests on those few runs): the summary says so instead of ranking.
FEW_RUNS = 10


def file_name(criterion: str) -> str:
    """A criterion's name as a file name: `direction[1]` -> `direction_1`, `stl.reverses` -> `stl.reverses`."""
    return re.sub(r"_+$", "", re.sub(r"[^A-Za-z0-9_.-]+", "_", criterion))


def narrow_expectation(base: dict[str, Any], fidelity: str, judged_as: str | None = None) -> None:
    """`base` (a case's parsed YAML) made a design's base on `fidelity` alone, in place: every run is
    on it, so the expectation of `judged_as` (default `fidelity`) under `per_fidelity` goes with it
    (as `fidelity`'s own), the other levels' do not."""
    per_fidelity = base["expect"].get("per_fidelity") or {}
    base["expect"] = {k: v for k, v in base["expect"].items() if k != "per_fidelity"}
    judged_as = judged_as or fidelity
    if judged_as in per_fidelity:
        base["expect"]["per_fidelity"] = {fidelity: per_fidelity[judged_as]}


def uncertain_axes(uncertainty: Uncertainty) -> tuple[Axis, ...]:
    """A design campaign's axes: each uncertain parameter over its range or its values."""
    return tuple(Axis(f"plant.{p.name}", values=tuple(p.values or (p.low, p.high))) for p in uncertainty.parameters)


def checked_design(
    file: Path, fidelity: str, method: str, samples: int, overrides: Sequence[Override] = ()
) -> tuple[Case, Uncertainty]:
    """The case of `file` (with the `--set` `overrides`) and its uncertainty, for a design of
    `samples` (its budget) on `fidelity`: CaseError (naming the file) for a case without
    `plant.uncertain`, HarnessError for a level no plant parameter acts on or a design beyond a
    campaign's runs (before it is drawn)."""
    case = load_case(file, overrides)
    uncertainty = uncertainty_of(case.plant)
    if uncertainty is None:
        raise CaseError(
            str(file), "plant.uncertain", "is required: a sensitivity analysis varies the case's uncertain parameters"
        )
    if fidelity not in MUJOCO_LEVELS:
        raise HarnessError(f"--fidelity {fidelity}: no plant parameter acts on it; expected one of: {', '.join(MUJOCO_LEVELS)}")
    for p in uncertainty.parameters:
        if line := without_effect(f"plant.uncertain.{p.name}", (fidelity,)):
            raise CaseError(
                str(file),
                f"plant.uncertain.{p.name}",
                f"{line.removeprefix(f'plant.uncertain.{p.name} ')}: its indices would be 0 by construction; "
                "choose a --fidelity that models it, or take it out of plant.uncertain",
            )
    check_budget(method, samples)
    runs = runs_needed(method, samples, len(uncertainty.parameters))
    if runs > MAX_RUNS:  # refused before the design is drawn: it would be held whole
        raise HarnessError(
            f"--samples {samples}: {method} over {len(uncertainty.parameters)} parameters makes {runs:,} runs; "
            f"at most {MAX_RUNS:,} (a campaign's limit)"
        )
    return case, uncertainty


def design_campaign(
    file: str | Path, fidelity: str, controller: str | None, method: str, samples: int, overrides: Sequence[Override] = ()
) -> tuple[Case, Uncertainty, np.ndarray, DesignCampaign]:
    """The case of `file`, its uncertainty, the design's unit points and the campaign that runs them.

    CaseError (naming the file) for a case without `plant.uncertain`, or a level no plant parameter acts on.
    `overrides`: `--set` settings of the case (never one of its uncertain parameters, which the design varies)."""
    file = Path(file)
    case, uncertainty = checked_design(file, fidelity, method, samples, overrides)
    controller = controller or case.controller_name  # None: the case's own
    unit = unit_design(method, len(uncertainty.parameters), samples, uncertainty.seed)
    seeds = noise_seeds(case)
    noise = {"plant.seed": NOISE_SEED} if len(seeds) == 1 else {"plant.seeds": list(seeds)}
    points = [{**{f"plant.{p.name}": p.value(float(x)) for p, x in zip(uncertainty.parameters, u)}, **noise} for u in unit]
    check_not_varied(overrides, [f"plant.{p.name}" for p in uncertainty.parameters], str(file))
    base = robot_data(apply_overrides(read_yaml(file), overrides, str(file)))
    narrow_expectation(base, fidelity)
    share = case.expectation_for(fidelity).seed_fraction
    if len(seeds) > 1 and share is not None:  # each point is judged over its seeds as a robot of the population is
        base["expect"]["seed_fraction"] = share
    campaign = DesignCampaign(
        name=f"{case.name}.sensitivity",
        source=str(file),
        base=base,
        base_dir=file.parent,
        axes=uncertain_axes(uncertainty),
        sample="grid",
        fidelity=(fidelity,),
        controller=controller,
        expect=base["expect"],
        description=f"{method} sensitivity of {case.name}",
        explicit=tuple(points),
        design={
            "method": method,
            "samples": samples,
            "seed": uncertainty.seed,
            "noise_seed": NOISE_SEED,
            "fidelity": fidelity,
            **({"noise_seeds": list(seeds)} if len(seeds) > 1 else {}),
        },
    )
    return case, uncertainty, unit, campaign


def given(kind: str, quantity: str, holding: float, n: int) -> bool:
    """Whether an output's indices are findings: a continuous margin, or a verdict that holds and
    fails on at least FEW_RUNS of the `n` runs each."""
    if quantity == "verdict":
        holds = round(holding * n)
        return kind == "two-valued" and min(holds, n - holds) >= FEW_RUNS
    return kind == "continuous"


def analyse_rows(
    method: str, uncertainty: Uncertainty, unit: np.ndarray, rows: Sequence[Mapping[str, Any]], with_tables: bool = True
) -> tuple[dict[str, dict[str, Indices]], dict[str, float], dict[str, dict[str, str]], dict[str, dict[str, Any]]]:
    """The indices, holding shares, output kinds and conditional tables of the design's `rows`
    (one per point of `unit`, in order). Without `with_tables`, no tables ({}): a stage that
    only decides whether the design grows needs its indices alone (the tables' bootstraps are
    seconds of one core while the workers wait)."""
    names = [c["name"] for c in rows[0]["criteria"]]
    independent = independent_rows(method, len(unit), len(uncertainty.parameters))
    indices: dict[str, dict[str, Indices]] = {}
    holding: dict[str, float] = {}
    kinds: dict[str, dict[str, str]] = {}
    tables: dict[str, dict[str, Any]] = {}
    for name in names:
        found = [next((c for c in row["criteria"] if c["name"] == name), None) for row in rows]
        if any(c is None for c in found):
            raise HarnessError(f"the runs have different criteria (at {name})")
        outputs = {
            "margin": [float(c["margin"]) for c in found],
            "verdict": [float(c["fraction"]) if c.get("fraction") is not None else float(c["passed"]) for c in found],
        }
        holding[name] = sum(outputs["verdict"]) / len(found)
        indices[name] = {q: analyze(method, uncertainty.names, unit, y, uncertainty.seed) for q, y in outputs.items()}
        kinds[name] = {q: output_kind(y) for q, y in outputs.items()}
        if not with_tables:
            continue
        tables[name] = {
            q: conditional(uncertainty.parameters, unit, y, independent, uncertainty.seed)
            for q, y in outputs.items()
            if kinds[name][q] != "constant"
        }
    return indices, holding, kinds, tables


def stage_of(method: str, samples: int, indices, holding, kinds, n: int) -> Stage:
    """The stage's widest total-index half-width per criterion and quantity whose indices are given."""
    widest: dict[str, dict[str, float]] = {}
    if method == "sobol":
        for name, per in indices.items():
            for q, ind in per.items():
                if given(kinds[name][q], q, holding[name], n):
                    widest.setdefault(name, {})[q] = max(ind.total_conf)
    return Stage(samples, n, widest)


def stage_sizes(method: str, budget: int) -> list[int]:
    """The base samples a design grows through up to `budget`: START_SAMPLES doubled (Sobol');
    the budget alone (Morris, whose trajectories are not a prefix of a larger design's)."""
    if method != "sobol" or budget <= START_SAMPLES:
        return [budget]
    sizes = [START_SAMPLES]
    while sizes[-1] * 2 <= budget:
        sizes.append(sizes[-1] * 2)
    return sizes


def sensitivity(
    file: str | Path,
    out: Path,
    *,
    fidelity: str = "mujoco-field",
    controller: str | None = None,
    method: str = "sobol",
    samples: int | None = None,
    target_width: float = TARGET_WIDTH,
    workers: int | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    overrides: Sequence[Override] = (),
) -> Analysis:
    """Run the design of the case in `file` into folder `out` (resuming what is there) and analyse
    it (`overrides`: `--set` settings of the case, as `design_campaign` takes them).

    `samples` is the budget: a Sobol' design grows from START_SAMPLES, doubling, until every total
    index's interval is narrower than `target_width` or the budget is reached (`stage_sizes`)."""
    budget = samples or DEFAULT_SAMPLES[method]
    checked_design(Path(file), fidelity, method, budget, overrides)  # the whole budget refused before a first run
    stages: list[Stage] = []
    with DaskSession(workers) as session:  # one cluster for every stage
        for size in stage_sizes(method, budget):
            case, uncertainty, unit, campaign = design_campaign(file, fidelity, controller, method, size, overrides)
            rows = run_campaign(
                campaign,
                out,
                fidelity=(fidelity,),
                controller=campaign.controller,
                workers=workers,
                on_progress=on_progress,
                on_row=on_row,
                session=session,
            )
            errors = [r for r in rows if r.get("error")]
            if errors:
                raise HarnessError(f"{len(errors)} of the {len(rows)} runs could not be made; the first: {errors[0]['error']}")
            if len(rows) != len(unit):
                raise HarnessError(f"{out}: holds {len(rows)} rows for a design of {len(unit)} points; choose another --out")
            indices, holding, kinds, _ = analyse_rows(method, uncertainty, unit, rows, with_tables=False)
            stages.append(stage_of(method, size, indices, holding, kinds, len(rows)))
            if method == "sobol" and stages[-1].width < target_width:
                break
    indices, holding, kinds, tables = analyse_rows(method, uncertainty, unit, rows)  # the last stage's, tables too
    return Analysis(
        case,
        fidelity,
        campaign.controller,
        method,
        stages[-1].samples,
        uncertainty.seed,
        uncertainty,
        unit,
        rows,
        indices,
        holding,
        kinds,
        tables,
        tuple(stages),
        budget,
        target_width,
    )
