"""Fuzz target for STL requirements: random well-formed and ill-formed formulas over the run's
signals, loaded as a case loads them and monitored on random traces. Neither step may raise
anything but the harness's own errors (docs/stl-errors.md):

- at load, a formula is accepted or refused with CaseError naming `expect.stl.KEY`;
- on a trace, an accepted formula gives a criterion, FormulaError, or UndefinedRobustness (its
  arithmetic has no value there: with the time of the first such sample); the run reports
  both as CaseError naming `expect.stl.KEY`.

The default run tries 300 formulas (a few seconds). `TFL_STL_FUZZ_LONG=1` tries 10^4 (170 s
measured on a shared 2-core machine).
"""

from __future__ import annotations

import copy
import math
import os
import random

import numpy as np
import pytest

from harness.cases.loader import check_claims, parse_case
from harness.core.metrics import Criterion
from harness.core.signals import SIGNALS
from harness.errors import CaseError
from harness.requirements.stl import FormulaError, UndefinedRobustness, stl_criterion

COUNT = 10**4 if os.environ.get("TFL_STL_FUZZ_LONG") else 300
PERIOD = 0.01
NAMES = list(SIGNALS)

BASE = {
    "name": "fuzz",
    "description": "random STL requirements",
    "path": [[0.0, 0.0], [6.0, 0.0]],
    "initial_state": {"x": 0.0, "y": 0.5, "heading": 0.0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.5, "switch_radius": 0.1},
    "duration": 20,
    "fidelity": ["kinematic"],
    "expect": {"goal_reached": True},
}

CONSTANTS = ["0", "-0.0", "1", "0.5", "-2", "1e300", "1e-300", "1e308", "3.5", "100"]
WINDOWS = ["[0:1]", "[0:0]", "[0.5:2]", "[0:500ms]", "[1:1]", "[0:20]"]
BAD_WINDOWS = ["[5:1]", "[-1:5]", "[0:1e300]", "[0:1e20]", "[0:0.005]", "[2:-3]", "[1e400:1e401]", "[0:x]", "[:]"]
UNARY_ARITH = ["abs", "sqrt", "exp"]
TEMPORAL = ["always", "eventually", "historically", "once"]
BINARY_ARITH = ["+", "-", "*", "/"]
COMPARE = ["<=", ">=", "<", ">", "==", "!=", "<>"]
LOGIC = ["and", "or", "implies", "iff", "xor", "until", "since"]


def term(rng: random.Random, depth: int) -> str:
    roll = rng.random()
    if depth <= 0 or roll < 0.35:
        return rng.choice(NAMES) if rng.random() < 0.7 else rng.choice(CONSTANTS)
    if roll < 0.55:
        return f"{rng.choice(UNARY_ARITH)}({term(rng, depth - 1)})"
    if roll < 0.65:
        return f"pow({term(rng, depth - 1)}, {term(rng, depth - 1)})"
    return f"({term(rng, depth - 1)} {rng.choice(BINARY_ARITH)} {term(rng, depth - 1)})"


def formula(rng: random.Random, depth: int) -> str:
    roll = rng.random()
    if depth <= 0 or roll < 0.3:
        return f"{term(rng, 2)} {rng.choice(COMPARE)} {term(rng, 1)}"
    if roll < 0.55:
        return f"{rng.choice(TEMPORAL)}{rng.choice(WINDOWS) if rng.random() < 0.6 else ''} ({formula(rng, depth - 1)})"
    if roll < 0.65:
        return f"not ({formula(rng, depth - 1)})"
    return f"({formula(rng, depth - 1)}) {rng.choice(LOGIC)} ({formula(rng, depth - 1)})"


