"""stlc.gym: the registered envs and TemporalRobustReward, with Gymnasium alone."""

import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import stlc
import stlc.gym
from stlc.compiler.reward import compile_reward
from stlc.errors import ConfigError, FragmentError, StlcError, TraceError
from stlc.gym import CASE_STUDIES, ENV_IDS, PointEnv, TemporalRobustReward
from stlc.semantics.api import robustness

POINT = ["stlc/PointReach-v0", "stlc/PointPatrol-v0"]
GRID = ["stlc/GridReach-v0", "stlc/GridPatrol-v0"]
OBSERVE = ["tau", "tau+time", "product", "flag"]
WRAPPED_WARNING = "is different from the unwrapped version"


def wrap(env_id: str, **kwargs: Any) -> TemporalRobustReward:
    case = CASE_STUDIES[env_id]
    kwargs.setdefault("delta", case.delta)
    kwargs.setdefault("rho_bounds", case.rho_bounds)
    return TemporalRobustReward(gym.make(env_id), case.spec, **kwargs)


def rollout(env: gym.Env, seed: int, rng: np.random.Generator) -> tuple[list, list, dict]:
    """One episode of random actions: (label samples s_0..s_T, rewards, last info)."""
    _, info = env.reset(seed=seed)
    samples, rewards, done = [info["labels"]], [], False
    env.action_space.seed(int(rng.integers(2**31)))
    while not done:
        _, r, terminated, truncated, info = env.step(env.action_space.sample())
        samples.append(info["labels"])
        rewards.append(r)
        done = terminated or truncated
    return samples, rewards, info


def columns(samples: list, signals: tuple[str, ...]) -> np.ndarray:
    return np.array([[s[name] for name in signals] for s in samples])


# ---------------------------------------------------------------- registered envs


def test_import_registers_the_four_envs_with_labels():
    assert set(ENV_IDS) <= set(gym.registry)
    stlc.gym.register_envs()  # idempotent
    for env_id in ENV_IDS:
        env = gym.make(env_id)
        _, info = env.reset(seed=0)
        assert set(info["labels"]) == {"x", "y"}
    assert gym.make("stlc/PointReach-v0").reset(seed=0)[1]["labels"] == {"x": 1.5, "y": 1.5}
    assert gym.make("stlc/GridPatrol-v0").reset(seed=0)[1]["labels"] == {"x": 2.5, "y": 2.5}


def test_point_env_steps_clip_at_the_walls_and_seed_through_reset():
    env = PointEnv(4, (2.5, 2.5), horizon=3, step=1.0, noise=0.0)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(np.array([5.0, -0.5], dtype=np.float32))  # action clipped
    assert obs.tolist() == [3.5, 2.0] and info["labels"] == {"x": 3.5, "y": 2.0}
    obs, *_ = env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert obs.tolist() == [4.0, 3.0]  # the wall clips x
    *_, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
    assert truncated
    noisy = [gym.make("stlc/PointPatrol-v0") for _ in range(2)]
    paths = []
    for env in noisy:
        env.reset(seed=7)
        paths.append([env.step(np.array([0.3, -0.2]))[0].tolist() for _ in range(5)])
    assert paths[0] == paths[1]


@pytest.mark.parametrize(
    "kwargs",
    [{"size": 0}, {"noise": -1.0}, {"horizon": 0}, {"start": (9.0, 1.0)}, {"step": math.nan}],
)
def test_point_env_rejects_bad_arguments(kwargs):
    args = {"size": 4, "start": (1.0, 1.0), "horizon": 3, **kwargs}
    with pytest.raises(ConfigError):
        PointEnv(**args)


def test_case_study_rho_bounds_are_the_exact_range_over_the_square():
    rng = np.random.default_rng(0)
    for env_id in POINT:
        case = CASE_STUDIES[env_id]
        reward = compile_reward(case.spec, "2A", 0, normalize="none")
        windows = rng.uniform(0, case.size, size=(20000, reward.tau, 2))
        centres = {"reach": [4.5, 4.5], "patrol": [[2.5, 2.5], [1.5, 3.5], [2.5, 2.5]]}
        best = np.broadcast_to(np.array(centres[case.task], dtype=float), (reward.tau, 2))
        worst = np.broadcast_to([0.0, 0.0], (reward.tau, 2))
        rho = reward.rho_delayed_batch(np.concatenate([windows, [best, worst]]))
        lo, hi = case.rho_bounds
        assert np.all((lo <= rho) & (rho <= hi)) and rho[-2] == hi and rho[-1] == lo


