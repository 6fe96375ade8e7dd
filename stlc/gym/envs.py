"""The registered environments: the paper's two case studies, on the grid and as a point robot.

    stlc/GridReach-v0    grid_world(6, (1, 1)), the authors' slip, specs/reach.stl, delta = 2
    stlc/GridPatrol-v0   grid_world(4, (2, 2)), the authors' slip, specs/patrol.stl, delta = 1
    stlc/PointReach-v0   PointEnv in [0, 6]^2 from (1.5, 1.5), the same spec and delta
    stlc/PointPatrol-v0  PointEnv in [0, 4]^2 from (2.5, 2.5), the same spec and delta

and two tasks where delays matter (the best satisfying policy is not delay-robust):

    stlc/GridCharge-v0       grid_world(5, (0, 0)), specs/charge.stl, delta = 2
    stlc/GridTightPatrol-v0  grid_world(4, (3, 1)), specs/tight-patrol.stl, delta = 1
    stlc/PointCharge-v0, stlc/PointTightPatrol-v0   their point-robot versions

Each episode has T = hrz(Phi) - 1 actions (12 for reach, 13 for patrol, 7 for charge, 12 for
the tight patrol), the length of the
trace the formula reads. The grids are `stlc.gym.world_env.WorldEnv` (observation: the node
index, a `Discrete`); every env puts its signals x and y in `info["labels"]`.
`CLASSIC_CONTROL` gives the STL tasks of CartPole-v1 and MountainCarContinuous-v0 (spec file,
label indices, delta). `CASE_STUDIES[env_id]` gives the spec path, delta and the exact range
of rho(phi) over the square that go with an env id; pass the range as `rho_bounds=` to
`TemporalRobustReward`: the spec's declared signal ranges give looser bounds (interval
arithmetic), and a loose upper bound scales every F reward of Problem 2A down by
exp(-beta * slack).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym

from stlc.bundled import specs_dir
from stlc.errors import ConfigError, require
from stlc.gym.point import PointEnv
from stlc.gym.world_env import WorldEnv
from stlc.spec import SpecFormula, load_spec
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import SlipModel

#: Point-robot defaults: a full-speed step moves one cell per axis, like the grid's compass
#: moves; the noise is the standard deviation of the actuation error, in cells per step.
POINT_STEP = 1.0
POINT_NOISE = 0.1


@dataclass(frozen=True)
class CaseStudy:
    """One of the paper's case studies: the square, the start cell, the spec and delta."""

    task: str
    size: int
    start: tuple[int, int]  # cell (column, row); the robot starts at its centre
    spec_file: str
    delta: int
    horizon: int  # T = hrz(Phi) - 1 actions
    rho_bounds: tuple[float, float]  # the exact range of rho(phi) over the square

    @property
    def spec(self) -> Path:
        """The bundled spec file (specs/ in a checkout, or inside the wheel)."""
        return specs_dir() / self.spec_file

    @property
    def spec_formula(self) -> SpecFormula:
        """The checked formula of the spec file."""
        return load_spec(self.spec).select()


TASKS = {
    # rho(G[0,2) Goal) is at most 1.5 (Goal's half-width) and at least -3 (at a corner);
    # rho(F[0,3) A & F[0,3) B) is at most 0.5 (both centres visited) and at least -3 (y = 0).
    "reach": CaseStudy("reach", 6, (1, 1), "reach.stl", 2, 12, (-3.0, 1.5)),
    "patrol": CaseStudy("patrol", 4, (2, 2), "patrol.stl", 1, 13, (-3.0, 0.5)),
    # Tasks where delays matter (docs/deep-rl.md): the best satisfying policy is not robust.
    # rho(G[0,2) Charger) is at most 0.5 (the charger's centre) and at least -4 (at (0, 0));
    # the tight patrol's phi has the patrol's range.
    "charge": CaseStudy("charge", 5, (0, 0), "charge.stl", 2, 7, (-4.0, 0.5)),
    "tight-patrol": CaseStudy("tight-patrol", 4, (3, 1), "tight-patrol.stl", 1, 12, (-3.0, 0.5)),
}

ENV_IDS = {
    "stlc/GridReach-v0": ("grid", "reach"),
    "stlc/GridPatrol-v0": ("grid", "patrol"),
    "stlc/PointReach-v0": ("point", "reach"),
    "stlc/PointPatrol-v0": ("point", "patrol"),
    "stlc/GridCharge-v0": ("grid", "charge"),
    "stlc/GridTightPatrol-v0": ("grid", "tight-patrol"),
    "stlc/PointCharge-v0": ("point", "charge"),
    "stlc/PointTightPatrol-v0": ("point", "tight-patrol"),
}

CASE_STUDIES = {env_id: TASKS[task] for env_id, (_, task) in ENV_IDS.items()}


@dataclass(frozen=True)
class ClassicTask:
    """An STL task for one of Gymnasium's classic-control envs: the spec, which observation
    entry each signal is (the wrapper's `labels=`) and delta."""

    spec_file: str
    labels: tuple[tuple[str, int], ...]
    delta: int

    @property
    def spec(self) -> Path:
        return specs_dir() / self.spec_file

    @property
    def label_index(self) -> dict[str, int]:
        return dict(self.labels)


#: TemporalRobustReward(gym.make(env_id), task.spec, labels=task.label_index, delta=task.delta)
CLASSIC_CONTROL = {
    "CartPole-v1": ClassicTask("cartpole.stl", (("x", 0), ("theta", 2)), 2),
    "MountainCarContinuous-v0": ClassicTask("mountaincar.stl", (("position", 0),), 2),
}


def _task(task: str) -> CaseStudy:
    if task not in TASKS:
        raise ConfigError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    return TASKS[task]


def grid_env(task: str, slip: SlipModel | None = None, horizon: int | None = None) -> WorldEnv:
    """The grid of `task` (a key of TASKS) with the authors' slip by default."""
    case = _task(task)
    if slip is not None:
        require(
            slip,
            SlipModel,
            "slip",
            expected="None (the authors' slip) or a SlipModel",
            show=True,
            hint="build one with stlc.worlds.slip.paper_slip(p), uniform_slip(p) or no_slip()",
        )
    world = grid_world(case.size, case.start, slip)
    return WorldEnv(world, case.horizon if horizon is None else horizon)


def point_env(
    task: str, step: float = POINT_STEP, noise: float = POINT_NOISE, horizon: int | None = None
) -> PointEnv:
    """The point robot in the square of `task`, starting at the centre of the start cell."""
    case = _task(task)
    start = (case.start[0] + 0.5, case.start[1] + 0.5)
    return PointEnv(
        case.size, start, case.horizon if horizon is None else horizon, step=step, noise=noise
    )


def register_envs() -> None:
    """Register the env ids of ENV_IDS with Gymnasium (idempotent)."""
    for env_id, (kind, task) in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=f"stlc.gym.envs:{kind}_env",
            kwargs={"task": task},
        )
