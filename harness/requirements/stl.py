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
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np

from harness.core.metrics import Criterion
from harness.core.signals import SIGNALS

#: Prefix of the criterion names of STL requirements in reports and JSON.
CRITERION_PREFIX = "stl."


class FormulaError(ValueError):
    """A formula that does not parse, names an unknown signal, or is not a requirement."""


class UndefinedRobustness(ArithmeticError):
    """A run on which the formula's arithmetic has no value at some sample (a division by zero,
    the square root of a negative value, an overflow, inf - inf): the requirement cannot be
    judged on that run, an error of the requirement (`stl_criterion`). `time`: s, the first
    sample whose value is undefined, where known."""

    def __init__(self, why: str, time: float | None = None) -> None:
        super().__init__(why)
        self.why = why
        self.time = time

    def __str__(self) -> str:
        at = f" at t = {self.time:g} s" if self.time is not None else ""
        return f"its robustness is undefined{at}: the formula's arithmetic meets {self.why}"


#: The deepest nesting of operators a formula may have (the monitors walk the tree recursively).
MAX_DEPTH = 64
#: The longest time bound of a temporal operator, in control periods.
MAX_WINDOW_STEPS = 10**6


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
        except RecursionError:
            raise FormulaError(f"nests its operators too deeply: at most {MAX_DEPTH} levels") from None
        except Exception as exc:  # noqa: BLE001 - the parser's other failures are bad input too
            raise FormulaError(f"does not parse: {type(exc).__name__}: {exc}") from None
    if not spec.ast.specs:
        raise FormulaError("must be a non-empty formula")
    top = spec.ast.specs[-1]
    _check_tree(top, spec.ast, period_ns)
    kind = type(top)
    if kind.__name__ in ("Variable", "Constant") or kind.__module__.startswith("rtamt.syntax.node.arithmetic"):
        raise FormulaError(f"{formula!r} is a value, not a requirement: compare it, e.g. 'always ({formula.strip()} <= 0.1)'")
    # rtamt checks the time bounds against the sampling period only when it evaluates: once on
    # a two-sample trace, so that a bad bound is refused with the file, not in mid-run.
    try:
        _evaluate(spec, {name: [0.0, 0.0] for name in SIGNALS} | {"time": [0.0, period_ns * 1e-9]})
    except UndefinedRobustness:
        pass  # e.g. 1 / xi1 on an all-zero trace: a property of that trace, not of the formula
    return spec


