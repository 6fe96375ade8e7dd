"""The operator checklist: every place that dispatches on AST node types names every node class.

Adding an operator (a new class in stlc/syntax/ast.py) touches the grammar and every module that
matches on node types. This test finds those places by reading the source with Python's `ast`:

- every `match` statement whose `case` patterns name an AST class;
- every dict literal whose keys are AST classes (a registry, such as the online monitor's
  `_KINDS`);
- the few places that dispatch with `isinstance` or build every class, listed in `NAMING`.

Each place must name every concrete Formula class (if it handles formulas) and every concrete Expr
class (if it handles expressions), or list the class in `SHARED` with the reason it is handled
without being named (a `case _` for the leaves, a fallback through `children`). A named base class
(`Binary`, `Temporal`) covers its subclasses. docs/architecture.md lists every place; the test
checks that too, so the checklist a reader follows is the one the test enforces.

    python -m tests.test_operators     # print every place, what it names and what it misses
"""

from __future__ import annotations

import ast
import functools
import typing
from dataclasses import dataclass, field
from pathlib import Path

from stlc.syntax import ast as A

ROOT = Path(__file__).resolve().parents[1]
#: Where dispatch on node types lives: the package, and the tests' literal reference semantics.
SOURCES = (*sorted((ROOT / "stlc").rglob("*.py")), ROOT / "tests" / "reference.py")
AST_MODULE = "stlc.syntax.ast"
ARCHITECTURE = ROOT / "docs" / "architecture.md"

FORMULAS = frozenset(c.__name__ for c in typing.get_args(A.Formula))
EXPRS = frozenset(c.__name__ for c in typing.get_args(A.Expr))
#: The AST names a place can use, each with the concrete classes it stands for: every node class
#: (a base class such as `Binary` or `Temporal` stands for its subclasses) and every tuple of
#: node classes in stlc/syntax/ast.py (`FORMULA_TYPES`, `TEMPORAL_TYPES`, ...).
GROUPS: dict[str, frozenset[str]] = {}
for _name in dir(A):
    _value = getattr(A, _name)
    if isinstance(_value, type) and issubclass(_value, A.Node) and _value is not A.Node:
        GROUPS[_name] = frozenset(n for n in FORMULAS | EXPRS if issubclass(getattr(A, n), _value))
    elif (
        isinstance(_value, tuple)
        and _value
        and all(isinstance(c, type) and issubclass(c, A.Node) for c in _value)
    ):
        GROUPS[_name] = frozenset(c.__name__ for c in _value)


#: Places that dispatch without `match` (isinstance chains, or code that builds every class):
#: file -> scopes (a function, a class, or "<module>" for the whole file).
NAMING: dict[str, tuple[str, ...]] = {
    "stlc/syntax/ast.py": ("node_operands",),
    "stlc/syntax/horizon.py": ("hrz",),
    "stlc/syntax/parser.py": ("_ToAst",),
    "stlc/strategies.py": ("<module>",),
}

_LEAVES = "a leaf: no sub-formulas, handled by the `case _` default"
_CHILDREN = "handled by the fallback through A.children (or A.expr_children)"
_MAX = "hrz is the max over the children (a past operator reads no future sample)"
_ONLINE = "the online monitor refuses it before it compiles (compile_program), with an error"
#: "file::scope" -> {class: why this place handles it without naming it}.
SHARED: dict[str, dict[str, str]] = {
    "stlc/syntax/ast.py::children": dict.fromkeys(("Const", "Atom", "Compare"), _LEAVES),
    "stlc/syntax/ast.py::expr_children": dict.fromkeys(("Num", "Var"), _LEAVES),
    "stlc/syntax/transform.py::_with_children": dict.fromkeys(
        ("Const", "Atom", "Compare"), "a leaf: returned as it is"
    ),
    "stlc/syntax/depth.py::_nested": dict.fromkeys(
        (
            "Const",
            "Atom",
            "Not",
            "Implies",
            "Iff",
            "Eventually",
            "Always",
            "Until",
            "Once",
            "Historically",
            "Since",
        ),
        _CHILDREN,
    ),
    "stlc/syntax/fragment.py::_operator": dict.fromkeys(
        ("Eventually", "Always", "Until"), "fragment_issue words these itself, before _operator"
    ),
    "stlc/compiler/bounds.py::_linear": {
        "Call": "not affine: its bounds come from interval arithmetic (_interval)"
    },
    "stlc/monitor/eager.py::_node": dict.fromkeys(("Once", "Historically", "Since"), _ONLINE),
    "stlc/monitor/program.py::_KINDS": dict.fromkeys(("Once", "Historically", "Since"), _ONLINE),
    "stlc/monitor/program.py::_lower": dict.fromkeys(("Once", "Historically", "Since"), _ONLINE),
    "stlc/monitor/program.py::_Builder._expr": {"Call": _ONLINE},
    "tests/reference.py::synchronous": dict.fromkeys(
        ("Once", "Historically", "Since"),
        "the synchronous theta variant is defined for future operators only",
    ),
    "stlc/mdp/machine.py::_kind": dict.fromkeys(
        ("Const", "Atom", "Compare"),
        "a leaf: _compile evaluates leaves once per world node and never asks _kind",
    ),
    "stlc/syntax/horizon.py::hrz": dict.fromkeys(
        (
            "Const",
            "Atom",
            "Compare",
            "Not",
            "And",
            "Or",
            "Implies",
            "Iff",
            "Once",
            "Historically",
            "Since",
        ),
        _MAX,
    ),
}


