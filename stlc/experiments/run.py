"""One run of an experiment: train with a seed, evaluate the greedy policy, value it exactly."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from stlc._arrays import Array
from stlc.errors import ConfigError, StlcWarning
from stlc.experiments.config import ExperimentConfig, build_world, default_protocol, load_formula
from stlc.experiments.flag_run import FlagExperiment, prepare_flag
from stlc.experiments.visited import warn_constant_reward
from stlc.fileio import write_atomic
from stlc.learn.config import MAX_AUTO_EPISODES, QLearningConfig
from stlc.learn.evaluate import Evaluation, evaluate, exact_value
from stlc.learn.optimum import reachable_states
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import QTable, TrainResult, check_curve, row_bytes, train
from stlc.mdp.tables import LearningMDP, build_mdp
from stlc.spec import SpecFormula
from stlc.worlds.world import World


@dataclass(frozen=True)
class Experiment:
    """What a run needs, built once from a config: the world, the formula, the protocol, the MDP."""

    config: ExperimentConfig
    state: str
    """The state option: tau, tau+time or product."""
    protocol: str
    """The protocol's name (stlc.learn.protocols), as the reports show it."""
    learning: QLearningConfig
    world: World
    formula: SpecFormula
    mdp: LearningMDP
    reachable: int | None = None
    """The product state: the states the optimum's forward pass reaches, when prepare counted
    them (to scale the episodes); None when it did not need to."""


def choose_learning(
    config: ExperimentConfig, state: str, protocol: str | None, episodes: int | None
) -> tuple[str, QLearningConfig]:
    """The config's own protocol and overrides for its own state option; otherwise the named
    protocol, or the default of the state option (authors for tau, long for the others)."""
    if protocol is None and state == config.state:
        name, learning = config.protocol, config.learning
    else:
        name = protocol or default_protocol(state)
        own = name == config.protocol and state == config.state
        learning = config.learning if own else PROTOCOLS[name]
    if episodes is not None:
        learning = replace(learning, episodes=episodes, episodes_per_state=0.0)
    return name, learning


def prepare_any(
    config: ExperimentConfig,
    state: str | None = None,
    protocol: str | None = None,
    episodes: int | None = None,
) -> Experiment | FlagExperiment:
    """The experiment of a config for any state option: the follow-up's flag state
    (stlc.experiments.flag_run) or one of stlc's learning MDPs (`prepare`)."""
    if (state or config.state) == "flag":
        return prepare_flag(config, protocol, episodes)
    return prepare(config, state, protocol, episodes)


def prepare(
    config: ExperimentConfig,
    state: str | None = None,
    protocol: str | None = None,
    episodes: int | None = None,
    learning: QLearningConfig | None = None,
) -> Experiment:
    """Build the world, load the formula and build the learner's MDP; `learning` replaces the
    protocol's configuration (as when a checkpoint is evaluated with the config it was
    trained with). The flag state is `prepare_any`'s."""
    state = state or config.state
    if state == "flag":
        raise ConfigError(
            f"{config.path}: state 'flag' has no learning MDP", hint="prepare it with prepare_any"
        )
    if protocol is not None and protocol not in PROTOCOLS:
        raise ConfigError(
            f"{config.path}: protocol {protocol!r} is a protocol of state 'flag'; state "
            f"{state!r} takes one of {', '.join(PROTOCOLS)}"
        )
    name, chosen = choose_learning(config, state, protocol, episodes)
    if chosen.counterfactual and state != "product":
        raise ConfigError(
            f"{config.path}: protocol {name!r} replays each step for the product state's other "
            f"machine states (counterfactual updates); state {state!r} has none",
            hint="use --state product",
        )
    world, f = build_world(config), load_formula(config)
    rewards = (learning or chosen).rewards
    mdp = build_mdp(world, f, config.problem, config.delta, state, config.beta, rewards)
    reachable = None
    if learning is None:
        learning, reachable = scaled(chosen, mdp)
    mdp.steps(learning)  # refuse an episode length the state option cannot run, before training
    return Experiment(config, state, name, learning, world, f, mdp, reachable)