# ---------------------------------------------------------------- checkers


@pytest.mark.parametrize("env_id", list(ENV_IDS))
@pytest.mark.parametrize("observe", OBSERVE)
@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_check_env_passes(env_id, observe, problem):
    env = wrap(env_id, problem=problem, observe=observe)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=f".*{WRAPPED_WARNING}")
        check_env(env, skip_render_check=True)
    assert isinstance(env.observation_space, spaces.Box)
    assert env.observation_space.dtype == np.float32
    assert env.objective == ("exact" if observe == "product" else "step")


@pytest.mark.parametrize("problem", ["rho", "rho-dense"])
@pytest.mark.parametrize("observe", OBSERVE)
def test_check_env_passes_for_the_baselines(problem, observe):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=f".*{WRAPPED_WARNING}")
        check_env(wrap("stlc/PointPatrol-v0", problem=problem, observe=observe))


# ---------------------------------------------------------------- rewards and verdicts


@pytest.mark.parametrize("env_id", ["stlc/PointReach-v0", "stlc/GridPatrol-v0"])
@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_step_rewards_are_the_compiled_reward_of_the_window(env_id, problem):
    case = CASE_STUDIES[env_id]
    env = wrap(env_id, problem=problem)
    reward = compile_reward(case.spec, problem, case.delta, "auto", rho_bounds=case.rho_bounds)
    assert env.beta == reward.beta
    rng = np.random.default_rng(1)
    for episode in range(5):
        samples, rewards, info = rollout(env, episode, rng)
        x = columns(samples, reward.signals)
        padded = np.concatenate([np.repeat(x[:1], reward.tau - 1, axis=0), x])
        expected = [reward.reward(padded[k : k + reward.tau]) for k in range(1, len(x))]
        assert rewards == expected
        assert len(rewards) == CASE_STUDIES[env_id].horizon == env.horizon
        trace = dict(zip(reward.signals, x.T, strict=True))
        assert info["stl"] == {
            "satisfied": stlc.satisfied(case.spec_formula, trace),
            "robustness": stlc.robustness(case.spec_formula, trace),
            "theta": stlc.temporal_robustness(case.spec_formula, trace),
            "delayed_robustness": stlc.delayed_robustness(case.spec_formula, trace, case.delta),
        }


def test_rho_pays_the_trajectory_robustness_at_the_end_and_rho_dense_every_window():
    case = CASE_STUDIES["stlc/PointPatrol-v0"]
    f = case.spec_formula
    rng = np.random.default_rng(2)
    sparse = wrap("stlc/PointPatrol-v0", problem="rho")
    dense = wrap("stlc/PointPatrol-v0", problem="rho-dense")
    samples, rewards, info = rollout(sparse, 0, rng)
    trace = dict(zip(f.signals, columns(samples, f.signals).T, strict=True))
    assert rewards[:-1] == [0.0] * (len(rewards) - 1)
    assert rewards[-1] == info["stl"]["robustness"] == stlc.robustness(f, trace)
    samples, rewards, _ = rollout(dense, 0, rng)
    x = columns(samples, f.signals)
    h = f.require_fragment().hrz_inner
    padded = np.concatenate([np.repeat(x[:1], h - 1, axis=0), x])
    inner = [{s: padded[k : k + h, j] for j, s in enumerate(f.signals)} for k in range(1, len(x))]
    assert rewards == pytest.approx(
        [robustness(f.require_fragment().inner_expanded, w) for w in inner], abs=0
    )


@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize("env_id", ["stlc/PointReach-v0", "stlc/GridPatrol-v0"])
def test_exact_objective_telescopes_to_the_terminal_value(problem, env_id):
    env = wrap(env_id, problem=problem, observe="product")
    delta = CASE_STUDIES[env_id].delta
    rng = np.random.default_rng(3)
    offsets = []
    for episode in range(6):
        _, rewards, info = rollout(env, episode, rng)
        stl = info["stl"]
        value = stl["delayed_robustness"] if problem == "2A" else float(stl["theta"] >= delta)
        offsets.append(sum(rewards) - value)  # = -P(s_0), the same in every episode
    assert np.allclose(offsets, offsets[0], atol=1e-9)


