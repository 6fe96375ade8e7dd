"""The F[0,H) phi / G[0,H) phi fragment the reward compiler reads, and declared signals.

A formula of the fragment Phi = F[0,H) phi or G[0,H) phi carries a `Fragment`; tau = hrz(phi) +
delta (stlc.syntax.horizon). The delay bound delta is a time bound, as interval bounds are: an
integer in [0, stlc.limits.MAX_DELTA]. `fragment_issue` and `past_issue` say, located, why a
formula is outside the fragment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from stlc.errors import FragmentError, Location, StlcError, require_int
from stlc.limits import MAX_DELTA
from stlc.syntax import ast as A
from stlc.syntax.horizon import past_depth
from stlc.syntax.printer import short_text

Locate = Callable[[A.Span | None], Location | None]


def check_delta(delta: object) -> int:
    """`delta` as an int if it is a delay bound: an integer (numpy integers too) in
    [0, MAX_DELTA]."""
    delta = require_int(delta, "delta")
    if delta > MAX_DELTA:
        raise StlcError(
            f"delta must be an integer in [0, {MAX_DELTA}], got {_shown(delta)}",
            hint="delta counts samples of delay, as interval bounds do (stlc.limits.MAX_DELTA)",
        )
    return delta


def _shown(n: int) -> str:
    """An integer for a message, its magnitude when it has hundreds of digits."""
    if abs(n) < 10**16:
        return str(n)
    return f"an integer of about {'-' if n < 0 else ''}10^{int(abs(n).bit_length() * 0.30103)}"


@dataclass(frozen=True, slots=True)
class SignalInfo:
    """A declared signal and its optional range [low, high]."""

    name: str
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True, slots=True)
class Fragment:
    """Phi = F[0,H) phi or G[0,H) phi: what the reward compiler and the learners read."""

    outer: str  # "F" or "G"
    H: int
    inner: A.Formula  # phi as written
    inner_expanded: A.Formula  # phi with its predicates inlined
    hrz_inner: int  # hrz(phi)

    @property
    def last(self) -> int:
        """T = hrz(Phi) - 1: the index of the last sample Phi reads."""
        return self.H + self.hrz_inner - 2

    def tau(self, delta: int) -> int:
        """tau = hrz(phi) + delta, the window of the tau-MDP."""
        return self.hrz_inner + check_delta(delta)


class FragmentView:
    """The fragment's parts on an object compiled from it (a reward, a plug-in, an exact
    objective): it holds `fragment` and `delta`."""

    fragment: Fragment
    delta: int

    @property
    def outer(self) -> str:
        return self.fragment.outer

    @property
    def H(self) -> int:
        return self.fragment.H

    @property
    def hrz_inner(self) -> int:
        return self.fragment.hrz_inner

    @property
    def inner(self) -> A.Formula:
        """phi, with its predicates inlined."""
        return self.fragment.inner_expanded

    @property
    def tau(self) -> int:
        return self.fragment.tau(self.delta)

    @property
    def last(self) -> int:
        return self.fragment.last


# ---------------------------------------------------------------- why a formula is outside


def past_issue(phi: A.Formula, locate: Locate) -> FragmentError | None:
    """Why phi's past-time operators put F[0,H) phi outside the fragment, if they do: they
    read samples before the instant phi is evaluated at (its past depth is not 0)."""
    depth = past_depth(phi)
    if depth == 0:
        return None
    culprit = next(n for n in A.walk(phi) if isinstance(n, A.PAST_TYPES))
    reads = "the whole past" if depth is None else f"{depth} sample{'s' * (depth > 1)}"
    return FragmentError(
        f"phi reads {reads} before the instant it is evaluated at (through "
        f"'{short_text(culprit)}'), but the reward's tau-window starts at that instant for "
        "the largest delay: a past-time operator inside F[0,H) phi or G[0,H) phi may read "
        "only samples inside the window",
        locate(culprit.span),
        hint="delay it with a future operator (F[a,b) with a >= its past depth, e.g. "
        "F[2,5) O[0,3) p), or keep past-time operators out of phi",
    )


def fragment_issue(top: A.Formula, locate: Locate) -> FragmentError:
    accepted = "the compiler accepts F[0,H) phi and G[0,H) phi"
    if isinstance(top, A.Eventually | A.Always):
        op = "F" if isinstance(top, A.Eventually) else "G"
        i = top.interval
        message = f"the outer {op}[{i.start},{i.end}) must start at 0; {accepted}"
    elif isinstance(top, A.Until):
        message = f"until cannot be the outer operator; {accepted}"
    else:
        message = f"found '{_operator(top)}' at the top; {accepted}"
    hint = 'the exact product state takes any bounded formula: state = "product", `stlc optimum`'
    return FragmentError(message, locate(top.span), hint=hint)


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
        A.Once: "O",
        A.Historically: "H",
        A.Since: "S",
    }.get(type(node), type(node).__name__)
