"""Where an STL requirement is decided: the moment, the comparison and the stretches that fail.

A formula's robustness at t = 0 is a min (and, always) or a max (or, eventually) of its parts'
robustness at chosen times. `explain` follows that choice down the syntax tree from t = 0: at
an `always` the time its operand is least in the window, at an `eventually` the time it is
greatest, at an `and` the least operand, at an `or` the greatest, through a `not`, until a
comparison (`progress_rate >= -0.01`) is reached. That comparison at that time is the worst
moment of the requirement (it fixes the robustness: a failing `always` is violated worst there,
a failing `eventually` came closest there), and the stretches of its window where the
comparison fails say for how long. Operators it does not take apart (until, since, shifts,
rises) end the walk at the time reached. Each part's robustness over time is rtamt's offline
monitor's, as for the criterion itself (`requirements.stl`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.core.diagnosis import violation_runs
from harness.core.signals import SIGNALS
from harness.requirements.stl import _compiled, _evaluate, _period_ns

_MIN = {"Conjunction"}
_MAX = {"Disjunction"}
_ALWAYS = {"Always", "TimedAlways"}
_EVENTUALLY = {"Eventually", "TimedEventually"}


@dataclass(frozen=True)
class Explanation:
    """The worst moment of a formula on a run: sample `step` (time `t`, s), the comparison that
    decides it there and its robustness, the window (s) that comparison was judged over, and
    the stretches of that window where it fails ((t first, t last, samples); `n_violations` in all)."""

    formula: str
    step: int
    t: float
    predicate: str
    robustness: float
    window: tuple[float, float]
    violations: list[tuple[float, float, int]] = field(default_factory=list)
    n_violations: int = 0
    #: the failing stretch that holds the worst moment ((t first, t last, samples)), None when it holds
    worst_stretch: tuple[float, float, int] | None = None
    signals: tuple[str, ...] = ()
    #: the temporal operator whose window the comparison was judged over (always, eventually, None)
    operator: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "predicate": self.predicate,
            "robustness": self.robustness,
            "window": list(self.window),
            "violations": [list(v) for v in self.violations],
            "n_violations": self.n_violations,
            "worst_stretch": None if self.worst_stretch is None else list(self.worst_stretch),
            "signals": list(self.signals),
            "operator": self.operator,
        }

    def text(self) -> str:
        """What decides the formula there: 'progress_rate >= -0.01 fails for 2 steps from
        t = 7.27 s', 'goal_distance <= 0.05 never holds in [0, 30] s', or the closest call."""
        lo, hi = self.window
        if not self.violations:
            return f"{self.predicate}: closest call (robustness {self.robustness:.3g})"
        if self.operator == "eventually":
            return f"{self.predicate} never holds in [{lo:.4g}, {hi:.4g}] s"
        t0, t1, n = self.worst_stretch or self.violations[0]
        first = f"for {n} steps from t = {t0:.4g} s to {t1:.4g} s" if n > 1 else f"for one step at t = {t0:.4g} s"
        more = ""
        if self.n_violations > 1:
            f0 = self.violations[0]
            more = f" ({self.n_violations} failing stretches in all, the first from t = {f0[0]:.4g} s)"
        return f"{self.predicate} fails {first}{more}"


def _variables(node) -> list[str]:
    if type(node).__name__ == "Variable":
        return [node.var]
    out: list[str] = []
    for child in node.children:
        out += [v for v in _variables(child) if v not in out]
    return out


def formula_signals(formula: str, period: float) -> tuple[str, ...]:
    """The signals `formula` speaks about, in the order it names them."""
    spec = _compiled(formula, _period_ns(period))
    return tuple(v for v in _variables(spec.ast.specs[-1]) if v in SIGNALS)


def _pretty(name: str) -> str:
    """rtamt's node name '(progress_rate)>=(-0.01)' as 'progress_rate >= -0.01'."""
    text = name
    for op in ("!==", ">=", "<=", "==", "!=", ">", "<"):
        if f"){op}(" in text:
            left, right = text.split(f"){op}(", 1)
            left = left[1:] if left.startswith("(") else left
            right = right[:-1] if right.endswith(")") else right
            return f"{left} {op} {right}"
    return text


def _dataset(signals: Mapping[str, np.ndarray]) -> dict[str, Any]:
    data: dict[str, Any] = {"time": [float(t) for t in signals["t"]]}
    for name in SIGNALS:
        data[name] = np.asarray(signals[name], dtype=float).tolist()
    return data


