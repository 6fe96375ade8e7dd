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

from stlc.errors import ArgumentError
from stlc.semantics.api import FormulaLike, as_formula
from stlc.spec import SpecFormula
from stlc.syntax import ast as A
from stlc.syntax.printer import to_text

NodesLike: TypeAlias = "bool | str | Mapping[str, FormulaLike]"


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
    named = dict(_predicates(given)) if isinstance(given, SpecFormula) else {}
    named[given.name if isinstance(given, SpecFormula) else "formula"] = phi
    if nodes == "all":
        taken = set(named.values())
        anonymous = [n for n in A.postorder(phi) if n not in taken]
        distinct = list(dict.fromkeys(anonymous))
        named.update({f"node_{k}": n for k, n in enumerate(distinct)})
    return tuple(named), tuple(named.values())


def _explicit(
    phi: A.Formula, nodes: Mapping[str, FormulaLike]
) -> tuple[tuple[str, ...], tuple[A.Formula, ...]]:
    inside = set(A.postorder(phi))
    shown = []
    for name, formula in nodes.items():
        if not isinstance(name, str) or not name:
            raise ArgumentError(f"a node's name must be a non-empty string, got {name!r}")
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
