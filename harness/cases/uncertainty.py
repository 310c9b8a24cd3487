"""What the model does not know about the robot (`plant.uncertain`), and the robots drawn from it.

A case names its uncertain plant parameters and how many robots to judge it on:

    plant:
      uncertain:                      # plant key -> [low, high] (uniform), a list of presets, or {values: [...]}
        latency: [0.1, 0.35]
        smoother: [none, kobuki_core, turtlebot]
      samples: 32                     # robots, from a scrambled Sobol' sequence (scipy.stats.qmc)
      sample_seed: 0                  # the sequence's scrambling (default 0)
      seeds_per_robot: 4              # noise seeds each robot runs on (default 1)

(`uncertain: default` is mujoco-field's own, `levels.FIELD_UNCERTAINTY`.) Robot i has the
parameters of the Sobol' point i, mapped to each parameter's range (a list: equal shares of
[0, 1), one per value), and the noise seed i; with `seeds_per_robot: K` the seeds i, i + N, ..,
i + (K - 1) N of N robots (`seed_of`: the one seed rule, so robot i's first seed is the seed it
has with K = 1, and no two runs of a population share a seed). `Robot.plant` is the whole `plant:` mapping of
that one robot (the case's fixed keys, its drawn values, its seed or `seeds: [..]`), so a case
with that mapping runs the same robot alone (over its seeds). A drawn latency is rounded to the physics step (a run's
times are whole steps), other numbers to 6 significant digits: the values shown are the values run.

The checks of `check_population` are the loader's; the schema has already checked each key,
type and bound (an endpoint of a range within the plant key's own range).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.cases.levels import PHYSICS_STEP, STOCHASTIC_LEVELS, is_stochastic, steps_in, uncertain_spec
from harness.errors import CaseError

#: The plant keys a population may leave uncertain: numbers, and the smoother's presets.
NUMBER_KEYS = (
    "latency",
    "wheel_lag",
    "wheel_radius_delta",
    "gyro_scale_error",
    "gyro_bias",
    "gyro_noise",
    "friction",
    "payload",
)
NAME_KEYS = ("smoother",)
UNCERTAIN_KEYS = (*NUMBER_KEYS, *NAME_KEYS)
#: The `plant:` keys of a population of robots, not of one robot.
POPULATION_KEYS = ("uncertain", "samples", "sample_seed", "seeds_per_robot")
#: The expectation keys that count robots (not of one robot's run).
ROBOT_SHARES = ("sample_fraction", "robot_fraction")
#: The design: scrambled Sobol' points (balanced when the number of robots is a power of two).
DESIGN = "sobol"
#: Significant digits a drawn number keeps (latency: whole physics steps).
DIGITS = 6


@dataclass(frozen=True)
class Parameter:
    """One uncertain plant key: a range [low, high] drawn uniformly, or `values`, each equally likely."""

    name: str
    low: float | None = None
    high: float | None = None
    values: tuple[Any, ...] | None = None

    @property
    def categorical(self) -> bool:
        return self.values is not None

    def value(self, u: float) -> Any:
        """The value at u in [0, 1): low + u (high - low), rounded (`robot_value`); or the value
        whose share of [0, 1) holds u."""
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        return robot_value(self.name, self.low + float(u) * (self.high - self.low))

    def as_dict(self) -> dict[str, Any]:
        if self.values is not None:
            return {"values": list(self.values)}
        return {"range": [self.low, self.high]}

    def text(self) -> str:
        if self.values is not None:
            return "{" + ", ".join(map(str, self.values)) + "}"
        return f"[{self.low:g}, {self.high:g}]"


@dataclass(frozen=True)
class Robot:
    """One robot of a population: its index, noise seed, drawn values, and whole `plant:` mapping."""

    index: int
    seed: int
    params: Mapping[str, Any]
    plant: Mapping[str, Any]
    #: Every noise seed the robot runs on (`seed_of`), its first `seed`.
    seeds: tuple[int, ...] = ()

    @property
    def nested(self) -> bool:
        """Whether the robot runs on several seeds (`plant.seeds_per_robot` > 1)."""
        return len(self.seeds) > 1


@dataclass(frozen=True)
class Uncertainty:
    parameters: tuple[Parameter, ...]
    samples: int
    seed: int = 0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def unit_points(self, n: int | None = None) -> np.ndarray:
        """(n, d) points of the scrambled Sobol' sequence in [0, 1)^d (default n: `samples`)."""
        from scipy.stats import qmc  # heavy (about 1 s): only a population draws its robots

        n = self.samples if n is None else n
        with warnings.catch_warnings():  # n not a power of two: the sequence's first n points, less balanced
            warnings.simplefilter("ignore", category=UserWarning)
            return qmc.Sobol(len(self.parameters), scramble=True, seed=self.seed).random(n)

    def values_at(self, u: Sequence[float]) -> dict[str, Any]:
        """The parameters at point u of the unit cube."""
        return {p.name: p.value(x) for p, x in zip(self.parameters, u)}

    def as_dict(self) -> dict[str, Any]:
        return {
            "design": DESIGN,
            "samples": self.samples,
            "sample_seed": self.seed,
            "parameters": {p.name: p.as_dict() for p in self.parameters},
        }


