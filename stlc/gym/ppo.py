"""PPO runs of the deep-RL table: one config document (a sweep cell) and one seed -> metrics.

A deep-RL config is an experiment config whose `[world]` is a Gymnasium env:

    [world]
    kind = "gym"
    env = "stlc/PointPatrol-v0"        # any registered id; CartPole-v1 needs labels
    labels = {x = 0, theta = 2}        # optional: signal -> observation index

    [task]
    spec = "../patrol.stl"             # relative to the config, as in `stlc train`
    reward = "2A"                      # a key of REWARDS; "2A@50" fixes beta
    delta = 1
    rho_bounds = [-3.0, 0.5]           # optional: the exact range of rho(phi)

    [learning]
    algorithm = "ppo"
    steps = 30000                      # and n_envs, n_steps, batch_size, n_epochs,
                                       # learning_rate, gamma, log_std_init (PPO_DEFAULTS)
    [evaluation]
    episodes = 200                     # deterministic episodes, per delay d = 0..delta

`run_metrics` trains Stable-Baselines3 PPO on the env wrapped in `TemporalRobustReward` with
one torch thread and evaluates the deterministic policy as trained and under `ActionDelay`
for every d = 1..delta: Pr(sat), Pr(theta- >= delta), Pr(sat) under each delay and the mean
rho_delta. The training seed and the evaluation seed are drawn from `SeedSequence(seed)`, so
a run is a function of its document, spec text and seed. `stlc sweep` runs such configs
(`stlc.sweep.worker`); Stable-Baselines3 is the `rl` extra.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from stlc.errors import ConfigError, StlcError, did_you_mean
from stlc.gym.delay import ActionDelay
from stlc.gym.wrapper import TemporalRobustReward
from stlc.limits import MAX_STEPS

KIND = "gym"
#: Reward tokens: the wrapper's arguments for each row of the table (the default observation
#: is "tau+time"; "+tau" drops the time left from it).
REWARDS: dict[str, dict[str, str]] = {
    "rho": {"problem": "rho"},
    "rho-dense": {"problem": "rho-dense"},
    "1A": {"problem": "1A"},
    "2A": {"problem": "2A"},
    "1A+shape": {"problem": "1A", "shaping": "rho"},
    "2A+shape": {"problem": "2A", "shaping": "rho"},
    "rho-dense+tau": {"problem": "rho-dense", "observe": "tau"},
    "1A+tau": {"problem": "1A", "observe": "tau"},
    "2A+tau": {"problem": "2A", "observe": "tau"},
    "1A+flag": {"problem": "1A", "observe": "flag"},
    "2A+flag": {"problem": "2A", "observe": "flag"},
    "product": {"problem": "2A", "observe": "product"},
    "product1": {"problem": "1A", "observe": "product"},
}
PPO_DEFAULTS: dict[str, int | float] = {
    "steps": 30_000,
    "n_envs": 8,
    "n_steps": 256,
    "batch_size": 256,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
    # ln of the Gaussian policy's initial action std (continuous actions only), SB3's default
    # (std 1); the patrol's config sets -0.5 (std 0.61), chosen by the runs in docs/deep-rl.md
    "log_std_init": 0.0,
}
#: Settings that may take any sign, each with the largest magnitude allowed.
PPO_SIGNED: dict[str, float] = {"log_std_init": 20.0}
#: Settings with an upper bound (inclusive): a discount past 1 makes PPO's returns diverge.
PPO_AT_MOST: dict[str, float] = {"gamma": 1.0}
#: The largest value of each integer setting: a typo of a few digits is refused at once, not
#: run for days (or allocated: n_envs x n_steps is PPO's rollout buffer).
PPO_MAXIMA: dict[str, int] = {
    "steps": 10**9,
    "n_envs": 256,
    "n_steps": 10**6,
    "batch_size": 10**7,
    "n_epochs": 10**4,
}
KEYS = {
    "world": ("kind", "env", "labels"),
    "task": ("spec", "reward", "delta", "rho_bounds"),
    "learning": ("algorithm", *PPO_DEFAULTS),
    "evaluation": ("episodes",),
}
#: The most evaluation episodes of one run.
MAX_EPISODES = 10**6
#: Evaluation episodes run side by side (one policy call a step for all of them).
EVAL_BATCH = 25


def is_gym(document: dict[str, Any]) -> bool:
    """Whether a config document is a deep-RL run (`[world] kind = "gym"`)."""
    world = document.get("world")
    return isinstance(world, dict) and world.get("kind") == KIND


@dataclass(frozen=True)
class PpoRun:
    """A validated deep-RL config: the env, the task, PPO's settings, the evaluation."""

    env_id: str
    labels: dict[str, int] | None
    reward: str
    beta: float | str
    delta: int
    rho_bounds: tuple[float, float] | None
    ppo: dict[str, int | float]
    episodes: int

    def wrapper_args(self) -> dict[str, Any]:
        name = self.reward.partition("@")[0]
        return {
            "labels": self.labels,
            "delta": self.delta,
            "rho_bounds": self.rho_bounds,
            "beta": self.beta,
            "shaping_gamma": float(self.ppo["gamma"]),
            **REWARDS[name],
        }


