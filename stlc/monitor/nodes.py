"""Which sub-formulas a monitor shows beside its verdicts (`Monitor(..., nodes=...)`,
`stlc monitor --all --nodes`), and their names.

- `nodes=True` (`--nodes`): the named ones, as the spec file names them: every predicate the
  formula uses (in the order they first appear), then the formula itself under its own name
  ("formula" for a formula given as text or AST, which has no name);
- `nodes="all"` (`--nodes=all`): those, then every other distinct sub-formula as node_0,
  node_1, ... (children before parents);
- a mapping name -> formula: exactly those, each a sub-formula of the (expanded) formula.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeAlias

from stlc.errors import ArgumentError, require
from stlc.semantics.api import FormulaLike, as_formula
from stlc.spec import SpecFormula
from stlc.syntax import ast as A
from stlc.syntax.printer import to_text
from stlc.syntax.structure import postorder

NodesLike: TypeAlias = "bool | str | Mapping[str, FormulaLike]"

#: What `stlc monitor --all --nodes[=CHOICE]` shows: the named sub-formulas (`nodes=True`), or
#: every one (`nodes="all"`).
NODE_CHOICES = ("named", "all")


def shown_nodes(
    given: FormulaLike, phi: A.Formula, nodes: NodesLike
) -> tuple[tuple[str, ...], tuple[A.Formula, ...]]:
    """(names, sub-formulas of phi) to show; `given` is the formula as the caller gave it."""
    if nodes is False or nodes is None:
        return (), ()
    if isinstance(nodes, Mapping):
        return _explicit(phi, nodes)
    if nodes is not True and nodes != "all":
        raise ArgumentError(f"nodes must be False, True, 'all' or a mapping, got {nodes!r}")
    spec = given if isinstance(given, SpecFormula) else None
    predicates = dict(_predicates(spec)) if spec is not None else {}
    named = named_nodes(predicates, spec.name if spec else "formula", phi, nodes == "all")
    return tuple(named), tuple(named.values())


def named_nodes(
    predicates: Mapping[str, A.Formula], name: str, phi: A.Formula, every: bool
) -> dict[str, A.Formula]:
    """The sub-formulas of phi to show, by name: the predicates (name -> expanded body) that
    occur in phi, in the mapping's order, then phi as `name`, then with `every` each other
    distinct sub-formula as node_0, node_1, ... (children before parents)."""
    inside = list(dict.fromkeys(postorder(phi)))
    present = set(inside)
    named = {p: body for p, body in predicates.items() if body in present}
    named[name] = phi
    if every:
        taken = set(named.values())
        anonymous = [n for n in inside if n not in taken]
        named.update({f"node_{k}": n for k, n in enumerate(anonymous)})
    return named


def _explicit(
    phi: A.Formula, nodes: Mapping[str, FormulaLike]
) -> tuple[tuple[str, ...], tuple[A.Formula, ...]]:
    inside = set(postorder(phi))
    shown = []
    for name, formula in nodes.items():
        require(name, str, "a node's name", expected="a non-empty string", valid=bool, show=True)
        sub = as_formula(formula)
        if sub not in inside:
            raise ArgumentError(
                f"node '{name}' ({to_text(sub)}) is not a sub-formula of {to_text(phi)}"
            )
        shown.append(sub)
    return tuple(nodes), tuple(shown)


def _predicates(spec: SpecFormula) -> list[tuple[str, A.Formula]]:
    """The predicates spec's formula uses directly, with their expanded bodies: the written
    formula and its expansion walked side by side (an Atom naming a predicate in one is its
    body in the other)."""
    found: dict[str, A.Formula] = {}
    uses = set(spec.predicates)
    stack = [(spec.formula, spec.expanded)]
    while stack:
        written, expanded = stack.pop()
        if isinstance(written, A.Atom) and written.name in uses:
            found.setdefault(written.name, expanded)
            continue
        pairs = zip(A.children(written), A.children(expanded), strict=False)
        stack.extend(reversed(list(pairs)))
    return list(found.items())