def robot_value(name: str, x: float) -> Any:
    """A drawn value of plant key `name` as it runs: a latency in whole physics steps, other
    numbers to DIGITS significant digits (so the value shown, written back, is the value run)."""
    if name == "latency":
        return round(round(x / PHYSICS_STEP) * PHYSICS_STEP, 9)
    return float(f"{x:.{DIGITS}g}")


def parameter(name: str, spec: Any) -> Parameter:
    """The Parameter of one (validated) entry of `uncertain`."""
    if isinstance(spec, Mapping):
        values = spec["values"]
        return Parameter(name, values=tuple(v if isinstance(v, str) else float(v) for v in values))
    if name in NAME_KEYS:
        return Parameter(name, values=tuple(spec))
    low, high = spec
    return Parameter(name, low=float(low), high=float(high))


def uncertainty_of(plant: Mapping[str, Any]) -> Uncertainty | None:
    """The uncertainty of a (validated) `plant:` mapping, or None when it names none."""
    spec = uncertain_spec(plant)
    if spec is None:
        return None
    return Uncertainty(
        tuple(parameter(name, value) for name, value in spec.items()),
        int(plant["samples"]),
        int(plant.get("sample_seed", 0)),
    )


def fixed_plant(plant: Mapping[str, Any]) -> dict[str, Any]:
    """A `plant:` mapping without its population keys (what every robot shares)."""
    return {k: v for k, v in plant.items() if k not in POPULATION_KEYS}


def seed_of(robot: int, k: int, robots: int) -> int:
    """The k-th noise seed (0-based) of robot `robot` of a design of `robots` robots: robot + k x robots.

    The one seed rule of the harness's designs: a population's robot i with K seeds runs on the
    seeds i, i + N, .., i + (K - 1) N (K = 1: the seed i), so adding seeds keeps every run made
    and no two runs share a seed. A sensitivity design's point and a falsification's candidate
    are robots of their own design, but hold the noise fixed instead (common random numbers:
    the seeds 0 .. K - 1 of every point, `harness.uncertainty.sensitivity`), so that the
    parameters alone move their outputs."""
    return robot + k * robots


def seeds_per_robot(plant: Mapping[str, Any]) -> int:
    """K of `plant.seeds_per_robot` (default 1)."""
    return int(plant.get("seeds_per_robot", 1))


def robots(plant: Mapping[str, Any]) -> tuple[Robot, ...]:
    """The robots of a (validated) `plant:` mapping with `uncertain` (none without)."""
    uncertainty = uncertainty_of(plant)
    if uncertainty is None:
        return ()
    fixed = fixed_plant(plant)
    k_seeds, n = seeds_per_robot(plant), uncertainty.samples
    out = []
    for i, u in enumerate(uncertainty.unit_points()):
        params = uncertainty.values_at(u)
        seeds = tuple(seed_of(i, k, n) for k in range(k_seeds))
        own = {"seed": i} if k_seeds == 1 else {"seeds": list(seeds)}
        out.append(Robot(i, i, params, {**fixed, **params, **own}, seeds))
    return tuple(out)


