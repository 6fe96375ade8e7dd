"""`state = "flag"`: one run of the follow-up's learners on its flag state, from a config.

The experiment runner's other state options build stlc's learning MDP (stlc.mdp.tables); the
flag state has its own automaton (stlc.learn.flag), learners (stlc.learn.flag_learn) and exact
values (stlc.learn.flag_optimum). A run trains with a seed, rolls the greedy policy out
`[evaluation] rollouts` times (seeded by the config's evaluation seed and the training seed,
as `stlc train` does) for the paper's metrics, and values the greedy policy exactly: its
`exact_value` is Pr[theta- >= delta] (Problem 1), beside its exact Pr[Phi] and Pr[the authors'
flag criterion]. The learning curve is the exact value after every `check_every` episodes.
`stlc train` of a flag config is stlc.experiments.flag_train.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

from stlc._arrays import IntArray
from stlc.errors import ConfigError, StlcError, TraceError
from stlc.experiments.config import (
    FLAG_SUPPORTS,
    ExperimentConfig,
    build_world,
    check_flag_config,
    load_formula,
)
from stlc.learn.evaluate import Metrics, trajectory_metrics
from stlc.learn.flag import FlagMachine, flag_machine
from stlc.learn.flag_learn import FlagRun, counterfactual_combos, greedy_paths, train_flag
from stlc.learn.flag_optimum import FlagValues, check_exact
from stlc.learn.flag_protocol import (
    DEFAULT_FLAG_PROTOCOL,
    FLAG_PROTOCOLS,
    FlagProtocol,
    named_protocol,
)
from stlc.limits import check_rollouts, size_text
from stlc.spec import SpecFormula
from stlc.syntax.structure import size_and_depth
from stlc.worlds.world import World


@dataclass(frozen=True)
class FlagExperiment:
    """What a flag run needs, built once from a config."""

    config: ExperimentConfig
    protocol: str
    """The protocol's name (stlc.learn.flag_protocol.FLAG_PROTOCOLS)."""
    learning: FlagProtocol
    world: World
    formula: SpecFormula
    machine: FlagMachine
    task: str
    """reaching (F F), charging (F G) or patrolling (G outer), as the follow-up names them."""
    state: str = "flag"


def flag_task(machine: FlagMachine) -> str:
    """The follow-up's name of the formula's shape (it picks the authors' config)."""
    if machine.outer == "G":
        return "patrolling"
    return "charging" if "G" in machine.ops else "reaching"


def prepare_flag(
    config: ExperimentConfig, protocol: str | None = None, episodes: int | None = None
) -> FlagExperiment:
    """The flag experiment of a config: its world, formula and flag automaton, and the named
    protocol (the config's own, else `cfer`) with the authors' values for its task and grid
    and the config's [learning] overrides; `episodes` replaces the episode count."""
    check_flag_config(config)
    name = protocol or (config.protocol if config.state == "flag" else DEFAULT_FLAG_PROTOCOL)
    if name not in FLAG_PROTOCOLS:
        raise ConfigError(
            f"{config.path}: protocol {name!r} is not a protocol of state 'flag' "
            f"(known: {', '.join(FLAG_PROTOCOLS)})"
        )
    world, f = build_world(config), load_formula(config)
    try:
        machine = flag_machine(world, f, config.delta)
        check_exact(machine, world)
    except StlcError as exc:
        hint = exc.hint if isinstance(exc, TraceError) else FLAG_SUPPORTS  # not the fragment's
        where = f"{config.spec_path}: spec '{f.name}'"
        raise ConfigError(f"{where}: {exc.message}", hint=hint) from None
    task = flag_task(machine)
    learning = named_protocol(name, task, int(config.world["size"]))
    learning = replace(learning, **(config.flag_learning if config.state == "flag" else {}))
    if episodes is not None:
        learning = replace(learning, episodes=episodes)
    nodes = size_and_depth(f.expanded)[0]
    check_rollouts(config.rollouts, machine.steps, len(world.signals), nodes)
    return FlagExperiment(config, name, learning, world, f, machine, task)


@dataclass(frozen=True)
class FlagPlan:
    """What a flag run will build and run, known before it starts (`--dry-run`)."""

    label: str
    state: str
    protocol: str
    algorithm: str
    counterfactuals: str
    episodes: int
    steps: int
    flag_combinations: int
    """(flags, g) combinations of the automaton."""
    table_states: int
    """world nodes x flag combinations: the Q table's rows."""
    counterfactuals_per_step: int
    """Experiences CFER adds to its buffer per step (0 for naive and naiveER)."""
    exact_checks: int
    """Exact values of the greedy policy computed during training (the learning curve)."""
    table_bytes: int


