"""A continuous 2-D point robot in an n x n square: the paper's grids without the grid.

The robot sits at (x, y) in [0, n]^2. An action a in [-1, 1]^2 is a velocity-like step: the
robot moves by `step * a` plus Gaussian actuation noise of standard deviation `noise` per
axis, and the walls clip the position to the square. The observation is the position (a
float32 `Box`); `info["labels"]` holds the signals x and y, the same names and units as the
grid worlds' cell centres, so the grid specs (specs/reach.stl, specs/patrol.stl) read it as is.
All randomness comes from the environment's `np_random`, seeded by `reset(seed=...)`.
"""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from stlc.errors import ConfigError, require_int

Obs = NDArray[np.float32]
SIGNALS = ("x", "y")


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be a finite number {bound}, got {value!r}")
    return float(value)


class PointEnv(gym.Env[Obs, Obs]):
    """A point robot in [0, size]^2 that starts at `start` and moves `step * a` plus noise."""

    metadata = {"render_modes": []}  # noqa: RUF012 - the Gymnasium convention
    signals = SIGNALS

    def __init__(
        self,
        size: float,
        start: tuple[float, float],
        horizon: int,
        step: float = 1.0,
        noise: float = 0.1,
    ) -> None:
        self.size = _positive("size", size)
        self.step_size = _positive("step", step)
        self.noise = _positive("noise", noise, allow_zero=True)
        self.horizon = require_int(horizon, "horizon", 1, ConfigError)
        x0, y0 = (float(start[0]), float(start[1]))
        if not (0 <= x0 <= self.size and 0 <= y0 <= self.size):
            raise ConfigError(f"the start {[x0, y0]} is outside the square [0, {self.size}]^2")
        self.start = np.array([x0, y0])
        self.observation_space = spaces.Box(0.0, self.size, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.noop = np.zeros(2, dtype=np.float32)  # zero velocity (what ActionDelay waits with)
        self._pos = self.start.copy()
        self._t = 0

    def _obs(self) -> Obs:
        return self._pos.astype(np.float32)

    def _info(self) -> dict[str, Any]:
        return {"labels": {"x": float(self._pos[0]), "y": float(self._pos[1])}, "t": self._t}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        super().reset(seed=seed)
        self._pos, self._t = self.start.copy(), 0
        return self._obs(), self._info()

    def step(self, action: Obs) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ConfigError(f"the action must be 2 finite numbers, got {action!r}")
        move = self.step_size * np.clip(a, -1.0, 1.0)
        if self.noise > 0:
            move = move + self.noise * self.np_random.standard_normal(2)
        self._pos = np.clip(self._pos + move, 0.0, self.size)
        self._t += 1
        return self._obs(), 0.0, False, self._t >= self.horizon, self._info()
