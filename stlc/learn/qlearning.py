"""Tabular Q-learning over a LearningMDP: compiled episodes, a readable driver around them.

The learner only samples: the kernel draws each successor from the world's distribution and
sees the reward of the state it enters; it never reads a probability to learn. All randomness
comes from one `np.random.Generator` seeded by the caller, drawn episode by episode inside the
kernel, so a run is bit-for-bit repeatable and a checkpoint, which stores the generator's state
with the Q table, resumes exactly where it was written.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from stlc._arrays import Array, IntArray
from stlc.errors import ConfigError
from stlc.learn.checkpoint import Checkpoint, load_checkpoint, save_checkpoint
from stlc.learn.config import QLearningConfig
from stlc.learn.qlearning_kernel import link_rows, room, train_episodes
from stlc.learn.qtable_kernel import rehash
from stlc.limits import check_memory
from stlc.mdp import layout as L
from stlc.mdp.tables import LearningMDP
from stlc.semantics.api import satisfied_batch

Visits = NDArray[np.float32]
Slots = NDArray[np.int32]

#: Episodes per kernel call (the learning curve is scored between calls).
BLOCK = 10_000
#: The exact checks of a run (`next_check`): every CHECK_FIRST episodes up to 100 times that,
#: then ten times as far apart for each tenfold of episodes.
CHECK_FIRST = 100


@dataclass
class QTable:
    """Q values of the states a learner has seen, rows in the order it first saw them.

    `keys[r]` is the state of row r (two int64 codes, see stlc.learn.qtable_kernel); `slots` is the
    open-addressing index over them, at most half full.
    """

    keys: IntArray  # (capacity, 2)
    q: Array  # (capacity, A)
    acted: NDArray[np.bool_]  # (capacity,) the learner chose an action there
    visits: Visits  # (capacity, A) updates of each (s, a), for visit-count learning rates:
    # float32, exact below 2^24 and saturating beyond it, where (1 + n)^-power is below 1e-5
    slots: Slots  # (2 * capacity,) int32 rows
    count: IntArray  # (1,) rows in use

    @classmethod
    def empty(cls, n_actions: int, capacity: int = 1024) -> QTable:
        return cls(
            keys=np.zeros((capacity, 2), dtype=np.int64),
            q=np.zeros((capacity, n_actions)),
            acted=np.zeros(capacity, dtype=bool),
            visits=np.zeros((capacity, n_actions), dtype=np.float32),
            slots=np.full(2 * capacity, -1, dtype=np.int32),
            count=np.zeros(1, dtype=np.int64),
        )

    @classmethod
    def from_rows(
        cls, keys: IntArray, q: Array, acted: NDArray[np.bool_], visits: Visits | None = None
    ) -> QTable:
        table = cls.empty(q.shape[1], max(1024, _power_of_two(len(keys))))
        n = len(keys)
        table.keys[:n], table.q[:n], table.acted[:n] = keys, q, acted
        if visits is not None:
            table.visits[:n] = visits
        table.count[0] = n
        rehash(table.slots, table.keys, n)
        return table

    def arrays(self) -> tuple[Slots, IntArray, IntArray, Array, NDArray[np.bool_], Visits]:
        """The table as the learning kernel takes it."""
        return self.slots, self.keys, self.count, self.q, self.acted, self.visits

    @property
    def n(self) -> int:
        """The number of states seen: the scripts' number of Q-table keys."""
        return int(self.count[0])

    def reserve(self, rows: int) -> None:
        """Make room for `rows` rows in all."""
        capacity = self.keys.shape[0]
        if rows <= capacity:
            return
        capacity = _power_of_two(rows)
        check_memory(f"a Q table of {capacity} states", capacity * row_bytes(self.q.shape[1]))
        n = self.n
        # one array at a time, so that the old and the new table never coexist whole
        self.keys = _grown(self.keys, n, capacity)
        self.q = _grown(self.q, n, capacity)
        self.acted = _grown(self.acted, n, capacity)
        self.visits = _grown(self.visits, n, capacity)
        self.slots = np.full(1, -1, dtype=np.int32)
        self.slots = np.full(2 * capacity, -1, dtype=np.int32)
        rehash(self.slots, self.keys, n)