def scaled(learning: QLearningConfig, mdp: LearningMDP) -> tuple[QLearningConfig, int | None]:
    """`learning` with its episodes raised to `episodes_per_state` per reachable product state
    (stlc.learn.config), and that count; for other states `learning` itself and None."""
    if learning.episodes_per_state <= 0 or mdp.state != "product":
        return learning, None
    reachable = reachable_states(mdp)
    need = math.ceil(learning.episodes_per_state * reachable)
    episodes = max(learning.episodes, min(need, MAX_AUTO_EPISODES))
    if episodes < need:
        warnings.warn(
            f"'{mdp.formula.name}': {learning.episodes_per_state:g} episodes per reachable "
            f"product state would be {need}; the automatic count is capped at {episodes} "
            f"(pass --episodes or `episodes =` to run more)",
            StlcWarning,
            stacklevel=2,
        )
    return replace(learning, episodes=episodes), reachable


@dataclass(frozen=True)
class TrainPlan:
    """What `stlc train` will build and run, known before it starts (`--dry-run`)."""

    label: str
    state: str
    protocol: str
    episodes: int
    steps: int
    phi_windows: int
    """Reachable windows of hrz(phi) nodes, with phi's value on each (the reward tables)."""
    histories: int | None
    """The product state: the reachable windows of hrz(phi) - 1 nodes it carries."""
    classes: int | None
    """The product state: the classes those histories merge into (the minimal window machine)."""
    reachable_states: int | None
    """The product state: the states the exact optimum's forward pass reaches undecided (the
    learner sees these and the decided ones it passes through)."""
    max_table_states: int
    """At most one new state per step: episodes x steps + 1."""
    capped_from: int | None
    """The automatic episode count before its cap (MAX_AUTO_EPISODES), where it was capped."""
    bytes_per_state: int
    curve_bytes: int
    layered: bool = False
    """The product state over phi's machine layered by sample (Problem 2 past the time-free
    machine's budget): `histories` counts its (sample, state, node) triples."""


def train_plan(experiment: Experiment) -> TrainPlan:
    """The sizes of an experiment's training run; refused as training would refuse it."""
    mdp, learning = experiment.mdp, experiment.learning
    check_curve(learning.episodes)
    steps = mdp.steps(learning)
    product = mdp.quotient is not None
    return TrainPlan(
        label=experiment.config.label,
        state=experiment.state,
        protocol=experiment.protocol,
        episodes=learning.episodes,
        steps=steps,
        phi_windows=mdp.quotient.n_windows if mdp.quotient is not None else mdp.windows.count,
        histories=mdp.quotient.n_windows if mdp.quotient is not None else None,
        classes=mdp.quotient.n_classes if mdp.quotient is not None else None,
        reachable_states=(
            experiment.reachable
            if experiment.reachable is not None or not product
            else reachable_states(mdp)
        ),
        max_table_states=learning.episodes * steps + 1,
        capped_from=_capped_from(experiment),
        bytes_per_state=row_bytes(mdp.world.n_actions, learning.counterfactual),
        curve_bytes=9 * learning.episodes,
        layered=mdp.quotient is not None and mdp.quotient.layered,
    )


@dataclass(frozen=True)
class RunResult:
    experiment: Experiment
    seed: int
    training: TrainResult
    evaluation: Evaluation
    exact_curve: tuple[tuple[int, float | None], ...] = ()
    """(episodes done, the exact value of the greedy policy then) at every check
    (stlc.learn.qlearning.next_check) when the run was asked for it; None where it is not
    computed (exact_value)."""

    def row(self) -> dict[str, Any]:
        config = self.experiment.config
        return {
            "task": config.label,
            "problem": config.problem,
            "delta": config.delta,
            "state": self.experiment.state,
            "protocol": self.experiment.protocol,
            "seed": self.seed,
            "episodes": len(self.training.returns),
            **self.evaluation.to_json(),
        }


