"""Which STL requirements cannot fail: a sound lower bound of a formula's robustness over
every run, from the range each signal can take on the level.

The harness judges a formula by its robustness at t = 0 (it holds when that is >= 0:
harness.requirements.stl), so a formula cannot fail when the least robustness any trace
could give is >= 0. `robustness_range` computes an interval that contains the robustness
of a formula at every sample of every trace whose signals stay within given ranges: interval
arithmetic over rtamt's own syntax tree, each operator bounded as rtamt's discrete-time
offline monitor computes it (rtamt.semantics.stl.discrete_time.offline.ast_visitor, 0.4.10):

- a predicate is a difference of its sides (`a <= b` and `a < b`: b - a; `==`: -|a - b|;
  `!==`: |a - b|), `not` a negation, `and`/`or` min/max, `implies` max(-a, b), `iff`
  -|a - b|, `xor` |a - b|;
- a temporal operator's value is one of its operands' values at some sample of the window,
  or (a window with no sample of the trace) +inf for always/historically/next/prev and
  -inf for eventually/once/until/since and their strong forms: a window that starts at the
  current sample ([0:b], or none) always holds a sample of the trace, one that starts later
  may not (near the trace's end, or its start for the past operators, whatever its length);
- anything else (pow, a field of a variable, an rtamt node this module does not know):
  (-inf, inf), so that an unknown part can only keep a formula from being refused.

Float rounding: an endpoint is computed with the same floating-point operation as the
monitor's, and rounding is monotone, so the monitor's value stays within it. A refusal is
a proof given the ranges; the ranges are the loader's (`signal_ranges`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from contextvars import ContextVar
from functools import lru_cache

Range = tuple[float, float]
INF = math.inf
UNKNOWN: Range = (-INF, INF)


def _low(value: float) -> float:
    return -INF if math.isnan(value) else value


def _high(value: float) -> float:
    return INF if math.isnan(value) else value


def _neg(a: Range) -> Range:
    return (-a[1], -a[0])


def _add(a: Range, b: Range) -> Range:
    return (_low(a[0] + b[0]), _high(a[1] + b[1]))


def _sub(a: Range, b: Range) -> Range:
    return _add(a, _neg(b))


def _corners(op, a: Range, b: Range) -> Range:
    try:
        values = [op(p, q) for p in a for q in b]
    except (ZeroDivisionError, OverflowError):
        return UNKNOWN
    if any(math.isnan(v) for v in values):
        return UNKNOWN
    return (min(values), max(values))


def _mul(a: Range, b: Range) -> Range:
    return _corners(lambda p, q: p * q, a, b)


def _div(a: Range, b: Range) -> Range:
    if b[0] <= 0.0 <= b[1]:
        return UNKNOWN
    return _corners(lambda p, q: p / q, a, b)


def _abs(a: Range) -> Range:
    lo, hi = a
    if lo >= 0.0:
        return a
    if hi <= 0.0:
        return (-hi, -lo)
    return (0.0, max(-lo, hi))


def _sqrt(a: Range) -> Range:
    if a[0] < 0.0:
        # some trace within the ranges takes the square root of a negative: the robustness is
        # undefined there and the criterion fails (docs/stl-errors.md), so nothing is proven
        return UNKNOWN
    return (math.sqrt(a[0]), math.sqrt(a[1]))


def _exp(a: Range) -> Range:
    try:
        return (math.exp(a[0]), math.exp(a[1]))
    except OverflowError:
        return UNKNOWN  # an overflow on some trace: undefined there, a failing criterion


def _min(a: Range, b: Range) -> Range:
    return (min(a[0], b[0]), min(a[1], b[1]))


def _max(a: Range, b: Range) -> Range:
    return (max(a[0], b[0]), max(a[1], b[1]))


def _window_starts_now(node) -> bool:
    # rtamt keeps the bound as a number (a Fraction) and its unit apart: the sign is unit-free.
    try:
        return float(node.begin) == 0.0
    except (AttributeError, TypeError, ValueError):
        return False


@lru_cache(maxsize=1)
def _rules() -> dict:
    """rtamt node class -> (node, the range of its child i) -> its range."""
    from rtamt.semantics.enumerations.comp_oper import StlComparisonOperator as Op
    from rtamt.syntax.node.arithmetic.abs import Abs
    from rtamt.syntax.node.arithmetic.addition import Addition
    from rtamt.syntax.node.arithmetic.division import Division
    from rtamt.syntax.node.arithmetic.exp import Exp
    from rtamt.syntax.node.arithmetic.multiplication import Multiplication
    from rtamt.syntax.node.arithmetic.sqrt import Sqrt
    from rtamt.syntax.node.arithmetic.subtraction import Subtraction
    from rtamt.syntax.node.ltl.always import Always
    from rtamt.syntax.node.ltl.conjunction import Conjunction
    from rtamt.syntax.node.ltl.constant import Constant
    from rtamt.syntax.node.ltl.disjunction import Disjunction
    from rtamt.syntax.node.ltl.eventually import Eventually
    from rtamt.syntax.node.ltl.fall import Fall
    from rtamt.syntax.node.ltl.historically import Historically
    from rtamt.syntax.node.ltl.iff import Iff
    from rtamt.syntax.node.ltl.implies import Implies
    from rtamt.syntax.node.ltl.neg import Neg
    from rtamt.syntax.node.ltl.next import Next
    from rtamt.syntax.node.ltl.once import Once
    from rtamt.syntax.node.ltl.predicate import Predicate
    from rtamt.syntax.node.ltl.previous import Previous
    from rtamt.syntax.node.ltl.rise import Rise
    from rtamt.syntax.node.ltl.since import Since
    from rtamt.syntax.node.ltl.strong_next import StrongNext
    from rtamt.syntax.node.ltl.strong_previous import StrongPrevious
    from rtamt.syntax.node.ltl.until import Until
    from rtamt.syntax.node.ltl.variable import Variable
    from rtamt.syntax.node.ltl.xor import Xor
    from rtamt.syntax.node.stl.timed_always import TimedAlways
    from rtamt.syntax.node.stl.timed_eventually import TimedEventually
    from rtamt.syntax.node.stl.timed_historically import TimedHistorically
    from rtamt.syntax.node.stl.timed_once import TimedOnce
    from rtamt.syntax.node.stl.timed_since import TimedSince
    from rtamt.syntax.node.stl.timed_until import TimedUntil

    def predicate(node, sub) -> Range:
        left, right = sub(0), sub(1)
        op = node.operator.value
        if op in (Op.LEQ.value, Op.LESS.value):
            return _sub(right, left)
        if op in (Op.GEQ.value, Op.GREATER.value):
            return _sub(left, right)
        if op == Op.EQ.value:
            return _neg(_abs(_sub(left, right)))
        if op == Op.NEQ.value:
            return _abs(_sub(left, right))
        return UNKNOWN

    def unary(f):
        return lambda node, sub: f(sub(0))

    def binary(f):
        return lambda node, sub: f(sub(0), sub(1))

    def timed(universal: bool, operand: int):
        # A window [0:b] holds the current sample; a later one may hold no sample of the trace.
        def rule(node, sub) -> Range:
            lo, hi = sub(operand)
            if _window_starts_now(node):
                return (lo, hi)
            return (lo, INF) if universal else (-INF, hi)

        return rule

    same = unary(lambda a: a)  # the operand's value at some sample of a window holding the current one
    return {
        Variable: lambda node, sub: UNKNOWN if node.field else _signal(node.var),
        Constant: lambda node, sub: (float(node.val), float(node.val)),
        Predicate: predicate,
        Abs: unary(_abs),
        Sqrt: unary(_sqrt),
        Exp: unary(_exp),
        Neg: unary(_neg),
        Always: same,
        Eventually: same,
        Historically: same,
        Once: same,
        # The trace's last (next) or first (prev) sample has none: +inf, or -inf for the strong forms.
        Next: unary(lambda a: (a[0], INF)),
        Previous: unary(lambda a: (a[0], INF)),
        StrongNext: unary(lambda a: (-INF, a[1])),
        StrongPrevious: unary(lambda a: (-INF, a[1])),
        # min(-previous, now) with the first sample's previous -inf; min(previous, -now), +inf.
        Rise: unary(lambda a: (min(a[0], -a[1]), a[1])),
        Fall: unary(lambda a: (min(a[0], -a[1]), -a[0])),
        Addition: binary(_add),
        Subtraction: binary(_sub),
        Multiplication: binary(_mul),
        Division: binary(_div),
        Conjunction: binary(_min),
        Disjunction: binary(_max),
        Implies: binary(lambda a, b: _max(_neg(a), b)),
        Iff: binary(lambda a, b: _neg(_abs(_sub(a, b)))),
        Xor: binary(lambda a, b: _abs(_sub(a, b))),
        # max over now and later of min(psi there, phi before it): psi now bounds it below.
        Until: binary(lambda a, b: b),
        Since: binary(lambda a, b: b),
        TimedAlways: timed(True, 0),
        TimedHistorically: timed(True, 0),
        TimedEventually: timed(False, 0),
        TimedOnce: timed(False, 0),
        TimedUntil: timed(False, 1),
        TimedSince: timed(False, 1),
    }


_RANGES: ContextVar[Mapping[str, Range]] = ContextVar("signal_ranges")


def _signal(name: str) -> Range:
    lo, hi = _RANGES.get().get(name, UNKNOWN)
    return (float(lo), float(hi))


def node_range(node, ranges: Mapping[str, Range]) -> Range:
    """An interval holding the value of rtamt syntax node `node` at every sample of every
    trace whose signals stay within `ranges` (name -> (low, high)); UNKNOWN where unbounded
    (a signal `ranges` does not name, a node this module does not know)."""
    token = _RANGES.set(ranges)
    try:
        return _range(node, _rules())
    finally:
        _RANGES.reset(token)


def _range(node, rules: dict) -> Range:
    rule = rules.get(type(node))
    if rule is None:
        return UNKNOWN
    children = node.children  # binary nodes list each child twice: rtamt reads [0] and [1]
    return rule(node, lambda i: _range(children[i], rules))


def variables(node) -> list[str]:
    """The variables `node` reads, in order of first use."""
    seen: dict[str, None] = {}
    stack = [node]
    while stack:
        n = stack.pop()
        var = getattr(n, "var", None)
        if isinstance(var, str) and not getattr(n, "children", None):
            seen.setdefault(var)
        stack.extend(reversed(getattr(n, "children", []) or []))
    return list(seen)


def robustness_range(formula: str, ranges: Mapping[str, Range], period: float) -> Range:
    """An interval holding the robustness at t = 0 of `formula` (as the harness monitors it at
    control period `period` s) on every trace whose signals stay within `ranges`.
    FormulaError as check_formula for a formula that is not a requirement."""
    from harness.requirements.stl import _compiled, _period_ns

    top = _compiled(formula, _period_ns(period)).ast.specs[-1]
    try:
        return node_range(top, ranges)
    except RecursionError:
        return UNKNOWN


def formula_variables(formula: str, period: float) -> list[str]:
    from harness.requirements.stl import _compiled, _period_ns

    return variables(_compiled(formula, _period_ns(period)).ast.specs[-1])