@dataclass
class RowLists:
    """The rows of each (k, world node) of a product-state table, for counterfactual updates
    (stlc.learn.qlearning_kernel.replay): a list per (k, node) through `link`, newest first.
    Without them (`none`), the kernel gets empty arrays and never reads them."""

    head: IntArray  # (T + 1, N) the newest row at (k, node), or -1
    link: IntArray  # (capacity,) the row added at the same (k, node) before each row, or -1
    sizes: IntArray  # (T + 1, N) rows at (k, node)

    @classmethod
    def none(cls) -> RowLists:
        empty = np.zeros((0, 0), dtype=np.int64)
        return cls(head=empty, link=np.zeros(0, dtype=np.int64), sizes=empty)

    @classmethod
    def of(cls, table: QTable, tables: L.Tables) -> RowLists:
        """The lists of the table's rows (k and the node are read from each key)."""
        shape = (int(tables.ip[L.LAST]) + 1, tables.succ.shape[0])
        lists = cls(
            head=np.full(shape, -1, dtype=np.int64),
            link=np.full(table.keys.shape[0], -1, dtype=np.int64),
            sizes=np.zeros(shape, dtype=np.int64),
        )
        shift_k, node_mask = int(tables.ip[L.SHIFT_K]), (1 << int(tables.ip[L.BITS])) - 1
        link_rows(table.keys, table.n, shift_k, node_mask, lists.head, lists.link, lists.sizes)
        return lists

    def longest(self) -> int:
        """The most rows at one (k, node), or -1 without lists (see `room`)."""
        return int(self.sizes.max()) if self.sizes.size else -1

    def fit(self, capacity: int) -> None:
        """Room for `capacity` rows (after the table grew)."""
        if self.sizes.size and self.link.shape[0] < capacity:
            check_memory(f"the counterfactual links of {capacity} states", 8 * capacity)
            self.link = np.concatenate(
                [self.link, np.full(capacity - self.link.shape[0], -1, dtype=np.int64)]
            )

    def arrays(self) -> tuple[IntArray, IntArray, IntArray]:
        return self.head, self.link, self.sizes


