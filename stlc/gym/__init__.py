"""Gymnasium faces of stlc: temporally-robust rewards for any env, and the paper's case studies.

`import stlc.gym` registers `stlc/GridReach-v0`, `stlc/GridPatrol-v0` (the paper's grids with
the authors' slip) and `stlc/PointReach-v0`, `stlc/PointPatrol-v0` (a continuous point robot in
the same squares), and two tasks where delays matter, `stlc/GridCharge-v0`,
`stlc/GridTightPatrol-v0` and their point versions (`stlc.gym.envs`); every one publishes its
signals in `info["labels"]`. `ActionDelay(env, d)` makes every action arrive d steps late.
`TemporalRobustReward(env, spec, ...)` turns any env into one that pays Problem 1A/2A (or plain
robustness) rewards and observes the tau-window or the exact product state:

    import gymnasium as gym
    import stlc.gym

    env = stlc.gym.TemporalRobustReward(
        gym.make("stlc/PointReach-v0"), "specs/reach.stl", problem="2A", delta=2
    )
"""

from stlc.gym.delay import ActionDelay
from stlc.gym.envs import (
    CASE_STUDIES,
    CLASSIC_CONTROL,
    ENV_IDS,
    CaseStudy,
    ClassicTask,
    grid_env,
    point_env,
    register_envs,
)
from stlc.gym.point import PointEnv
from stlc.gym.wrapper import OBJECTIVES, PROBLEMS, SHAPINGS, TemporalRobustReward

register_envs()

__all__ = [
    "CASE_STUDIES",
    "CLASSIC_CONTROL",
    "ENV_IDS",
    "OBJECTIVES",
    "PROBLEMS",
    "SHAPINGS",
    "ActionDelay",
    "CaseStudy",
    "ClassicTask",
    "PointEnv",
    "TemporalRobustReward",
    "grid_env",
    "point_env",
    "register_envs",
]
