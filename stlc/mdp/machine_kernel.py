"""phi's window machine's one step, compiled: what every machine of stlc.mdp builds its states
with (the time-free one, stlc.mdp.machine, and the one layered by sample, stlc.mdp.staged).

A machine state is one float64 row (stlc.mdp.machine_program lays it out): per state slot of
phi's operators its values, a slot of variable length (a monotone staircase of (age, value)
pairs) led by the count of its floats, unused cells 0; the layered machine appends the
objective's running summary (m under G, M_0..M_delta under F). One step reads a state and the
next node's leaf values (its letter), and writes the next state and phi's value:

- `F[a,b) chi` / `G[a,b) chi` (and O/H[0,b)): Lemire's monotone deque of chi's last b - a
  values as (age, value) pairs, oldest first;
- a Boolean operator whose operands lag differently: the recent values of the faster operand;
- `l U[a,b) r`, `l S[a,b) r`: the last b aligned (l, r) pairs; O/H[a,b) with a > 0: the last b
  values; unbounded O/H/S: one running value.

Every value is produced by min, max and negation of leaf values with the comparisons the offline
semantics makes (np.minimum / np.maximum: ties to the second operand), so it is the same float.
The layered machine then forgets what no counted window can tell apart and clamps to the
summary (`normalise`; stlc.mdp.staged says why that is exact). States are interned in an open
addressing hash table over the rows (0.0 and -0.0 hash alike and compare equal, as Python's
tuples do), in the order they are met, so a machine's state ids do not depend on how it is run.
"""

import numpy as np
from numba import njit

from stlc.kernel_cache import drop_stale_caches

LEAF, NOT, AND, OR, IMPLIES, IFF, EVENTUALLY, ALWAYS, UNTIL, ONCE, HISTORICALLY, SINCE = range(12)
KINDS = ("leaf", "not", "and", "or", "implies", "iff", "F", "G", "U", "O", "H", "S")


@njit(cache=True, inline="always")
def combine(kind, x, n):
    """A Boolean operator over its n operands' values x[:n] at one instant."""
    if kind == NOT:
        return -x[0]
    if kind in (AND, OR):
        out = x[0]
        for i in range(1, n):
            v = x[i]
            if kind == AND:  # noqa: SIM108
                out = v if v <= out else out
            else:
                out = v if v >= out else out
        return out
    if kind == IMPLIES:
        left, right = -x[0], x[1]
        return right if right >= left else left
    left, right = x[0], x[1]  # iff: max(min(a, b), min(-a, -b))
    both = right if right <= left else left
    neither = -right if -right <= -left else -left
    return neither if neither >= both else both


@njit(cache=True, inline="always")
def until_value(p, o, a, b):
    """l U[a,b) r at the oldest of b aligned (l, r) pairs p[o : o + 2b]: max over t' in [a, b)
    of min(r(t'), min of l over [0, t'))."""
    best = -np.inf
    low = np.inf
    for i in range(b):
        left, right = p[o + 2 * i], p[o + 2 * i + 1]
        if i >= a:
            cand = right if right <= low else low
            best = cand if cand >= best else best
        low = left if left <= low else low
    return best


@njit(cache=True, inline="always")
def since_value(p, o, a, b):
    """l S[a,b) r at the newest of b aligned (l, r) pairs p[o : o + 2b]: max over t - t' in
    [a, b) of min(r(t'), min of l over (t', t])."""
    best = -np.inf
    low = np.inf
    for j in range(b):  # t' = t - j, newest first
        left, right = p[o + 2 * (b - 1 - j)], p[o + 2 * (b - 1 - j) + 1]
        if j >= a:
            cand = right if right <= low else low
            best = cand if cand >= best else best
        low = left if left <= low else low
    return best


@njit(cache=True, inline="always")
def _stair(row, out, o, cap, width, value, maximum):
    """The staircase at row[o] (count, then pairs) after `value` arrives, into out[o]; returns
    the max (min) of the last `width` values."""
    m = 0
    for p in range(0, int(row[o]), 2):
        age = row[o + 1 + p] + 1.0
        if age < width:
            out[o + 1 + m] = age
            out[o + 2 + m] = row[o + 2 + p]
            m += 2
    while m > 0 and ((out[o + m] <= value) if maximum else (out[o + m] >= value)):
        m -= 2
    out[o + 1 + m] = 0.0
    out[o + 2 + m] = value
    m += 2
    for q in range(m, cap):
        out[o + 1 + q] = 0.0
    out[o] = m
    return out[o + 2]


