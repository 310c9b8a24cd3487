"""Keyword expressions, as `pytest -k` reads them: select runs by their names.

    expression := [or_expr]
    or_expr    := and_expr ("or" and_expr)*
    and_expr   := not_expr ("and" not_expr)*
    not_expr   := "not" not_expr | "(" or_expr ")" | word

A word holds when it is a substring, ignoring case, of one of the names it is matched
against (`tfl-harness suite -k`: the run's id `name[level]`, as the pytest plugin names
its item, the case file's name, and the level's marker name, `mujoco_ideal`). An empty
expression selects everything. `not` and parentheses nest at most MAX_DEPTH deep (deeper is
an ExpressionError, not a RecursionError: pytest's own parser has no bound). Written here
rather than taken from pytest, whose parser is private (`_pytest.mark.expression`); the
grammar and the word's characters are pytest's.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass

#: A word: pytest's identifier characters.
_WORD = re.compile(r"(?:\w|:|\+|-|\.|\[|\]|\\|/)+")
_RESERVED = ("or", "and", "not")
#: How deep `not` and parentheses may nest: far beyond any expression a person writes, far below
#: Python's recursion limit (the parser and the predicate it builds recurse once per level).
MAX_DEPTH = 100


class ExpressionError(ValueError):
    """An expression that does not parse; says where and what was expected."""


@dataclass(frozen=True)
class _Token:
    kind: str  # "(", ")", "or", "and", "not", "word", "end"
    text: str
    column: int  # 1-based


def _tokens(text: str) -> list[_Token]:
    out, i = [], 0
    while i < len(text):
        c = text[i]
        if c.isspace():
            i += 1
        elif c in "()":
            out.append(_Token(c, c, i + 1))
            i += 1
        elif m := _WORD.match(text, i):
            word = m.group()
            out.append(_Token(word if word in _RESERVED else "word", word, i + 1))
            i = m.end()
        else:
            raise ExpressionError(f"at column {i + 1}: unexpected character {c!r}")
    out.append(_Token("end", "end of input", len(text) + 1))
    return out


Matcher = Callable[[str], bool]
Predicate = Callable[[Matcher], bool]


class _Parser:
    def __init__(self, text: str) -> None:
        self.tokens = _tokens(text)
        self.i = 0
        self.depth = 0

    @property
    def token(self) -> _Token:
        return self.tokens[self.i]

    def accept(self, kind: str) -> bool:
        if self.token.kind == kind:
            self.i += 1
            return True
        return False

    def fail(self, expected: str) -> ExpressionError:
        t = self.token
        got = t.text if t.kind == "end" else repr(t.text)
        return ExpressionError(f"at column {t.column}: expected {expected}; got {got}")

    def expression(self) -> Predicate:
        if self.token.kind == "end":
            return lambda match: True
        predicate = self.or_expr()
        if self.token.kind != "end":
            raise self.fail("'and', 'or' or the end")
        return predicate

    def or_expr(self) -> Predicate:
        terms = [self.and_expr()]
        while self.accept("or"):
            terms.append(self.and_expr())
        return terms[0] if len(terms) == 1 else (lambda match: any(t(match) for t in terms))

    def and_expr(self) -> Predicate:
        terms = [self.not_expr()]
        while self.accept("and"):
            terms.append(self.not_expr())
        return terms[0] if len(terms) == 1 else (lambda match: all(t(match) for t in terms))

    def not_expr(self) -> Predicate:
        if self.token.kind in ("not", "("):
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise ExpressionError(f"at column {self.token.column}: 'not' and parentheses nest deeper than {MAX_DEPTH} levels")
            try:
                return self._nested()
            finally:
                self.depth -= 1
        token = self.token
        if token.kind == "word":
            self.i += 1
            word = token.text
            return lambda match: match(word)
        raise self.fail("'not', '(' or a word")

    def _nested(self) -> Predicate:
        if self.accept("not"):
            inner = self.not_expr()
            return lambda match: not inner(match)
        if self.accept("("):
            inner = self.or_expr()
            if not self.accept(")"):
                raise self.fail("')'")
            return inner
        raise self.fail("'not' or '('")  # not reached: not_expr saw one of them


@dataclass(frozen=True)
class Expression:
    """A parsed keyword expression; `matches(names)` tells whether a run of those names is selected."""

    text: str
    _predicate: Predicate

    @classmethod
    def parse(cls, text: str) -> Expression:
        """The expression `text`; ExpressionError (a ValueError) saying where it does not parse."""
        return cls(text, _Parser(text).expression())

    def matches(self, names: Iterable[str]) -> bool:
        lowered = [n.lower() for n in names]
        return self._predicate(lambda word: any(word.lower() in n for n in lowered))
