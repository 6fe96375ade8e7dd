"""Tasks where delays matter (their exact DP gap), and ActionDelay, which makes delays real."""

import copy
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from stlc.compiler.reward import compile_reward
from stlc.errors import ConfigError
from stlc.gym import CASE_STUDIES, CLASSIC_CONTROL, ActionDelay, TemporalRobustReward, grid_env
from stlc.learn.optimum import optimum
from stlc.semantics.api import satisfied, temporal_robustness
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import no_slip

DELAY_TASKS = {  # env id: (max Pr[sat], max Pr[theta- >= delta]) under the authors' slip
    "stlc/GridCharge-v0": (0.943, 0.449),
    "stlc/GridTightPatrol-v0": (0.865, 0.630),
}


@pytest.mark.parametrize("env_id", list(DELAY_TASKS))
def test_on_the_delay_tasks_the_best_satisfying_policy_is_not_delay_robust(env_id):
    case = CASE_STUDIES[env_id]
    world = grid_world(case.size, case.start)
    assert grid_env(case.task).world.labels.tolist() == world.labels.tolist()
    best = optimum(world, case.spec_formula, case.delta)
    assert best.pr_sat - best.pr_robust >= 0.15
    assert (best.pr_sat, best.pr_robust) == pytest.approx(DELAY_TASKS[env_id], abs=5e-4)


def test_the_delay_tasks_point_versions_share_spec_delta_and_exact_rho_range():
    rng = np.random.default_rng(0)
    centres = {"charge": [4.5, 4.5], "tight-patrol": [[2.5, 2.5], [1.5, 3.5]] * 2}
    for task in ("charge", "tight-patrol"):
        name = "Charge" if task == "charge" else "TightPatrol"
        grid, point = CASE_STUDIES[f"stlc/Grid{name}-v0"], CASE_STUDIES[f"stlc/Point{name}-v0"]
        assert grid == point
        env = gym.make(f"stlc/Point{name}-v0")
        _, info = env.reset(seed=0)
        assert [info["labels"]["x"], info["labels"]["y"]] == [
            grid.start[0] + 0.5,
            grid.start[1] + 0.5,
        ]
        reward = compile_reward(point.spec, "2A", 0, normalize="none")
        windows = rng.uniform(0, point.size, size=(20000, reward.tau, 2))
        best = np.broadcast_to(np.array(centres[task], dtype=float), (reward.tau, 2))
        worst = np.zeros((reward.tau, 2))
        rho = reward.rho_delayed_batch(np.concatenate([windows, [best, worst]]))
        lo, hi = point.rho_bounds
        assert np.all((lo <= rho) & (rho <= hi)) and rho[-2] == hi and rho[-1] == lo
        assert TemporalRobustReward(env, point.spec, delta=point.delta).horizon == point.horizon


# ---------------------------------------------------------------- ActionDelay


def labels_of(env: gym.Env, actions: list, seed: int = 0) -> list[tuple[float, float]]:
    _, info = env.reset(seed=seed)
    out = [(info["labels"]["x"], info["labels"]["y"])]
    for a in actions:
        *_, info = env.step(a)
        out.append((info["labels"]["x"], info["labels"]["y"]))
    return out


@pytest.mark.parametrize("d", [0, 1, 3])
def test_without_slip_a_delay_of_d_gives_the_trace_delayed_by_d(d):
    env = grid_env("charge", slip=no_slip())
    actions = [1, 1, 1, 0, 2, 8, 1]  # NE, NE, NE, N, E, stay, NE
    plain = labels_of(env, actions)
    delayed = labels_of(ActionDelay(grid_env("charge", slip=no_slip()), d), actions)
    assert delayed == ([plain[0]] * d + plain)[: len(plain)]  # s_{t-d}, s_0 before the start


def test_temporal_robustness_is_what_a_delayed_execution_keeps():
    """theta-(Phi) >= d of the undelayed trace <=> the delayed execution still satisfies Phi
    (deterministic world, open-loop actions): what the benchmark's delay columns measure."""
    case = CASE_STUDIES["stlc/GridCharge-v0"]
    f = case.spec_formula
    rng = np.random.default_rng(4)
    for _ in range(30):
        actions = rng.choice([0, 1, 2, 8], size=case.horizon, p=[0.15, 0.6, 0.15, 0.1]).tolist()
        plain = np.array(labels_of(grid_env("charge", slip=no_slip()), actions))
        theta = temporal_robustness(f, {"x": plain[:, 0], "y": plain[:, 1]})
        for d in range(case.delta + 1):
            env = TemporalRobustReward(
                ActionDelay(grid_env("charge", slip=no_slip()), d), case.spec, problem="rho"
            )
            env.reset(seed=0)
            for a in actions:
                *_, info = env.step(a)
            assert info["stl"]["satisfied"] == (
                theta >= d if d > 0 else satisfied(f, {"x": plain[:, 0], "y": plain[:, 1]})
            )


def test_point_delays_wait_with_zero_velocity_and_copies_keep_the_queue():
    env = ActionDelay(gym.make("stlc/PointCharge-v0"), 2)
    assert env.noop.tolist() == [0.0, 0.0]
    env.reset(seed=1)
    one = np.ones(2, dtype=np.float32)
    executed = [env.step(one * k / 4)[4]["executed_action"].tolist() for k in range(3)]
    assert executed == [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    twin = copy.deepcopy(env)
    a, b = env.step(one), twin.step(one)
    assert a[0].tolist() == b[0].tolist() and a[4]["executed_action"].tolist() == [0.25, 0.25]


def test_action_delay_refuses_bad_delays_and_unknown_noops():
    with pytest.raises(ConfigError, match="the delay d must be an integer >= 0, got -1"):
        ActionDelay(gym.make("stlc/PointCharge-v0"), -1)
    with pytest.raises(ConfigError, match="is not in the action space"):
        ActionDelay(gym.make("stlc/PointCharge-v0"), 1, noop=np.array([5.0, 0.0], dtype=np.float32))

    class NoStay(gym.Env):
        observation_space = spaces.Discrete(2)
        action_space = spaces.Discrete(2)

    with pytest.raises(ConfigError, match="pass noop=ACTION"):
        ActionDelay(NoStay(), 1)
    assert ActionDelay(NoStay(), 1, noop=0).noop == 0


# ---------------------------------------------------------------- classic control


@pytest.mark.parametrize("env_id", list(CLASSIC_CONTROL))
@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_classic_control_tasks_pay_exactly_the_specs_compiled_reward(env_id, problem):
    task = CLASSIC_CONTROL[env_id]
    env = TemporalRobustReward(
        gym.make(env_id), task.spec, labels=task.label_index, problem=problem, delta=task.delta
    )
    assert env.reward_fn == compile_reward(task.spec, problem, task.delta, "auto")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    env.reset(seed=0)
    env.action_space.seed(0)
    done, steps = False, 0
    while not done:
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        done, steps = terminated or truncated, steps + 1
    assert "stl" in info and steps <= env.horizon