@dataclass
class Place:
    """One place that dispatches on node types, and the classes it names."""

    file: str
    scope: str
    how: str  # "match", "registry" or "names"
    line: int
    named: set[str] = field(default_factory=set)

    @property
    def key(self) -> str:
        return f"{self.file}::{self.scope}"

    def missing(
        self, formulas: frozenset[str] = FORMULAS, exprs: frozenset[str] = EXPRS
    ) -> list[str]:
        """The classes it should name and does not: every Formula class if it names one, every
        Expr class if it names one, less those SHARED lists for it."""
        need = (formulas if self.named & formulas else set()) | (
            exprs if self.named & exprs else set()
        )
        return sorted(need - self.named - SHARED.get(self.key, {}).keys())


def _aliases(tree: ast.Module, module_is_ast: bool) -> tuple[set[str], dict[str, str]]:
    """(names bound to stlc.syntax.ast, local name -> class name imported from it)."""
    modules: set[str] = set()
    classes: dict[str, str] = {n: n for n in GROUPS} if module_is_ast else {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == AST_MODULE:
            classes.update({a.asname or a.name: a.name for a in node.names if a.name in GROUPS})
        elif isinstance(node, ast.ImportFrom) and node.module == "stlc.syntax":
            modules.update(a.asname or a.name for a in node.names if a.name == "ast")
        elif isinstance(node, ast.Import):
            modules.update(a.asname for a in node.names if a.name == AST_MODULE and a.asname)
    return modules, classes


class _Finder(ast.NodeVisitor):
    """Collects the places of one file."""

    def __init__(self, file: str, tree: ast.Module) -> None:
        self.file = file
        self.modules, self.classes = _aliases(tree, file == "stlc/syntax/ast.py")
        self.scopes: list[str] = []
        self.places: dict[str, Place] = {}
        self.naming = NAMING.get(file, ())

    def classes_in(self, node: ast.AST) -> set[str]:
        found: set[str] = set()
        for sub in ast.walk(node):
            name = None
            if isinstance(sub, ast.Attribute) and isinstance(sub.value, ast.Name):
                name = sub.attr if sub.value.id in self.modules else None
            elif isinstance(sub, ast.Name):
                name = self.classes.get(sub.id)
            if name in GROUPS:
                found |= GROUPS[name]
        return found

    def place(self, how: str, line: int, scope: str | None = None) -> Place:
        scope = scope or (".".join(self.scopes) if self.scopes else "<module>")
        key = f"{self.file}::{scope}"
        if key not in self.places:
            self.places[key] = Place(self.file, scope, how, line)
        return self.places[key]

    def visit_scope(self, node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> None:
        self.scopes.append(node.name)
        if node.name in self.naming:
            self.place("names", node.lineno, node.name).named |= self.classes_in(node)
        self.generic_visit(node)
        self.scopes.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = visit_scope

    def visit_Match(self, node: ast.Match) -> None:
        named = set().union(*(self.classes_in(case.pattern) for case in node.cases))
        if named:
            self.place("match", node.lineno).named |= named
        self.generic_visit(node)

    def visit_Dict(self, node: ast.Dict) -> None:
        named = set().union(*(self.classes_in(k) for k in node.keys if k is not None))
        if named:
            self.place("registry", node.lineno, self.target.get(id(node))).named |= named
        self.generic_visit(node)

    def visit_Module(self, node: ast.Module) -> None:
        # a registry is named after the variable that holds it
        self.target: dict[int, str] = {}
        for stmt in node.body:
            if isinstance(stmt, ast.Assign | ast.AnnAssign) and isinstance(stmt.value, ast.Dict):
                targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
                if isinstance(targets[0], ast.Name):
                    self.target[id(stmt.value)] = targets[0].id
        if "<module>" in self.naming:
            self.place("names", 1, "<module>").named |= self.classes_in(node)
        self.generic_visit(node)


@functools.cache
def places() -> tuple[Place, ...]:
    """Every place of the checklist, in file order (the sources are parsed once a run)."""
    found: list[Place] = []
    for path in SOURCES:
        file = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(), file)
        finder = _Finder(file, tree)
        finder.visit(tree)
        found += finder.places.values()
    return tuple(found)


def test_the_ast_module_lists_every_node_class():
    """Formula and Expr (the unions) and FORMULA_TYPES / EXPR_TYPES name the same classes, and
    every concrete node class is in one of them."""
    assert GROUPS["FORMULA_TYPES"] == FORMULAS, "FORMULA_TYPES and the Formula union differ"
    assert GROUPS["EXPR_TYPES"] == EXPRS, "EXPR_TYPES and the Expr union differ"
    leaves = {
        name
        for name, members in GROUPS.items()
        if isinstance(getattr(A, name), type) and not members and name != "Interval"
    }
    assert not leaves, f"node classes in neither Formula nor Expr: {sorted(leaves)}"


def test_every_place_names_every_node_class():
    gaps = [f"{p.key} (line {p.line}, {p.how}) misses {', '.join(p.missing())}" for p in places()]
    gaps = [g for g in gaps if not g.endswith("misses ")]
    assert not gaps, (
        "node classes that a place handling node types does not name:\n  "
        + "\n  ".join(gaps)
        + "\nHandle each there, or, if that place handles it through a shared case, add it to"
        " SHARED in tests/test_operators.py with the reason."
    )


def test_the_allow_list_names_real_places_and_classes():
    keys = {p.key for p in places()}
    stale = sorted(set(SHARED) - keys)
    assert not stale, f"SHARED names places that no longer dispatch on node types: {stale}"
    unknown = {k: sorted(set(v) - FORMULAS - EXPRS) for k, v in SHARED.items()}
    assert not any(unknown.values()), f"SHARED names unknown classes: {unknown}"
    absent = [
        f"{f}::{s}" for f, scopes in NAMING.items() for s in scopes if f"{f}::{s}" not in keys
    ]
    assert not absent, f"NAMING lists places that do not exist or name no class (moved?): {absent}"


def checklist_items() -> list[str]:
    """The items of the checklist of docs/architecture.md, each with its continuation lines."""
    items: list[str] = []
    for line in ARCHITECTURE.read_text().split("## Adding an operator", 1)[1].splitlines():
        if line.startswith("  ") and items:
            items[-1] += " " + line.strip()
        else:
            items.append(line.strip())
    return items


def test_the_architecture_page_lists_every_place():
    """Each place is in docs/architecture.md's checklist: its file and scope in one item."""
    items = checklist_items()
    unlisted = [
        p.key
        for p in places()
        if not any(f"`{p.file}`" in item and f"`{p.scope}`" in item for item in items)
    ]
    assert not unlisted, (
        "places missing from the operator checklist of docs/architecture.md (an item with the "
        f"file and the scope, each in backticks): {unlisted}"
    )


def test_a_missing_class_is_reported():
    """The check itself: a class added to the Formula union is reported where it is not named."""
    report = {p.key: p.missing(FORMULAS | {"NewOperator"}) for p in places()}
    assert "NewOperator" in report["stlc/semantics/robustness.py::_node"]
    assert "NewOperator" in report["stlc/syntax/horizon.py::hrz"]
    assert "NewOperator" in report["stlc/monitor/program.py::_KINDS"]
    assert "NewOperator" not in report["stlc/syntax/ast.py::expr_children"]  # expressions only


if __name__ == "__main__":
    for p in places():
        print(f"{p.key:55} {p.how:8} line {p.line:4}  misses: {', '.join(p.missing()) or '-'}")
