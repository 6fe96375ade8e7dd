"""What the policy sees: flat float32 Boxes built from the env's observation and the STL state.

    tau        [env obs, the tau-window of signal values (oldest first)]
    tau+time   [env obs, the tau-window, the fraction of the horizon left]
    product    [env obs, the last hrz(phi) - 1 samples, M_0..M_delta clipped to phi's range,
                the fraction of the horizon left]
    flag       [env obs, the authors' flags f_i / tau_i and (g + 1) / (delta + 1)
                (`stlc.gym.flags`), the fraction of the horizon left]

The env's observation is flattened with `gymnasium.spaces.flatten`, so a `Discrete` one is
one-hot encoded (and `MultiDiscrete`, `Tuple` and `Dict` spaces are concatenated). M_d is the
running max (F) or min (G) of phi's value under delay d (`stlc.compiler.exact`); before any
window counts it is the identity -inf (F) or +inf (G), which the clipping maps to phi's lowest
or highest value, so every entry stays finite.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from stlc._arrays import Array
from stlc.errors import ConfigError

OBSERVE = ("tau", "tau+time", "product", "flag")


def flat_space(space: spaces.Space[Any]) -> spaces.Box:
    """The env's observation space flattened to a float32 Box (Discrete: one-hot)."""
    try:
        flat = spaces.flatten_space(space)
    except NotImplementedError:
        raise ConfigError(
            f"the env's observation space {space} cannot be flattened to a Box"
        ) from None
    if not isinstance(flat, spaces.Box):
        raise ConfigError(f"the env's observation space {space} does not flatten to a Box")
    return flat


class Layout:
    """The parts of the observation vector and their bounds, for one observe option."""

    def __init__(
        self,
        observe: str,
        env_space: spaces.Space[Any],
        signal_bounds: Array,
        tau: int,
        history: int,
        value_bounds: tuple[float, float],
        delays: int,
        flags: int = 0,
    ) -> None:
        if observe not in OBSERVE:
            raise ConfigError(f"observe must be one of {', '.join(OBSERVE)}, got {observe!r}")
        self.observe = observe
        self.env_space = env_space
        self.value_bounds = value_bounds
        base = flat_space(env_space)
        lows = [np.asarray(base.low, dtype=np.float64).reshape(-1)]
        highs = [np.asarray(base.high, dtype=np.float64).reshape(-1)]
        samples = {"product": history, "flag": 0}.get(observe, tau)
        lows.append(np.tile(signal_bounds[:, 0], samples))
        highs.append(np.tile(signal_bounds[:, 1], samples))
        if observe == "product":
            lows.append(np.full(delays, value_bounds[0]))
            highs.append(np.full(delays, value_bounds[1]))
        if observe == "flag":
            lows.append(np.zeros(flags))
            highs.append(np.ones(flags))
        if observe != "tau":
            lows.append(np.zeros(1))
            highs.append(np.ones(1))
        self.samples = samples
        self.space = spaces.Box(
            np.concatenate(lows).astype(np.float32),
            np.concatenate(highs).astype(np.float32),
            dtype=np.float32,
        )

    def vector(
        self, obs: Any, window: Array, m: Array | None, time_left: float
    ) -> NDArray[np.float32]:
        """The observation: `window` holds the latest samples, oldest first (at least
        `self.samples` of them); `m` is M_0..M_delta (product) or the flag vector (flag)."""
        parts = [np.asarray(spaces.flatten(self.env_space, obs), dtype=np.float64).reshape(-1)]
        if self.samples:
            parts.append(window[-self.samples :].reshape(-1))
        if self.observe == "product":
            assert m is not None
            parts.append(np.clip(m, *self.value_bounds))
        if self.observe == "flag":
            assert m is not None
            parts.append(m)
        if self.observe != "tau":
            parts.append(np.array([time_left]))
        return np.concatenate(parts).astype(np.float32)