@njit(cache=True)
def step(prog, kids, off, cap, row, letter, out, vals, inputs):
    """The state after `letter` from state `row` into `out`; returns phi's value. prog: per
    operator (children first) kind, leaf, a, b, its first and past-last rows of `kids` (kid,
    delay), its first state slot; off, cap: per slot its first cell and capacity."""
    n_ops = prog.shape[0]
    for i in range(n_ops):
        kind = prog[i, 0]
        if kind == LEAF:
            vals[i] = letter[prog[i, 1]]
            continue
        a, b, s = prog[i, 2], prog[i, 3], prog[i, 6]
        n_in = 0
        for j in range(prog[i, 4], prog[i, 5]):
            d, v = kids[j, 1], vals[kids[j, 0]]
            if d > 0:  # the operand is d steps ahead: its value from d steps ago
                o = off[s]
                inputs[n_in] = row[o]
                for q in range(d - 1):
                    out[o + q] = row[o + q + 1]
                out[o + d - 1] = v
                s += 1
            else:
                inputs[n_in] = v
            n_in += 1
        if kind in (EVENTUALLY, ALWAYS):
            vals[i] = _stair(row, out, off[s], cap[s], b - a, inputs[0], kind == EVENTUALLY)
        elif kind == UNTIL or (kind == SINCE and b > 0):
            o, w = off[s], 2 * b
            for q in range(w - 2):
                out[o + q] = row[o + q + 2]
            out[o + w - 2] = inputs[0]
            out[o + w - 1] = inputs[1]
            vals[i] = until_value(out, o, a, b) if kind == UNTIL else since_value(out, o, a, b)
        elif kind == SINCE:  # S(t) = max(r(t), min(l(t), S(t - 1)))
            o = off[s]
            low = inputs[0] if inputs[0] <= row[o] else row[o]
            value = inputs[1] if inputs[1] >= low else low
            out[o] = value
            vals[i] = value
        elif kind in (ONCE, HISTORICALLY):
            maximum, o, v = kind == ONCE, off[s], inputs[0]
            if b == 0:  # a running max (min) of all the past
                old = row[o]
                value = (v if v >= old else old) if maximum else (v if v <= old else old)
                out[o] = value
                vals[i] = value
            elif a == 0:
                vals[i] = _stair(row, out, o, cap[s], b, v, maximum)
            else:  # the last b values; the max (min) of the oldest b - a
                for q in range(b - 1):
                    out[o + q] = row[o + q + 1]
                out[o + b - 1] = v
                best = out[o]
                for q in range(1, b - a):
                    x = out[o + q]
                    if (x > best) if maximum else (x < best):
                        best = x
                vals[i] = best
        else:
            vals[i] = combine(kind, inputs, n_in)
    return vals[n_ops - 1]


@njit(cache=True, inline="always")
def _clamp(v, level, minimum):
    if minimum:
        return v if v <= level else level
    return v if v >= level else level


@njit(cache=True, inline="always")
def level(row, at, n, t, minimum, ends):
    """After sample t: later windows matter through min(value, m) (G) or max(value, l), l the
    least M_d of the delays with windows after t (F); +-inf: nothing to clamp."""
    if minimum:
        return row[at]
    found, out = False, -np.inf
    for d in range(n):
        # `>`: a delay whose last window is t has none left. `>=` gives the same l before the
        # last sample (a delay ending at t has counted every window a smaller delay has, so its
        # M_d is no lower) and after it clamps the states the optimum never reads: same
        # minimised machine, fewer states before it (tests/test_round3_mutants.py tells them
        # apart)
        if ends[d] > t and (not found or row[at + d] < out):
            found, out = True, row[at + d]
    return out


@njit(cache=True)
def normalise(out, t, cuts, off, cap, clamp, low, minimum):
    """The state after sample t with what no needed window can tell apart forgotten and the
    clamped parts clamped to `low` (where `clamp`). cuts rows: slot, oldest position kept,
    position from which entries merge, clamped, a queue (stlc.mdp.staged._cuts)."""
    for c in range(cuts.shape[0]):
        s, oldest, merge = cuts[c, 0], cuts[c, 1], cuts[c, 2]
        clamped, queue = cuts[c, 3], cuts[c, 4]
        o = off[s]
        if queue:  # a faster operand's last values
            if clamp:
                for q in range(cap[s]):
                    out[o + q] = _clamp(out[o + q], low, minimum)
            continue
        n, m = int(out[o]), 0
        for p in range(0, n, 2):
            age, value = out[o + 1 + p], out[o + 2 + p]
            position = t - int(age)
            if position < oldest:
                continue
            if clamp and clamped:
                value = _clamp(value, low, minimum)
            if m > 0 and out[o + m] == value:  # the newer entry is in every window the older is
                m -= 2
            if position >= merge:
                out[o + 1 + m] = float(t - merge)
                out[o + 2 + m] = value
                m += 2
                break
            out[o + 1 + m] = age
            out[o + 2 + m] = value
            m += 2
        for q in range(m, n):
            out[o + 1 + q] = 0.0
        out[o] = m