def flag_plan(experiment: FlagExperiment) -> FlagPlan:
    p, m, w = experiment.learning, experiment.machine, experiment.world
    cf = len(counterfactual_combos(m, p.counterfactuals)) if p.algorithm == "cfer" else 0
    rows = w.n_nodes * m.n_combos
    return FlagPlan(
        label=experiment.config.label,
        state="flag",
        protocol=experiment.protocol,
        algorithm=p.algorithm,
        counterfactuals=p.counterfactuals,
        episodes=p.episodes,
        steps=m.steps,
        flag_combinations=m.n_combos,
        table_states=rows,
        counterfactuals_per_step=cf,
        exact_checks=(p.episodes - 1) // p.check_every + 1 if p.check_every else 1,
        table_bytes=rows * (8 * w.n_actions + 1),
    )


def flag_plan_text(plan: FlagPlan) -> str:
    cf = f", {plan.counterfactuals_per_step} counterfactual experiences per step" * bool(
        plan.counterfactuals_per_step
    )
    return (
        f"{plan.label}: state 'flag', protocol '{plan.protocol}' ({plan.algorithm}, "
        f"{plan.counterfactuals} counterfactuals), {plan.episodes} episodes of {plan.steps} "
        f"steps{cf}; {plan.flag_combinations} flag combinations, Q table of "
        f"{plan.table_states} states ({size_text(plan.table_bytes)}); "
        f"{plan.exact_checks} exact values of the greedy policy"
    )


@dataclass(frozen=True, eq=False)
class FlagResult:
    experiment: FlagExperiment
    seed: int
    run: FlagRun
    metrics: Metrics
    paths: IntArray

    @property
    def curve(self) -> tuple[tuple[int, float], ...]:
        """(episodes done, exact value), ending with the final policy's."""
        return self.run.curve or ((self.experiment.learning.episodes, self.run.final.pr_robust),)

    def row(self) -> dict[str, Any]:
        """The JSON fields of a run, as the other state options' rows have them."""
        e, final = self.experiment, self.run.final
        return {
            "task": e.config.label,
            "problem": e.config.problem,
            "delta": e.config.delta,
            "state": "flag",
            "protocol": e.protocol,
            "algorithm": e.learning.algorithm,
            "counterfactuals": e.learning.counterfactuals,
            "seed": self.seed,
            "episodes": e.learning.episodes,
            **self.metrics.to_json(),
            "exact_value": final.pr_robust,
            "exact_pr_sat": final.pr_sat,
            "exact_pr_flag": final.pr_flag,
            "q_entries": self.run.q_entries,
        }


def run_flag(experiment: FlagExperiment, seed: int) -> FlagResult:
    """Train with `seed`, roll the greedy policy out and value it exactly."""
    e, config = experiment, experiment.config
    run = train_flag(e.machine, e.world, e.learning, seed, e.learning.check_every or None)
    paths = greedy_paths(e.machine, e.world, run, config.rollouts, [config.eval_seed, seed])
    read = paths[:, : e.machine.T + e.machine.tau - 1]  # the states Phi reads
    metrics = trajectory_metrics(e.world, e.formula, config.delta, read)
    return FlagResult(experiment, seed, run, metrics, paths)


def versus_optimum(result: FlagResult, best: FlagValues, share: float) -> dict[str, Any]:
    """The exact optima beside a run, its value over the optimum and the episodes to `share`
    of it (the first exact check that reaches it; None if none does or the optimum is 0)."""
    value, target = result.run.final.pr_robust, best.pr_robust
    hits = [ep for ep, v in result.curve if target > 0 and v >= share * target]
    return {
        "optimum_pr_robust": best.pr_robust,
        "optimum_rho_delta": None,
        "optimum_pr_sat": best.pr_sat,
        "optimum_pr_flag": best.pr_flag,
        "value_over_optimum": value / target if target > 0 else None,
        "episodes_to_095": hits[0] if hits else None,
        "exact_episodes_to_095": hits[0] if hits else None,
        "curve": {
            "episode": [ep for ep, _ in result.curve],
            "exact_value": [v for _, v in result.curve],
        },
    }


def plan_json(plan: FlagPlan) -> dict[str, Any]:
    return asdict(plan)
