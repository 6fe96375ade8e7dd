"""Horizons: how many samples a formula reads after an instant (hrz) and before it (past depth).

hrz counts samples (docs/paper-notes.md 2): hrz(atom) = 1, Boolean operators take the max of
their children, F[a,b) and G[a,b) give b - 1 + hrz(arg), U[a,b) gives
b - 1 + max(hrz(left), hrz(right)). So `G[0,2) Goal` has hrz 2 and `F[0,3) A & F[0,3) B` hrz 3.
A past-time operator reads no sample after the instant: hrz(O[a,b) phi) = hrz(H[a,b) phi) =
hrz(phi), hrz(phi S[a,b) psi) = max(hrz(phi), hrz(psi)), bounded or not.

The past depth counts the samples a formula reads *before* the instant: 0 for a formula without
past-time operators; O[a,b) and H[a,b) add b - 1 to their argument's, S[a,b) adds b - 1 to
the larger of its operands'; a future operator F[a,b) / G[a,b) starts its reads a samples
later, so it takes a off (never below 0), and so does U[a,b) off its right operand's (its left
one is read from the instant on); the unbounded O, H and S read the whole past
(None). So `O[0,3) x > 0` has past depth 2 and `F[2,5) O[0,3) x > 0` past depth 0: at t it
reads samples t .. t + 4. At t, a formula reads samples [t - past depth, t + hrz - 1].

`settle` is how many samples after the end of a trace (which holds its last sample) every
sub-formula takes to become constant: the past depth, with an unbounded operator counting as
its operands' plus one. The semantics extend a trace by that many held samples.
Every pass is computed over the shared structure of the AST (memoised by node), without
recursion.
"""

from __future__ import annotations

from stlc.syntax import ast as A
from stlc.syntax.structure import by_identity, postorder


@by_identity
def hrz(formula: A.Formula) -> int:
    """The number of consecutive samples `formula` reads from an instant on to decide its value
    there."""
    memo: dict[int, int] = {}
    for node in postorder(formula):
        widest = max((memo[id(c)] for c in A.children(node)), default=1)
        if isinstance(node, A.Eventually | A.Always | A.Until):
            widest += node.interval.end - 1
        memo[id(node)] = widest
    return memo[id(formula)]


def has_past(formula: A.Formula) -> bool:
    """Whether `formula` has a past-time operator (O, H or S)."""
    return any(isinstance(node, A.PAST_TYPES) for node in postorder(formula))


def _depths(formula: A.Formula, unbounded_adds: int | None) -> dict[int, int | None]:
    """The past depth of every sub-formula, by id; an unbounded operator adds `unbounded_adds`
    to its operands' (None: it makes the depth None)."""
    memo: dict[int, int | None] = {}
    for node in postorder(formula):
        kids = [memo[id(c)] for c in A.children(node)]
        deepest = None if None in kids else max((k for k in kids if k is not None), default=0)
        if deepest is not None:
            if isinstance(node, A.PAST_TYPES):
                if node.interval is not None:
                    deepest += node.interval.end - 1
                elif unbounded_adds is None:
                    deepest = None
                else:
                    deepest += unbounded_adds
            elif isinstance(node, A.Until):  # left is read from the instant on, right from a
                left, right = memo[id(node.left)], memo[id(node.right)]
                assert left is not None and right is not None
                deepest = max(left, right - node.interval.start, 0)
            elif isinstance(node, A.Eventually | A.Always):
                deepest = max(deepest - node.interval.start, 0)
        memo[id(node)] = deepest
    return memo


@by_identity
def past_depth(formula: A.Formula) -> int | None:
    """How many samples before an instant `formula` reads to decide its value there; None when
    it reads the whole past (an unbounded O, H or S)."""
    return _depths(formula, None)[id(formula)]


def settle(formula: A.Formula) -> int:
    """How many held samples past the end of a trace every sub-formula of `formula` needs to be
    constant (0 without past-time operators): the largest past depth of a sub-formula, an
    unbounded operator counting its operands' plus one."""
    if not has_past(formula):
        return 0
    return max(d or 0 for d in _depths(formula, 1).values())
