"""The wrapper under a careful and a hostile user: copies, sizes, huge labels, the bounds of
every mix of ranges, early ends, truncation and the observation sample by sample."""

import copy
import itertools
import math
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from stlc.compiler.reward import compile_reward
from stlc.errors import ConfigError, StlcError, TraceError
from stlc.gym import CASE_STUDIES, ActionDelay, TemporalRobustReward
from stlc.gym.labels import IndexLabels, signal_bounds
from stlc.gym.world_env import TauHistory, WorldEnv
from stlc.worlds.grid import grid_world


def wrap(env_id: str, **kwargs: Any) -> TemporalRobustReward:
    case = CASE_STUDIES[env_id]
    kwargs.setdefault("delta", case.delta)
    kwargs.setdefault("rho_bounds", case.rho_bounds)
    return TemporalRobustReward(gym.make(env_id), case.spec, **kwargs)


class Line(gym.Env):
    """x moves by the action (a Box of one number); the episode ends when x leaves [-3, 3] or
    after `limit` steps; x is both the observation and info['labels']['x']."""

    def __init__(self, limit: int = 50, low: float = -10.0, high: float = 10.0) -> None:
        self.observation_space = spaces.Box(low, high, shape=(1,), dtype=np.float64)
        self.action_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float64)
        self.limit = limit
        self.x, self.t = 0.0, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = 0.0, 0
        return np.array([self.x]), {"labels": {"x": self.x}}

    def step(self, action):
        self.x += float(np.asarray(action).reshape(-1)[0]) + 0.1 * self.np_random.standard_normal()
        self.t += 1
        out = abs(self.x) > 3
        return np.array([self.x]), 0.0, out, self.t >= self.limit, {"labels": {"x": self.x}}


# ---------------------------------------------------------------- copies


def wrap_delayed() -> TemporalRobustReward:
    case = CASE_STUDIES["stlc/GridCharge-v0"]
    env = ActionDelay(gym.make("stlc/GridCharge-v0"), 1)
    return TemporalRobustReward(env, case.spec, problem="2A", delta=2, observe="product")


def stateful_objects() -> list[tuple[str, Any]]:
    world = grid_world(4, (2, 2))
    reward = compile_reward(CASE_STUDIES["stlc/GridPatrol-v0"].spec, "1A", 1)
    out: list[tuple[str, Any]] = [
        ("PointEnv", gym.make("stlc/PointReach-v0")),
        ("WorldEnv", WorldEnv(world, 13)),
        ("TauHistory", TauHistory(WorldEnv(world, 13), reward)),
        ("ActionDelay", ActionDelay(gym.make("stlc/PointCharge-v0"), 2)),
        ("ActionDelay in the wrapper", wrap_delayed()),
    ]
    for env_id in ("stlc/GridPatrol-v0", "stlc/PointReach-v0"):
        for problem, observe in itertools.product(("1A", "2A", "rho", "rho-dense"), OBSERVES):
            extra = {"shaping": "rho", "shaping_gamma": 0.9} if observe != "product" else {}
            if problem in ("rho", "rho-dense"):
                extra = {}
            out.append(
                (
                    f"{env_id} {problem} {observe}",
                    wrap(env_id, problem=problem, observe=observe, **extra),
                )
            )
    return out


OBSERVES = ("tau", "tau+time", "product")


def play(env: gym.Env, actions: list[Any]) -> list[tuple]:
    out = []
    for a in actions:
        obs, r, terminated, truncated, info = env.step(a)
        out.append((np.asarray(obs).tolist(), float(r), terminated, truncated, repr(info)))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_copies_of_every_stateful_gym_object_behave_exactly_like_the_original(how):
    for label, env in stateful_objects():
        env.reset(seed=7)
        env.action_space.seed(7)
        actions = [env.action_space.sample() for _ in range(20)]
        play(env, actions[:3])  # mid-episode
        twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
        assert play(twin, actions[3:]) == play(env, actions[3:]), label
        # and a fresh episode of the copy is the original's
        env.reset(seed=11)
        twin.reset(seed=11)
        assert play(twin, actions) == play(env, actions), label


def test_a_copied_product_wrapper_pays_the_originals_rewards_and_tracks_m():
    env = wrap("stlc/GridReach-v0", problem="2A", observe="product")
    env.reset(seed=1)
    for a in (0, 1):
        env.step(a)
    twin = copy.deepcopy(env)
    results = []
    for e in (env, twin):
        e.unwrapped.np_random = np.random.default_rng(5)
        results.append(play(e, [3] * 12))
    assert results[0] == results[1]
    assert sum(r for _, r, *_ in results[0]) != 0  # the objective is paid, not frozen