def hostile(rng: random.Random) -> str:
    """An ill-formed or extreme variant: each of the ways a formula can go wrong."""
    good = formula(rng, rng.randint(0, 3))
    kind = rng.randrange(10)
    if kind == 0:
        return f"{rng.choice(TEMPORAL)}{rng.choice(BAD_WINDOWS)} ({good})"
    if kind == 1:
        return " and ".join(f"({rng.choice(NAMES)} >= -1)" for _ in range(rng.randint(50, 400)))
    if kind == 2:
        depth = rng.randint(40, 400)
        return "always (" + "abs(" * depth + rng.choice(NAMES) + ")" * depth + " >= 0)"
    if kind == 3:
        return good[: rng.randrange(len(good) + 1)]  # truncated
    if kind == 4:
        return good.replace(rng.choice(NAMES), rng.choice(["xi", "speed", "T", "__import__", "x.y", "1x"]))
    if kind == 5:
        return f"always ({rng.choice(NAMES)} / {rng.choice(['0', '(1 - 1)', '0.0 * 5', '-0'])} >= 0)"
    if kind == 6:
        constant = rng.choice(["1e400", "exp(1000)", "pow(10, 400)", "sqrt(-1)", "1e308 * 10", "exp(1000) - exp(1000)"])
        return f"always ({constant} >= x)"
    if kind == 7:
        return "".join(rng.choice("()[]:<>=!&|~^+-*/ 0123456789.eaxtv") for _ in range(rng.randint(0, 40)))
    if kind == 8:
        return rng.choice(["", "   ", "x", "1", "x + 1", "abs(x)", "\n", "always", "always ()", "#"])
    return f"always ({term(rng, 3)} {rng.choice(COMPARE)} {term(rng, 3)})"


def trace(rng: random.Random, n: int) -> dict[str, np.ndarray]:
    pool = [0.0, -0.0, 1.0, -1.0, 0.5, 1e308, -1e308, 1e-308, math.inf, -math.inf, math.nan]
    out = {}
    for name in NAMES:
        column = [rng.choice(pool) if rng.random() < 0.3 else rng.uniform(-3, 3) for _ in range(n)]
        out[name] = np.asarray(column, dtype=float)
    out["t"] = np.arange(n) * PERIOD
    return out


def check_one(rng: random.Random, text: str) -> str:
    data = copy.deepcopy(BASE)
    data["expect"]["stl"] = {"k": text}
    try:
        check_claims(parse_case(data, "fuzz.yaml"))
    except CaseError as exc:
        assert exc.field == "expect.stl.k", (text, str(exc))
        assert "\n" not in str(exc) or "\n" in text, (text, str(exc))
        return "refused"
    outcomes = []
    for _ in range(2):
        signals = trace(rng, rng.randint(2, 60))
        try:
            criterion = stl_criterion("k", text, signals, PERIOD)
        except FormulaError:
            outcomes.append("formula-error")
            continue
        except UndefinedRobustness as exc:  # an error of the requirement, at a sample of the run
            assert exc.time is None or exc.time in signals["t"], (text, exc.time)
            assert "undefined" in str(exc) and "\n" not in str(exc), text
            outcomes.append("undefined")
            continue
        assert isinstance(criterion, Criterion) and math.isfinite(criterion.margin), text
        outcomes.append("measured")
    return "+".join(outcomes)


def test_no_formula_and_no_trace_gives_a_traceback():
    rng = random.Random(20261216)
    seen: dict[str, int] = {}
    for i in range(COUNT):
        text = formula(rng, rng.randint(0, 4)) if i % 2 == 0 else hostile(rng)
        try:
            outcome = check_one(rng, text)
        except AssertionError:
            raise
        except Exception as exc:  # noqa: BLE001 - the point: any other exception is a bug
            pytest.fail(f"{text!r}: {type(exc).__name__}: {exc}")
        for part in outcome.split("+"):
            seen[part] = seen.get(part, 0) + 1
    # the fuzzer reaches every outcome, so that it tests something
    assert seen.get("refused", 0) > COUNT // 10, seen
    assert seen.get("measured", 0) > COUNT // 10, seen
    assert seen.get("undefined", 0) > 0, seen
