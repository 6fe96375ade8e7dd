"""Diagnostics shared by the parser: source locations of spans, and the nesting-depth limit
(the rule is in stlc.syntax.parser's docstring)."""

from __future__ import annotations

from functools import lru_cache

from stlc.errors import Location, SpecSyntaxError
from stlc.syntax import ast as A

#: The deepest formula accepted (the depth rule above): recursive passes must stay far below
#: Python's recursion limit. Deeper input gets a located error.
MAX_DEPTH = 300


def location(text: str, filename: str, span: A.Span | None) -> Location | None:
    if span is None:
        return None
    return Location(filename, span.line, span.column, source_line(text, span.line))


@lru_cache(maxsize=4)
def _lines(text: str) -> tuple[str, ...]:
    """The lines as lark counts them (at '\\n'), split once however many diagnostics a text has."""
    return tuple(line.removesuffix("\r") for line in text.split("\n"))


def source_line(text: str, line: int) -> str:
    lines = _lines(text)
    return lines[line - 1] if 0 < line <= len(lines) else ""


# ---------------------------------------------------------------- depth


def _nested(node: A.Formula | A.Expr) -> list[tuple[A.Formula | A.Expr, int]]:
    """The operands of a node, each with the levels it adds: 0 along a chain of & or of |."""
    match node:
        case A.And(left=A.And() as left, right=right) | A.Or(left=A.Or() as left, right=right):
            return [(left, 0), (right, 1)]
        case A.Compare(terms=terms):
            return [(term, 1) for term in terms]
        case A.Neg() | A.BinOp() | A.Call():
            return [(e, 1) for e in A.expr_children(node)]
        case A.Num() | A.Var():
            return []
    return [(f, 1) for f in A.children(node)]


def check_depth(root: A.Formula, text: str, filename: str) -> None:
    """Refuse a formula deeper than MAX_DEPTH at its innermost node that is; iterative."""
    depth: dict[int, int] = {}
    stack: list[tuple[A.Formula | A.Expr, bool]] = [(root, False)]
    while stack:
        node, ready = stack.pop()
        operands = _nested(node)
        if operands and not ready:
            stack.append((node, True))
            stack.extend((operand, False) for operand, _ in operands)
            continue
        d = max((depth[id(operand)] + adds for operand, adds in operands), default=1)
        if d > MAX_DEPTH:
            raise SpecSyntaxError(
                f"formula nested too deeply (more than {MAX_DEPTH} levels)",
                location(text, filename, node.span),
                hint="split it into named predicates (pred NAME := ...)",
            )
        depth[id(node)] = d