def evaluation_seed(config: ExperimentConfig, seed: int) -> list[int]:
    """The rollout generator's seed of a run: the config's [evaluation] seed and the training
    seed together, so `stlc train` and `stlc eval` score a checkpoint with the same rollouts."""
    return [config.eval_seed, seed]


def run_experiment(
    experiment: Experiment,
    seed: int,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
    curve: bool = True,
    exact_curve: bool = False,
) -> RunResult:
    """Train with `seed`, then evaluate the greedy policy (rollouts and exact value); with
    `exact_curve`, also value the greedy policy exactly at every check as it learns."""
    checks: list[tuple[int, float | None]] = []

    def check(done: int, table: QTable) -> None:
        checks.append((done, exact_value(experiment.mdp, table, experiment.learning)))

    trained = train(
        experiment.mdp,
        experiment.learning,
        seed=seed,
        checkpoint=checkpoint,
        resume=resume,
        progress=progress,
        curve=curve,
        on_check=check if exact_curve else None,
    )
    warn_constant_reward(experiment.mdp, trained.table)
    config = experiment.config
    ev = evaluate(
        experiment.mdp,
        trained.table,
        experiment.learning,
        n=config.rollouts,
        seed=evaluation_seed(config, seed),
    )
    return RunResult(experiment, seed, trained, ev, tuple(checks))


#: Rows of a learning curve at most: longer runs are summarised in equal blocks of episodes.
CURVE_POINTS = 10_000


def learning_curve(
    result: TrainResult, window: int = 100, points: int = CURVE_POINTS
) -> dict[str, Array]:
    """Episodic return and satisfaction of the training episodes, with rolling means over the
    last `window` episodes. A run of more than `points` episodes is summarised: each row is a
    block of consecutive episodes (`episode` is its last one, `return` and `satisfied` are the
    block's means, the rolling means end at that episode)."""
    if result.satisfied is None:
        raise ValueError("the run was trained without scoring its learning curve")
    sat = result.satisfied.astype(np.float64)
    n = len(sat)
    block = max(1, -(-n // points))
    ends = np.arange(block - 1, n, block)
    if n and ends[-1] != n - 1:
        ends = np.append(ends, n - 1)

    def cumulative(x: Array) -> Array:
        return np.concatenate([[0.0], np.cumsum(x)])

    def mean_before(cs: Array, span: int) -> Array:
        starts = np.maximum(ends + 1 - span, 0)
        out: Array = (cs[ends + 1] - cs[starts]) / (ends + 1 - starts)
        return out

    def block_means(cs: Array) -> Array:
        starts = np.concatenate([[0], ends[:-1] + 1])
        out: Array = (cs[ends + 1] - cs[starts]) / (ends + 1 - starts)
        return out

    cr, cs = cumulative(result.returns), cumulative(sat)
    return {
        "episode": ends.astype(np.float64),
        "return": block_means(cr),
        "satisfied": block_means(cs),
        "rolling_return": mean_before(cr, window),
        "rolling_satisfied": mean_before(cs, window),
    }


def write_curve(path: Path, curve: dict[str, Array]) -> None:
    """The learning curve as CSV (episode, return, satisfied, rolling means), atomically."""
    keys = list(curve)
    columns = np.stack([curve[k] for k in keys], axis=1)
    rows = [",".join(keys)]
    rows += [",".join(f"{v:.10g}" for v in row) for row in columns.tolist()]
    write_atomic(path, "\n".join(rows) + "\n")  # at most CURVE_POINTS rows


def _capped_from(experiment: Experiment) -> int | None:
    """The episodes `episodes_per_state` asked for, where the cap cut them, else None."""
    learning, reachable = experiment.learning, experiment.reachable
    if reachable is None or learning.episodes_per_state <= 0:
        return None
    need = math.ceil(learning.episodes_per_state * reachable)
    return need if need > learning.episodes else None
