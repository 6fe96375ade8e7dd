"""Name resolution, declarations and the F[0,H) / G[0,H) fragment: a parsed Module -> a Spec.

A name in a formula is a declared predicate (inlined), or a signal: inside a comparison a signal
read as a number, alone an atom whose value is its robustness. Predicates are expanded in
dependency order (Kahn's algorithm, no recursion), so a cycle is an error that names it. A
formula of the fragment Phi = F[0,H) phi or G[0,H) phi carries a `Fragment`, the part the
reward compiler reads; tau = hrz(phi) + delta (stlc.syntax.horizon). Past-time operators may
appear inside phi only where they read no sample before the instant phi is evaluated at (past
depth 0, e.g. `F[2,5) O[0,3) p`): the reward evaluates phi at the first sample of its window
for the largest delay, so anything earlier is outside the window.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from stlc.errors import (
    FragmentError,
    Location,
    SpecError,
    SpecWarning,
    StlcError,
    did_you_mean,
    require,
)
from stlc.fileio import read_limited
from stlc.limits import MAX_NODES, MAX_SPEC_BYTES
from stlc.syntax import ast as A
from stlc.syntax.fragment import Fragment as Fragment
from stlc.syntax.fragment import FragmentView as FragmentView
from stlc.syntax.fragment import SignalInfo as SignalInfo
from stlc.syntax.fragment import check_delta as check_delta
from stlc.syntax.fragment import fragment_issue, past_issue
from stlc.syntax.horizon import hrz
from stlc.syntax.parser import KEYWORDS, MAX_DEPTH, Definition, Module, parse_module
from stlc.syntax.structure import size_and_depth
from stlc.syntax.transform import substitute_atoms

BARE_NAME = "main"


@dataclass(frozen=True, slots=True)
class SpecFormula:
    """A checked named formula: what the user wrote, its expansion, its horizon and, in the
    compiler's fragment, its `Fragment` (else the located reason it is not in it)."""

    name: str
    formula: A.Formula
    expanded: A.Formula
    hrz: int
    signals: tuple[str, ...]
    predicates: tuple[str, ...]
    fragment: Fragment | None
    fragment_issue: FragmentError | None = field(default=None, compare=False)
    ranges: tuple[tuple[str, float, float], ...] = ()  # declared [low, high] of its signals
    location: Location | None = field(default=None, compare=False)  # where it is written

    def require_fragment(self) -> Fragment:
        """The fragment, or the located error saying why the formula is outside it."""
        if self.fragment is None:
            raise self.fragment_issue or FragmentError(f"'{self.name}' is not F[0,H) or G[0,H)")
        return self.fragment

    def exact_fragment(self) -> Fragment:
        """The fragment the exact objectives read: its own, or G[0,1) Phi (= Phi) for any
        other bounded Phi (the step rewards of Problems 1A and 2A need the real fragment)."""
        if self.fragment is not None:
            return self.fragment
        return Fragment("G", 1, self.formula, self.expanded, self.hrz)

    def tau(self, delta: int) -> int:
        return self.require_fragment().tau(delta)

    def signal_ranges(self) -> dict[str, tuple[float, float]]:
        """Declared ranges [low, high] of the signals this formula reads."""
        return {name: (lo, hi) for name, lo, hi in self.ranges}


@dataclass(frozen=True)
class Spec:
    """A checked spec file: declared signals, expanded predicates and named formulas."""

    filename: str
    source: str
    signals: Mapping[str, SignalInfo]
    predicates: Mapping[str, A.Formula]
    formulas: Mapping[str, SpecFormula]
    warnings: tuple[SpecWarning, ...] = ()

    def __getitem__(self, name: str) -> SpecFormula:
        return self.select(name)

    def __iter__(self) -> Iterator[SpecFormula]:
        return iter(self.formulas.values())

    def select(self, name: str | None = None, how: str = "") -> SpecFormula:
        """The formula called `name`, or the only one when `name` is None; `how` says how the
        caller names one (e.g. "--spec NAME"), for the error when there are several."""
        if name is not None:
            require(name, str, "a formula name")
        known = ", ".join(self.formulas) or "none"
        if name is None:
            if len(self.formulas) == 1:
                return next(iter(self.formulas.values()))
            raise SpecError(
                f"{self.filename} defines {len(self.formulas)} formulas ({known}); name one",
                hint=f"name one with {how}" if how else "",
            )
        if name not in self.formulas:
            raise SpecError(
                f"no formula named '{name}' in {self.filename} (it has: {known})",
                hint=did_you_mean(name, self.formulas),
            )
        return self.formulas[name]


def loads_spec(text: str, filename: str = "<string>") -> Spec:
    """Parse and check spec text."""
    require(text, str, "loads_spec: text")
    require(filename, str, "loads_spec: filename")
    return check_module(parse_module(text, filename))