class _Traces:
    """Robustness over time of a formula's parts, each monitored once."""

    def __init__(self, signals: Mapping[str, np.ndarray], period: float) -> None:
        self.period_ns = _period_ns(period)
        self.data = _dataset(signals)
        self.n = len(self.data["time"])
        self.cache: dict[str, np.ndarray] = {}

    def __call__(self, node) -> np.ndarray:
        name = node.name
        if name not in self.cache:
            spec = _compiled(name, self.period_ns)
            values = np.array([float(v) for _, v in _evaluate(spec, self.data)], dtype=float)
            if values.size != self.n:  # not one value per sample: align on the start
                values = np.resize(np.append(values, np.full(max(0, self.n - values.size), np.nan)), self.n)
            self.cache[name] = values
        return self.cache[name]


def robustness_trace(formula: str, signals: Mapping[str, np.ndarray], period: float) -> np.ndarray:
    """The robustness of `formula` monitored from each sample on (its value at t = 0 is the
    criterion's margin): one value per sample, nan where the monitor gives none."""
    traces = _Traces(signals, period)
    values = traces(_compiled(formula, traces.period_ns).ast.specs[-1])
    return np.where(np.isfinite(values), values, np.nan)


def _pick(values: np.ndarray, lo: int, hi: int, least: bool) -> int:
    """The first index in [lo, hi] of the least (greatest) finite value, within rounding (1e-9
    relative: a robot reversing at |e| = pi is as wrong at the start as later); lo when none is finite."""
    window = values[lo : hi + 1]
    finite = np.where(np.isfinite(window), window, np.inf if least else -np.inf)
    if not np.isfinite(finite).any():
        return lo
    best = float(finite.min() if least else finite.max())
    slack = 1e-9 * max(1.0, abs(best))
    near = finite <= best + slack if least else finite >= best - slack
    return lo + int(np.argmax(near))


def _bounds(node, k: int, n: int, period: float) -> tuple[int, int]:
    begin, end = getattr(node, "begin", None), getattr(node, "end", None)
    if begin is None or end is None:
        return k, n - 1
    a = k + int(round(float(begin) / period))
    b = k + int(round(float(end) / period))
    return min(a, n - 1), min(b, n - 1)


def explain(formula: str, signals: Mapping[str, np.ndarray], period: float) -> Explanation:
    """The worst moment of `formula` over `signals` (name -> one sample per control step) at
    control period `period` s (see the module's docstring). FormulaError as `stl.robustness`."""
    traces = _Traces(signals, period)
    n = traces.n
    node = _compiled(formula, traces.period_ns).ast.specs[-1]
    k, window, sign, last = 0, (0, 0), 1.0, None
    while True:
        kind = type(node).__name__
        if kind in _ALWAYS or kind in _EVENTUALLY:
            lo, hi = _bounds(node, k, n, period)
            window, last = (lo, hi), ("always" if kind in _ALWAYS else "eventually")
            child = node.children[0]
            k = _pick(traces(child), lo, hi, least=kind in _ALWAYS)
            node = child
        elif kind in _MIN or kind in _MAX or kind == "Implies":
            children = list(node.children)
            values = [traces(c)[k] for c in children]
            if kind == "Implies":  # a -> b is (not a) or b
                values[0] = -values[0]
            finite = [v if math.isfinite(v) else (math.inf if kind in _MIN else -math.inf) for v in values]
            j = int(np.argmin(finite) if kind in _MIN else np.argmax(finite))
            node = children[j]
        elif kind == "Neg":
            sign = -sign
            node = node.children[0]
        else:
            break
    t = np.asarray(signals["t"], dtype=float)
    rho = sign * traces(node)  # what the comparison contributes: through a `not`, its negation
    lo, hi = window
    # the stretches that fail, where the requirement fails there (a holding `eventually` has some, and they say nothing)
    runs, count = violation_runs(t[lo : hi + 1], rho[lo : hi + 1]) if rho[k] < 0.0 else ([], 0)
    stretch = None
    if runs:
        a = b = k
        while a > lo and rho[a - 1] < 0.0:
            a -= 1
        while b < hi and rho[b + 1] < 0.0:
            b += 1
        stretch = (round(float(t[a]), 9), round(float(t[b]), 9), int(b - a + 1))
    return Explanation(
        formula=formula,
        step=int(k),
        t=round(float(t[k]), 9),
        predicate=("not " if sign < 0 else "") + _pretty(node.name),
        robustness=float(rho[k]),
        window=(round(float(t[lo]), 9), round(float(t[hi]), 9)),
        violations=runs,
        n_violations=count,
        worst_stretch=stretch,
        signals=tuple(v for v in _variables(node) if v in SIGNALS),
        operator=last,
    )
