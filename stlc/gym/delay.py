"""`ActionDelay`: every action reaches the env d steps after the policy chose it.

What temporal robustness promises is that a policy whose trace satisfies Phi with
theta-(Phi) >= delta still satisfies it when its actions arrive up to delta steps late. This
wrapper makes the delay real: at step t the env executes the action chosen at step t - d; for
the first d steps, before any chosen action has arrived, it executes the env's no-op (stay
where you are). The episode keeps its length, so the last d chosen actions are never executed.
The observation, reward and ends are the env's own: the policy sees the world as it is, not
as its queued actions will make it.

The no-op is `noop=` if given, else the env's own `noop` attribute (stlc's grids: "stay";
the point robot: zero velocity), else the zero action of a Box action space that contains it.
"""

from __future__ import annotations

from collections import deque
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from stlc.errors import ConfigError, require_int


def default_noop(env: gym.Env[Any, Any]) -> Any:
    """The action that leaves the env as it is: its `noop`, else a Box's zero action."""
    noop = getattr(env.unwrapped, "noop", None)
    if noop is not None:
        return noop
    space = env.action_space
    if isinstance(space, spaces.Box):
        zero = np.zeros(space.shape, dtype=space.dtype)
        if space.contains(zero):
            return zero
    raise ConfigError(
        f"ActionDelay needs the action that does nothing for the env's action space {space}; "
        "pass noop=ACTION"
    )


class ActionDelay(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Hold every action back by `d` >= 0 steps; the first d steps execute `noop`."""

    def __init__(self, env: gym.Env[Any, Any], d: int, noop: Any = None) -> None:
        d = require_int(d, "the delay d", 0, ConfigError)
        gym.utils.RecordConstructorArgs.__init__(self, d=d, noop=noop)
        gym.Wrapper.__init__(self, env)
        self.d = d
        self.noop = default_noop(env) if noop is None else noop
        if not env.action_space.contains(self.noop):
            raise ConfigError(f"noop={self.noop!r} is not in the action space {env.action_space}")
        self._queue: deque[Any] = deque()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        self._queue = deque([self.noop] * self.d)
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        self._queue.append(action)
        executed = self._queue.popleft()
        obs, reward, terminated, truncated, info = self.env.step(executed)
        return obs, reward, terminated, truncated, {**info, "executed_action": executed}
