"""Name resolution, declarations, the F[0,H)/G[0,H) fragment and horizons: Module -> Spec.

For Phi = F[0,H) phi or G[0,H) phi the tau-MDP needs tau = hrz(phi) + delta samples, with hrz
from stlc.syntax.horizon.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from stlc.errors import FragmentError, SpecError, SpecWarning, StlcError, did_you_mean
from stlc.syntax import ast as A
from stlc.syntax.parser import KEYWORDS, MAX_DEPTH, Module, location, parse_module
from stlc.syntax.printer import to_text
from stlc.syntax.horizon import hrz
from stlc.syntax.transform import substitute_atoms

BARE_NAME = "main"

#: The largest formula, counted as a tree after inlining predicates. Specs that share
#: predicates exponentially (p2 := p1 & p1, p3 := p2 & p2, ...) are refused here instead of
#: making every later pass exponential.
MAX_NODES = 10_000


@dataclass(frozen=True, slots=True)
class SignalInfo:
    """A declared signal and its optional range [low, high]."""

    name: str
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True, slots=True)
class SpecFormula:
    """A checked named formula: what the user wrote, its expansion and its horizons."""

    name: str
    formula: A.Formula
    expanded: A.Formula
    outer: str | None
    H: int | None
    inner: A.Formula | None
    inner_expanded: A.Formula | None
    hrz_inner: int | None
    hrz: int
    signals: tuple[str, ...]
    predicates: tuple[str, ...]
    fragment_issue: FragmentError | None = field(default=None, compare=False)
    ranges: tuple[tuple[str, float, float], ...] = ()

    def signal_ranges(self) -> dict[str, tuple[float, float]]:
        """Declared ranges [low, high] of the signals this formula reads."""
        return {name: (lo, hi) for name, lo, hi in self.ranges}

    def tau(self, delta: int) -> int:
        """tau = hrz(phi) + delta, the window length of the tau-MDP (fragment formulas only)."""
        self.require_fragment()
        assert self.hrz_inner is not None
        if isinstance(delta, bool) or not isinstance(delta, int) or delta < 0:
            raise StlcError(f"delta must be an integer >= 0, got {delta!r}")
        return self.hrz_inner + delta

    def require_fragment(self) -> None:
        if self.fragment_issue is not None:
            raise self.fragment_issue

    def summary(self, delta: int | None = None) -> dict[str, object]:
        """The JSON object of `stlc check` for this formula."""
        return {
            "name": self.name,
            "formula": to_text(self.formula),
            "outer": self.outer,
            "H": self.H,
            "inner": None if self.inner is None else to_text(self.inner),
            "hrz_inner": self.hrz_inner,
            "hrz": self.hrz,
            "tau": None if delta is None or self.outer is None else self.tau(delta),
            "signals": list(self.signals),
            "predicates": list(self.predicates),
        }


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

    def select(self, name: str | None = None) -> SpecFormula:
        """The formula called `name`, or the only one when `name` is None."""
        if name is None:
            if len(self.formulas) == 1:
                return next(iter(self.formulas.values()))
            known = ", ".join(self.formulas) or "none"
            raise SpecError(
                f"{self.filename} defines {len(self.formulas)} formulas ({known}); name one"
            )
        if name not in self.formulas:
            hint = did_you_mean(name, self.formulas)
            known = ", ".join(self.formulas) or "none"
            raise SpecError(
                f"no formula named '{name}' in {self.filename} (it has: {known})", hint=hint
            )
        return self.formulas[name]

    def signal_ranges(self) -> dict[str, tuple[float, float]]:
        return {
            s.name: (s.low, s.high)
            for s in self.signals.values()
            if s.low is not None and s.high is not None
        }


def loads_spec(text: str, filename: str = "<string>") -> Spec:
    """Parse and check spec text."""
    return check_module(parse_module(text, filename))


def load_spec(path: str | Path) -> Spec:
    """Read, parse and check a spec file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise StlcError(f"cannot read spec file {p}: {exc}") from None
    return loads_spec(text, str(p))


def check_module(module: Module) -> Spec:
    return _Checker(module).run()