_NEGATIVE_ZERO = np.int64(-(1 << 63))  # the bits of -0.0


@njit(cache=True, inline="always")
def _hash(row):
    """A row's hash: a polynomial over its cells' bits, then murmur3's finaliser (floats such as
    ages and grid values have empty low bits)."""
    cells = row.view(np.int64)
    h = 0
    for q in range(cells.shape[0]):
        b = cells[q]
        h = h * 1000003 + (0 if b == _NEGATIVE_ZERO else b)  # -0.0 hashes as 0.0: they are equal
    h ^= h >> 33
    h *= -49064778989728563  # 0xff51afd7ed558ccd
    h ^= h >> 33
    h *= -4265267296055464877  # 0xc4ceb9fe1a85ec53
    return h ^ (h >> 33)


@njit(cache=True, inline="always")
def intern(rows, hashes, table, count, row, limit):
    """The id of state `row`, added at the end of `rows` if new (-1: `limit` states already)."""
    h = _hash(row)
    mask = table.shape[0] - 1
    j = h & mask
    while True:
        k = table[j]
        if k < 0:
            c = count[0]
            if c >= limit:
                return -1
            rows[c, :] = row
            hashes[c] = h
            table[j] = c
            count[0] = c + 1
            return c
        if hashes[k] == h:
            same = True
            for q in range(row.shape[0]):
                if rows[k, q] != row[q]:
                    same = False
                    break
            if same:
                return k
        j = (j + 1) & mask


@njit(cache=True)
def rehash(hashes, count, table):
    """Every interned state's id into an emptied `table`."""
    table[:] = -1
    mask = table.shape[0] - 1
    for c in range(count):
        j = hashes[c] & mask
        while table[j] >= 0:
            j = (j + 1) & mask
        table[j] = c


@njit(cache=True)
def advance(
    prog,
    kids,
    off,
    cap,
    src,
    zs,
    ls,
    letters,
    t,
    cuts,
    summary,
    rows,
    hashes,
    table,
    count,
    limit,
    nxt,
    outs,
):
    """Steps state src[zs[i]] by letter ls[i] at sample t for every i, interning the results:
    nxt[i] their ids, outs[i] phi's values (NaN at a sample no delay counts). summary: (its
    first cell, its size n (0: the time-free machine, no summary), minimum, counted (T+1,),
    active (T+1, n), ends (n,)). Returns how many were done (fewer: `limit` states reached)."""
    at, n, minimum, counted, active, ends = summary
    out = np.zeros(rows.shape[1])
    vals = np.empty(prog.shape[0])
    inputs = np.empty(max(kids.shape[0], 1))
    for i in range(zs.shape[0]):
        row = src[zs[i]]
        out[:] = 0.0
        value = step(prog, kids, off, cap, row, letters[ls[i]], out, vals, inputs)
        if n > 0:
            low = level(row, at, n, t - 1, minimum, ends)
            if np.isfinite(low):
                value = _clamp(value, low, minimum)
            for d in range(n):  # the summary after this sample's window
                m = row[at + d]
                if counted[t]:
                    if minimum:
                        m = value if value <= m else m
                    elif active[t, d] and value > m:
                        m = value
                out[at + d] = m
            low = level(out, at, n, t, minimum, ends)
            normalise(out, t, cuts, off, cap, np.isfinite(low), low, minimum)
            if not counted[t]:
                value = np.nan  # read by no one
        z = intern(rows, hashes, table, count, out, limit)
        if z < 0:
            return i
        nxt[i] = z
        outs[i] = value
    return zs.shape[0]


@njit(cache=True)
def fresh(table, codes, out):
    """Adds codes (>= 0) to the open addressing set `table` (-1: empty); writes those it did
    not hold into out, in the order met, and returns how many."""
    mask = table.shape[0] - 1
    m = 0
    for i in range(codes.shape[0]):
        v = codes[i]
        h = v * -7046029254386353131  # 0x9e3779b97f4a7c15
        j = (h ^ (h >> 29)) & mask
        while True:
            k = table[j]
            if k < 0:
                table[j] = v
                out[m] = v
                m += 1
                break
            if k == v:
                break
            j = (j + 1) & mask
    return m


drop_stale_caches(__name__)
