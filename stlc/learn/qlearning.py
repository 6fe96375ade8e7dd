"""Tabular Q-learning over a LearningMDP: the paper's schedule and the authors' exploration.

The learner only samples: its simulator draws s' from the tables' successor distribution and
hands back (s', r); the learner never reads the probabilities. All randomness comes from one
`np.random.Generator` seeded by the caller and drawn up front per episode, so a run is
bit-for-bit repeatable and a resumed run continues exactly where a checkpoint left it.
"""

from __future__ import annotations

import bisect
import io
import json
import sys
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlc._version import __version__
from stlc.errors import ConfigError
from stlc.fileio import write_atomic
from stlc.learn.mdp import LearningMDP

CHECKPOINT_FORMAT = 1


@dataclass(frozen=True)
class QLearningConfig:
    """Tabular Q-learning; the defaults are the protocol the paper's authors actually ran."""

    episodes: int = 10_000
    """Training episodes (the paper: 10^4)."""
    alpha0: float = 0.95
    """Learning rate in episode 0; alpha_i = max(alpha0 * alpha_decay^i, alpha_min)."""
    alpha_decay: float = 0.999
    """Per-episode decay of the learning rate (the paper: 0.999)."""
    alpha_min: float = 1e-4
    """Floor of the learning rate (the paper: 1e-4)."""
    gamma: float = 0.9999
    """Discount factor (the paper: 0.9999)."""
    epsilon: float = 0.1
    """Exploration probability in episode 0 (the authors' code: a constant 0.1)."""
    epsilon_decay: float = 1.0
    """Per-episode decay of epsilon; 1.0 keeps it constant."""
    epsilon_min: float = 0.0
    """Floor of epsilon."""
    explore: str = "untried-first"
    """Exploratory action: 'untried-first' (among actions whose Q is still exactly 0, else
    uniformly, as the authors' code) or 'uniform'."""
    bootstrap_last: bool = False
    """Bootstrap from the state reached by an episode's last action (an infinite-horizon
    reading of the tau-MDP). False: the last step's target is its reward alone, the episodic
    finite-horizon objective the metrics measure."""

    def __post_init__(self) -> None:
        if (
            isinstance(self.episodes, bool)
            or not isinstance(self.episodes, int)
            or self.episodes < 1
        ):
            raise ConfigError(f"episodes must be an integer >= 1, got {self.episodes!r}")
        for name in (
            "alpha0",
            "alpha_decay",
            "alpha_min",
            "gamma",
            "epsilon",
            "epsilon_decay",
            "epsilon_min",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
                raise ConfigError(f"{name} must be a number in [0, 1], got {value!r}")
        if self.explore not in ("untried-first", "uniform"):
            raise ConfigError(f"explore must be 'untried-first' or 'uniform', got {self.explore!r}")

    def alpha(self, episode: int) -> float:
        return max(self.alpha0 * self.alpha_decay**episode, self.alpha_min)

    def epsilon_at(self, episode: int) -> float:
        return max(self.epsilon * self.epsilon_decay**episode, self.epsilon_min)

    @classmethod
    def from_dict(cls, values: dict[str, Any], where: str = "learning") -> QLearningConfig:
        known = {f.name for f in fields(cls)}
        preset = values.get("preset", "paper")
        if preset not in PRESETS:
            raise ConfigError(
                f"{where}.preset: unknown preset {preset!r} (known: {', '.join(PRESETS)})"
            )
        extra = set(values) - known - {"preset"}
        if extra:
            raise ConfigError(f"{where}: unknown keys {sorted(extra)} (known: {sorted(known)})")
        overrides = {k: v for k, v in values.items() if k != "preset"}
        return replace(PRESETS[preset], **overrides)


PRESETS: dict[str, QLearningConfig] = {
    # the paper's schedule with the exploration its authors' code actually runs
    "paper": QLearningConfig(),
    # for the time-indexed state options: 10x the episodes, exploration decaying from fully
    # random, a slower learning-rate decay and no discounting of the finite horizon
    "long": QLearningConfig(
        episodes=100_000,
        alpha0=0.5,
        alpha_decay=0.99997,
        alpha_min=0.01,
        epsilon=1.0,
        epsilon_decay=0.99995,
        epsilon_min=0.02,
        explore="uniform",
        gamma=1.0,
    ),
    # a decaying epsilon-greedy schedule with uniform exploration
    "decay": QLearningConfig(epsilon=1.0, epsilon_decay=0.999, epsilon_min=0.05, explore="uniform"),
}


@dataclass
class TrainResult:
    """A trained Q table and the learning curve."""

    q: NDArray[np.float64]  # (S, A)
    visited: NDArray[np.bool_]  # (S,) states the learner acted from
    returns: NDArray[np.float64]  # (episodes,) episodic return
    paths: NDArray[np.int64]  # (episodes, T + 1) world nodes of each training episode
    config: QLearningConfig
    seed: int
    fingerprint: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def policy(self) -> NDArray[np.int64]:
        """The greedy policy: first best action (as MATLAB's max), action 0 where unvisited."""
        return np.argmax(self.q, axis=1).astype(np.int64)

    @property
    def q_entries(self) -> int:
        """Rows of the Q table the learner touched (states it acted from)."""
        return int(self.visited.sum())


class _Simulator:
    """Samples transitions from the tables, materialising each state's rows on first visit."""

    def __init__(self, mdp: LearningMDP) -> None:
        self.mdp = mdp
        self.rows: dict[int, tuple[list[list[int]], list[list[float]]]] = {}
        self.reward = mdp.reward.tolist()
        self.potential = mdp.potential.tolist()
        self.terminal = mdp.terminal.tolist()

    def row(self, s: int) -> tuple[list[list[int]], list[list[float]]]:
        cached = self.rows.get(s)
        if cached is None:
            nxt, prob = self.mdp.next_state[s], self.mdp.prob[s]
            succ = [[int(j) for j in nxt[a] if j >= 0] for a in range(nxt.shape[0])]
            cum = [np.cumsum(prob[a][nxt[a] >= 0]).tolist() for a in range(nxt.shape[0])]
            cached = self.rows[s] = (succ, cum)
        return cached

    def step(self, s: int, a: int, u: float) -> int:
        succ, cum = self.row(s)
        options = succ[a]
        if not options:
            raise ConfigError(f"state {s} has no successor for action {a} before the horizon")
        j = bisect.bisect_right(cum[a], u * cum[a][-1])
        return options[min(j, len(options) - 1)]


def train(
    mdp: LearningMDP,
    config: QLearningConfig,
    seed: int = 0,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 1000,
    resume: bool = False,
    progress: bool | None = None,
    stop_after: int | None = None,
) -> TrainResult:
    """Train for `config.episodes` episodes of mdp.horizon steps each.

    With `checkpoint`, the state is written atomically every `checkpoint_every` episodes and
    at the end; `resume=True` continues from it. `stop_after` ends the run early after that
    many episodes (as if killed right after a checkpoint), for testing resumption.
    """
    # every random number of the run, drawn up front: a resumed run replays the same ones
    draws = np.random.default_rng(seed).random((config.episodes, mdp.horizon, 3))
    q: dict[int, list[float]] = {}
    returns = np.zeros(config.episodes)
    paths = np.zeros((config.episodes, mdp.horizon + 1), dtype=np.int64)
    start, fingerprint = 0, mdp.fingerprint()
    if resume and checkpoint is not None and Path(checkpoint).exists():
        start, q, returns, paths = _load_checkpoint(Path(checkpoint), config, seed, fingerprint)
    episode = _Episode(mdp, config, q)
    bar = _progress(config.episodes, start, progress)
    end = config.episodes if stop_after is None else min(config.episodes, start + stop_after)
    for ep in range(start, end):
        returns[ep], paths[ep] = episode.run(ep, draws[ep].tolist())
        if bar is not None:
            bar.update(1)
        done = ep + 1
        if checkpoint is not None and (done % checkpoint_every == 0 or done == end):
            _save_checkpoint(Path(checkpoint), config, seed, fingerprint, done, q, returns,
                             paths, mdp.n_states, mdp.n_actions, mdp.state)  # fmt: skip
    if bar is not None:
        bar.close()
    table = np.zeros((mdp.n_states, mdp.n_actions))
    visited = np.zeros(mdp.n_states, dtype=bool)
    for s, row in q.items():
        table[s], visited[s] = row, True
    return TrainResult(q=table, visited=visited, returns=returns[:end], paths=paths[:end],
                       config=config, seed=seed, fingerprint=fingerprint)  # fmt: skip


class _Episode:
    """One episode of epsilon-greedy Q-learning; the Q table `q` is updated in place."""

    def __init__(self, mdp: LearningMDP, config: QLearningConfig, q: dict[int, list[float]]):
        self.mdp, self.config, self.q = mdp, config, q
        self.sim = _Simulator(mdp)
        self.node = mdp.node.tolist()
        self.shaped = bool(mdp.potential.any())

    def run(self, ep: int, draws: list[list[float]]) -> tuple[float, list[int]]:
        """Returns the episode's return (unshaped) and its world nodes s_0..s_T."""
        cfg, sim, q, n_actions = self.config, self.sim, self.q, self.mdp.n_actions
        gamma, rewards, terminal, potential = cfg.gamma, sim.reward, sim.terminal, sim.potential
        alpha, eps = cfg.alpha(ep), cfg.epsilon_at(ep)
        last_step = -1 if cfg.bootstrap_last else self.mdp.horizon - 1
        untried_first, zeros = cfg.explore == "untried-first", [0.0] * n_actions
        s, total = self.mdp.initial, 0.0
        path = [self.node[s]]
        for k, (u_explore, u_pick, u_move) in enumerate(draws):
            row = q.get(s)
            if row is None:
                row = q[s] = [0.0] * n_actions
            if u_explore < eps:  # explore: among untried actions first (the authors' rule)
                pool = [a for a in range(n_actions) if row[a] == 0.0] if untried_first else []
                pool = pool or list(range(n_actions))
                a = pool[int(u_pick * len(pool))]
            else:  # exploit: the first best action, as MATLAB's max
                a = row.index(max(row))
            s2 = sim.step(s, a, u_move)
            r = rewards[s2]
            total += r
            if self.shaped:  # potential-based shaping: leaves optimal policies unchanged
                r += gamma * potential[s2] - potential[s]
            # where the episode ends there is no bootstrapping past the horizon
            ends = terminal[s2] or k == last_step
            target = r if ends else r + gamma * max(q.get(s2, zeros))
            row[a] += alpha * (target - row[a])  # the Q-learning update
            path.append(self.node[s2])
            s = s2
        return total, path


def _progress(total: int, start: int, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=start, unit="ep", desc="training", leave=False)


def _save_checkpoint(
    path: Path,
    config: QLearningConfig,
    seed: int,
    fingerprint: str,
    done: int,
    q: dict[int, list[float]],
    returns: NDArray[np.float64],
    paths: NDArray[np.int64],
    n_states: int,
    n_actions: int,
    state: str,
) -> None:
    states = np.array(sorted(q), dtype=np.int64)
    values = np.array([q[s] for s in states.tolist()], dtype=np.float64).reshape(-1, n_actions)
    meta = {
        "format": CHECKPOINT_FORMAT,
        "stlc": __version__,
        "config": asdict(config),
        "seed": seed,
        "fingerprint": fingerprint,
        "episodes_done": done,
        "shape": [n_states, n_actions],
        "state": state,
    }
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        meta=np.array(json.dumps(meta)),
        states=states,
        values=values,
        returns=returns[:done],
        paths=paths[:done],
    )
    write_atomic(path, buf.getvalue())


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The arrays and metadata of a checkpoint; corrupt or foreign files are refused."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            out = {
                "meta": json.loads(str(data["meta"])),
                "states": data["states"],
                "values": data["values"],
                "returns": data["returns"],
                "paths": data["paths"],
            }
    except FileNotFoundError:
        raise ConfigError(f"checkpoint {p} does not exist") from None
    except Exception as exc:  # zip, npy and JSON errors alike: the file is not a checkpoint
        raise ConfigError(f"checkpoint {p} is corrupt or not an stlc checkpoint ({exc})") from None
    meta = out["meta"]
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise ConfigError(f"checkpoint {p} has format {found}, expected {CHECKPOINT_FORMAT}")
    return out