def load_spec(path: str | Path) -> Spec:
    """Read, parse and check a spec file."""
    require(path, (str, Path), "load_spec: path")
    data = read_limited(path, MAX_SPEC_BYTES, "spec file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StlcError(f"cannot read spec file {path}: {exc}") from None
    return loads_spec(text, str(path))


def check_formula(formula: A.Formula, what: str = "the formula") -> A.Formula:
    """`formula` if it passes the limits every formula passes at a public entry point, however
    it was built: its nesting (every recursive pass stays far below Python's stack limit) and its
    size as a tree (an AST that shares sub-formulas, `p = And(p, p)` n times, is 2^n nodes to
    every pass that reads it as a tree). Linear in the distinct nodes."""
    size, depth = size_and_depth(formula, arithmetic=True)
    if depth > MAX_DEPTH:
        raise SpecError(f"{what} is nested {depth} levels deep (the limit is {MAX_DEPTH})")
    if size > MAX_NODES:
        raise SpecError(
            f"{what} has {size} nodes as a tree (the limit is {MAX_NODES})",
            hint="a sub-formula used twice is read twice; restructure the formula",
        )
    return formula


def check_module(module: Module) -> Spec:
    return _Checker(module).run()


class _Checker:
    def __init__(self, module: Module) -> None:
        self.m = module
        self.lines = module.source.splitlines()
        self.warnings: list[SpecWarning] = []
        self.declared: dict[str, A.Span | None] = {}
        self.signals = {s.name: SignalInfo(s.name, s.low, s.high) for s in module.signals}
        self.pred_decls = {d.name: d for d in module.definitions if d.kind == "pred"}
        self.spec_names = {d.name for d in module.definitions if d.kind == "spec"}
        self.expanded: dict[str, A.Formula] = {}
        self.reaches: dict[str, frozenset[str]] = {}  # predicates a predicate uses, transitively

    def locate(self, span: A.Span | None) -> Location | None:
        if span is None:
            return None
        line = self.lines[span.line - 1] if 0 < span.line <= len(self.lines) else ""
        return Location(self.m.filename, span.line, span.column, line)

    def error(self, message: str, span: A.Span | None, hint: str = "") -> SpecError:
        return SpecError(message, self.locate(span), hint=hint)

    def warn(self, message: str, span: A.Span | None, hint: str = "") -> None:
        self.warnings.append(SpecWarning(message, self.locate(span), hint))

    def check_name(self, name: str, span: A.Span | None) -> None:
        """The one keyword check, for every name a spec declares or uses."""
        if name in KEYWORDS:
            raise self.error(f"'{name}' is a keyword and cannot be used as a name", span)

    def run(self) -> Spec:
        for signal in self.m.signals:
            self.declare(signal.name, signal.span)
        for definition in self.m.definitions:
            self.declare(definition.name, definition.span)
        for decl in self.dependency_order():
            self.expanded[decl.name], uses = self.resolve(decl.body)
            self.reaches[decl.name] = frozenset(uses)
        entries = [(d.name, d.body) for d in self.m.definitions if d.kind == "spec"]
        if self.m.bare is not None:
            entries.append((BARE_NAME, self.m.bare))
        if not entries:
            raise SpecError(
                f"{self.m.filename} defines no formula",
                hint="add one: spec NAME := ..., or a bare formula",
            )
        formulas = {name: self.spec_formula(name, body) for name, body in entries}
        self.unused_warnings(formulas)
        return Spec(
            filename=self.m.filename,
            source=self.m.source,
            signals=MappingProxyType(self.signals),
            predicates=MappingProxyType(dict(self.expanded)),
            formulas=MappingProxyType(formulas),
            warnings=tuple(self.warnings),
        )

    def declare(self, name: str, span: A.Span | None) -> None:
        self.check_name(name, span)
        if name in self.declared:
            first = self.declared[name]
            where = f" at {first.line}:{first.column}" if first else ""
            raise self.error(f"'{name}' is already declared{where}", span)
        self.declared[name] = span

    def dependency_order(self) -> list[Definition]:
        """Predicates, each after the predicates its body uses (Kahn's algorithm, iterative);
        a cycle is reported as an error naming it."""
        uses = {
            name: {n.name for n in A.walk(d.body) if isinstance(n, A.Atom)} & self.pred_decls.keys()
            for name, d in self.pred_decls.items()
        }
        waiting = {name: len(deps) for name, deps in uses.items()}
        users: dict[str, list[str]] = {name: [] for name in uses}
        for name, deps in uses.items():
            for dep in deps:
                users[dep].append(name)
        ready = [name for name, count in waiting.items() if count == 0]
        order: list[str] = []
        while ready:
            name = ready.pop()
            order.append(name)
            for user in users[name]:
                waiting[user] -= 1
                if waiting[user] == 0:
                    ready.append(user)
        if len(order) < len(uses):
            raise self.cycle_error(uses, set(order))
        return [self.pred_decls[name] for name in order]

    def cycle_error(self, uses: dict[str, set[str]], done: set[str]) -> SpecError:
        start = next(name for name in self.pred_decls if name not in done)
        cycle, seen = [start], {start}
        while True:
            step = next(d for d in sorted(uses[cycle[-1]]) if d not in done)
            if step in seen:
                cycle = [*cycle[cycle.index(step) :], step]
                break
            cycle.append(step)
            seen.add(step)
        return self.error(
            f"predicate '{cycle[0]}' refers to itself ({' -> '.join(cycle)})",
            self.pred_decls[cycle[0]].span,
        )

    def resolve(self, body: A.Formula) -> tuple[A.Formula, set[str]]:
        """Check every name of `body` and inline the (already expanded) predicates it uses;
        also the predicates it reaches, transitively."""
        bodies: dict[str, A.Formula] = {}
        reached: set[str] = set()
        for node in A.walk(body):
            if isinstance(node, A.Atom):
                if self.resolve_atom(node):
                    bodies[node.name] = self.expanded[node.name]
                    reached |= {node.name, *self.reaches[node.name]}
            elif isinstance(node, A.Compare):
                for term in node.terms:
                    for e in A.walk_expr(term):
                        if isinstance(e, A.Var):
                            self.resolve_var(e)
        expanded = substitute_atoms(body, bodies)
        size, depth = size_and_depth(expanded)
        if depth > MAX_DEPTH:
            raise self.error(
                f"after inlining predicates the formula nests more than {MAX_DEPTH} levels",
                body.span,
            )
        if size > MAX_NODES:
            raise self.error(
                f"after inlining predicates the formula has {size} nodes (the limit is "
                f"{MAX_NODES})",
                body.span,
                hint="a predicate used twice in another is copied twice; restructure the spec",
            )
        return expanded, reached

    def resolve_atom(self, node: A.Atom) -> bool:
        """Check a bare name; True when it is a predicate (to be inlined)."""
        name = node.name
        self.check_name(name, node.span)
        if name in self.pred_decls:
            return True
        if name in self.spec_names:
            raise self.error(
                f"'{name}' is a spec; only predicates can be used inside formulas",
                node.span,
                hint=f"declare it with: pred {name} := ...",
            )
        if self.signals and name not in self.signals:
            hint = did_you_mean(name, [*self.signals, *self.pred_decls])
            self.warn(
                f"'{name}' is not declared; it is read as a free atom (a trace column)",
                node.span,
                hint,
            )
        return False

    def resolve_var(self, node: A.Var) -> None:
        name = node.name
        self.check_name(name, node.span)
        if name in self.pred_decls or name in self.spec_names:
            raise self.error(
                f"'{name}' is a formula, not a signal; it cannot be compared", node.span
            )
        if self.signals and name not in self.signals:
            raise self.error(
                f"unknown signal '{name}' (declared: {', '.join(self.signals)})",
                node.span,
                hint=did_you_mean(name, self.signals) or f"declare it: signal {name}",
            )

    def spec_formula(self, name: str, body: A.Formula) -> SpecFormula:
        expanded, reached = self.resolve(body)
        top = body  # what the user wrote at the top, through predicates
        while isinstance(top, A.Atom) and top.name in self.pred_decls:
            top = self.pred_decls[top.name].body
        fragment, issue = None, None
        if isinstance(top, A.Eventually | A.Always) and top.interval.start == 0:
            assert isinstance(expanded, A.Eventually | A.Always)  # the expansion of `top`
            issue = past_issue(expanded.arg, self.locate)
            if issue is None:
                fragment = Fragment(
                    outer="F" if isinstance(top, A.Eventually) else "G",
                    H=top.interval.end,
                    inner=top.arg,
                    inner_expanded=expanded.arg,
                    hrz_inner=hrz(expanded.arg),
                )
        else:
            issue = fragment_issue(top, self.locate)
        atoms, variables = A.names(expanded)
        used = atoms | variables
        signals = [s for s in self.signals if s in used] + sorted(used - set(self.signals))
        return SpecFormula(
            name=name,
            formula=body,
            expanded=expanded,
            hrz=hrz(expanded),
            signals=tuple(signals),
            predicates=tuple(p for p in self.pred_decls if p in reached),
            fragment=fragment,
            fragment_issue=issue,
            location=self.locate(body.span),
            ranges=tuple(
                (n, info.low, info.high)
                for n in signals
                if (info := self.signals.get(n)) is not None
                and info.low is not None
                and info.high is not None
            ),
        )

    def unused_warnings(self, formulas: Mapping[str, SpecFormula]) -> None:
        used_preds = {p for f in formulas.values() for p in f.predicates}
        used_signals = {s for f in formulas.values() for s in f.signals}
        for s in self.m.signals:
            if s.name not in used_signals:
                self.warn(f"signal '{s.name}' is declared but never used", s.span)
        for d in self.m.definitions:
            if d.kind == "pred" and d.name not in used_preds:
                self.warn(f"predicate '{d.name}' is declared but never used", d.span)