def next_check(done: int) -> int:
    """The episode count of the check after `done` episodes: every 100 episodes up to 10^4,
    every 1000 up to 10^5, every 10^4 up to 10^6, and so on (at most 90 checks a decade, at a
    resolution of 1 % of the episodes beyond 10^4). The follow-up's flag runs (4000 or 10000
    episodes, checked every 100) are checked at the same episodes."""
    step = CHECK_FIRST
    while done >= 100 * step:
        step *= 10
    return (done // step + 1) * step


def check_curve(episodes: int) -> None:
    """Refuse a run whose learning curve (a return and a flag per episode) outgrows memory."""
    check_memory(
        f"the learning curve of {episodes} episodes", episodes * 9.0, "train fewer episodes"
    )


def row_bytes(n_actions: int, counterfactual: bool = False) -> int:
    """The bytes of one state of a Q table: q (float64) and visits (float32) per action, its
    key, its two slots and its `acted` flag; and, under counterfactual updates, its link in the
    list of the rows at its (k, node)."""
    return 12 * n_actions + 16 + 8 + 1 + (8 if counterfactual else 0)


def _grown(arr: Any, n: int, capacity: int) -> Any:
    """`arr` with room for `capacity` rows, its first n rows kept, the rest zero."""
    out = np.zeros((capacity, *arr.shape[1:]), dtype=arr.dtype)
    out[:n] = arr[:n]
    return out


def _power_of_two(n: int) -> int:
    return 1 << max(int(n) - 1, 1).bit_length()


@dataclass(frozen=True)
class TrainResult:
    """A trained Q table and its learning curve."""

    table: QTable
    returns: Array  # (episodes,) episodic return (unshaped)
    satisfied: NDArray[np.bool_] | None  # (episodes,) whether each training trajectory
    # satisfied Phi (the learning curve), or None when it was not scored
    config: QLearningConfig
    seed: int
    fingerprint: str

    @property
    def q_entries(self) -> int:
        """States the learner has seen (queried as s or s'): the scripts' "#Q entries"."""
        return self.table.n


def train(
    mdp: LearningMDP,
    config: QLearningConfig,
    seed: int = 0,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 10_000,
    checkpoint_seconds: float = 60.0,
    resume: bool = False,
    progress: bool | None = None,
    stop_after: int | None = None,
    curve: bool = True,
    on_check: Callable[[int, QTable], object] | None = None,
) -> TrainResult:
    """Train for `config.episodes` episodes.

    With `checkpoint`, the state is written atomically at the end and, during the run, at
    multiples of `checkpoint_every` episodes at least `checkpoint_seconds` apart (a large table
    is not rewritten every few seconds); `resume=True` continues from it. `stop_after` ends the
    run early after that many episodes (as if killed right after a checkpoint), for testing
    resumption. `curve` scores every training trajectory for the learning curve (it costs about
    as much as the
    training itself on short episodes). `on_check(episodes done, table)` is called at every
    `next_check` and at the end (for the exact value of the greedy policy as it learns).
    """
    steps = mdp.steps(config)
    tables = mdp.tables(config)
    rng = np.random.default_rng(seed)
    table = QTable.empty(mdp.world.n_actions)
    schedule = np.array([config.alpha0, config.epsilon], dtype=np.float64)
    check_curve(config.episodes)
    returns = np.zeros(config.episodes)
    satisfied = np.zeros(config.episodes, dtype=bool)
    done, fingerprint = 0, mdp.fingerprint()
    if resume and checkpoint is not None and not Path(checkpoint).exists():
        raise ConfigError(f"resume=True, but there is no checkpoint {checkpoint} to continue")
    if resume and checkpoint is not None:
        state = load_checkpoint(checkpoint, mdp.world.n_actions, fingerprint, config, seed, curve)
        table = QTable.from_rows(state.keys, state.q, state.acted, state.visits)
        rng.bit_generator.state = state.rng
        schedule[:] = state.schedule
        done = state.episodes_done
        returns[:done], satisfied[:done] = state.returns, state.satisfied
    lists = RowLists.of(table, tables) if config.counterfactual else RowLists.none()
    end = config.episodes if stop_after is None else min(config.episodes, done + stop_after)
    bar = _progress(config.episodes, done, progress)
    saved = time.monotonic()
    while done < end:
        stop = min(end, done + BLOCK, (done // checkpoint_every + 1) * checkpoint_every)
        check = next_check(done) if on_check is not None else stop
        stop = min(stop, check)
        paths = np.zeros((stop - done, steps + 1), dtype=np.int64)
        episode = done
        while episode < stop:
            # room for a few more episodes: a compact table stays in cache; the kernel returns
            # early when it could overflow, and the table doubles
            longest = lists.longest()
            table.reserve(table.n + 64 * (steps + 1) + room(steps, longest) - steps - 2)
            lists.fit(table.keys.shape[0])
            episode = train_episodes(
                tables,
                *table.arrays(),
                *lists.arrays(),
                schedule,
                returns[done:stop],
                paths,
                done,
                episode,
                stop,
                rng,
            )
        if curve:
            satisfied[done:stop] = _satisfied(mdp, paths)
        if bar is not None:
            bar.update(stop - done)
        done = stop
        if on_check is not None and (done == check or done == config.episodes):
            on_check(done, table)
        due = done % checkpoint_every == 0 and time.monotonic() - saved >= checkpoint_seconds
        if checkpoint is not None and (due or done == end):
            saved = time.monotonic()
            n = table.n
            state = Checkpoint(
                keys=table.keys[:n],
                q=table.q[:n],
                acted=table.acted[:n],
                visits=table.visits[:n],
                returns=returns[:done],
                satisfied=satisfied[:done] if curve else satisfied[:0],
                episodes_done=done,
                schedule=schedule.copy(),
                rng=dict(rng.bit_generator.state),
            )
            save_checkpoint(checkpoint, state, config, seed, fingerprint, mdp.state)
    if bar is not None:
        bar.close()
    return TrainResult(
        table=table,
        returns=returns[:end],
        satisfied=satisfied[:end] if curve else None,
        config=config,
        seed=seed,
        fingerprint=fingerprint,
    )


def _satisfied(mdp: LearningMDP, paths: IntArray, chunk: int = 512) -> NDArray[np.bool_]:
    """Whether each trajectory (its first hrz(Phi) states) satisfies the formula, scored in
    chunks (the semantics' window arrays grow with paths x samples x interval, and the
    allocator keeps the largest working set: 512 paths hold it near 40 MB at full speed)."""
    out = np.empty(paths.shape[0], dtype=bool)
    for start in range(0, paths.shape[0], chunk):
        trace = mdp.world.trace(paths[start : start + chunk, : mdp.last + 1])
        out[start : start + chunk] = np.asarray(satisfied_batch(mdp.formula, trace), dtype=bool)
    return out


def _progress(total: int, start: int, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    return tqdm(total=total, initial=start, unit="ep", desc="training", leave=False)
