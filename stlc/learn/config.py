"""The Q-learning configuration: one documented dataclass, every field a knob of a protocol.

Schedules are iterated, as the authors' scripts do: alpha <- max(alpha * alpha_decay,
alpha_min) once per episode (before it with `decay_before`, else after it), and the same for
epsilon. With `alpha_floor_at` / `epsilon_floor_at` the decay factor is instead chosen so that
the floor is reached at that fraction of the run, whatever the number of episodes.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields
from typing import Any

from stlc.errors import ConfigError, require

STATE_OPTIONS = ("tau", "tau+time", "product", "flag")
#: The state options of stlc's own tables (stlc.mdp); "flag" is the follow-up's flag state
#: (stlc.learn.flag), learned by its own protocols (stlc.learn.flag_protocol).
MDP_STATES = ("tau", "tau+time", "product")
EPISODE_LENGTHS = ("horizon", "T+h")
REWARDS = ("authors", "normalized")
EXPLORE = ("untried-first", "uniform")
TIES = ("random", "first")

_RATES = ("alpha0", "alpha_decay", "alpha_min", "gamma", "epsilon", "epsilon_decay", "epsilon_min")

#: The largest number of training episodes (the per-episode curve is kept in memory).
MAX_EPISODES = 10**8
#: The most episodes `episodes_per_state` asks for.
MAX_AUTO_EPISODES = 2 * 10**7


def is_int(value: object) -> bool:
    """An int that is not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: object) -> bool:
    """An int or float that is not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class QLearningConfig:
    """Tabular epsilon-greedy Q-learning."""

    episodes: int = 10_000
    """Training episodes (the paper: 10^4; the authors' scripts: 5000)."""
    episodes_per_state: float = 0.0
    """If > 0, the product state trains for at least this many episodes per product state the
    exact optimum's forward pass reaches, at most MAX_AUTO_EPISODES, so that a larger world or
    horizon gets a longer run. Setting `episodes` (in a config or with --episodes) turns it
    off: then `episodes` is the count."""
    episode_length: str = "horizon"
    """Actions per episode: 'horizon' = hrz(Phi) - 1 (the trajectory s_0..s_T the formula reads)
    or 'T+h' = H + hrz(phi) (the authors' scripts). Time-indexed states need 'horizon'."""
    rewards: str = "normalized"
    """Step rewards of the tau states: 'authors' (the per-task constants of the scripts'
    getReward.m) or 'normalized' (the paper's definitions, shifted into [-1, 1]). The product
    state always learns the exact objective."""
    alpha0: float = 0.95
    """Learning rate before the first update of the schedule."""
    alpha_decay: float = 0.999
    """Factor applied to the learning rate once per episode (the paper: 0.999)."""
    alpha_min: float = 1e-4
    """Floor of the learning rate (the paper: 1e-4)."""
    alpha_floor_at: float | None = None
    """If set, the fraction of the run at which alpha reaches alpha_min (replaces alpha_decay)."""
    alpha_visits_power: float | None = None
    """If set, the learning rate of (s, a) is (1 + n)^-power with n its earlier updates, a
    polynomial rate that converges (Even-Dar & Mansour 2003; 1/2 < power <= 1), instead of the
    per-episode schedule."""
    gamma: float = 0.9999
    """Discount factor (the paper: 0.9999)."""
    epsilon: float = 0.1
    """Exploration probability before the first update of the schedule."""
    epsilon_decay: float = 1.0
    """Factor applied to epsilon once per episode; 1.0 keeps it constant."""
    epsilon_min: float = 0.0
    """Floor of epsilon."""
    epsilon_floor_at: float | None = None
    """If set, the fraction of the run at which epsilon reaches epsilon_min."""
    decay_before: bool = False
    """Update the schedules before each episode (the scripts) instead of after it."""
    explore: str = "untried-first"
    """Exploratory action: 'untried-first' (uniformly among the actions whose Q is exactly 0,
    else among all, as the scripts' chooseAction.m) or 'uniform'."""
    ties: str = "first"
    """Greedy ties: 'random' (uniformly among all maximal Q values, as chooseAction.m) or
    'first' (the first maximal action). Training and evaluation use the same rule."""
    backward: bool = False
    """Apply an episode's updates after it, from its last step back to its first (episodic
    backward update): a reward reaches the first state in one episode instead of T. Off by
    default; the Q-learning update itself is the same."""
    optimistic: bool = False
    """Start the Q values of a state seen for the first time at an upper bound of its return
    instead of 0 (optimism in the face of uncertainty): the greedy policy then tries every
    action of the states it reaches, which finds rewards that random exploration misses."""
    bootstrap_last: bool = False
    """On the untimed tau state: bootstrap after an episode's last action too (the scripts), an
    infinite-horizon reading; False makes the last target the reward alone."""
    counterfactual: bool = False
    """The product state only: after each episode, replay each of its world steps (node,
    action, next node) for every other machine state (window class, M) already seen at the
    same (k, node), from its last step back to its first: the machine's move is deterministic
    and known, so each is a true sample of that state's transition (counterfactual experience,
    as for reward machines). The successors it reaches get rows as the real ones do."""

    def __post_init__(self) -> None:
        if not is_int(self.episodes) or not 1 <= self.episodes <= MAX_EPISODES:
            raise ConfigError(
                f"episodes must be an integer in [1, {MAX_EPISODES}], got {self.episodes!r}"
            )
        per_state = self.episodes_per_state
        if not is_number(per_state) or not 0 <= per_state <= 10**6:
            raise ConfigError(f"episodes_per_state must be a number in [0, 1e6], got {per_state!r}")
        for name in _RATES:
            value = getattr(self, name)
            if not is_number(value) or not 0 <= value <= 1:
                raise ConfigError(f"{name} must be a number in [0, 1], got {value!r}")
        power = self.alpha_visits_power
        if power is not None and (not is_number(power) or not 0.5 < power <= 1):
            raise ConfigError(
                f"alpha_visits_power must be a number in (0.5, 1] or absent, got {power!r}"
            )
        for name in ("alpha_floor_at", "epsilon_floor_at"):
            value = getattr(self, name)
            if value is not None and (not is_number(value) or not 0 < value <= 1):
                raise ConfigError(f"{name} must be a number in (0, 1] or absent, got {value!r}")
        for name, allowed in (
            ("episode_length", EPISODE_LENGTHS),
            ("rewards", REWARDS),
            ("explore", EXPLORE),
            ("ties", TIES),
        ):
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}"
                )
        flags = ("decay_before", "bootstrap_last", "backward", "optimistic", "counterfactual")
        for name in flags:
            require(getattr(self, name), bool, name, ConfigError, "true or false", show=True)

    def decays(self) -> tuple[float, float]:
        """The per-episode factors of alpha and epsilon."""
        n = self.episodes
        alpha = _factor(self.alpha0, self.alpha_min, self.alpha_decay, self.alpha_floor_at, n)
        eps = _factor(self.epsilon, self.epsilon_min, self.epsilon_decay, self.epsilon_floor_at, n)
        return alpha, eps

    @classmethod
    def from_dict(
        cls, values: dict[str, Any], base: QLearningConfig, where: str = "learning"
    ) -> QLearningConfig:
        """`base` with the fields in `values` replaced; unknown keys are refused."""
        known = {f.name: f for f in fields(cls)}
        extra = sorted(set(values) - set(known))
        if extra:
            raise ConfigError(
                f"{where}: unknown keys {', '.join(extra)} (known: {', '.join(sorted(known))})"
            )
        merged = {f: getattr(base, f) for f in known}
        if "episodes" in values and "episodes_per_state" not in values:
            merged["episodes_per_state"] = 0.0  # an explicit count is the count
        merged.update(values)
        try:
            return cls(**merged)
        except ConfigError as exc:  # "name must be ..." as the config's other keys say it
            key = re.match(r"(\w+) must be (.*)", exc.message, re.S)
            if key is None:
                raise ConfigError(f"{where}: {exc.message}") from None
            raise ConfigError(f"{where}.{key[1]}: expected {key[2]}") from None


def _factor(start: float, floor: float, decay: float, at: float | None, episodes: int) -> float:
    if at is None:
        return decay
    if start <= floor:
        return 1.0
    if floor <= 0:
        raise ConfigError("a schedule that reaches its floor at a fraction needs a floor > 0")
    return math.exp(math.log(floor / start) / max(at * episodes, 1.0))