def _check_tree(top, ast, period_ns: int) -> None:
    """FormulaError for a formula whose tree is too deep, whose time bounds are negative,
    reversed or too long, or whose constant arithmetic has no finite value (`1 / 0`, `exp(1000)`)."""
    stack = [(top, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise FormulaError(f"nests its operators too deeply: at most {MAX_DEPTH} levels")
        if hasattr(node, "begin") and hasattr(node, "end") and hasattr(node, "begin_unit"):
            shown = f"[{_bound(node.begin)}{node.begin_unit}:{_bound(node.end)}{node.end_unit}]"
            if node.begin < 0 or node.end < 0:
                raise FormulaError(f"the time interval {shown} has a negative end: bounds are >= 0 s from now")
            try:  # in control periods, as rtamt's time_unit_transformer reads them
                unit_of = node.begin_unit or node.end_unit or ast.unit
                period = Fraction(period_ns) * Fraction(ast.U["ns"])
                begin = Fraction(node.begin) * Fraction(ast.U[unit_of]) / period
                end = Fraction(node.end) * Fraction(ast.U[node.end_unit or ast.unit]) / period
            except (OverflowError, ValueError, ZeroDivisionError, KeyError, TypeError) as exc:
                raise FormulaError(f"the time interval {shown} cannot be read: {exc}") from None
            if begin.denominator != 1 or end.denominator != 1:
                raise FormulaError(f"the time interval {shown}: a time bound is not a whole multiple of the control period")
            if begin > end:
                raise FormulaError(f"the time interval {shown} has its ends reversed: write [a:b] with a <= b")
            if end > MAX_WINDOW_STEPS:
                raise FormulaError(
                    f"the time interval {shown} is too long: at most {MAX_WINDOW_STEPS} control periods"
                    f" ({MAX_WINDOW_STEPS * period_ns * 1e-9:g} s)"
                )
        children = list(getattr(node, "children", None) or [])
        if type(node).__name__ == "Constant" and not math.isfinite(float(node.val)):
            raise FormulaError(f"the constant {node.val} is not a finite number")
        if type(node).__name__ == "Division" and not _reads_signals(children[1]):
            try:
                zero = _constant_value(children[1]) == 0.0
            except (ArithmeticError, ValueError, _Unfoldable):
                zero = False  # reported below as a constant without a value
            if zero:
                raise FormulaError("divides by a constant zero")
        if children and not _reads_signals(node):
            kind = type(node).__module__
            if kind.startswith("rtamt.syntax.node.arithmetic"):
                try:
                    value = _constant_value(node)
                except _Unfoldable:
                    value = 0.0
                except (ArithmeticError, ValueError) as exc:
                    raise FormulaError(f"a constant part of it has no value: {exc}") from None
                if not math.isfinite(value):
                    raise FormulaError(f"a constant part of it is not a finite number ({value})")
                continue
        stack.extend((child, depth + 1) for child in children)


def _bound(value) -> str:
    try:
        return f"{float(value):g}"
    except OverflowError:
        return f"{str(value)[:6]}...({len(str(value))} digits)"


def _reads_signals(node) -> bool:
    stack = [node]
    while stack:
        n = stack.pop()
        if _node_kinds().get(type(n)) == "variable":
            return True
        stack.extend(getattr(n, "children", None) or [])
    return False


def _constant_value(node) -> float:
    """The value of an arithmetic subtree without signals, as rtamt computes it (Python floats)."""
    name = type(node).__name__
    if name == "Constant":
        return float(node.val)
    arity = 1 if name in ("Neg", "Abs", "Sqrt", "Exp") else 2
    # rtamt evaluates children[0] (and [1]); its parser sometimes lists them twice
    args = [_constant_value(child) for child in node.children[:arity]]
    operations = {
        "Neg": lambda a: -a,
        "Abs": abs,
        "Addition": lambda a, b: a + b,
        "Subtraction": lambda a, b: a - b,
        "Multiplication": lambda a, b: a * b,
        "Division": lambda a, b: a / b,
        "Sqrt": math.sqrt,
        "Exp": math.exp,
        "Pow": math.pow,
    }
    if name not in operations or len(args) != arity:
        raise _Unfoldable
    return float(operations[name](*args))


class _Unfoldable(Exception):
    """A constant subtree of a shape the load-time fold does not know: rtamt evaluates it."""


def _evaluate(spec, dataset: dict[str, Any]) -> list:
    from rtamt.exception.exception import RTAMTException

    with _quiet_rtamt():
        try:
            return spec.evaluate(dataset)
        except RTAMTException as exc:
            raise FormulaError(_short(str(exc))) from None
        except ZeroDivisionError:
            raise UndefinedRobustness("a division by zero") from None
        except OverflowError:
            raise UndefinedRobustness("an overflow (exp or pow beyond the largest float)") from None
        except ValueError as exc:  # math.sqrt or math.pow outside their domain
            raise UndefinedRobustness(f"a value outside an operation's domain ({exc}: e.g. sqrt of a negative value)") from None


def check_formula(formula: str, period: float) -> None:
    """FormulaError when `formula` is not a requirement the monitor can check at `period` s."""
    _compiled(formula, _period_ns(period))


def robustness(formula: str, signals: Mapping[str, np.ndarray], period: float) -> float:
    """The robustness of `formula` at t = 0 over `signals` (name -> one sample per control step):
    rtamt's value, computed by `_NumpyMonitor` where it covers the formula and the trace, by
    rtamt otherwise."""
    period_ns = _period_ns(period)
    spec = _compiled(formula, period_ns)
    if len(signals["t"]) < 2:
        # rtamt 0.4.10's offline monitor fails (UnboundLocalError) on a single sample: a run
        # that ends at its start, e.g. one that starts within the goal's switch circle.
        raise FormulaError("the run has a single sample (it ends where it starts): rtamt cannot monitor it")
    fast = _numpy_monitor(formula, period_ns)
    if fast is not None:
        try:
            return fast.robustness(signals)
        except _NotCovered:
            pass
    try:
        return rtamt_robustness(spec, signals)
    except RecursionError:
        raise FormulaError(f"nests its operators too deeply for the monitor: at most {MAX_DEPTH} levels") from None


def rtamt_robustness(spec, signals: Mapping[str, np.ndarray]) -> float:
    """rtamt's own robustness at t = 0 of the compiled `spec` over `signals`."""
    dataset: dict[str, Any] = {"time": [float(t) for t in signals["t"]]}
    for name in SIGNALS:
        dataset[name] = np.asarray(signals[name], dtype=float).tolist()
    return float(_evaluate(spec, dataset)[0][1])


# --- rtamt's offline monitor in numpy ---------------------------------------------------------
#
# rtamt 0.4.10's discrete-time offline monitor (rtamt.semantics.stl.discrete_time.offline.
# ast_visitor) walks the formula's tree with a Python loop per node and sample: 90 % of a run
# with STL requirements. _NumpyMonitor computes the same numbers over whole arrays: each
# arithmetic step is the same IEEE operation on the same operands (numpy's elementwise
# float64 +, -, *, /, abs, negation), and each min / max picks the element Python's builtins
# pick: min(a, b) is b if b < a else a (NaN and the sign of a zero follow), a running or
# windowed min / max of rtamt's loops keeps the first of equal values in its scan order, which
# only matters for 0.0 against -0.0 (`_zero_signs`). What it does not reproduce it leaves to
# rtamt: a node kind it does not cover (until, since, next, prev, rise, fall, sqrt, exp, pow, a
# variable's field), always[a:b] or eventually[a:b] applied to a variable itself (on a short
# trace rtamt pads the variable's own list, which later reads then see), and on a trace, a NaN
# entering a running or windowed min / max or a division by zero (rtamt raises).
# tests/test_stl.py holds it to rtamt's value bit for bit over the shipped requirements and
# random formulas and traces.


class _NotCovered(Exception):
    """A formula, or a trace, whose robustness rtamt computes itself."""


class _NumpyMonitor:
    """A formula's tree as numpy functions of the signals (name -> float64 array)."""

    def __init__(self, top, interpreter) -> None:
        self.variables: set[str] = set()
        self.interpreter = interpreter
        self.top = self._plan(top)

    def robustness(self, signals: Mapping[str, np.ndarray]) -> float:
        n = len(signals["t"])
        env = {name: np.asarray(signals[name], dtype=float) for name in self.variables}
        if any(a.shape != (n,) for a in env.values()):
            raise _NotCovered
        with np.errstate(all="ignore"):  # inf - inf and the like: NaN, as in Python, without a warning
            return float(self.top(env, n)[0])

    def arithmetic_fault(self, signals: Mapping[str, np.ndarray]) -> str | None:
        """What of the formula's arithmetic overflows or has no value on `signals`, or None."""
        env = {name: np.asarray(signals[name], dtype=float) for name in self.variables}
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                self.top(env, len(signals["t"]))
        except FloatingPointError as exc:
            return str(exc).replace("encountered in", "in")
        except _NotCovered:
            return None
        return None

    def _plan(self, node):
        kinds = _node_kinds()
        kind = kinds.get(type(node))
        if kind is None:
            raise _NotCovered
        return getattr(self, "_" + kind)(node)

    def _children(self, node):
        return self._plan(node.children[0]), self._plan(node.children[1])

    def _variable(self, node):
        if node.field:
            raise _NotCovered
        name = node.var
        self.variables.add(name)
        return lambda env, n: env[name]

    def _constant(self, node):
        value = node.val
        if type(value) is not float:
            raise _NotCovered
        return lambda env, n: np.full(n, value)

    def _predicate(self, node):
        from rtamt.semantics.enumerations.comp_oper import StlComparisonOperator as Op

        left, right = self._children(node)
        op = node.operator.value
        if op == Op.EQ.value:
            return lambda env, n: -np.abs(left(env, n) - right(env, n))
        if op == Op.NEQ.value:
            return lambda env, n: np.abs(left(env, n) - right(env, n))
        if op in (Op.LEQ.value, Op.LESS.value):
            return lambda env, n: right(env, n) - left(env, n)
        if op in (Op.GEQ.value, Op.GREATER.value):
            return lambda env, n: left(env, n) - right(env, n)
        raise _NotCovered

    def _neg(self, node):
        (child,) = self._unary(node)
        return lambda env, n: -child(env, n)

    def _abs(self, node):
        (child,) = self._unary(node)
        return lambda env, n: np.abs(child(env, n))

    def _unary(self, node):
        return (self._plan(node.children[0]),)

    def _add(self, node):
        left, right = self._children(node)
        return lambda env, n: left(env, n) + right(env, n)

    def _sub(self, node):
        left, right = self._children(node)
        return lambda env, n: left(env, n) - right(env, n)

    def _mul(self, node):
        left, right = self._children(node)
        return lambda env, n: left(env, n) * right(env, n)

    def _div(self, node):
        left, right = self._children(node)

        def div(env, n):
            a, b = left(env, n), right(env, n)
            if (b == 0.0).any():  # Python raises ZeroDivisionError there
                raise _NotCovered
            return a / b

        return div

    def _and(self, node):  # min(l, r) per sample
        left, right = self._children(node)

        def conjunction(env, n):
            a, b = left(env, n), right(env, n)
            return np.where(b < a, b, a)

        return conjunction

    def _or(self, node):  # max(l, r)
        left, right = self._children(node)

        def disjunction(env, n):
            a, b = left(env, n), right(env, n)
            return np.where(b > a, b, a)

        return disjunction

    def _implies(self, node):  # max(-l, r)
        left, right = self._children(node)

        def implies(env, n):
            a, b = -left(env, n), right(env, n)
            return np.where(b > a, b, a)

        return implies

    def _iff(self, node):
        left, right = self._children(node)
        return lambda env, n: -np.abs(left(env, n) - right(env, n))

    def _xor(self, node):
        left, right = self._children(node)
        return lambda env, n: np.abs(left(env, n) - right(env, n))

    def _always(self, node):
        (child,) = self._unary(node)
        return lambda env, n: _running(child(env, n), np.minimum, backward=True)

    def _eventually(self, node):
        (child,) = self._unary(node)
        return lambda env, n: _running(child(env, n), np.maximum, backward=True)

    def _historically(self, node):
        (child,) = self._unary(node)
        return lambda env, n: _running(child(env, n), np.minimum, backward=False)

    def _once(self, node):
        (child,) = self._unary(node)
        return lambda env, n: _running(child(env, n), np.maximum, backward=False)

    def _window_operand(self, node):
        child = node.children[0]
        if _node_kinds().get(type(child)) == "variable":
            raise _NotCovered  # on a short trace rtamt pads the variable's own list (see above)
        return self._plan(child)

    def _timed_always(self, node):
        child = self._window_operand(node)
        begin, end = self.interpreter.time_unit_transformer(node)
        return lambda env, n: _windowed(child(env, n), begin, end, np.minimum, math.inf)

    def _timed_eventually(self, node):
        child = self._window_operand(node)
        begin, end = self.interpreter.time_unit_transformer(node)
        return lambda env, n: _windowed(child(env, n), begin, end, np.maximum, -math.inf)

    def _timed_historically(self, node):
        (child,) = self._unary(node)
        begin, end = self.interpreter.time_unit_transformer(node)
        return lambda env, n: _windowed_past(child(env, n), begin, end, np.minimum, math.inf)

    def _timed_once(self, node):
        (child,) = self._unary(node)
        begin, end = self.interpreter.time_unit_transformer(node)
        return lambda env, n: _windowed_past(child(env, n), begin, end, np.maximum, -math.inf)


@lru_cache(maxsize=1)
def _node_kinds() -> dict:
    """rtamt node class -> the _NumpyMonitor method that plans it."""
    from rtamt.syntax.node.arithmetic.abs import Abs
    from rtamt.syntax.node.arithmetic.addition import Addition
    from rtamt.syntax.node.arithmetic.division import Division
    from rtamt.syntax.node.arithmetic.multiplication import Multiplication
    from rtamt.syntax.node.arithmetic.subtraction import Subtraction
    from rtamt.syntax.node.ltl.always import Always
    from rtamt.syntax.node.ltl.conjunction import Conjunction
    from rtamt.syntax.node.ltl.constant import Constant
    from rtamt.syntax.node.ltl.disjunction import Disjunction
    from rtamt.syntax.node.ltl.eventually import Eventually
    from rtamt.syntax.node.ltl.historically import Historically
    from rtamt.syntax.node.ltl.iff import Iff
    from rtamt.syntax.node.ltl.implies import Implies
    from rtamt.syntax.node.ltl.neg import Neg
    from rtamt.syntax.node.ltl.once import Once
    from rtamt.syntax.node.ltl.predicate import Predicate
    from rtamt.syntax.node.ltl.variable import Variable
    from rtamt.syntax.node.ltl.xor import Xor
    from rtamt.syntax.node.stl.timed_always import TimedAlways
    from rtamt.syntax.node.stl.timed_eventually import TimedEventually
    from rtamt.syntax.node.stl.timed_historically import TimedHistorically
    from rtamt.syntax.node.stl.timed_once import TimedOnce

    return {
        Variable: "variable",
        Constant: "constant",
        Predicate: "predicate",
        Neg: "neg",
        Abs: "abs",
        Addition: "add",
        Subtraction: "sub",
        Multiplication: "mul",
        Division: "div",
        Conjunction: "and",
        Disjunction: "or",
        Implies: "implies",
        Iff: "iff",
        Xor: "xor",
        Always: "always",
        Eventually: "eventually",
        Historically: "historically",
        Once: "once",
        TimedAlways: "timed_always",
        TimedEventually: "timed_eventually",
        TimedHistorically: "timed_historically",
        TimedOnce: "timed_once",
    }


def _running(values: np.ndarray, pick, backward: bool) -> np.ndarray:
    """rtamt's untimed always / eventually (backward) or historically / once (forward): the
    running min or max (`pick`), each sample against the run so far, keeping the sample on a tie."""
    if np.isnan(values).any():
        raise _NotCovered  # a NaN resets Python's running min / max: rtamt computes it
    if backward:
        out = pick.accumulate(values[::-1])[::-1].copy()
    else:
        out = pick.accumulate(values)
    # On a tie the scan keeps the current sample: a zero result is the nearest zero in scan order.
    _zero_signs(out, values, np.arange(values.size), first_after=backward)
    return out


def _windowed(values: np.ndarray, begin: int, end: int, pick, pad: float) -> np.ndarray:
    """rtamt's always[a:b] (`pick` np.minimum, `pad` inf) or eventually[a:b] (np.maximum, -inf),
    a, b in samples: visitTimedAlways / visitTimedEventually over whole arrays."""
    if np.isnan(values).any():
        raise _NotCovered
    n = values.size
    if begin >= n:  # every window lies beyond the trace
        return np.full(n, pad)
    end = min(end, n - 1)  # a window cut at the trace's end: the same extreme
    width = end - begin + 1
    # At sample i: Python's min / max over values[i + a : i + b + 1], cut at the trace's end (the
    # first of equal values on a tie), and `pad` where the window holds no sample (rtamt pads a
    # short trace with it, which changes no window's extreme). Windows by van Herk / Gil-Werman.
    starts = _sliding(np.concatenate([values, np.full(width - 1, pad)]), width, pick, pad)[begin:n]
    out = np.concatenate([starts, np.full(n - starts.size, pad)])
    _zero_signs(out[: starts.size], values, np.arange(begin, begin + starts.size), first_after=True)
    return out


def _windowed_past(values: np.ndarray, begin: int, end: int, pick, pad: float) -> np.ndarray:
    """rtamt's historically[a:b] (np.minimum, inf) or once[a:b] (np.maximum, -inf): at sample i,
    Python's min / max over `end` pads and the trace, from i to i + b - a (visitTimedHistorically,
    visitTimedOnce; they pad a new list, not the operand's)."""
    if np.isnan(values).any():
        raise _NotCovered
    n = values.size
    if begin >= n:  # every window lies before the trace's start
        return np.full(n, pad)
    end = min(end, n)  # the windows reach before the start: pads, which change no extreme
    padded = np.concatenate([np.full(end, pad), values])
    out = _sliding(padded, end - begin + 1, pick, pad)[:n]
    _zero_signs(out, padded, np.arange(n), first_after=True)
    return out


def _sliding(values: np.ndarray, width: int, pick, pad: float) -> np.ndarray:
    """pick.reduce(values[j : j + width]) for every j = 0 .. values.size - width."""
    m = values.size
    blocks = -(-m // width)
    b = np.concatenate([values, np.full(blocks * width - m, pad)]).reshape(blocks, width)
    prefix = pick.accumulate(b, axis=1).ravel()
    suffix = pick.accumulate(b[:, ::-1], axis=1)[:, ::-1].ravel()
    return pick(suffix[: m - width + 1], prefix[width - 1 : m])


def _zero_signs(out: np.ndarray, values: np.ndarray, at: np.ndarray, first_after: bool) -> None:
    """Where `out` is a zero, give it the sign of values' first zero at or after `at`
    (`first_after`) or of its last zero at or before it: the one a scan that keeps the
    earlier-seen of equal values picks."""
    zero = out == 0.0
    if not zero.any():
        return
    index = np.arange(values.size)
    if first_after:
        nearest = np.minimum.accumulate(np.where(values == 0.0, index, values.size)[::-1])[::-1]
    else:
        nearest = np.maximum.accumulate(np.where(values == 0.0, index, -1))
    out[zero] = values[nearest[at[zero]]]


@lru_cache(maxsize=256)
def _numpy_monitor(formula: str, period_ns: int) -> _NumpyMonitor | None:
    """`formula`'s _NumpyMonitor at `period_ns`, or None where rtamt alone computes it."""
    spec = _compiled(formula, period_ns)
    if len(spec.ast.specs) != 1:
        return None
    try:
        return _NumpyMonitor(spec.ast.specs[-1], spec.offline_interpreter)
    except _NotCovered:
        return None


def stl_criterion(key: str, formula: str, signals: Mapping[str, np.ndarray], period: float) -> Criterion:
    """The criterion `stl.KEY`: the formula, its robustness, holds iff the robustness is >= 0.

    FormulaError when the robustness is infinite: rtamt's value for a time window that lies
    beyond the end of the run, where the run says nothing either way.

    UndefinedRobustness when the formula's arithmetic has no value on the run somewhere (a
    division by zero, the square root of a negative signal, an overflow, a NaN robustness),
    with the time of the first sample it has none at (docs/stl-errors.md): the run cannot
    judge the requirement, which is an error of that requirement on every command."""
    rho, why = _robustness_or_why(formula, signals, period)
    if why is not None:
        raise UndefinedRobustness(why, first_undefined_time(formula, signals, period))
    if not math.isfinite(rho):
        end = float(signals["t"][-1])
        raise FormulaError(f"robustness {rho}: the run ends at t = {end:g} s, before the formula's time window")
    return Criterion(CRITERION_PREFIX + key, formula, round(rho, 6), rho >= 0.0, margin=rho)


def _robustness_or_why(formula: str, signals: Mapping[str, np.ndarray], period: float) -> tuple[float, str | None]:
    """(the robustness of `formula` over `signals`, None), or (NaN, why it has no value: see
    `stl_criterion`); an infinite one from a time window past the run's end is a value here."""
    try:
        rho = robustness(formula, signals, period)
    except UndefinedRobustness as exc:
        return math.nan, exc.why
    if math.isnan(rho):
        return rho, "a NaN (e.g. inf - inf)"
    if not math.isfinite(rho):
        fast = _numpy_monitor(formula, _period_ns(period))
        fault = fast.arithmetic_fault(signals) if fast is not None else None
        if fault is not None:
            return rho, f"an overflow to {rho} ({fault})"
    return rho, None


def first_undefined_time(formula: str, signals: Mapping[str, np.ndarray], period: float) -> float | None:
    """s: the time of the first sample from which the robustness of `formula` over the run's first
    samples has no value, found by bisection over prefixes of the run (the monitor needs two
    samples: the first prefix is the first sample twice); None when the whole run has one."""
    t = np.asarray(signals["t"], dtype=float)
    n = t.size

    def undefined_up_to(m: int) -> bool:  # over samples 0 .. m
        if m == 0:
            prefix = {name: np.repeat(np.asarray(values, dtype=float)[:1], 2) for name, values in signals.items()}
            prefix["t"] = np.array([t[0], t[0] + period]) if n else prefix["t"]
        else:
            prefix = {name: np.asarray(values, dtype=float)[: m + 1] for name, values in signals.items()}
        try:
            return _robustness_or_why(formula, prefix, period)[1] is not None
        except FormulaError:
            return False  # a prefix shorter than a time window: nothing undefined in it

    if n == 0 or not undefined_up_to(n - 1):
        return None
    lo, hi = 0, n - 1  # undefined up to hi; find the least such index
    while lo < hi:
        mid = (lo + hi) // 2
        if undefined_up_to(mid):
            hi = mid
        else:
            lo = mid + 1
    return float(t[lo])


def stl_criteria(formulas: Iterable[tuple[str, str]], signals: Mapping[str, np.ndarray], period: float) -> list[Criterion]:
    return [stl_criterion(key, formula, signals, period) for key, formula in formulas]