def robot_data(data: Mapping[str, Any]) -> dict[str, Any]:
    """A case mapping (as the YAML parses) of one robot: the population's keys dropped from
    `plant:` and the shares of robots (`ROBOT_SHARES`) from every expectation, so that parameters set on it
    (a campaign's axes, a search's point, a sensitivity's sample) make one run (with
    `seeds_per_robot`, `seed_fraction` goes too: a robot's share of its seeds)."""
    out = dict(data)
    shares = ROBOT_SHARES
    if isinstance(out.get("plant"), Mapping):
        if "seeds_per_robot" in out["plant"]:
            shares = (*ROBOT_SHARES, "seed_fraction")
        out["plant"] = fixed_plant(out["plant"])
    expect = out.get("expect")
    if isinstance(expect, Mapping):
        expect = {k: v for k, v in expect.items() if k not in shares}
        if isinstance(expect.get("per_fidelity"), Mapping):
            expect["per_fidelity"] = {
                level: {k: v for k, v in e.items() if k not in shares} if isinstance(e, Mapping) else e
                for level, e in expect["per_fidelity"].items()
            }
        out["expect"] = expect
    return out


def check_population(
    plant: Mapping[str, Any],
    fidelity: Sequence[str],
    duration: float,
    source: str,
    fractions: Sequence[tuple[str, Any]] = (),
) -> None:
    """CaseError for a population that cannot be drawn or run as written (after the schema):
    `samples` and `uncertain` each without the other, with `seeds` or `seed`, off mujoco-field;
    a key both fixed and uncertain; a range with low >= high; a latency that is not a whole
    number of physics steps or not shorter than the run; `wheel_radius_delta` with
    `wheel_radius`. `fractions`: (field, value) of each `sample_fraction` the case sets."""
    if "wheel_radius_delta" in plant and "wheel_radius" in plant:
        raise CaseError(source, "plant.wheel_radius_delta", "not with plant.wheel_radius: give {left, right} or the difference")
    has_samples, spec = "samples" in plant, plant.get("uncertain")
    for where, value in fractions:
        if value is not None and not has_samples:
            raise CaseError(source, where, "needs a population of robots: plant.uncertain and plant.samples")
    for key in ("sample_seed", "seeds_per_robot"):
        if key in plant and not has_samples:
            raise CaseError(source, f"plant.{key}", "needs plant.samples (the robots it draws)")
    if "sample_seed" in plant and not has_samples:
        raise CaseError(source, "plant.sample_seed", "needs plant.samples (the robots it draws)")
    if has_samples and spec is None:
        raise CaseError(source, "plant.samples", "needs plant.uncertain: what differs between the robots")
    if spec is None:
        return
    if not has_samples:
        raise CaseError(source, "plant.uncertain", "needs plant.samples: how many robots to draw")
    if "seeds" in plant:
        raise CaseError(
            source,
            "plant.samples",
            "give seeds (one robot, N noise seeds) or samples (N robots, each its own seed), not both",
        )
    if "seed" in plant:
        raise CaseError(source, "plant.seed", "not with plant.samples: robot i runs with the noise seed i")
    if not any(is_stochastic(level) for level in fidelity):
        only = " and ".join(STOCHASTIC_LEVELS)
        raise CaseError(source, "plant.uncertain", f"a population runs on {only} only, and the case does not run on it")
    resolved = uncertain_spec(plant)
    where = "plant.uncertain" if spec == "default" else None
    for name, value in resolved.items():
        field = where or f"plant.uncertain.{name}"
        if name in plant:
            raise CaseError(source, f"plant.{name}", f"is also uncertain ({field}): give it fixed or uncertain, not both")
        if name == "wheel_radius_delta" and "wheel_radius" in plant:
            raise CaseError(source, "plant.wheel_radius", f"not with an uncertain wheel_radius_delta ({field})")
        p = parameter(name, value)
        if not p.categorical and not p.low < p.high:
            raise CaseError(
                source,
                field,
                f"a range needs low < high, got [{p.low:g}, {p.high:g}] (a known value goes under plant.{name})",
            )
        if name == "latency":
            values = p.values if p.categorical else (p.low, p.high)
            for i, v in enumerate(values):
                at = f"{field}.values[{i}]" if p.categorical and where is None else field
                if p.categorical and v > 0:
                    steps_in(v, PHYSICS_STEP, "latency", source, at)
                if v >= duration:
                    raise CaseError(
                        source,
                        at,
                        f"latency {v!r} s is not shorter than the duration {duration!r} s: no command would act",
                    )


def population_size(plant: Mapping[str, Any], fidelity: str) -> int:
    """The runs a case makes on `fidelity`: its robots or seeds on the stochastic level, else one."""
    if not is_stochastic(fidelity):
        return 1
    if "samples" in plant:
        return int(plant["samples"]) * seeds_per_robot(plant)
    seeds = plant.get("seeds", 1)
    return len(seeds) if isinstance(seeds, list) else int(seeds)
