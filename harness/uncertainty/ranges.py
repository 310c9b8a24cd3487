"""What a population's verdict rests on: its share recomputed with each uncertain range's edges moved.

A case's `plant.uncertain` box is a choice (docs/uncertainty.md gives each range's source), and a
population's share ("reverses on 91 % of plausible Kobukis") is a volume of that box. This study
moves one edge of one range at a time and recomputes every criterion's share over the robots:

- each numeric range [low, high] of width w: its low edge to low - f w and low + f w, its high edge
  to high - f w and high + f w (f = `edge`, default 0.25); an edge at 0 of a key whose 0 is a
  physical floor (no latency, no lag, an exact gyro: `FLOORS`) is not moved outward; an edge
  that would leave the plant key's own range (the schema's) is not moved;
- the latency's high edge to `latency_high` (default 0.45 s, where the latency map changes outcome);
- a categorical parameter (the smoother) is not averaged away: every variant's share is also
  given per value, over the robots that drew that value.

Every variant draws the same scrambled Sobol' points (the case's `sample_seed`) mapped onto its
own box, robot i with noise seed i, as a population does: common random numbers, so a change
of share is the box's, not a new draw's. Each share comes with a 95 % Wilson interval (robots
treated as independent draws; Sobol' points are more even than that, so it is conservative).
The runs are a campaign (`campaign.engine.run_campaign`): on Dask workers, journalled in the
output folder, resumed by a rerun with the same folder.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from harness.campaign.engine import run_campaign
from harness.campaign.spec import MAX_RUNS
from harness.cases.levels import STOCHASTIC_LEVELS
from harness.cases.loader import Case, load_case, load_schema, read_yaml
from harness.cases.uncertainty import Parameter, Uncertainty, robot_data, uncertainty_of
from harness.errors import CaseError, HarnessError
from harness.uncertainty.sensitivity import DesignCampaign, narrow_expectation, uncertain_axes

#: How far an edge moves, as a share of its range's width.
EDGE = 0.25
#: The latency's high edge in the variant that stretches it (s): where docs/uncertainty.md's
#: latency map changes the corner outcome with every smoother.
LATENCY_HIGH = 0.45
#: The robots of each variant (a power of two keeps the Sobol' points balanced).
DEFAULT_SAMPLES = 64
#: Plant keys whose 0 is a physical floor: an edge at 0 is not moved below it.
FLOORS = ("latency", "wheel_lag", "gyro_scale_error", "gyro_noise", "payload")
#: z of a 95 % two-sided interval.
Z95 = 1.959963984540054
#: The value of a variant's row that names every criterion at once.
EVERY = "every criterion"


@dataclass(frozen=True)
class Variant:
    """One box: its label (`default`, `latency high +25 %`, ...), what changed, and its parameters."""

    label: str
    change: str
    parameters: tuple[Parameter, ...]


def wilson(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of k successes in n trials."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def _key_range(name: str) -> tuple[float, float]:
    """The plant key's own range (the case schema's minimum and maximum)."""
    spec = load_schema()["properties"]["plant"]["properties"].get(name, {})
    return float(spec.get("minimum", -math.inf)), float(spec.get("maximum", math.inf))


def variants(uncertainty: Uncertainty, edge: float = EDGE, latency_high: float | None = LATENCY_HIGH) -> list[Variant]:
    """The default box, then each numeric range with one edge moved (low out, low in, high in,
    high out, by `edge` of its width; see the module's rules), then the latency's high edge at
    `latency_high` (when the box has a latency range ending below it)."""
    params = uncertainty.parameters
    out = [Variant("default", "the case's box", params)]
    for j, p in enumerate(params):
        if p.categorical:
            continue
        width = p.high - p.low
        lowest, highest = _key_range(p.name)
        pct = f"{edge * 100:g} %"
        moves = (
            ("low", -1, p.low - edge * width, p.high),
            ("low", +1, p.low + edge * width, p.high),
            ("high", -1, p.low, p.high - edge * width),
            ("high", +1, p.low, p.high + edge * width),
        )
        for which, sign, low, high in moves:
            at = p.low if which == "low" else p.high
            if sign < 0 and which == "low" and at == 0.0 and p.name in FLOORS:
                continue  # 0 is no latency, no lag, an exact gyro: nothing lies below it
            if low < lowest or high > highest or not low < high:
                continue
            moved = low if which == "low" else high
            label = f"{p.name} {which} {'-' if sign < 0 else '+'}{pct}"
            out.append(
                Variant(label, f"[{low:.6g}, {high:.6g}] ({which} edge {at:g} -> {moved:.6g})", _with(params, j, low, high))
            )
        if p.name == "latency" and latency_high is not None and latency_high > p.high and latency_high <= highest:
            out.append(
                Variant(
                    f"latency high {latency_high:g} s",
                    f"[{p.low:g}, {latency_high:g}] (high edge {p.high:g} -> {latency_high:g})",
                    _with(params, j, p.low, latency_high),
                )
            )
    return out


def _with(params: tuple[Parameter, ...], j: int, low: float, high: float) -> tuple[Parameter, ...]:
    return tuple(replace(p, low=float(f"{low:.9g}"), high=float(f"{high:.9g}")) if i == j else p for i, p in enumerate(params))


@dataclass(frozen=True)
class Share:
    """A criterion's share of a variant's robots: k of n, its 95 % Wilson interval, and per value
    of each categorical parameter (value -> (k, n))."""

    holds: int
    robots: int
    by_value: Mapping[str, Mapping[str, tuple[int, int]]]

    @property
    def fraction(self) -> float:
        return self.holds / self.robots if self.robots else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.holds, self.robots)

    def as_dict(self) -> dict[str, Any]:
        return {
            "holds": self.holds,
            "robots": self.robots,
            "share": self.fraction,
            "interval_95": list(self.interval),
            "by_value": {
                name: {value: {"holds": k, "robots": n, "share": k / n if n else None} for value, (k, n) in per.items()}
                for name, per in self.by_value.items()
            },
        }


@dataclass(frozen=True)
class RangeStudy:
    """The study: the case, its level, the robots per variant, each variant and its shares
    (criterion name, or EVERY, -> Share), and the runs' rows."""

    case: Case
    fidelity: str
    controller: str
    samples: int
    edge: float
    expect_of: str
    variants: tuple[Variant, ...]
    shares: tuple[Mapping[str, Share], ...]
    rows: list[dict[str, Any]]

    @property
    def criteria(self) -> tuple[str, ...]:
        return tuple(self.shares[0]) if self.shares else ()

    def as_dict(self) -> dict[str, Any]:
        return {
            "case": self.case.name,
            "fidelity": self.fidelity,
            "controller": self.controller,
            "samples": self.samples,
            "edge": self.edge,
            "expect_of": self.expect_of,
            "runs": len(self.rows),
            "variants": [
                {
                    "label": v.label,
                    "change": v.change,
                    "parameters": {p.name: p.as_dict() for p in v.parameters},
                    "shares": {name: s.as_dict() for name, s in shares.items()},
                }
                for v, shares in zip(self.variants, self.shares)
            ],
        }


def _shares(parameters: Sequence[Parameter], points: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]) -> dict:
    names = [c["name"] for c in rows[0]["criteria"]]
    holds = {name: [bool(next(c for c in row["criteria"] if c["name"] == name)["passed"]) for row in rows] for name in names}
    holds[EVERY] = [all(c["passed"] for c in row["criteria"]) for row in rows]
    out = {}
    for name in (EVERY, *names):
        by_value: dict[str, dict[str, tuple[int, int]]] = {}
        for p in parameters:
            if not p.categorical:
                continue
            per = {}
            for value in p.values:
                mine = [h for h, pt in zip(holds[name], points) if pt[f"plant.{p.name}"] == value]
                per[str(value)] = (sum(mine), len(mine))
            by_value[p.name] = per
        out[name] = Share(sum(holds[name]), len(rows), by_value)
    return out


