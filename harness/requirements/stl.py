"""Requirements as Signal Temporal Logic formulas over a run's signals, monitored by rtamt.

A case states them under `expect.stl` (key -> formula); each becomes a criterion named
`stl.KEY` whose margin is the formula's robustness at t = 0 (positive: holds by that much,
negative: violated by that much; it holds when the robustness is >= 0, as the `<=` bounds of
the other criteria hold on their boundary). The monitor is rtamt's discrete-time offline
one, with the sampling period equal to the control period of the level that ran: one sample
per control step, the signals of `harness.core.signals`. Time bounds of the temporal
operators are in seconds (`eventually[0:20] (...)`, or with a unit: `[0:500ms]`) and must
be whole multiples of the control period.
"""

from __future__ import annotations

import difflib
import logging
import math
import re
from collections.abc import Iterable, Mapping
from contextlib import contextmanager
from functools import lru_cache
from typing import Any

import numpy as np

from harness.core.metrics import Criterion
from harness.core.signals import SIGNALS

#: Prefix of the criterion names of STL requirements in reports and JSON.
CRITERION_PREFIX = "stl."


class FormulaError(ValueError):
    """A formula that does not parse, names an unknown signal, or is not a requirement."""


@contextmanager
def _quiet_rtamt():
    # rtamt reports an undeclared variable through the root logger before failing on it; the
    # harness reports it itself, in one line.
    previous = logging.root.manager.disable
    logging.disable(logging.WARNING)
    try:
        yield
    finally:
        logging.disable(previous)


def _period_ns(period: float) -> int:
    ns = round(period * 1e9)
    if ns <= 0 or not math.isclose(ns, period * 1e9, rel_tol=1e-9, abs_tol=1e-6):
        raise FormulaError(f"the control period {period!r} s is not a whole number of nanoseconds")
    return ns


def _unknown_signal(name: str) -> FormulaError:
    hint = difflib.get_close_matches(name, SIGNALS, n=1)
    suggestion = f" (did you mean {hint[0]!r}?)" if hint else ""
    return FormulaError(f"unknown signal {name!r}{suggestion}; expected one of: {', '.join(SIGNALS)}")


def _short(message: str) -> str:
    # ANTLR lists every token it would have accepted; the position and the culprit suffice.
    message = re.sub(r"\s*expecting \{.*\}", "", message)
    message = message.replace("RTAMT Exception: ", "").replace("Syntax ERROR, ", "").strip()
    return message.replace(
        "The operator bound must be a multiple of the sampling period",
        "a time bound is not a whole multiple of the control period",
    )


@lru_cache(maxsize=256)
def _compiled(formula: str, period_ns: int):
    """The parsed rtamt specification of `formula` at sampling period `period_ns` (cached: a
    falsification evaluates one formula hundreds of times; the offline monitor keeps no state
    between evaluations)."""
    import rtamt  # ~0.1 s to import: only where a case states STL requirements
    from rtamt.exception.exception import RTAMTException

    if not isinstance(formula, str) or not formula.strip():
        raise FormulaError("must be a non-empty formula")
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in SIGNALS:
        spec.declare_var(name, "float")
    spec.spec = formula
    spec.set_sampling_period(period_ns, "ns", 0.1)
    with _quiet_rtamt():
        try:
            spec.parse()
        except KeyError as exc:  # rtamt's way of meeting an undeclared identifier
            raise _unknown_signal(str(exc.args[0]) if exc.args else "?") from None
        except RTAMTException as exc:
            raise FormulaError(f"does not parse: {_short(str(exc))}") from None
        except Exception as exc:  # noqa: BLE001 - the parser's other failures are bad input too
            raise FormulaError(f"does not parse: {type(exc).__name__}: {exc}") from None
    top = spec.ast.specs[-1]
    kind = type(top)
    if kind.__name__ in ("Variable", "Constant") or kind.__module__.startswith("rtamt.syntax.node.arithmetic"):
        raise FormulaError(f"{formula!r} is a value, not a requirement: compare it, e.g. 'always ({formula.strip()} <= 0.1)'")
    # rtamt checks the time bounds against the sampling period only when it evaluates: once on
    # a two-sample trace, so that a bad bound is refused with the file, not in mid-run.
    _evaluate(spec, {name: [0.0, 0.0] for name in SIGNALS} | {"time": [0.0, period_ns * 1e-9]})
    return spec


def _evaluate(spec, dataset: dict[str, Any]) -> list:
    from rtamt.exception.exception import RTAMTException

    with _quiet_rtamt():
        try:
            return spec.evaluate(dataset)
        except RTAMTException as exc:
            raise FormulaError(_short(str(exc))) from None


def check_formula(formula: str, period: float) -> None:
    """FormulaError when `formula` is not a requirement the monitor can check at `period` s."""
    _compiled(formula, _period_ns(period))


def robustness(formula: str, signals: Mapping[str, np.ndarray], period: float) -> float:
    """The robustness of `formula` at t = 0 over `signals` (name -> one sample per control step)."""
    spec = _compiled(formula, _period_ns(period))
    if len(signals["t"]) < 2:
        # rtamt 0.4.10's offline monitor fails (UnboundLocalError) on a single sample: a run
        # that ends at its start, e.g. one that starts within the goal's switch circle.
        raise FormulaError("the run has a single sample (it ends where it starts): rtamt cannot monitor it")
    dataset: dict[str, Any] = {"time": [float(t) for t in signals["t"]]}
    for name in SIGNALS:
        dataset[name] = np.asarray(signals[name], dtype=float).tolist()
    return float(_evaluate(spec, dataset)[0][1])


def stl_criterion(key: str, formula: str, signals: Mapping[str, np.ndarray], period: float) -> Criterion:
    """The criterion `stl.KEY`: the formula, its robustness, holds iff the robustness is >= 0.

    FormulaError when the robustness is infinite: rtamt's value for a time window that lies
    beyond the end of the run, where the run says nothing either way."""
    rho = robustness(formula, signals, period)
    if not math.isfinite(rho):
        end = float(signals["t"][-1])
        raise FormulaError(f"robustness {rho}: the run ends at t = {end:g} s, before the formula's time window")
    return Criterion(CRITERION_PREFIX + key, formula, round(rho, 6), rho >= 0.0, margin=rho)


def stl_criteria(formulas: Iterable[tuple[str, str]], signals: Mapping[str, np.ndarray], period: float) -> list[Criterion]:
    return [stl_criterion(key, formula, signals, period) for key, formula in formulas]