# ---------------------------------------------------------------- sizes and huge labels


def test_a_huge_delta_is_refused_by_the_memory_budget_before_anything_is_allocated(monkeypatch):
    with pytest.raises(
        StlcError, match=r"TemporalRobustReward with delta = 1000000000 .* would need"
    ):
        wrap("stlc/PointReach-v0", delta=10**9)
    with pytest.raises(StlcError, match="would need"):
        wrap("stlc/PointReach-v0", delta=10**9, observe="product")
    monkeypatch.setenv("STLC_MAX_MEMORY", "64K")
    with pytest.raises(StlcError, match=r"delta = 5000 .*more than the limit of 64.0 KiB"):
        wrap("stlc/PointReach-v0", delta=5000)
    wrap("stlc/PointReach-v0", delta=2)


@pytest.mark.parametrize("value", [3.5e38, -1e39, 1e308, -1.7e308])
def test_labels_beyond_float32_are_refused_with_the_signal_and_step(value):
    def labels(obs, info):
        return {"x": value if info["t"] == 2 else 1.0, "y": 1.0}

    env = wrap("stlc/PointReach-v0", labels=labels, problem="rho")
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(
        TraceError, match=r"step 2: signal 'x' has the value .*outside float32's range"
    ):
        env.step(np.zeros(2, dtype=np.float32))


def test_labels_at_the_float32_maximum_give_a_finite_observation_and_finite_verdicts():
    big = 3.4e38

    def labels(obs, info):
        return {"x": big, "y": -big}

    env = wrap("stlc/PointReach-v0", labels=labels, problem="rho", observe="tau+time")
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        obs, r, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        done = terminated or truncated
    assert all(math.isfinite(info["stl"][k]) for k in ("robustness", "delayed_robustness"))


# ---------------------------------------------------------------- bounds: every mix


RANGES = {"none": None, "inside": (-1.0, 2.0), "wide": (-50.0, 50.0), "half": (-1.0, 50.0)}
BOXES = {
    "finite": (-5.0, 5.0),
    "low-inf": (-np.inf, 5.0),
    "high-inf": (-5.0, np.inf),
    "inf": (-np.inf, np.inf),
}


@pytest.mark.parametrize(("declared", "box"), list(itertools.product(RANGES, BOXES)))
def test_signal_bounds_are_the_box_and_the_declared_range_intersected(declared, box):
    space = spaces.Box(np.array([BOXES[box][0]]), np.array([BOXES[box][1]]), dtype=np.float64)
    source = IndexLabels(("x",), {"x": 0}, space)
    ranges = {} if RANGES[declared] is None else {"x": RANGES[declared]}
    lo, hi = signal_bounds(source, ranges)[0]
    want_lo = max([BOXES[box][0]] + [r[0] for r in ranges.values()])
    want_hi = min([BOXES[box][1]] + [r[1] for r in ranges.values()])
    assert (lo, hi) == (want_lo, want_hi)
    decl = (
        ""
        if RANGES[declared] is None
        else f"signal x in [{RANGES[declared][0]}, {RANGES[declared][1]}]\n"
    )
    spec = decl + "spec s := F[0,3) x > 1"
    env = TemporalRobustReward(  # "tau": the observation ends with the window's newest sample
        Line(low=BOXES[box][0], high=BOXES[box][1]),
        spec,
        labels={"x": 0},
        problem="1A",
        observe="tau",
    )
    finite = math.isfinite(want_lo) and math.isfinite(want_hi)
    assert env.signal_ranges == ({"x": (want_lo, want_hi)} if finite else {})
    box_space = env.observation_space
    assert (float(box_space.low[-1]), float(box_space.high[-1])) == pytest.approx(
        (want_lo, want_hi)
    )
    if finite:  # 2A: exactly compile_reward over the intersected ranges
        env2 = TemporalRobustReward(
            Line(low=BOXES[box][0], high=BOXES[box][1]), spec, labels={"x": 0}, problem="2A"
        )
        ref = compile_reward(spec, "2A", 1, "auto", signal_ranges=env2.signal_ranges)
        assert (env2.reward_fn.rho_low, env2.reward_fn.rho_high, env2.beta) == (
            ref.rho_low,
            ref.rho_high,
            ref.beta,
        )
        if declared == "inside":  # the declared range lies in the Box: compile_reward(spec) itself
            assert env2.reward_fn == compile_reward(spec, "2A", 1, "auto")


