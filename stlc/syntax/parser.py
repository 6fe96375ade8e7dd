"""Text -> AST: the lark LALR parser over `grammars/stl.lark` and its transformer to the AST.

`_ToAst`, lark's non-recursive transformer (a method per grammar alias), builds the AST, so any
nesting parses; the depth is checked afterwards. Lark's exceptions never escape: syntax errors
become located `SpecSyntaxError`s, and a `VisitError` is unwrapped. Beyond the grammar:

- **Depth**: at most MAX_DEPTH levels. An atom is one level; an operator adds one to its deepest
  operand (arithmetic included), except along a chain of `&` or of `|`: `a1 & a2 & ... & an` is
  one level however long (it is left-nested, so `(a & b) & c` is the same tree), while `!!!a`,
  `F F F a` and `a & (b & (c & d))` count every level.
- **Interval bounds** are written in digits and read as exact integers, never through a float
  (`1.5`, `3.0` and `1e2` are refused), at most MAX_BOUND; `[a,b]` is exactly `[a,b+1)`. Signal
  ranges (`signal x in [lo, hi]`) are floats.
- **Functions** are `abs(e)`, `min(e1, e2)` and `max(e1, e2)` (ast.FUNCTIONS); another name, or
  another number of arguments, gets a located error. Their names are not keywords (a signal may
  be called `max`): a name directly followed by `(` is a call. A `(` that starts a line after a
  name (`pred P := A` then a line `(x > 1) ...`) is refused for the reason below.
- **Past-time operators** O, H and S take an interval or none (the whole past); F, G and U
  need one.
- **A line that starts with `-`** after a declaration is ambiguous: `pred P := x > 0` then a line
  `-x > 1` reads `x > 0 - x > 1`. A subtraction whose `-` is the first token of its line, outside
  parentheses, in the body of a `pred` or `spec`, is refused with a located error that says to
  parenthesise. Formulas broken across lines stay legal otherwise (`a` newline `& b`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import lark
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput
from lark.visitors import Transformer_NonRecursive, VisitError, v_args

from stlc.errors import Location, SpecSyntaxError, require
from stlc.limits import check_tokens
from stlc.syntax import ast as A
from stlc.syntax.depth import MAX_DEPTH as MAX_DEPTH
from stlc.syntax.depth import check_depth, location, source_line
from stlc.syntax.grammar import grammar_text
from stlc.syntax.typos import misspelt_declaration

#: The largest interval bound accepted, in samples. Larger bounds get a located error.
MAX_BOUND = 10**9

_OPERATOR_WORDS = (
    "F G U O H S true false not and or implies iff eventually always until once historically since"
)
KEYWORDS = frozenset(f"{_OPERATOR_WORDS} signal pred spec in inf".split())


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
    require(text, str, "text"), require(filename, str, "filename"), check_tokens(text, filename)
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, filename) from None
    _check_line_minus(tree, text, filename)
    try:
        module: Module = _ToAst(text, filename).transform(tree)
    except VisitError as exc:
        raise exc.orig_exc from None
    formulas = [d.body for d in module.definitions]
    for formula in formulas if module.bare is None else [*formulas, module.bare]:
        check_depth(formula, text, filename)
    return module


def parse(text: str, filename: str = "<formula>") -> A.Formula:
    """Parse a single formula, e.g. ``parse("G[0,12) (F[0,3) A & F[0,3) B)")``."""
    module = parse_module(text, filename)
    if module.bare is None or module.signals or module.definitions:
        raise SpecSyntaxError(
            "expected a single formula",
            Location(filename, 1, 1, source_line(text, 1)),
            hint="use stlc.loads_spec for text with signal, pred or spec declarations",
        )
    return module.bare


# ---------------------------------------------------------------- tree -> AST


def _span(meta_or_token: Any) -> A.Span | None:
    """Where a rule (its lark meta) or a token starts; None for an empty rule."""
    line, column = getattr(meta_or_token, "line", None), getattr(meta_or_token, "column", None)
    return A.Span(line, column) if isinstance(line, int) and isinstance(column, int) else None


def _binary(cls: type[A.Iff | A.Implies | A.Or | A.And]) -> Callable[..., A.Formula]:
    def build(self: _ToAst, meta: Any, args: list[Any]) -> A.Formula:
        return cls(self._formula(args[0]), self._formula(args[2]), span=_span(args[1]))

    return build


def _temporal(cls: type[A.Eventually | A.Always], op: str) -> Callable[..., A.Formula]:
    def build(self: _ToAst, meta: Any, args: list[Any]) -> A.Formula:
        if len(args) == 1:
            raise self._unbounded(op, _span(meta))
        return cls(args[0], self._formula(args[1]), span=_span(meta))

    return build


def _past(cls: type[A.Once | A.Historically]) -> Callable[..., A.Formula]:
    def build(self: _ToAst, meta: Any, args: list[Any]) -> A.Formula:
        interval = args[0] if len(args) == 2 else None
        return cls(interval, self._formula(args[-1]), span=_span(meta))

    return build


@v_args(meta=True)
class _ToAst(Transformer_NonRecursive[lark.Token, Module]):
    """A method per grammar alias builds the AST class it is named after, a binary node located at
    its operator; the helpers start with _."""

    def __init__(self, text: str, filename: str) -> None:
        super().__init__()
        self.text = text
        self.filename = filename

    def _error(self, message: str, span: A.Span | None, hint: str = "") -> SpecSyntaxError:
        return SpecSyntaxError(message, location(self.text, self.filename, span), hint=hint)

    def _formula(self, x: Any) -> A.Formula:
        if isinstance(x, A.Var):
            return A.Atom(x.name, span=x.span)
        if isinstance(x, A.FORMULA_TYPES):
            return x
        what, example = ("a number", "x > 0.5") if isinstance(x, A.Num) else ("", "x + y > 1")
        message = f"{what or 'an arithmetic expression'} is not a formula"
        raise self._error(message, x.span, hint=f"compare it, e.g. {example}")

    def _expr(self, x: Any) -> A.Expr:
        if isinstance(x, A.EXPR_TYPES):
            return x
        if isinstance(x, A.Const):
            raise self._error(f"'{str(x.value).lower()}' cannot be used as a number", x.span)
        raise self._error("a formula cannot be used as a number", getattr(x, "span", None))

    def start(self, meta: Any, items: list[Any]) -> Module:
        signals = tuple(item for item in items if isinstance(item, SignalDecl))
        definitions = tuple(item for item in items if isinstance(item, Definition))
        last = items[-1] if items else None
        bare = None if isinstance(last, SignalDecl | Definition | None) else self._formula(last)
        if bare is not None and any(d.kind == "spec" for d in definitions):
            message = "a bare formula cannot stand beside named specs"
            raise self._error(message, bare.span, hint="name it: spec NAME := ...")
        return Module(self.filename, self.text, signals, definitions, bare)

    def signal_item(self, meta: Any, args: list[Any]) -> SignalDecl:
        name, span = str(args[0]), _span(meta)
        if len(args) == 1:
            return SignalDecl(name, None, None, span)
        low, high = (self._range_bound(b) for b in args[1:])
        if not low <= high:
            raise self._error(f"signal range needs low <= high, got [{low:g}, {high:g}]", span)
        return SignalDecl(name, low, high, span)

    def pred_decl(self, meta: Any, args: list[Any]) -> Definition:
        return Definition("pred", str(args[0]), self._formula(args[1]), _span(meta))

    def spec_decl(self, meta: Any, args: list[Any]) -> Definition:
        return Definition("spec", str(args[0]), self._formula(args[1]), _span(meta))

    def _op(self, meta: Any, tokens: list[lark.Token]) -> lark.Token:
        return tokens[0]

    iff_op = implies_op = or_op = and_op = until_op = since_op = sum_op = product_op = _op

    def group(self, meta: Any, args: list[Any]) -> Any:
        return args[0]

    iff = _binary(A.Iff)
    implies = _binary(A.Implies)
    or_ = _binary(A.Or)
    and_ = _binary(A.And)
    eventually = _temporal(A.Eventually, "F")
    always = _temporal(A.Always, "G")
    once = _past(A.Once)
    historically = _past(A.Historically)

    def since(self, meta: Any, args: list[Any]) -> A.Formula:
        interval = args[2] if len(args) == 4 else None
        left, right = self._formula(args[0]), self._formula(args[-1])
        return A.Since(interval, left, right, span=_span(args[1]))

    def call(self, meta: Any, args: list[Any]) -> A.Expr:
        token, values = args[0], [a for a in args[1:] if a is not None]
        func, span = str(token), _span(token)
        opening = self.text.find("(", token.end_pos)
        if "\n" in self.text[token.end_pos : opening]:
            raise self._error(
                f"this '(' starts a line, so it reads as a call of '{func}' on the line above",
                location_span(self.text, opening),
                hint="parenthesise what you mean, or put the '(' on the line of the name",
            )
        known = ", ".join(f"{f}({_PARAMS[n]})" for f, n in A.FUNCTIONS.items())
        arity = A.FUNCTIONS.get(func)
        if arity is None:
            raise self._error(f"unknown function '{func}'", span, hint=f"functions: {known}")
        if len(values) != arity:
            got = f"{len(values)} argument{'s' * (len(values) != 1)}"
            message = f"{func}() takes {arity} argument{'s' * (arity != 1)}, got {got}"
            raise self._error(message, span, hint=f"{func}({_PARAMS[arity]})")
        return A.Call(func, tuple(self._expr(v) for v in values), span=span)

    def until(self, meta: Any, args: list[Any]) -> A.Formula:
        if len(args) == 3:
            raise self._unbounded("U", _span(args[1]))
        left, right = self._formula(args[0]), self._formula(args[3])
        return A.Until(args[2], left, right, span=_span(args[1]))

    def _unbounded(self, op: str, span: A.Span | None) -> SpecSyntaxError:
        message = f"unbounded '{op}' is not supported: stlc's semantics are bounded in time"
        return self._error(message, span, hint=f"give an interval, e.g. {op}[0,10)")

    def not_(self, meta: Any, args: list[Any]) -> A.Formula:
        return A.Not(self._formula(args[0]), span=_span(meta))

    def compare(self, meta: Any, args: list[Any]) -> A.Formula:
        terms = tuple(self._expr(a) for a in args[0::2])
        return A.Compare(terms, tuple(str(op) for op in args[1::2]), span=_span(meta))

    def const(self, meta: Any, tokens: list[lark.Token]) -> A.Const:
        return A.Const(tokens[0] == "true", span=_span(meta))

    def name(self, meta: Any, tokens: list[lark.Token]) -> A.Var:
        return A.Var(str(tokens[0]), span=_span(meta))

    def bin_op(self, meta: Any, args: list[Any]) -> A.Expr:
        return A.BinOp(str(args[1]), self._expr(args[0]), self._expr(args[2]), span=_span(meta))

    def neg(self, meta: Any, args: list[Any]) -> A.Expr:
        return A.Neg(self._expr(args[0]), span=_span(meta))

    def num(self, meta: Any, tokens: list[lark.Token]) -> A.Num:
        value = float(tokens[0])
        if not math.isfinite(value):
            raise self._error(f"number {tokens[0]:.24} is too large", _span(meta))
        return A.Num(value, span=_span(meta))

    def bound(self, meta: Any, tokens: list[lark.Token]) -> lark.Token:
        """A bound as its text: an interval reads it as an exact integer, a signal range a float."""
        if tokens[0] == "inf":
            hint = "stlc's semantics are bounded in time; give a finite bound"
            raise self._error("an infinite bound is not supported here", _span(meta), hint=hint)
        return lark.Token.new_borrow_pos("BOUND", "".join(tokens), tokens[0])  # e.g. "-1.5"

    def interval(self, meta: Any, tokens: list[lark.Token]) -> A.Interval:
        lo, hi, closed = self._time_bound(tokens[1]), self._time_bound(tokens[3]), tokens[4] == "]"
        if not lo < hi + closed:
            message = f"empty interval [{lo},{hi}{tokens[4]}: need a < b (or a <= b for [a,b])"
            raise self._error(message, _span(meta))
        return A.Interval(lo, hi + closed, span=_span(meta))

    def _time_bound(self, bound: lark.Token) -> int:
        """An interval bound: digits only, read as an exact integer in [0, MAX_BOUND]."""
        digits, shown = bound.lstrip("-"), f"{bound:.24}"
        if bound.startswith("-") and float(digits) != 0:
            raise self._error(f"interval bounds must be >= 0, got {shown}", _span(bound))
        if not digits.isdecimal():
            hint = "time is discrete: a bound counts samples and is written in digits"
            raise self._error(f"interval bounds must be integers, got {shown}", _span(bound), hint)
        if len(digits.lstrip("0")) > len(str(MAX_BOUND)) or int(digits) > MAX_BOUND:
            message = f"interval bound {shown} is too large (at most {MAX_BOUND})"
            hint = "bounds count samples; the limit is stlc.syntax.parser.MAX_BOUND"
            raise self._error(message, _span(bound), hint)
        return int(digits)

    def _range_bound(self, bound: lark.Token) -> float:
        value = float(bound)
        if not math.isfinite(value):
            raise self._error(f"number {bound:.24} is too large", _span(bound))
        return value


_PARAMS = {1: "e", 2: "e1, e2"}


def location_span(text: str, position: int) -> A.Span:
    """The span of a character offset of `text`."""
    line = text.count("\n", 0, position) + 1
    return A.Span(line, position - (text.rfind("\n", 0, position) + 1) + 1)


# ---------------------------------------------------------------- a '-' that starts a line

_INDENT = re.compile(r"[ \t\f\v\r]*")


def _check_line_minus(tree: lark.Tree[Any], text: str, filename: str) -> None:
    """Refuse a '-' that starts a line outside parentheses in the body of a declaration."""
    for item in tree.children:
        if not isinstance(item, lark.Tree) or item.data not in ("pred_decl", "spec_decl"):
            continue
        stack: list[Any] = [item.children[1]]
        while stack:  # depth first, left to right: the first such '-' in the text
            node = stack.pop()
            if not isinstance(node, lark.Tree) or node.data == "group":
                continue
            op: Any = node.children[0]
            minus = node.data == "sum_op" and op == "-"
            indent = _INDENT.match(text, op.start_pos - op.column + 1) if minus else None
            if indent is not None and indent.end() == op.start_pos:
                kind, name = item.data.removesuffix("_decl"), item.children[0]
                raise SpecSyntaxError(
                    f"this '-' starts a line, so it continues the {kind} '{name}' above",
                    location(text, filename, _span(op)),
                    hint="parenthesise what you mean: a formula of its own as (-x > 1), "
                    f"or the body of '{name}' as a whole",
                )
            stack.extend(reversed(node.children))


# ---------------------------------------------------------------- syntax errors


@cache
def _words() -> dict[str, str]:
    """Each terminal of the grammar in words, for the `expected ...` hints."""
    words = {t.name: f"'{t.pattern.value}'" for t in _lark().terminals}
    words.update(NAME="a name", NUMBER="a number", CMP="a comparison (< <= > >=)")
    return {**words, "$END": "end of input"}


def _syntax_error(exc: UnexpectedInput, text: str, filename: str) -> SpecSyntaxError:
    line, column = getattr(exc, "line", None), getattr(exc, "column", None)
    token: lark.Token | None = getattr(exc, "token", None)
    at_end = isinstance(exc, UnexpectedEOF) or getattr(token, "type", 0) == "$END"
    if at_end or not isinstance(line, int) or line < 1:
        # end of input: point just past the last character that is not white space
        stripped = text.rstrip()
        line = stripped.count("\n") + 1
        column = len(stripped) - (stripped.rfind("\n") + 1) + 1
    expected: Sequence[str] = sorted(
        getattr(exc, "allowed", None) or getattr(exc, "expected", None) or ()
    )
    if isinstance(exc, UnexpectedCharacters):
        position = exc.pos_in_stream if isinstance(exc.pos_in_stream, int) else 0
        message = f"unexpected character {text[position]!r}"
    elif token is None or at_end:
        message = "unexpected end of input"
    elif str(token) in KEYWORDS and "NAME" in expected:
        message = f"'{token}' is a keyword and cannot be used as a name"
    elif typo := misspelt_declaration(text, filename, line, int(column or 1), KEYWORDS):
        return typo
    else:
        quoted = f"'{token}'"
        shown = {"NAME": f"name {quoted}", "NUMBER": f"number {token}"}.get(token.type, quoted)
        message = f"unexpected {shown}"
    words = sorted({_words().get(t, t) for t in expected})
    words.sort(key=lambda w: not w.startswith("a "))  # stable: "a name" first, then the quoted
    hint = "expected " + ", ".join(words[:12] + ["..."] * (len(words) > 12)) if words else ""
    loc = Location(filename, line, int(column or 1), source_line(text, line))
    return SpecSyntaxError(message, loc, hint=hint)