def study(
    file: str | Path,
    out: Path,
    *,
    fidelity: str = "mujoco-field",
    controller: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    edge: float = EDGE,
    latency_high: float | None = LATENCY_HIGH,
    expect_of: str | None = None,
    workers: int | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> RangeStudy:
    """Run every variant of the case's box in `file` with `samples` robots each into folder `out`
    (resuming what is there) and give each criterion's share per variant. `expect_of`: judge every
    robot by that level's expectation (`mujoco`: the bounds of the robot as it comes) instead of
    `fidelity`'s own.

    CaseError (naming the file) for a case without `plant.uncertain`; HarnessError for a level
    that draws no robots or more runs than a campaign holds (before any run)."""
    file = Path(file)
    case = load_case(file)
    uncertainty = uncertainty_of(case.plant)
    if uncertainty is None:
        raise CaseError(str(file), "plant.uncertain", "is required: the study moves the edges of the case's uncertain ranges")
    if fidelity not in STOCHASTIC_LEVELS:
        raise HarnessError(f"--fidelity {fidelity}: draws no robots; expected one of: {', '.join(STOCHASTIC_LEVELS)}")
    if not 0.0 < edge < 0.5:
        raise HarnessError(f"--edge {edge:g}: must be > 0 and < 0.5 (a share of each range's width)")
    boxes = variants(uncertainty, edge, latency_high)
    if len(boxes) * samples > MAX_RUNS:
        raise HarnessError(f"--samples {samples}: {len(boxes)} variants make {len(boxes) * samples:,} runs; at most {MAX_RUNS:,}")
    unit = Uncertainty(uncertainty.parameters, samples, uncertainty.seed).unit_points()
    points: list[dict[str, Any]] = []
    for v in boxes:
        for i, u in enumerate(unit):
            points.append({**{f"plant.{p.name}": p.value(float(x)) for p, x in zip(v.parameters, u)}, "plant.seed": i})
    base = robot_data(read_yaml(file))
    judged_as = expect_of or fidelity
    if judged_as not in case.fidelity:
        raise HarnessError(f"--expect-of {judged_as}: {case.name} is not judged on it ({', '.join(case.fidelity)})")
    narrow_expectation(base, fidelity, judged_as)
    chosen = controller or case.controller_name
    campaign = DesignCampaign(
        name=f"{case.name}.ranges",
        source=str(file),
        base=base,
        base_dir=file.parent,
        axes=uncertain_axes(uncertainty),
        sample="grid",
        fidelity=(fidelity,),
        controller=chosen,
        expect=base["expect"],
        description=f"range study of {case.name}",
        explicit=tuple(points),
        design={
            "method": "ranges",
            "samples": samples,
            "edge": edge,
            "latency_high": latency_high,
            "seed": uncertainty.seed,
            **({"expect_of": expect_of} if expect_of else {}),
        },
    )
    rows = run_campaign(campaign, out, fidelity=(fidelity,), controller=chosen, workers=workers, on_progress=on_progress)
    errors = [r for r in rows if r.get("error")]
    if errors:
        raise HarnessError(f"{len(errors)} of the {len(rows)} runs could not be made; the first: {errors[0]['error']}")
    if len(rows) != len(points):
        raise HarnessError(f"{out}: holds {len(rows)} rows for a study of {len(points)} runs; choose another --out")
    shares = tuple(
        _shares(v.parameters, points[k * samples : (k + 1) * samples], rows[k * samples : (k + 1) * samples])
        for k, v in enumerate(boxes)
    )
    return RangeStudy(case, fidelity, chosen, samples, edge, judged_as, tuple(boxes), shares, rows)


def _pct(k: int, n: int) -> str:
    return f"{k}/{n} ({100 * k / n:.0f} %)" if n else "-"


def markdown(result: RangeStudy, criterion: str = EVERY) -> str:
    """The study as a Markdown table: per variant, `criterion`'s share with its interval, and per
    value of each categorical parameter."""
    if criterion not in result.criteria:
        raise HarnessError(
            f"--criterion {criterion}: not a criterion of {result.case.name}; one of: {', '.join(result.criteria)}"
        )
    first = result.shares[0][criterion]
    values = [(name, value) for name, per in first.by_value.items() for value in per]
    head = ["box", "ranges", f"{criterion}: robots", "share (95 %)", *[f"{name} {value}" for name, value in values]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v, shares in zip(result.variants, result.shares):
        s = shares[criterion]
        low, high = s.interval
        cells = [v.label, v.change, f"{s.holds} of {s.robots}", f"{100 * s.fraction:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"]
        cells += [_pct(*s.by_value[name][value]) for name, value in values]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
