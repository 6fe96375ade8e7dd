"""Gymnasium faces of a World: the world itself, and a tau-history wrapper with a reward.

`WorldEnv` samples the next node from the world's transition probabilities with the
environment's own `np_random` (seeded by `reset(seed=...)`), observes the node index and puts
the node's signal values in `info["labels"]`. `TauHistory` observes the last tau nodes (padded
with s0 at reset, as the paper does) and pays a compiled reward (a `Reward` or a loaded plug-in)
on the window of their labels. Episodes are truncated after `horizon` steps.
"""

from __future__ import annotations

from collections import deque
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from stlc.compiler.plugin import RewardFunction
from stlc.errors import ConfigError, require_int
from stlc.worlds.world import World


class WorldEnv(gym.Env[np.int64, np.int64]):
    metadata = {"render_modes": []}  # noqa: RUF012 - the Gymnasium convention

    def __init__(self, world: World, horizon: int) -> None:
        self.world = world
        self.horizon = require_int(horizon, "horizon", 1, ConfigError)
        self.observation_space = spaces.Discrete(world.n_nodes)
        self.action_space = spaces.Discrete(world.n_actions)
        self._node = world.start
        self._t = 0

    @property
    def noop(self) -> int | None:
        """The action "stay", if the world has it (what `ActionDelay` executes while waiting)."""
        return self.world.actions.index("stay") if "stay" in self.world.actions else None

    def _info(self) -> dict[str, Any]:
        labels = dict(zip(self.world.signals, self.world.labels[self._node].tolist(), strict=True))
        return {"labels": labels, "node": self.world.nodes[self._node], "t": self._t}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        super().reset(seed=seed)
        self._node, self._t = self.world.start, 0
        return np.int64(self._node), self._info()

    def step(self, action: np.int64) -> tuple[np.int64, SupportsFloat, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < self.world.n_actions:
            raise ConfigError(f"action {action!r} is outside 0..{self.world.n_actions - 1}")
        self._node = self.world.step(self._node, a, float(self.np_random.random()))
        self._t += 1
        return np.int64(self._node), 0.0, False, self._t >= self.horizon, self._info()


class TauHistory(gym.Wrapper[NDArray[np.int64], np.int64, np.int64, np.int64]):
    """Observe the last tau nodes (oldest first) and receive the compiled reward of their window."""

    def __init__(self, env: WorldEnv, reward: RewardFunction) -> None:
        super().__init__(env)  # type: ignore[arg-type]
        world = env.world
        missing = [s for s in reward.signals if s not in world.signals]
        if missing:
            raise ConfigError(f"the reward reads signals {missing} that the world does not label")
        self.reward_fn = reward
        self.tau = reward.tau
        self._columns = [world.signals.index(s) for s in reward.signals]
        self._labels = world.labels
        self.observation_space = spaces.MultiDiscrete([world.n_nodes] * self.tau)
        self._history: deque[int] = deque(maxlen=self.tau)

    def _obs(self) -> NDArray[np.int64]:
        return np.array(self._history, dtype=np.int64)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.int64], dict[str, Any]]:
        node, info = self.env.reset(seed=seed, options=options)
        self._history.clear()
        self._history.extend([int(node)] * self.tau)
        return self._obs(), info

    def step(
        self, action: np.int64
    ) -> tuple[NDArray[np.int64], SupportsFloat, bool, bool, dict[str, Any]]:
        node, _, terminated, truncated, info = self.env.step(action)
        self._history.append(int(node))
        window = self._labels[np.array(self._history)][:, self._columns]
        reward = float(self.reward_fn.reward_batch(window[None])[0])
        return self._obs(), reward, terminated, truncated, info
