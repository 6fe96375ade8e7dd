"""The product state's one transition, compiled: (k, window class, M_0..M_delta) and the node
the world moves to -> the successor state, with its reward and shaping potential.

Every kernel that moves a product state calls these functions: the rollouts and the exact
value of a policy (stlc.learn.evaluate_kernel), the dynamic program
(stlc.learn.optimum_kernel) and the learner (stlc.learn.qlearning_kernel), which holds the one
copy of `step` in its loop, for speed (its comment gives the measured cost;
tests/test_product_step.py checks that every user moves the state alike). The class moves
through the minimal machine of phi's windows (stlc.mdp.quotient: `trans`, `tmids`,
`position`); M takes in phi's value on the completed window by the exact objective's fold
(stlc.compiler.exact_kernel), which the stream tracker of the Gymnasium wrapper runs too. It
lives here, beside the tables it reads (stlc.mdp.layout), below every kernel that uses it.

The functions take the row's `Tables` (stlc.mdp.layout) first and work on mids; `code`,
`terminal_reward` and `mean_potential` take the one table they read instead, for a kernel that
holds it in a local (a field of `Tables` read in a hot loop costs a reference count each time).
"""

from numba import njit

from stlc.compiler.exact_kernel import fold
from stlc.compiler.exact_kernel import start as start_m
from stlc.kernel_cache import drop_stale_caches
from stlc.mdp import layout as L


@njit(cache=True, inline="always")
def start(t, m):
    """The first state, s0 s0 ... s0 after sample 0.

    Parameters
    ----------
    t : Tables.
    m : (D,) int64, filled with M_0..M_delta.

    Returns
    -------
    (class code, min_d M_d).
    """
    maximum = t.ip[L.MAXIMUM] == 1
    top = t.ip[L.RADIX] - 1
    return t.ip[L.START_STATE], start_m(m, t.ip[L.START_MID], t.active, maximum, 0, top)


@njit(cache=True, inline="always")
def step(t, c, m, k, node):
    """The successor of the product state (k - 1, c, M) when the world moves to `node`.

    Parameters
    ----------
    t : Tables.
    c : the class code of the last max(h - 1, 1) nodes ((class << BITS) | its newest node).
    m : (D,) int64 M_0..M_delta, updated in place to the successor's.
    k : the sample `node` is (1..T).
    node : the world node moved to, a successor of c's node.

    Returns
    -------
    (the successor's class code, its min_d M_d): the objective's argument.
    """
    bits = t.ip[L.BITS]
    ci, j = c >> bits, t.position[c & ((1 << bits) - 1), node]
    maximum = t.ip[L.MAXIMUM] == 1
    low = fold(m, t.tmids[ci, j], t.active, k, maximum, t.ip[L.RADIX] - 1)
    return t.trans[ci, j], low


@njit(cache=True, inline="always")
def m_code(t, m):
    """M_0..M_delta as one int64, digits in base RADIX, M_0 most significant (the second key
    of a product state)."""
    return code(t.ip[L.RADIX], m)


@njit(cache=True, inline="always")
def code(radix, m):
    """`m_code` with the radix given (for a kernel that holds it in a local)."""
    out = 0
    for d in range(m.shape[0]):
        out = out * radix + m[d]
    return out


@njit(cache=True, inline="always")
def decode(t, key, m):
    """The inverse of `m_code`: M from its code `key`, into m."""
    radix = t.ip[L.RADIX]
    for d in range(m.shape[0] - 1, -1, -1):
        m[d] = key % radix
        key //= radix


@njit(cache=True, inline="always")
def reward(t, low, k):
    """The learner's reward of entering the state at sample k with min_d M_d = low: the exact
    objective's terminal reward after the last sample, 0 before it."""
    return terminal_reward(t.terminal_by_mid, low, k == t.ip[L.LAST])


@njit(cache=True, inline="always")
def terminal_reward(table, low, after_last):
    """`reward` on the terminal reward table itself (for a kernel that holds it in a local)."""
    return table[low] if after_last else 0.0


@njit(cache=True, inline="always")
def potential(t, m, k):
    """The shaping potential of the state at sample k: the mean over d of `potential[M_d]`,
    and 0 after the last sample (so that the shaping telescopes to -potential(s0))."""
    return mean_potential(t.potential, m, k == t.ip[L.LAST])


@njit(cache=True, inline="always")
def mean_potential(table, m, after_last):
    """`potential` on the potential table itself (for a kernel that holds it in a local)."""
    if after_last:
        return 0.0
    total = 0.0
    for d in range(m.shape[0]):
        total += table[m[d]]
    return total / m.shape[0]


@njit(cache=True, inline="always")
def settled(t, low):
    """Whether min_d M_d = low fixes the objective: M_d only grow (F) or shrink (G)."""
    return (low >= t.ip[L.SETTLE]) if t.ip[L.MAXIMUM] == 1 else (low <= t.ip[L.SETTLE])


drop_stale_caches(__name__)
