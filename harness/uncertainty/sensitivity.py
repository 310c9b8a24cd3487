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

Every point runs with the same noise seed (`NOISE_SEED`: common random numbers), so the
indices are those of the parameters, not of the gyro's noise; a population (`run` on the case)
shows the spread over seeds. Each parameter is drawn on [0, 1) and mapped as a population maps
it (`cases.uncertainty.Parameter.value`): the indices do not depend on the scale.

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
from harness.cases.levels import MUJOCO_LEVELS
from harness.cases.loader import Case, load_case, read_yaml
from harness.cases.overrides import Override, check_not_varied
from harness.cases.overrides import apply as apply_overrides
from harness.cases.uncertainty import Parameter, Uncertainty, robot_data, uncertainty_of
from harness.errors import CaseError, HarnessError

METHODS = ("sobol", "morris")
#: The default budget: Sobol' base sample N (N (d + 2) runs), or Morris trajectories r (r (d + 1) runs).
DEFAULT_SAMPLES = {"sobol": 64, "morris": 10}
#: Morris's grid: levels of each parameter's unit interval.
MORRIS_LEVELS = 4
#: Bootstrap resamples of the confidence intervals, and their level.
RESAMPLES = 1000
CONFIDENCE = 0.95
#: The noise seed of every run of a design (common random numbers).
NOISE_SEED = 0
#: The quantities analysed per criterion: its margin, and its verdict (1 holds, 0 fails).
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
        """The base, the points, the design and the expectation (the points replace the axes)."""
        return {
            "name": self.name,
            "base": self.base,
            "points": list(self.explicit),
            "design": dict(self.design),
            "expect": self.expect,
        }


@dataclass(frozen=True)
class Analysis:
    """A sensitivity analysis: the case, its design, every run's row, and the indices of each
    criterion's margin and verdict."""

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

    @property
    def names(self) -> tuple[str, ...]:
        return self.uncertainty.names

    def as_dict(self) -> dict[str, Any]:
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
            "confidence": CONFIDENCE,
            "uncertainty": self.uncertainty.as_dict(),
            "criteria": {
                name: {"holding": self.holding[name], **{q: ind.as_dict() for q, ind in per.items()}}
                for name, per in self.indices.items()
            },
        }


def file_name(criterion: str) -> str:
    """A criterion's name as a file name: `direction[1]` -> `direction_1`, `stl.reverses` -> `stl.reverses`."""
    return re.sub(r"_+$", "", re.sub(r"[^A-Za-z0-9_.-]+", "_", criterion))


def design_campaign(
    file: str | Path, fidelity: str, controller: str, method: str, samples: int, overrides: Sequence[Override] = ()
) -> tuple[Case, Uncertainty, np.ndarray, DesignCampaign]:
    """The case of `file`, its uncertainty, the design's unit points and the campaign that runs them.

    CaseError (naming the file) for a case without `plant.uncertain`, or a level no plant parameter acts on.
    `overrides`: `--set` settings of the case (never one of its uncertain parameters, which the design varies)."""
    file = Path(file)
    case = load_case(file, overrides)
    uncertainty = uncertainty_of(case.plant)
    if uncertainty is None:
        raise CaseError(
            str(file), "plant.uncertain", "is required: a sensitivity analysis varies the case's uncertain parameters"
        )
    if fidelity not in MUJOCO_LEVELS:
        raise HarnessError(f"--fidelity {fidelity}: no plant parameter acts on it; expected one of: {', '.join(MUJOCO_LEVELS)}")
    check_budget(method, samples)
    runs = runs_needed(method, samples, len(uncertainty.parameters))
    if runs > MAX_RUNS:  # refused before the design is drawn: it would be held whole
        raise HarnessError(
            f"--samples {samples}: {method} over {len(uncertainty.parameters)} parameters makes {runs:,} runs; "
            f"at most {MAX_RUNS:,} (a campaign's limit)"
        )
    unit = unit_design(method, len(uncertainty.parameters), samples, uncertainty.seed)
    points = [
        {**{f"plant.{p.name}": p.value(float(x)) for p, x in zip(uncertainty.parameters, u)}, "plant.seed": NOISE_SEED}
        for u in unit
    ]
    check_not_varied(overrides, [f"plant.{p.name}" for p in uncertainty.parameters], str(file))
    base = robot_data(apply_overrides(read_yaml(file), overrides, str(file)))
    # every run is on `fidelity`: its own override of the expectation goes with it, the other levels' do not
    overrides = base["expect"].get("per_fidelity") or {}
    base["expect"] = {k: v for k, v in base["expect"].items() if k != "per_fidelity"}
    if fidelity in overrides:
        base["expect"]["per_fidelity"] = {fidelity: overrides[fidelity]}
    campaign = DesignCampaign(
        name=f"{case.name}.sensitivity",
        source=str(file),
        base=base,
        base_dir=file.parent,
        axes=tuple(Axis(f"plant.{p.name}", values=tuple(p.values or (p.low, p.high))) for p in uncertainty.parameters),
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
        },
    )
    return case, uncertainty, unit, campaign


def sensitivity(
    file: str | Path,
    out: Path,
    *,
    fidelity: str = "mujoco-field",
    controller: str = "python",
    method: str = "sobol",
    samples: int | None = None,
    workers: int | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    overrides: Sequence[Override] = (),
) -> Analysis:
    """Run the design of the case in `file` into folder `out` (resuming what is there) and analyse
    it (`overrides`: `--set` settings of the case, as `design_campaign` takes them)."""
    samples = samples or DEFAULT_SAMPLES[method]
    case, uncertainty, unit, campaign = design_campaign(file, fidelity, controller, method, samples, overrides)
    rows = run_campaign(
        campaign, out, fidelity=(fidelity,), controller=controller, workers=workers, on_progress=on_progress, on_row=on_row
    )
    errors = [r for r in rows if r.get("error")]
    if errors:
        raise HarnessError(f"{len(errors)} of the {len(rows)} runs could not be made; the first: {errors[0]['error']}")
    if len(rows) != len(unit):
        raise HarnessError(f"{out}: holds {len(rows)} rows for a design of {len(unit)} points; choose another --out")
    names = [c["name"] for c in rows[0]["criteria"]]
    indices: dict[str, dict[str, Indices]] = {}
    holding: dict[str, float] = {}
    for name in names:
        found = [next((c for c in row["criteria"] if c["name"] == name), None) for row in rows]
        if any(c is None for c in found):
            raise HarnessError(f"the runs have different criteria (at {name})")
        margins = [float(c["margin"]) for c in found]
        verdicts = [1.0 if c["passed"] else 0.0 for c in found]
        holding[name] = sum(verdicts) / len(verdicts)
        indices[name] = {
            "margin": analyze(method, uncertainty.names, unit, margins, uncertainty.seed),
            "verdict": analyze(method, uncertainty.names, unit, verdicts, uncertainty.seed),
        }
    return Analysis(case, fidelity, controller, method, samples, uncertainty.seed, uncertainty, unit, rows, indices, holding)