def test_observations_hold_the_padded_window_one_hot_nodes_and_the_time():
    env = wrap("stlc/GridReach-v0", problem="1A", observe="tau+time")
    n = env.env.observation_space.n
    obs, _ = env.reset(seed=0)
    start = CASE_STUDIES["stlc/GridReach-v0"].start
    node = env.unwrapped.world.nodes.index(start)
    assert obs[:n].tolist() == np.eye(n)[node].tolist()  # Discrete: one-hot
    assert obs[n:-1].tolist() == [1.5, 1.5] * env.tau  # padded with s0
    assert obs[-1] == 1.0
    obs, *_ = env.step(np.int64(0))
    assert obs[-1] == pytest.approx(1 - 1 / env.horizon)
    product = wrap("stlc/PointPatrol-v0", observe="product")
    obs, _ = product.reset(seed=0)
    # position, the last hrz(phi) - 1 = 2 samples, M_0..M_1 clipped to [-1, 1], time left
    assert obs.shape == (2 + 2 * 2 + 2 + 1,) and np.all(np.isfinite(obs))


# ---------------------------------------------------------------- labels


def test_labels_as_index_mapping_and_callable():
    case = CASE_STUDIES["stlc/PointReach-v0"]
    rng = np.random.default_rng(4)
    by_info = wrap("stlc/PointReach-v0", problem="2A")
    by_call = wrap(
        "stlc/PointReach-v0", problem="2A", labels=lambda obs, info: dict(info["labels"])
    )
    by_list = wrap("stlc/PointReach-v0", problem="2A", labels=lambda obs, info: [obs[0], obs[1]])
    by_index = wrap("stlc/PointReach-v0", problem="2A", labels={"y": 1, "x": 0})
    assert rollout(by_info, 0, rng)[1] == rollout(by_call, 0, np.random.default_rng(4))[1]
    r_list = rollout(by_list, 0, np.random.default_rng(5))[1]
    r_index = rollout(by_index, 0, np.random.default_rng(5))[1]
    assert r_list == r_index  # both read the float32 observation
    lo, hi = by_index.observation_space.low, by_index.observation_space.high
    # the tau-window's 4 samples of (x, y), then the time left (the default "tau+time")
    assert lo[2:].tolist() == [0.0] * 9 and hi[2:].tolist() == [6.0] * 8 + [1.0]
    assert case.size == 6


class Line(gym.Env):
    """A 1-D env of our own, with no labels in info, that ends early after 3 steps."""

    def __init__(self):
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.x = 0.0
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = 0.0, 0
        return np.array([self.x], dtype=np.float32), {}

    def step(self, action):
        self.x = float(np.clip(self.x + float(action[0]), -10, 10))
        self.t += 1
        return np.array([self.x], dtype=np.float32), 0.0, self.t >= 3, False, {}


def test_any_env_with_index_labels_and_early_termination_holds_the_trace():
    env = TemporalRobustReward(Line(), "F[0,5) (x > 2)", labels={"x": 0}, problem="rho")
    assert env.horizon == 4
    env.reset(seed=0)
    rewards, done, info = [], False, {}
    while not done:
        _, r, terminated, truncated, info = env.step(np.array([1.0], dtype=np.float32))
        rewards.append(r)
        done = terminated or truncated
    assert terminated and len(rewards) == 3
    held = {"x": np.array([0.0, 1.0, 2.0, 3.0, 3.0])}  # held to hrz(Phi) = 5 samples
    assert info["stl"]["robustness"] == rewards[-1] == stlc.robustness("F[0,5) (x > 2)", held)
    with pytest.raises(StlcError, match="episode has ended"):
        env.step(np.array([1.0], dtype=np.float32))
    exact = TemporalRobustReward(
        Line(), "F[0,5) (x > 2)", labels={"x": 0}, problem="2A", observe="product"
    )
    exact.reset(seed=0)
    total = sum(exact.step(np.array([1.0], dtype=np.float32))[1] for _ in range(3))
    assert math.isfinite(total)


# ---------------------------------------------------------------- vector envs


def make_patrol_2a() -> gym.Env:
    return wrap("stlc/PointPatrol-v0", problem="2A", observe="tau+time")


@pytest.mark.parametrize("vector", [gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv])
def test_vector_envs_step_and_report_verdicts(vector):
    envs = vector([make_patrol_2a] * 2)
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs.shape == (2, *make_patrol_2a().observation_space.shape)
        for _ in range(13):
            obs, _, terminated, truncated, infos = envs.step(envs.action_space.sample())
        assert terminated.all() and not truncated.any()
        assert infos["_stl"].all() and infos["stl"]["robustness"].shape == (2,)
    finally:
        envs.close()


