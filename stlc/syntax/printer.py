"""AST -> text, with the fewest parentheses the precedence ladder allows.

The law `parse(to_text(phi)) == phi` holds for every AST the parser can produce.
"""

from __future__ import annotations

from stlc.errors import SpecError, require
from stlc.limits import MAX_NODES
from stlc.syntax import ast as A
from stlc.syntax.parser import MAX_DEPTH
from stlc.syntax.structure import size_and_depth

# precedence levels, loosest first (see grammars/stl.lark)
_IFF, _IMPLIES, _OR, _AND, _UNTIL, _UNARY, _CMP, _SUM, _PRODUCT, _NEG, _ATOM = range(1, 12)
_KINDS = "a formula or an expression"


def to_text(node: A.Formula | A.Expr) -> str:
    """The canonical text of a formula or an arithmetic expression, of at most MAX_NODES nodes
    as a tree and MAX_DEPTH levels (the text of a formula that shares sub-formulas is as long
    as the tree)."""
    require(node, A.FORMULA_TYPES + A.EXPR_TYPES, "to_text: node", expected=_KINDS, show=True)
    size, depth = size_and_depth(node, arithmetic=True)
    if size > MAX_NODES or depth > MAX_DEPTH:
        raise SpecError(
            f"to_text: the formula has {size} nodes as a tree and {depth} levels, more than "
            f"the {MAX_NODES} nodes or {MAX_DEPTH} levels it prints"
        )
    if isinstance(node, A.EXPR_TYPES):
        return _expr(node, 0)
    return _formula(node, 0)


#: Formulas larger than this (as trees) are named, not printed, in messages.
SHORT_NODES = 400


def short_text(node: A.Formula) -> str:
    """The text of a formula for a message: itself, or a description when it is so large (or
    shares so much structure) that its text would be unreadable or exponentially long."""
    size = size_and_depth(node)[0]
    return to_text(node) if size <= SHORT_NODES else f"<a formula of {size} nodes>"


def interval_text(interval: A.Interval) -> str:
    return f"[{interval.start},{interval.end})"


def _past_interval(interval: A.Interval | None) -> str:
    """The interval of a past-time operator: none when it is unbounded (the whole past)."""
    return "" if interval is None else interval_text(interval)


def number_text(value: float) -> str:
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _wrap(text: str, level: int, need: int) -> str:
    return f"({text})" if level < need else text


def _formula(node: A.Formula, need: int) -> str:
    match node:
        case A.Const(value=v):
            return "true" if v else "false"
        case A.Atom(name=n):
            return n
        case A.Compare(terms=terms, ops=ops):
            parts = [_expr(terms[0], _SUM)]
            for op, term in zip(ops, terms[1:], strict=True):
                parts += [op, _expr(term, _SUM)]
            return _wrap(" ".join(parts), _CMP, need)
        case A.Not(arg=a):
            return _wrap("!" + _formula(a, _UNARY), _UNARY, need)
        case A.Eventually(interval=i, arg=a):
            return _wrap(f"F{interval_text(i)} {_formula(a, _UNARY)}", _UNARY, need)
        case A.Always(interval=i, arg=a):
            return _wrap(f"G{interval_text(i)} {_formula(a, _UNARY)}", _UNARY, need)
        case A.Until(interval=i, left=l, right=r):
            text = f"{_formula(l, _UNARY)} U{interval_text(i)} {_formula(r, _UNTIL)}"
            return _wrap(text, _UNTIL, need)
        case A.Once(interval=i, arg=a) | A.Historically(interval=i, arg=a):
            op = "O" if isinstance(node, A.Once) else "H"
            return _wrap(f"{op}{_past_interval(i)} {_formula(a, _UNARY)}", _UNARY, need)
        case A.Since(interval=i, left=l, right=r):
            text = f"{_formula(l, _UNARY)} S{_past_interval(i)} {_formula(r, _UNTIL)}"
            return _wrap(text, _UNTIL, need)
        case A.And() | A.Or():
            # a chain along the left spine, printed without recursing down it: the first
            # operand binds like the chain's left side, the others like its right side
            first, *rest = A.operands(node)
            level, right = (_AND, _UNTIL) if isinstance(node, A.And) else (_OR, _AND)
            parts = [_formula(first, level), *(_formula(o, right) for o in rest)]
            return _wrap((" & " if isinstance(node, A.And) else " | ").join(parts), level, need)
        case A.Implies(left=l, right=r):
            return _wrap(f"{_formula(l, _OR)} -> {_formula(r, _IMPLIES)}", _IMPLIES, need)
        case A.Iff(left=l, right=r):
            return _wrap(f"{_formula(l, _IFF)} <-> {_formula(r, _IMPLIES)}", _IFF, need)
    raise TypeError(f"not a formula node: {node!r}")


def _expr(node: A.Expr, need: int) -> str:
    match node:
        case A.Num(value=v):
            return number_text(v)
        case A.Var(name=n):
            return n
        case A.Neg(arg=a):
            return _wrap("-" + _expr(a, _NEG), _NEG, need)
        case A.BinOp(op=op, left=l, right=r):
            level = _SUM if op in "+-" else _PRODUCT
            return _wrap(f"{_expr(l, level)} {op} {_expr(r, level + 1)}", level, need)
        case A.Call(func=func, args=args):
            return f"{func}({', '.join(_expr(a, 0) for a in args)})"
    raise TypeError(f"not an expression node: {node!r}")