def parse(document: dict[str, Any], where: str = "config") -> PpoRun:
    """The checked deep-RL run of a config document; errors name the key."""
    unknown = sorted(set(document) - set(KEYS))
    if unknown:
        raise ConfigError(
            f"{where}: unknown sections {', '.join(unknown)} (known: {', '.join(KEYS)})",
            hint=did_you_mean(unknown[0], KEYS),
        )
    for section, table in document.items():
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: {section}: expected a table, got {table!r}")
        bad = sorted(set(table) - set(KEYS[section]))
        if bad:
            known = ", ".join(sorted(KEYS[section]))
            raise ConfigError(
                f"{where}: {section}: unknown keys {', '.join(bad)} (known: {known})",
                hint=did_you_mean(bad[0], KEYS[section]),
            )
    world, task = document.get("world", {}), document.get("task", {})
    learning, evaluation = document.get("learning", {}), document.get("evaluation", {})
    env_id = world.get("env")
    if not isinstance(env_id, str) or env_id not in gym.registry:
        raise ConfigError(f"{where}: world.env: expected a registered Gymnasium id, got {env_id!r}")
    labels = world.get("labels")
    if labels is not None and not (
        isinstance(labels, dict) and all(_int(v, 0) for v in labels.values())
    ):
        raise ConfigError(f"{where}: world.labels: expected {{signal = index}}, got {labels!r}")
    token = task.get("reward")
    name, _, beta_text = token.partition("@") if isinstance(token, str) else ("", "", "")
    if name not in REWARDS:
        raise ConfigError(f"{where}: task.reward: expected one of {list(REWARDS)}, got {token!r}")
    beta: float | str = "auto"
    if beta_text:
        try:
            beta = float(beta_text)
        except ValueError:
            raise ConfigError(f"{where}: task.reward: bad beta in {token!r}") from None
        if not (math.isfinite(beta) and beta > 0):
            raise ConfigError(f"{where}: task.reward: beta must be a number > 0, in {token!r}")
    delta = task.get("delta", 1)
    if not _int(delta, 0) or delta > MAX_STEPS:
        raise ConfigError(
            f"{where}: task.delta: expected an integer in [0, {MAX_STEPS}], got {delta!r}"
        )
    bounds = task.get("rho_bounds")
    if bounds is not None and not (
        isinstance(bounds, list) and len(bounds) == 2 and all(_real(b) for b in bounds)
    ):
        raise ConfigError(f"{where}: task.rho_bounds: expected [low, high], got {bounds!r}")
    if learning.get("algorithm", "ppo") != "ppo":
        raise ConfigError(f"{where}: learning.algorithm: expected 'ppo', got {learning!r}")
    ppo = {**PPO_DEFAULTS, **{k: v for k, v in learning.items() if k != "algorithm"}}
    for key, value in ppo.items():
        if key in PPO_SIGNED:
            if not (_real(value) and abs(value) <= PPO_SIGNED[key]):
                raise ConfigError(
                    f"{where}: learning.{key}: expected a number in "
                    f"[-{PPO_SIGNED[key]:g}, {PPO_SIGNED[key]:g}], got {value!r}"
                )
            continue
        ok = _real(value) and value > 0 if isinstance(PPO_DEFAULTS[key], float) else _int(value, 1)
        if not ok:
            raise ConfigError(f"{where}: learning.{key}: expected a number > 0, got {value!r}")
        if key in PPO_AT_MOST and value > PPO_AT_MOST[key]:
            raise ConfigError(
                f"{where}: learning.{key}: expected a number in (0, {PPO_AT_MOST[key]:g}], "
                f"got {value!r}"
            )
        if key in PPO_MAXIMA and value > PPO_MAXIMA[key]:
            raise ConfigError(
                f"{where}: learning.{key}: expected at most {PPO_MAXIMA[key]}, got {value!r}"
            )
    episodes = evaluation.get("episodes", 200)
    if not _int(episodes, 1) or episodes > MAX_EPISODES:
        raise ConfigError(
            f"{where}: evaluation.episodes: expected an integer in [1, {MAX_EPISODES}], "
            f"got {episodes!r}"
        )
    rho = None if bounds is None else (float(bounds[0]), float(bounds[1]))
    return PpoRun(env_id, labels, token, beta, delta, rho, ppo, episodes)


