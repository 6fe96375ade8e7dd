"""observe="flag": the authors' flag state beside the env's observation, updated by the
follow-up's rules from each sample, and refused where phi is not a conjunction of F/G of
state formulas."""

import copy

import gymnasium as gym
import numpy as np
import pytest

import stlc.gym  # noqa: F401 - registers the envs
from stlc.errors import FragmentError
from stlc.gym import CASE_STUDIES, CLASSIC_CONTROL, TemporalRobustReward

PATROL = CASE_STUDIES["stlc/PointPatrol-v0"]


def patrol(**kwargs) -> TemporalRobustReward:
    env = gym.make("stlc/PointPatrol-v0", noise=0.0)
    return TemporalRobustReward(
        env, PATROL.spec, delta=1, rho_bounds=PATROL.rho_bounds, observe="flag", **kwargs
    )


def test_the_flags_follow_the_follow_ups_rules_sample_by_sample():
    # patrol: G[0,12) (F[0,3) A & F[0,3) B), A at (1.5, 3.5), the start (2.5, 2.5) in B
    env = patrol()
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (6,)  # x, y, f_A, f_B, g, time left
    np.testing.assert_allclose(obs[2:], [0, 0, 0, 1])  # flags 0 and g = -1, s0 unread
    moves = [(-1, 1), (1, -1), (-1, 1), (0, 0), (0, 0), (0, 0)]
    # (f_A, f_B, g) after each sample: F flags drop by one a step off their predicate
    expected = [(3, 0, -1), (2, 3, 0), (3, 2, 1), (3, 1, 1), (3, 0, -1), (3, 0, -1)]
    for k, (move, (fa, fb, g)) in enumerate(zip(moves, expected, strict=True), start=1):
        obs, *_ = env.step(np.array(move, dtype=np.float32))
        np.testing.assert_allclose(obs[2:5], [fa / 3, fb / 3, (g + 1) / 2], atol=1e-7)
        assert obs[5] == pytest.approx(1 - k / 13)
    twin = copy.deepcopy(env)
    assert np.array_equal(twin.step(np.zeros(2, np.float32))[0], env.step(np.zeros(2))[0])
    again, _ = env.reset(seed=1)
    np.testing.assert_allclose(again[2:], [0, 0, 0, 1])


def test_the_rewards_do_not_depend_on_the_observation():
    rewards = []
    for observe in ("tau", "flag"):
        env = TemporalRobustReward(
            gym.make("stlc/PointPatrol-v0"),
            PATROL.spec,
            problem="2A",
            observe=observe,
            rho_bounds=PATROL.rho_bounds,
        )
        env.reset(seed=3)
        rng = np.random.default_rng(3)
        rewards.append([env.step(rng.uniform(-1, 1, 2))[1] for _ in range(13)])
    assert rewards[0] == rewards[1]


def test_a_phi_that_is_not_a_conjunction_of_f_and_g_of_state_formulas_is_refused():
    cartpole = CLASSIC_CONTROL["CartPole-v1"]  # phi = Upright & F[0,20) Centre
    with pytest.raises(FragmentError, match="the flag state needs phi = a conjunction"):
        TemporalRobustReward(
            gym.make("CartPole-v1"), cartpole.spec, labels=cartpole.label_index, observe="flag"
        )