def load_q(
    path: str | Path, mdp: LearningMDP
) -> tuple[NDArray[np.float64], NDArray[np.bool_], dict[str, Any]]:
    """The Q table of a checkpoint for `mdp` (whose tables it must have been trained on)."""
    data = read_checkpoint(path)
    meta = data["meta"]
    if meta.get("fingerprint") != mdp.fingerprint():
        raise ConfigError(
            f"checkpoint {path} was written for other tables ({meta.get('fingerprint')}); "
            f"these are {mdp.fingerprint()}",
            hint="evaluate with the config and state option it was trained with",
        )
    q = np.zeros((mdp.n_states, mdp.n_actions))
    visited = np.zeros(mdp.n_states, dtype=bool)
    states = data["states"].astype(np.int64)
    q[states] = data["values"]
    visited[states] = True
    return q, visited, meta


def _load_checkpoint(
    path: Path, config: QLearningConfig, seed: int, fingerprint: str
) -> tuple[int, dict[int, list[float]], NDArray[np.float64], NDArray[np.int64]]:
    data = read_checkpoint(path)
    meta, states, values = data["meta"], data["states"], data["values"]
    done_returns, done_paths = data["returns"], data["paths"]
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(
            f"checkpoint {path} has format {meta.get('format')}, expected {CHECKPOINT_FORMAT}"
        )
    if meta.get("fingerprint") != fingerprint:
        raise ConfigError(
            f"checkpoint {path} was written for other tables ({meta.get('fingerprint')}); "
            f"this run's are {fingerprint}",
            hint="a checkpoint resumes only the same world, spec and state option",
        )
    if meta.get("config") != asdict(config) or meta.get("seed") != seed:
        raise ConfigError(f"checkpoint {path} was written with another learning config or seed")
    done = int(meta["episodes_done"])
    q = {
        int(s): list(map(float, row))
        for s, row in zip(states.tolist(), values.tolist(), strict=True)
    }
    returns = np.zeros(config.episodes)
    paths = np.zeros(
        (config.episodes, done_paths.shape[1] if done_paths.ndim == 2 else 1), dtype=np.int64
    )
    returns[:done], paths[:done] = done_returns, done_paths
    return done, q, returns, paths