def _int(value: Any, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


def _real(value: Any) -> bool:
    """A finite float64 number: not a bool, NaN, an infinity or an int too large for a float."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    return ok and abs(value) <= sys.float_info.max


def env_maker(run: PpoRun, spec: str, delay: int = 0) -> Callable[[], gym.Env[Any, Any]]:
    """A function that builds the wrapped env, with every action `delay` steps late."""

    def make() -> gym.Env[Any, Any]:
        env = gym.make(run.env_id)
        if delay:  # CartPole has no no-op: it waits pushing left
            env = ActionDelay(env, delay, noop=0 if run.env_id == "CartPole-v1" else None)
        return TemporalRobustReward(env, spec, **run.wrapper_args())

    return make


def check(run: PpoRun, spec: str) -> TemporalRobustReward:
    """The wrapped env of a run, built once (every check of the wrapper applies)."""
    env = env_maker(run, spec)()
    assert isinstance(env, TemporalRobustReward)
    return env


def check_available() -> None:
    """Refuse at once, before a sweep runs anything, where Stable-Baselines3 or torch is not
    installed here (every deep-RL run would fail one by one)."""
    import importlib.util

    missing = [m for m in ("stable_baselines3", "torch") if importlib.util.find_spec(m) is None]
    if missing:
        raise StlcError(
            f"deep-RL runs need Stable-Baselines3 and torch; {' and '.join(missing)} "
            "cannot be imported here",
            hint="pip install 'stlc[rl]'",
        )


def _sb3() -> Any:
    try:
        import stable_baselines3
        import torch
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise StlcError(
            f"{exc}: deep-RL runs need Stable-Baselines3", hint="pip install 'stlc[rl]'"
        ) from None
    torch.set_num_threads(1)
    return stable_baselines3


def train(run: PpoRun, spec: str, seed: int) -> Any:
    """PPO trained on the run's env for `steps` steps from `seed`."""
    sb3 = _sb3()
    from stable_baselines3.common.vec_env import DummyVecEnv

    p = run.ppo
    venv = DummyVecEnv([env_maker(run, spec)] * int(p["n_envs"]))
    venv.seed(seed)
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        n_steps=int(p["n_steps"]),
        batch_size=int(p["batch_size"]),
        n_epochs=int(p["n_epochs"]),
        learning_rate=float(p["learning_rate"]),
        gamma=float(p["gamma"]),
        policy_kwargs={"log_std_init": float(p["log_std_init"])},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    model.learn(int(p["steps"]))
    return model


class Policy(Protocol):
    """What the evaluation needs of a trained model: SB3's `predict`."""

    def predict(self, observation: Any, deterministic: bool = ...) -> tuple[Any, Any]: ...


def rollouts(
    policy: Policy, make: Callable[[], gym.Env[Any, Any]], episodes: int, seed: int
) -> list[dict[str, Any]]:
    """info["stl"] of `episodes` deterministic episodes, EVAL_BATCH envs side by side; the
    i-th episode is reset with seed + i."""
    envs = [make() for _ in range(min(EVAL_BATCH, episodes))]
    obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    started, active = len(envs), list(range(len(envs)))
    verdicts: list[dict[str, Any]] = []
    while active:
        actions, _ = policy.predict(np.stack([obs[i] for i in active]), deterministic=True)
        going = []
        for i, action in zip(active, actions, strict=True):
            obs[i], _, terminated, truncated, info = envs[i].step(action)
            if terminated or truncated:
                verdicts.append(info["stl"])
                if started == episodes:
                    continue
                obs[i], started = envs[i].reset(seed=seed + started)[0], started + 1
            going.append(i)
        active = going
    return verdicts


def evaluate(model: Policy, run: PpoRun, spec: str, seed: int) -> dict[str, float]:
    """Pr(sat), Pr(theta- >= delta) and mean rho_delta as trained; Pr(sat) under each delay."""
    v = rollouts(model, env_maker(run, spec), run.episodes, seed)
    out = {
        "pr_sat": float(np.mean([x["satisfied"] for x in v])),
        "pr_robust": float(np.mean([x["theta"] >= run.delta for x in v])),
        "mean_rho_delta": float(np.mean([x["delayed_robustness"] for x in v])),
    }
    for d in range(1, run.delta + 1):
        vd = rollouts(model, env_maker(run, spec, d), run.episodes, seed)
        out[f"sat_d{d}"] = float(np.mean([x["satisfied"] for x in vd]))
    return out


def run_metrics(document: dict[str, Any], spec: str, seed: int) -> dict[str, Any]:
    """Train and evaluate one run: the metrics of a sweep row (beta is the step reward's)."""
    run = parse(document)
    train_seed, eval_seed = (int(s) for s in np.random.SeedSequence(seed).generate_state(2))
    env = check(run, spec)
    model = train(run, spec, train_seed)
    return {
        "env": run.env_id,
        "reward": run.reward,
        "delta": run.delta,
        "beta": env.beta,
        "steps": int(run.ppo["steps"]),
        "episodes": run.episodes,
        **evaluate(model, run, spec, eval_seed),
    }
