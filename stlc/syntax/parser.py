"""Text -> AST: the lark LALR parser over `grammars/stl.lark` and the tree-to-AST builder.

Lark's exceptions never escape: every syntax error becomes a `SpecSyntaxError` with line,
column, the source line and the expected tokens in words. The lark tree is turned into the
AST by an explicit-stack post-order walk, so input nested thousands of levels deep gets a
clear error (see MAX_DEPTH) instead of exhausting the interpreter's stack.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import lark

from stlc.errors import Location, SpecSyntaxError
from stlc.syntax import ast as A
from stlc.syntax.grammar import grammar_text

#: The deepest formula accepted. Deeper input is rejected with a located error, because
#: every recursive pass over the AST (printing, semantics, equality) must stay far below
#: Python's recursion limit.
MAX_DEPTH = 300

KEYWORDS = frozenset(
    {
        "F", "G", "U", "true", "false", "not", "and", "or", "implies", "iff",
        "eventually", "always", "until", "signal", "pred", "spec", "in", "inf",
    }
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class SignalDecl:
    name: str
    low: float | None
    high: float | None
    span: A.Span | None = None


@dataclass(frozen=True, slots=True)
class Definition:
    """`pred NAME := body` or `spec NAME := body`."""

    kind: str  # "pred" | "spec"
    name: str
    body: A.Formula
    span: A.Span | None = None


@dataclass(frozen=True, slots=True)
class Module:
    """A parsed spec file, before name resolution."""

    filename: str
    source: str
    signals: tuple[SignalDecl, ...]
    definitions: tuple[Definition, ...]
    bare: A.Formula | None


@cache
def _lark() -> lark.Lark:
    return lark.Lark(grammar_text(), parser="lalr", propagate_positions=True)


def parse_module(text: str, filename: str = "<string>") -> Module:
    """Parse a whole spec file (declarations, named formulas or one bare formula)."""
    try:
        tree = _lark().parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise _syntax_error(exc, text, filename) from None
    return _Builder(text, filename).build(tree)


def parse(text: str, filename: str = "<formula>") -> A.Formula:
    """Parse a single formula, e.g. ``parse("G[0,12) (F[0,3) A & F[0,3) B)")``."""
    module = parse_module(text, filename)
    if module.bare is None or module.signals or module.definitions:
        raise SpecSyntaxError(
            "expected a single formula",
            Location(filename, 1, 1, _line(text, 1)),
            hint="use stlc.loads_spec for text with signal, pred or spec declarations",
        )
    return module.bare


def location(text: str, filename: str, span: A.Span | None) -> Location | None:
    if span is None:
        return None
    return Location(filename, span.line, span.column, _line(text, span.line))


def _line(text: str, line: int) -> str:
    lines = text.splitlines()
    return lines[line - 1] if 0 < line <= len(lines) else ""


# ---------------------------------------------------------------- syntax errors

_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "CMP": "a comparison (< <= > >=)",
    "$END": "end of input",
}


def _describe(terminal: str) -> str:
    if terminal in _WORDS:
        return _WORDS[terminal]
    try:
        pattern = _lark().get_terminal(terminal).pattern
    except KeyError:
        return terminal
    return f"'{pattern.value}'"


def _expected_words(expected: Sequence[str]) -> str:
    words = sorted({_describe(t) for t in expected}, key=lambda w: (not w.startswith("a "), w))
    if len(words) > 12:
        words = [*words[:12], "..."]
    return ", ".join(words)


def _syntax_error(
    exc: lark.exceptions.UnexpectedInput, text: str, filename: str
) -> SpecSyntaxError:
    line = getattr(exc, "line", None)
    column = getattr(exc, "column", None)
    token = getattr(exc, "token", None)
    at_end = isinstance(exc, lark.exceptions.UnexpectedEOF) or (
        token is not None and token.type == "$END"
    )
    if at_end or not isinstance(line, int) or line < 1:
        # end of input: point just past the last character that is not white space
        stripped = text.rstrip()
        line = stripped.count("\n") + 1
        column = len(stripped) - (stripped.rfind("\n") + 1) + 1
    loc = Location(filename, line, int(column or 1), _line(text, line))
    if isinstance(exc, lark.exceptions.UnexpectedCharacters):
        position = exc.pos_in_stream if isinstance(exc.pos_in_stream, int) else 0
        message = f"unexpected character {text[position]!r}"
        expected = sorted(exc.allowed or ())
    elif isinstance(exc, lark.exceptions.UnexpectedToken):
        token = exc.token
        expected = sorted(exc.expected or ())
        if token.type == "$END":
            message = "unexpected end of input"
        elif str(token) in KEYWORDS and "NAME" in expected:
            message = f"'{token}' is a keyword and cannot be used as a name"
        else:
            message = f"unexpected {_token_words(token)}"
    else:
        message = "unexpected end of input"
        expected = sorted(getattr(exc, "expected", None) or ())
    hint = f"expected {_expected_words(expected)}" if expected else ""
    return SpecSyntaxError(message, loc, hint=hint)


def _token_words(token: lark.Token) -> str:
    if token.type == "NAME":
        return f"name '{token}'"
    if token.type == "NUMBER":
        return f"number {token}"
    return f"'{token}'"


# ---------------------------------------------------------------- tree -> AST


@dataclass(frozen=True, slots=True)
class _Bound:
    """An interval or range bound before validation: a number, possibly negative or infinite."""

    value: float
    span: A.Span | None


class _Builder:
    def __init__(self, text: str, filename: str) -> None:
        self.text = text
        self.filename = filename

    def error(self, message: str, span: A.Span | None, hint: str = "") -> SpecSyntaxError:
        return SpecSyntaxError(message, location(self.text, self.filename, span), hint=hint)

    def build(self, tree: lark.Tree[Any]) -> Module:
        order: list[lark.Tree[Any]] = []
        stack = [tree]
        while stack:
            node = stack.pop()
            order.append(node)
            stack.extend(c for c in node.children if isinstance(c, lark.Tree))
        done: dict[int, Any] = {}
        depth: dict[int, int] = {}
        for node in reversed(order):
            args = [done.pop(id(c)) if isinstance(c, lark.Tree) else c for c in node.children]
            d = 1 + max(
                (depth.pop(id(c), 0) for c in node.children if isinstance(c, lark.Tree)), default=0
            )
            span = _span(node.meta)
            if d > MAX_DEPTH and node.data != "start" and not node.data.endswith("_op"):
                raise self.error(
                    f"formula nested too deeply (more than {MAX_DEPTH} levels)",
                    span,
                    hint="split it into named predicates (pred NAME := ...)",
                )
            depth[id(node)] = d
            handler: Callable[[A.Span | None, list[Any]], Any] = getattr(self, f"_{node.data}")
            done[id(node)] = handler(span, args)
        result: Module = done[id(tree)]
        return result

    # ---- conversions between the formula and expression worlds

    def formula(self, x: Any) -> A.Formula:
        if isinstance(x, A.Var):
            return A.Atom(x.name, span=x.span)
        if isinstance(x, A.FORMULA_TYPES):
            return x
        if isinstance(x, A.Num):
            raise self.error("a number is not a formula", x.span, hint="compare it, e.g. x > 0.5")
        raise self.error(
            "an arithmetic expression is not a formula", x.span, hint="compare it, e.g. x + y > 1"
        )

    def expr(self, x: Any) -> A.Expr:
        if isinstance(x, A.EXPR_TYPES):
            return x
        if isinstance(x, A.Const):
            raise self.error(f"'{str(x.value).lower()}' cannot be used as a number", x.span)
        raise self.error("a formula cannot be used as a number", getattr(x, "span", None))

    # ---- handlers, one per rule alias of the grammar

    def _start(self, span: A.Span | None, args: list[Any]) -> Module:
        signals: list[SignalDecl] = []
        definitions: list[Definition] = []
        bare: A.Formula | None = None
        for item in args:
            if isinstance(item, list):
                signals.extend(item)
            elif isinstance(item, Definition):
                definitions.append(item)
            else:
                bare = self.formula(item)
        if bare is not None and any(d.kind == "spec" for d in definitions):
            raise self.error(
                "a bare formula cannot stand beside named specs",
                bare.span,
                hint="name it: spec NAME := ...",
            )
        return Module(self.filename, self.text, tuple(signals), tuple(definitions), bare)

    def _signal_decl(self, span: A.Span | None, args: list[SignalDecl]) -> list[SignalDecl]:
        return args

    def _signal_item(self, span: A.Span | None, args: list[Any]) -> SignalDecl:
        name = args[0]
        if len(args) == 1:
            return SignalDecl(str(name), None, None, span)
        low, high = (self.bound_value(b, allow_negative=True) for b in args[1:])
        if not low <= high:
            raise self.error(f"signal range needs low <= high, got [{low:g}, {high:g}]", span)
        return SignalDecl(str(name), low, high, span)

    def _pred_decl(self, span: A.Span | None, args: list[Any]) -> Definition:
        return Definition("pred", str(args[0]), self.formula(args[1]), span)

    def _spec_decl(self, span: A.Span | None, args: list[Any]) -> Definition:
        return Definition("spec", str(args[0]), self.formula(args[1]), span)

    def _op(self, span: A.Span | None, args: list[Any]) -> A.Span | None:
        return span

    _iff_op = _implies_op = _or_op = _and_op = _until_op = _op

    # binary nodes are located at their operator
    def _iff(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        return A.Iff(self.formula(args[0]), self.formula(args[2]), span=args[1])

    def _implies(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        return A.Implies(self.formula(args[0]), self.formula(args[2]), span=args[1])

    def _or_(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        return A.Or(self.formula(args[0]), self.formula(args[2]), span=args[1])

    def _and_(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        return A.And(self.formula(args[0]), self.formula(args[2]), span=args[1])

    def _until(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        if len(args) == 3:
            raise self._unbounded("U", args[1])
        return A.Until(args[2], self.formula(args[0]), self.formula(args[3]), span=args[1])

    def _not_(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        return A.Not(self.formula(args[0]), span=span)

    def _eventually(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        if len(args) == 1:
            raise self._unbounded("F", span)
        return A.Eventually(args[0], self.formula(args[1]), span=span)

    def _always(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        if len(args) == 1:
            raise self._unbounded("G", span)
        return A.Always(args[0], self.formula(args[1]), span=span)

    def _unbounded(self, op: str, span: A.Span | None) -> SpecSyntaxError:
        return self.error(
            f"unbounded '{op}' is not supported: stlc's semantics are bounded in time",
            span,
            hint=f"give an interval, e.g. {op}[0,10)",
        )

    def _compare(self, span: A.Span | None, args: list[Any]) -> A.Formula:
        terms = tuple(self.expr(a) for a in args[0::2])
        ops = tuple(str(op) for op in args[1::2])
        return A.Compare(terms, ops, span=span)

    def _binop(self, op: str, span: A.Span | None, args: list[Any]) -> A.Expr:
        return A.BinOp(op, self.expr(args[0]), self.expr(args[1]), span=span)

    def _add(self, span: A.Span | None, args: list[Any]) -> A.Expr:
        return self._binop("+", span, args)

    def _sub(self, span: A.Span | None, args: list[Any]) -> A.Expr:
        return self._binop("-", span, args)

    def _mul(self, span: A.Span | None, args: list[Any]) -> A.Expr:
        return self._binop("*", span, args)

    def _div(self, span: A.Span | None, args: list[Any]) -> A.Expr:
        return self._binop("/", span, args)

    def _neg(self, span: A.Span | None, args: list[Any]) -> A.Expr:
        return A.Neg(self.expr(args[0]), span=span)

    def _number(self, span: A.Span | None, args: list[Any]) -> A.Num:
        value = float(args[0])
        if not math.isfinite(value):
            raise self.error(f"number {args[0]} is too large", span)
        return A.Num(value, span=span)

    def _name(self, span: A.Span | None, args: list[Any]) -> A.Var:
        return A.Var(str(args[0]), span=span)

    def _true(self, span: A.Span | None, args: list[Any]) -> A.Const:
        return A.Const(True, span=span)

    def _false(self, span: A.Span | None, args: list[Any]) -> A.Const:
        return A.Const(False, span=span)

    def _neg_number(self, span: A.Span | None, args: list[Any]) -> _Bound:
        return _Bound(-float(args[0]), span)

    def _infinity(self, span: A.Span | None, args: list[Any]) -> _Bound:
        return _Bound(math.inf, span)

    def bound_value(self, bound: Any, allow_negative: bool = False) -> float:
        if isinstance(bound, A.Num):
            return bound.value
        assert isinstance(bound, _Bound)
        if math.isinf(bound.value):
            raise self.error(
                "an infinite bound is not supported here",
                bound.span,
                hint="stlc's semantics are bounded in time; give a finite bound",
            )
        if bound.value < 0 and not allow_negative:
            raise self.error(f"interval bounds must be >= 0, got {bound.value:g}", bound.span)
        return bound.value

    def _interval(self, span: A.Span | None, args: list[Any], closed: bool) -> A.Interval:
        lo, hi = (self.bound_value(b) for b in args)
        for value, b in ((lo, args[0]), (hi, args[1])):
            if not float(value).is_integer():
                raise self.error(
                    f"interval bounds must be integers, got {value:g}",
                    b.span,
                    hint="time is discrete: bounds count samples",
                )
        start, end = int(lo), int(hi) + (1 if closed else 0)
        if not start < end:
            shown = f"[{int(lo)},{int(hi)}{']' if closed else ')'}"
            raise self.error(f"empty interval {shown}: need a < b (or a <= b for [a,b])", span)
        return A.Interval(start, end, span=span)

    def _half_open(self, span: A.Span | None, args: list[Any]) -> A.Interval:
        return self._interval(span, args, closed=False)

    def _closed(self, span: A.Span | None, args: list[Any]) -> A.Interval:
        return self._interval(span, args, closed=True)


def _span(meta: Any) -> A.Span | None:
    line = getattr(meta, "line", None)
    column = getattr(meta, "column", None)
    if isinstance(line, int) and isinstance(column, int):
        return A.Span(line, column)
    return None
