"""Window states of a world: the last L visited nodes (padded with s0), enumerated once.

The paper's tau-MDP is the untimed version with L = tau; `timed` adds the step index k (the
`tau+time` state option). States are found breadth-first from s0 s0 ... s0 with vectorised
successor computation: a window is coded in base n (oldest node most significant), so the next
window is (code mod n^(L-1)) * n + successor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlc.errors import ConfigError
from stlc.worlds.world import World

IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class WindowTables:
    """Reachable window states with their successor lists (one entry per world successor)."""

    length: int
    timed: bool
    horizon: int  # T: actions per episode
    windows: IntArray  # (S, length) node indices, newest last
    layer: IntArray  # (S,) step index k, or -1 when untimed
    next_state: IntArray  # (S, A, K), -1 where there is no successor
    prob: NDArray[np.float64]  # (S, A, K)
    initial: int

    @property
    def n_states(self) -> int:
        return int(self.windows.shape[0])

    @property
    def newest(self) -> IntArray:
        """The current node of each state."""
        out: IntArray = self.windows[:, -1]
        return out


def build_window_tables(world: World, length: int, horizon: int, timed: bool) -> WindowTables:
    """Enumerate the window states reachable from s0 (within `horizon` steps when timed)."""
    n = world.n_nodes
    if length < 1 or horizon < 1:
        raise ConfigError(f"window length and horizon must be >= 1, got {length}, {horizon}")
    if float(n) ** length * (horizon + 1) >= 2.0**62:
        raise ConfigError(f"{n} nodes and windows of {length} are too many to enumerate")
    span = n**length
    keep = n ** (length - 1)
    start_code = sum(world.start * n**i for i in range(length))
    ids: dict[int, int] = {start_code: 0}
    keys: list[int] = [start_code]
    rows_next: list[IntArray] = []
    rows_prob: list[NDArray[np.float64]] = []
    frontier = np.array([start_code], dtype=np.int64)
    while frontier.size:
        k, code = (
            (frontier // span, frontier % span) if timed else (np.zeros_like(frontier), frontier)
        )
        succ = world.successors[code % n]  # (m, A, K)
        prob = world.probabilities[code % n]
        new_code = (code % keep)[:, None, None] * n + np.maximum(succ, 0)
        key = (k + 1)[:, None, None] * span + new_code if timed else new_code
        valid = succ >= 0
        if timed:
            valid &= (k < horizon)[:, None, None]
        nxt = np.full(succ.shape, -1, dtype=np.int64)
        unique, inverse = np.unique(key[valid], return_inverse=True)
        found = np.empty(unique.shape, dtype=np.int64)
        fresh = []
        for i, u in enumerate(unique.tolist()):
            j = ids.get(u)
            if j is None:
                j = ids[u] = len(keys)
                keys.append(u)
                fresh.append(u)
            found[i] = j
        nxt[valid] = found[inverse]
        rows_next.append(nxt)
        rows_prob.append(np.where(valid, prob, 0.0))
        frontier = np.array(fresh, dtype=np.int64)
    codes = np.array(keys, dtype=np.int64)
    layer = codes // span if timed else np.full(codes.shape, -1, dtype=np.int64)
    window_codes = codes % span
    digits = [(window_codes // n ** (length - 1 - i)) % n for i in range(length)]
    return WindowTables(
        length=length,
        timed=timed,
        horizon=horizon,
        windows=np.stack(digits, axis=1).astype(np.int64),
        layer=layer.astype(np.int64),
        next_state=np.concatenate(rows_next),
        prob=np.concatenate(rows_prob),
        initial=0,
    )