def test_the_same_seed_gives_the_same_episode():
    runs = [
        rollout(wrap("stlc/PointPatrol-v0", problem="2A"), 11, np.random.default_rng(0))
        for _ in range(2)
    ]
    assert runs[0][1] == runs[1][1] and runs[0][0] == runs[1][0]


def test_spec_as_text_path_string_and_formula():
    case = CASE_STUDIES["stlc/PointReach-v0"]
    for spec in (case.spec, str(case.spec), case.spec.read_text(), case.spec_formula):
        env = TemporalRobustReward(gym.make("stlc/PointReach-v0"), spec, delta=2)
        assert env.tau == 4 and env.horizon == 12


def test_end_truncated_reports_a_time_limit():
    env = wrap("stlc/PointReach-v0", end="truncated", horizon=3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"observe": "window"},
            "observe must be one of tau, tau\\+time, product, flag, got 'window'",
        ),
        ({"problem": "3B"}, "problem must be one of 1A, 2A, rho, rho-dense, got '3B'"),
        ({"objective": "exact"}, "objective='exact' .* needs observe='product'"),
        ({"horizon": 20, "observe": "product"}, "horizon must be <= hrz\\(Phi\\) - 1 = 12"),
        ({"horizon": 0}, "horizon must be an integer >= 1"),
        ({"delta": -1}, "delta must be an integer >= 0"),
        ({"labels": {"x": 0, "y": 2}}, "labels\\['y'\\] must be an index .* 2 entries"),
        ({"labels": {"x": 0}}, "no observation index for signal 'y'"),
        ({"labels": {"x": 0, "y": 1, "z": 1}}, "labels maps signal 'z'"),
        ({"labels": 3}, "labels must be None, a callable"),
        ({"end": "stop"}, "end must be one of terminated, truncated"),
        ({"shaping_gamma": 2.0}, "shaping_gamma must be in \\[0, 1\\]"),
    ],
)
def test_bad_arguments_are_refused_at_construction(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        wrap("stlc/PointReach-v0", **kwargs)


def test_missing_signals_and_unbounded_rewards_are_refused():
    with pytest.raises(ConfigError, match="reads signal 'z', but the env labels only x, y"):
        TemporalRobustReward(gym.make("stlc/PointReach-v0"), "F[0,3) (z > 1)")
    with pytest.raises(ConfigError, match="needs a Box observation"):
        TemporalRobustReward(gym.make("stlc/GridReach-v0"), "F[0,3) (x > 1)", labels={"x": 0})
    with pytest.raises(StlcError, match="needs finite bounds of rho") as err:
        TemporalRobustReward(gym.make("stlc/PointReach-v0"), "F[0,3) (x > 1)", problem="2A")
    assert "rho_bounds=(low, high)" in err.value.hint
    with pytest.raises(StlcError, match="observe='product' needs finite bounds"):
        TemporalRobustReward(
            gym.make("stlc/PointReach-v0"), "F[0,3) (x > 1)", observe="product", problem="2A"
        )
    with pytest.raises(FragmentError):
        TemporalRobustReward(gym.make("stlc/PointReach-v0"), "F[1,3) (x > 1)")
    ok = TemporalRobustReward(
        gym.make("stlc/PointReach-v0"), "F[0,3) (x > 1)", problem="2A", rho_bounds=(-6, 5)
    )
    # beta='auto': ln 100 / (5 - 0), rounded down to 3 digits, binds ((15.94 - ln 2) / 11 = 1.38
    # would not): the boundary window min_d rho = 0 pays exp(-0.921 * 5) >= 1/100
    assert ok.beta == 0.921
    assert ok.reward_fn is not None and ok.reward_fn.reward_range() == (math.exp(-0.921 * 11), 1.0)


def test_run_time_label_errors_name_the_signal_and_the_step():
    env = TemporalRobustReward(
        gym.make("stlc/PointReach-v0"), "F[0,3) (x > 1)", labels=lambda obs, info: {"y": 1.0}
    )
    with pytest.raises(TraceError, match="step 0: the labels have no value for signal 'x'"):
        env.reset(seed=0)
    values = iter([0.0, math.nan])
    env = TemporalRobustReward(
        gym.make("stlc/PointReach-v0"), "F[0,3) (x > 1)", labels=lambda obs, info: [next(values)]
    )
    env.reset(seed=0)
    with pytest.raises(TraceError, match="step 1: signal 'x' has the value nan"):
        env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(StlcError, match="call reset"):
        wrap("stlc/PointReach-v0").step(np.zeros(2, dtype=np.float32))