class _Checker:
    def __init__(self, module: Module) -> None:
        self.m = module
        self.warnings: list[SpecWarning] = []
        self.declared: dict[str, A.Span | None] = {}
        self.signals = {s.name: SignalInfo(s.name, s.low, s.high) for s in module.signals}
        self.pred_bodies = {d.name: d for d in module.definitions if d.kind == "pred"}
        self.spec_names = {d.name for d in module.definitions if d.kind == "spec"}
        self.expanded: dict[str, A.Formula] = {}
        self.used_preds: set[str] = set()
        self.used_signals: set[str] = set()

    def error(self, message: str, span: A.Span | None, hint: str = "") -> SpecError:
        return SpecError(message, location(self.m.source, self.m.filename, span), hint=hint)

    def warn(self, message: str, span: A.Span | None, hint: str = "") -> None:
        self.warnings.append(
            SpecWarning(message, location(self.m.source, self.m.filename, span), hint)
        )

    def run(self) -> Spec:
        for signal in self.m.signals:
            self.declare(signal.name, signal.span)
        for definition in self.m.definitions:
            self.declare(definition.name, definition.span)
        for name in self.dependency_order():
            self.expand_pred(name, ())
        formulas: dict[str, SpecFormula] = {}
        entries = [(d.name, d.body) for d in self.m.definitions if d.kind == "spec"]
        if self.m.bare is not None:
            entries.append((BARE_NAME, self.m.bare))
        for name, body in entries:
            formulas[name] = self.spec_formula(name, body)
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
        if name in KEYWORDS:
            raise self.error(f"'{name}' is a keyword and cannot be used as a name", span)
        if name in self.declared:
            first = self.declared[name]
            where = f" at {first.line}:{first.column}" if first else ""
            raise self.error(f"'{name}' is already declared{where}", span)
        self.declared[name] = span

    def dependency_order(self) -> list[str]:
        """Predicates, each after the predicates its body uses (Kahn's algorithm, iterative);
        a cycle is reported as an error naming it."""
        uses = {
            name: {
                n.name
                for n in A.walk(d.body)
                if isinstance(n, A.Atom) and n.name in self.pred_bodies
            }
            for name, d in self.pred_bodies.items()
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
            start = next(name for name in self.pred_bodies if name not in order)
            cycle, seen = [start], {start}
            while True:
                step = next(d for d in sorted(uses[cycle[-1]]) if d not in order)
                if step in seen:
                    cycle = [*cycle[cycle.index(step) :], step]
                    break
                cycle.append(step)
                seen.add(step)
            raise self.error(
                f"predicate '{cycle[0]}' refers to itself ({' -> '.join(cycle)})",
                self.pred_bodies[cycle[0]].span,
            )
        return order

    def expand_pred(self, name: str, chain: tuple[str, ...]) -> A.Formula:
        if name in self.expanded:
            return self.expanded[name]
        decl = self.pred_bodies[name]
        if name in chain:
            cycle = " -> ".join((*chain[chain.index(name) :], name))
            raise self.error(f"predicate '{name}' refers to itself ({cycle})", decl.span)
        body = self.resolve(decl.body, (*chain, name))
        self.expanded[name] = body
        return body

    def resolve(self, body: A.Formula, chain: tuple[str, ...]) -> A.Formula:
        """Check every name of `body` and inline the predicates it uses."""
        bodies: dict[str, A.Formula] = {}
        for node in A.walk(body):
            if isinstance(node, A.Atom):
                self.resolve_atom(node, chain, bodies)
            elif isinstance(node, A.Compare):
                for term in node.terms:
                    for e in A.walk_expr(term):
                        if isinstance(e, A.Var):
                            self.resolve_var(e)
        expanded = substitute_atoms(body, bodies)
        size, depth = A.size_and_depth(expanded)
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
        return expanded

    def resolve_atom(
        self, node: A.Atom, chain: tuple[str, ...], bodies: dict[str, A.Formula]
    ) -> None:
        name = node.name
        if name in KEYWORDS:
            raise self.error(f"'{name}' is a keyword and cannot be used as a name", node.span)
        if name in self.pred_bodies:
            self.used_preds.add(name)
            bodies[name] = self.expand_pred(name, chain)
        elif name in self.spec_names:
            raise self.error(
                f"'{name}' is a spec; only predicates can be used inside formulas",
                node.span,
                hint=f"declare it with: pred {name} := ...",
            )
        elif name in self.signals:
            self.used_signals.add(name)
        elif self.signals:
            hint = did_you_mean(name, [*self.signals, *self.pred_bodies])
            self.warn(
                f"'{name}' is not declared; it is read as a free atom (a trace column)",
                node.span,
                hint,
            )

    def resolve_var(self, node: A.Var) -> None:
        name = node.name
        if name in KEYWORDS:
            raise self.error(f"'{name}' is a keyword and cannot be used as a name", node.span)
        if name in self.pred_bodies or name in self.spec_names:
            raise self.error(
                f"'{name}' is a formula, not a signal; it cannot be compared", node.span
            )
        if name in self.signals:
            self.used_signals.add(name)
        elif self.signals:
            raise self.error(
                f"unknown signal '{name}' (declared: {', '.join(self.signals)})",
                node.span,
                hint=did_you_mean(name, self.signals) or f"declare it: signal {name}",
            )

    def spec_formula(self, name: str, body: A.Formula) -> SpecFormula:
        expanded = self.resolve(body, ())
        top = body
        while isinstance(top, A.Atom) and top.name in self.pred_bodies:
            top = self.pred_bodies[top.name].body
        outer: str | None = None
        issue: FragmentError | None = None
        H = inner = inner_expanded = hrz_inner = None
        if isinstance(top, A.Eventually | A.Always) and top.interval.start == 0:
            outer = "F" if isinstance(top, A.Eventually) else "G"
            H, inner = top.interval.end, top.arg
            assert isinstance(expanded, A.Eventually | A.Always)
            inner_expanded = expanded.arg
            hrz_inner = hrz(inner_expanded)
        else:
            issue = self.fragment_issue(top)
        atoms, variables = A.names(expanded)
        order = list(self.signals)
        used = atoms | variables
        signals = [s for s in order if s in used] + sorted(used - set(order))
        preds = [p for p in self.pred_bodies if p in self.preds_reached(body)]
        return SpecFormula(
            name=name,
            formula=body,
            expanded=expanded,
            outer=outer,
            H=H,
            inner=inner,
            inner_expanded=inner_expanded,
            hrz_inner=hrz_inner,
            hrz=hrz(expanded),
            signals=tuple(signals),
            predicates=tuple(preds),
            fragment_issue=issue,
            ranges=tuple(
                (n, info.low, info.high)
                for n in signals
                if (info := self.signals.get(n)) is not None
                and info.low is not None
                and info.high is not None
            ),
        )

    def preds_reached(self, body: A.Formula) -> set[str]:
        seen: set[str] = set()
        stack = [body]
        while stack:
            for node in A.walk(stack.pop()):
                if (
                    isinstance(node, A.Atom)
                    and node.name in self.pred_bodies
                    and node.name not in seen
                ):
                    seen.add(node.name)
                    stack.append(self.pred_bodies[node.name].body)
        return seen

    def fragment_issue(self, top: A.Formula) -> FragmentError:
        accepted = "the compiler accepts F[0,H) phi and G[0,H) phi"
        if isinstance(top, A.Eventually | A.Always):
            op = "F" if isinstance(top, A.Eventually) else "G"
            i = top.interval
            message = f"the outer {op}[{i.start},{i.end}) must start at 0; {accepted}"
        elif isinstance(top, A.Until):
            message = f"until cannot be the outer operator; {accepted}"
        else:
            message = f"found '{_operator(top)}' at the top; {accepted}"
        return FragmentError(message, location(self.m.source, self.m.filename, top.span))

    def unused_warnings(self, formulas: Mapping[str, SpecFormula]) -> None:
        if not formulas:
            self.warn("the file defines no formula (spec NAME := ... or a bare formula)", None)
            return
        used_preds: set[str] = set()
        for f in formulas.values():
            used_preds |= set(f.predicates)
        used_signals: set[str] = set()
        for f in formulas.values():
            used_signals |= set(f.signals)
        for s in self.m.signals:
            if s.name not in used_signals:
                self.warn(f"signal '{s.name}' is declared but never used", s.span)
        for d in self.m.definitions:
            if d.kind == "pred" and d.name not in used_preds:
                self.warn(f"predicate '{d.name}' is declared but never used", d.span)


def _operator(node: A.Formula) -> str:
    return {
        A.Not: "!",
        A.And: "&",
        A.Or: "|",
        A.Implies: "->",
        A.Iff: "<->",
        A.Const: "true/false",
        A.Atom: "an atom",
        A.Compare: "a comparison",
    }.get(type(node), type(node).__name__)
