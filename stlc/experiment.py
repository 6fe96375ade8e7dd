"""Experiment configs (TOML, one file per experiment) and one run: train, evaluate, compare.

[world]       kind = "grid": size, start = [i, j], slip = "paper" | "uniform" | "none",
              slip_probability, obstacles = [[i, j], ...]
              kind = "graph": start, actions, slip, [world.nodes.NAME] signal = value ...,
              [[world.edges]] from, to, action
[task]        spec (path relative to the config), name, problem ("1A" | "2A"), delta, beta
[learning]    preset ("paper" | "long" | "decay"), state ("tau" | "tau+time" | "product"),
              seed, and any QLearningConfig field as an override
[evaluation]  rollouts, seed
[paper]       the paper's numbers for this row (shown beside ours by `stlc reproduce`)
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import networkx as nx

from stlc.check import SpecFormula, load_spec
from stlc.errors import ConfigError, StlcError
from stlc.learn.mdp import STATE_OPTIONS, LearningMDP, build_mdp
from stlc.learn.qlearning import QLearningConfig
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import COMPASS, slip_from_config
from stlc.worlds.world import World, world_from_graph

_SECTIONS = {"world", "task", "learning", "evaluation", "paper"}


@dataclass(frozen=True)
class ExperimentConfig:
    path: Path
    world: dict[str, Any]
    spec_path: Path
    spec_name: str | None
    problem: str
    delta: int
    beta: float
    state: str
    seed: int
    learning: QLearningConfig
    rollouts: int
    eval_seed: int
    paper: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return self.path.stem


def _get(
    table: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str, default: Any = ...
) -> Any:
    if key not in table:
        if default is ...:
            raise ConfigError(f"{where}: missing key '{key}'")
        return default
    value = table[key]
    if isinstance(value, bool) and kind is not bool:
        raise ConfigError(f"{where}.{key}: expected {_kind(kind)}, got {value!r}")
    if not isinstance(value, kind):
        raise ConfigError(f"{where}.{key}: expected {_kind(kind)}, got {value!r}")
    return value


def _kind(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config; every error names the file and key."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read config {p}: {exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    unknown = set(data) - _SECTIONS
    if unknown:
        raise ConfigError(f"{p}: unknown sections {sorted(unknown)} (known: {sorted(_SECTIONS)})")
    for section in ("world", "task"):
        if not isinstance(data.get(section), dict):
            raise ConfigError(f"{p}: missing section [{section}]")
    task, learning = data["task"], dict(data.get("learning", {}))
    evaluation = data.get("evaluation", {})
    where = f"{p}: task"
    problem = _get(task, "problem", str, where)
    if problem not in ("1A", "2A"):
        raise ConfigError(f"{where}.problem: expected '1A' or '2A', got {problem!r}")
    delta = _get(task, "delta", int, where)
    if delta < 0:
        raise ConfigError(f"{where}.delta: expected an integer >= 0, got {delta}")
    beta = float(_get(task, "beta", (int, float), where, 50.0))
    if not beta > 0:
        raise ConfigError(f"{where}.beta: expected a number > 0, got {beta}")
    state = learning.pop("state", "tau")
    if state not in STATE_OPTIONS:
        raise ConfigError(
            f"{p}: learning.state: expected one of {list(STATE_OPTIONS)}, got {state!r}"
        )
    seed = learning.pop("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{p}: learning.seed: expected an integer >= 0, got {seed!r}")
    try:
        config = QLearningConfig.from_dict(learning, f"{p}: learning")
    except TypeError as exc:
        raise ConfigError(f"{p}: learning: {exc}") from None
    rollouts = _get(evaluation, "rollouts", int, f"{p}: evaluation", 1000)
    if rollouts < 1:
        raise ConfigError(f"{p}: evaluation.rollouts: expected an integer >= 1, got {rollouts}")
    return ExperimentConfig(
        path=p,
        world=data["world"],
        spec_path=(p.parent / _get(task, "spec", str, where)),
        spec_name=_get(task, "name", str, where, None),
        problem=problem,
        delta=delta,
        beta=beta,
        state=state,
        seed=seed,
        learning=config,
        rollouts=rollouts,
        eval_seed=_get(evaluation, "seed", int, f"{p}: evaluation", 12345),
        paper=dict(data.get("paper", {})),
    )


def build_world(config: ExperimentConfig) -> World:
    w, where = config.world, f"{config.path}: world"
    kind = _get(w, "kind", str, where)
    slip_kind = _get(w, "slip", str, where, "paper" if kind == "grid" else "none")
    p = w.get("slip_probability")
    if p is not None and (isinstance(p, bool) or not isinstance(p, int | float)):
        raise ConfigError(f"{where}.slip_probability: expected a number, got {p!r}")
    if kind == "grid":
        size = _get(w, "size", int, where)
        start = _get(w, "start", list, where)
        obstacles = _get(w, "obstacles", list, where, [])
        if len(start) != 2 or not all(isinstance(c, int) for c in start):
            raise ConfigError(f"{where}.start: expected [column, row], got {start!r}")
        cells = []
        for c in obstacles:
            if not (isinstance(c, list) and len(c) == 2 and all(isinstance(v, int) for v in c)):
                raise ConfigError(f"{where}.obstacles: expected [[column, row], ...], got {c!r}")
            cells.append((c[0], c[1]))
        slip = slip_from_config(slip_kind, p, COMPASS)
        return grid_world(size, (start[0], start[1]), slip, cells)
    if kind == "graph":
        return _graph_world(w, where, slip_kind, p)
    raise ConfigError(f"{where}.kind: expected 'grid' or 'graph', got {kind!r}")


def _graph_world(w: dict[str, Any], where: str, slip_kind: str, p: float | None) -> World:
    actions = _get(w, "actions", list, where)
    if (
        not actions
        or not all(isinstance(a, str) for a in actions)
        or len(set(actions)) != len(actions)
    ):
        raise ConfigError(f"{where}.actions: expected a list of distinct action names")
    nodes = _get(w, "nodes", dict, where)
    g = nx.MultiDiGraph()
    for name, labels in nodes.items():
        if not isinstance(labels, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in labels.values()
        ):
            raise ConfigError(f"{where}.nodes.{name}: expected signal = number entries")
        g.add_node(name, labels={k: float(v) for k, v in labels.items()})
    for i, e in enumerate(_get(w, "edges", list, where, [])):
        if not isinstance(e, dict) or set(e) != {"from", "to", "action"}:
            raise ConfigError(f"{where}.edges[{i}]: expected from, to and action")
        for end in ("from", "to"):
            if e[end] not in g:
                raise ConfigError(f"{where}.edges[{i}].{end}: unknown node {e[end]!r}")
        g.add_edge(e["from"], e["to"], action=e["action"])
    start = _get(w, "start", str, where)
    return world_from_graph(g, start, actions, slip_from_config(slip_kind, p, actions))


def load_formula(config: ExperimentConfig) -> SpecFormula:
    return load_spec(config.spec_path).select(config.spec_name)


@dataclass(frozen=True)
class Setup:
    """Everything a run needs, built once from a config."""

    config: ExperimentConfig
    world: World
    formula: SpecFormula
    mdp: LearningMDP


def setup(config: ExperimentConfig, state: str | None = None) -> Setup:
    world = build_world(config)
    f = load_formula(config)
    if f.outer is None:
        f.require_fragment()
    try:
        mdp = build_mdp(world, f, config.problem, config.delta, state or config.state, config.beta)
    except StlcError:
        raise
    except ValueError as exc:
        raise ConfigError(f"{config.path}: {exc}") from None
    return Setup(
        config=replace(config, state=state or config.state), world=world, formula=f, mdp=mdp
    )