def test_disjoint_ranges_are_refused():
    spec = "signal x in [20, 30]\nspec s := F[0,3) x > 1"
    with pytest.raises(
        ConfigError, match="declared in \\[20, 30\\], but the observation bounds it"
    ):
        TemporalRobustReward(Line(), spec, labels={"x": 0})


# ---------------------------------------------------------------- early ends and truncation


def held_return(env: TemporalRobustReward, xs: list[float]) -> float:
    """The return of the trace xs completed by holding its last sample to the horizon."""
    full = xs + [xs[-1]] * (env.horizon + 1 - len(xs))
    padded = np.array([full[0]] * (env.tau - 1) + full)[:, None]
    windows = [padded[k : k + env.tau] for k in range(1, env.horizon + 1)]
    return sum(env._window_reward(w) for w in windows)


@pytest.mark.parametrize("problem", ["1A", "2A", "rho-dense"])
@pytest.mark.parametrize("spec", ["G[0,20) (x < 2.5 & x > -2.5)", "F[0,20) G[0,2) x > 2"])
def test_an_early_end_pays_the_held_completion_so_the_return_is_the_full_traces(problem, spec):
    text = "signal x in [-10, 10]\nspec s := " + spec
    env = TemporalRobustReward(Line(), text, labels={"x": 0}, problem=problem, delta=1)
    ends = 0
    for seed in range(6):
        _, info = env.reset(seed=seed)
        xs, rewards, done = [info["labels"]["x"]], [], False
        while not done:
            _, r, terminated, truncated, info = env.step(np.array([0.9]))
            xs.append(info["labels"]["x"])
            rewards.append(r)
            done = terminated or truncated
        ends += len(rewards) < env.horizon
        assert "stl" in info
        assert sum(rewards) == pytest.approx(held_return(env, xs), rel=1e-9, abs=1e-12)
    assert ends == 6  # every episode ended early


def test_an_inner_time_limit_ends_the_episode_with_verdicts_and_the_completion():
    text = "signal x in [-10, 10]\nspec s := G[0,20) (x < 2.5 & x > -2.5)"
    env = TemporalRobustReward(TimeLimit(Line(), 4), text, labels={"x": 0}, problem="1A")
    _, info = env.reset(seed=0)
    xs, rewards = [info["labels"]["x"]], []
    for k in range(4):
        _, r, terminated, truncated, info = env.step(np.array([0.0]))
        xs.append(info["labels"]["x"])
        rewards.append(r)
        assert (terminated, truncated) == (False, k == 3)
        assert ("stl" in info) == (k == 3)
    assert sum(rewards) == pytest.approx(held_return(env, xs))
    with pytest.raises(StlcError, match="the episode has ended"):
        env.step(np.array([0.0]))


@pytest.mark.parametrize("end", ["terminated", "truncated"])
def test_both_ends_of_a_full_episode_report_verdicts(end):
    env = wrap("stlc/PointPatrol-v0", end=end)
    env.reset(seed=0)
    for k in range(env.horizon):
        *_, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        assert (terminated, truncated) == (
            (k == env.horizon - 1) and end == "terminated",
            (k == env.horizon - 1) and end == "truncated",
        )
        assert ("stl" in info) == (k == env.horizon - 1)


# ---------------------------------------------------------------- the observation, sample by sample


@pytest.mark.parametrize("observe", OBSERVES)
def test_the_observation_holds_the_newest_samples_of_the_label_trace(observe):
    env = wrap("stlc/PointPatrol-v0", observe=observe, problem="2A")
    n_env = 2  # the point's (x, y)
    h = env.formula.require_fragment().hrz_inner
    samples = env.tau if observe != "product" else h - 1
    obs, info = env.reset(seed=3)
    trace = [[info["labels"]["x"], info["labels"]["y"]]]
    rng = np.random.default_rng(0)
    for k in range(env.horizon + 1):
        padded = [trace[0]] * (env.tau - 1) + trace  # padded with s0 at reset
        want = np.array(padded[-samples:], dtype=np.float32).reshape(-1)
        got = obs[n_env : n_env + 2 * samples]
        assert got.tolist() == want.tolist(), f"step {k}"
        if observe != "tau":
            assert obs[-1] == np.float32((env.horizon - k) / env.horizon)
        if k == env.horizon:
            break
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        trace.append([info["labels"]["x"], info["labels"]["y"]])
