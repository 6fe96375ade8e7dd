"""Experiment configs: one TOML file per experiment, validated completely before anything runs.

[world]       kind = "grid": size, start = [column, row], slip = "paper" | "uniform" | "none",
              slip_probability, obstacles = [[column, row], ...]
              kind = "cfer": size (5 or 10), slip_probability (default 0.07): the follow-up's
              world (stlc.worlds.cfer, docs/cfer.md)
              kind = "graph": start, actions, slip, slip_probability,
              [world.nodes] NAME = { signal = value, ... }, [[world.edges]] from, to, action
[task]        spec (a path relative to the config), name, problem ("1A" | "2A"), delta, beta
[learning]    protocol ("authors" | "normalized" | "long" | "decay"), state ("tau" | "tau+time" |
              "product"), seed, and any QLearningConfig field as an override;
              state = "flag" (the follow-up's flag state, kind = "cfer" worlds only): protocol
              ("naive" | "naiveER" | "cfer" | "cfer-corrected"), seed, and any FlagProtocol
              field as an override (stlc.learn.flag_protocol)
[evaluation]  rollouts, seed
[paper]       the paper's numbers for this row (shown beside ours by `stlc reproduce`)

Every key is checked for its type; an unknown key or section is an error that names the file,
the section and the key (a typo such as `obstacle = ...` must not silently run without
obstacles).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx

from stlc.errors import ConfigError, StlcError, did_you_mean, require
from stlc.fileio import read_limited
from stlc.learn.config import STATE_OPTIONS, QLearningConfig, is_int, is_number
from stlc.learn.flag_protocol import DEFAULT_FLAG_PROTOCOL, FLAG_PROTOCOLS, check_overrides
from stlc.learn.protocols import PROTOCOLS
from stlc.limits import MAX_CONFIG_BYTES, MAX_STEPS, check_steps
from stlc.spec import SpecFormula, load_spec
from stlc.worlds.cfer import SIZES as CFER_SIZES
from stlc.worlds.cfer import cfer_world
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import COMPASS, SLIP_MODELS, slip_from_config
from stlc.worlds.world import World, check_world_size, world_from_graph

SECTIONS = ("world", "task", "learning", "evaluation", "paper")
PAPER_KEYS = ("q_entries", "pr_sat", "pr_robust", "mean_rho", "mean_theta")
DEFAULT_EVAL_SEED = 12345
DELTAS = f"an integer in [0, {MAX_STEPS}] (a delay longer than any episode is never met)"


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: a world, a task, a learning protocol and an evaluation."""

    path: Path
    world: dict[str, Any]
    spec_path: Path
    spec_name: str | None
    problem: str
    delta: int
    beta: float
    state: str
    protocol: str
    seed: int
    learning: QLearningConfig
    rollouts: int
    eval_seed: int
    paper: dict[str, float] = field(default_factory=dict)
    flag_learning: dict[str, Any] = field(default_factory=dict)
    """state = "flag": the [learning] overrides of the flag protocol (`learning` is unused)."""

    @property
    def label(self) -> str:
        return self.path.stem


class Section:
    """Typed access to one TOML table; remembers which keys were read. `get` is the one check
    of a config file's values: its errors name the file, the table and the key."""

    def __init__(self, table: Any, where: str) -> None:
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: expected a table, got {table!r}")
        self.table, self.where = table, where
        self.read: set[str] = set()

    def get(self, key: str, check: Callable[[Any], bool], expected: str, default: Any = ...) -> Any:
        self.read.add(key)
        if key not in self.table:
            if default is ...:
                typo = [k for k in map(str, self.table) if k not in KEYS and did_you_mean(k, [key])]
                if typo:  # the unknown key first: it is the cause
                    raise ConfigError(
                        f"{self.where}: unknown key '{typo[0]}'", hint=f"did you mean '{key}'?"
                    )
                raise ConfigError(f"{self.where}: missing key '{key}'")
            return default
        value = self.table[key]
        if not check(value):
            raise ConfigError(f"{self.where}.{key}: expected {expected}, got {value!r}")
        return value

    def done(self, also: tuple[str, ...] = ()) -> None:
        unknown = sorted(set(self.table) - self.read - set(also))
        if unknown:
            known = ", ".join(sorted(self.read | set(also)))
            raise ConfigError(f"{self.where}: unknown keys {', '.join(unknown)} (known: {known})")


#: Every key of [world] and [task]: a table's key that is none of them, and close to a missing
#: one, is named as the typo it likely is.
KEYS = frozenset(
    {"kind", "size", "slip", "slip_probability", "start", "obstacles", "actions", "nodes"}
    | {"edges", "problem", "delta", "beta", "spec", "name"}
)
#: The tabular worlds of [world] kind.
KINDS = ("grid", "graph", "cfer")
KIND_TEXT = "'grid', 'graph' or 'cfer'"


def _str(v: Any) -> bool:
    return isinstance(v, str)


def _nonneg_int(v: Any) -> bool:
    return is_int(v) and v >= 0


def _cell(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_nonneg_int(c) for c in v)


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The TOML document of a config or sweep file (`what` names it in the size error), within
    stlc.limits.MAX_CONFIG_BYTES; every failure is a `ConfigError` that names the file."""
    try:
        return tomllib.loads(read_limited(path, MAX_CONFIG_BYTES, what).decode("utf-8"))
    except StlcError as exc:
        raise ConfigError(exc.message, hint=exc.hint) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: nested too deeply") from None


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config; every error names the file and key."""
    p = Path(require(path, (str, Path), "config path"))
    data = read_toml(p, "config")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            f"{p}: unknown sections {', '.join(unknown)} (known: {', '.join(SECTIONS)})"
        )
    for name in ("world", "task"):
        if not isinstance(data.get(name), dict):
            raise ConfigError(f"{p}: missing section [{name}]")
    if data["world"].get("kind") == "gym":
        raise ConfigError(
            f'{p}: a deep-RL config ([world] kind = "gym") is run by `stlc sweep` (PPO), not as '
            "a tabular experiment",
            hint="name it in a sweep file's configs, as specs/sweeps/deep-rl.toml does",
        )
    task = Section(data["task"], f"{p}: task")
    problem = task.get("problem", _one_of(("1A", "2A")), "'1A' or '2A'")
    delta = task.get("delta", lambda v: _nonneg_int(v) and v <= MAX_STEPS, DELTAS)
    beta = task.get("beta", lambda v: is_number(v) and 0 < v < float("inf"), "a number > 0", 50.0)
    spec = task.get("spec", _str, "a path")
    name = task.get("name", _str, "a formula name", None)
    task.done()
    raw = data.get("learning", {})
    if isinstance(raw, dict) and raw.get("state") == "flag":  # the world first: it is the cause
        Section(data["world"], f"{p}: world").get("kind", _one_of(KINDS), KIND_TEXT)
        _check_flag_world(p, data["world"])
    learning, state, protocol, seed, flag = _learning(raw, f"{p}: learning")
    evaluation = Section(data.get("evaluation", {}), f"{p}: evaluation")
    rollouts = evaluation.get("rollouts", lambda v: is_int(v) and v >= 1, "an integer >= 1", 1000)
    eval_seed = evaluation.get("seed", _nonneg_int, "an integer >= 0", DEFAULT_EVAL_SEED)
    evaluation.done()
    paper = Section(data.get("paper", {}), f"{p}: paper")
    numbers = {k: paper.get(k, is_number, "a number", None) for k in PAPER_KEYS}
    paper.done()
    config = ExperimentConfig(
        path=p,
        world=data["world"],
        spec_path=_spec_path(p, spec),
        spec_name=name,
        problem=problem,
        delta=delta,
        beta=float(beta),
        state=state,
        protocol=protocol,
        seed=seed,
        learning=learning,
        rollouts=rollouts,
        eval_seed=eval_seed,
        paper={k: float(v) for k, v in numbers.items() if v is not None},
        flag_learning=flag,
    )
    _check_world(config)
    if state == "flag":
        check_flag_config(config)
    return config


def _learning(table: Any, where: str) -> tuple[QLearningConfig, str, str, int, dict[str, Any]]:
    section = Section(table, where)
    options = f"one of {', '.join(STATE_OPTIONS)}"
    state = section.get("state", _one_of(STATE_OPTIONS), options, "tau")
    names = list(FLAG_PROTOCOLS) if state == "flag" else list(PROTOCOLS)
    expected = f"one of {', '.join(names)}" + (
        " (the protocols of state 'flag')" if state == "flag" else ""
    )
    protocol = section.get("protocol", _one_of(names), expected, default_protocol(state))
    seed = section.get("seed", _nonneg_int, "an integer >= 0", 0)
    overrides = {k: v for k, v in section.table.items() if k not in ("state", "protocol", "seed")}
    if state == "flag":
        return PROTOCOLS["normalized"], state, protocol, seed, check_overrides(overrides, where)
    learning = QLearningConfig.from_dict(overrides, PROTOCOLS[protocol], where)
    if learning.counterfactual and state != "product":
        raise ConfigError(
            f"{where}: counterfactual updates (protocol {protocol!r}) replay a step for the "
            f"product state's other machine states; state {state!r} has none",
            hint='use state = "product", or counterfactual = false',
        )
    return learning, state, protocol, seed, {}


def _one_of(options: Iterable[str]) -> Callable[[Any], bool]:
    """A check that a value is one of the strings `options` (a TOML array or table is not)."""
    allowed = frozenset(options)
    return lambda v: isinstance(v, str) and v in allowed


def default_protocol(state: str) -> str:
    """The authors' protocol for the paper's tau state, `long` for the time-indexed ones,
    `cfer` for the follow-up's flag state."""
    if state == "flag":
        return DEFAULT_FLAG_PROTOCOL
    return "authors" if state == "tau" else "long"


#: What `state = "flag"` runs on, for its errors.
FLAG_SUPPORTS = (
    'the flag state runs the follow-up\'s tasks: [world] kind = "cfer", problem "1A", and '
    "Phi = F[0,T) phi or G[0,T) phi with phi a conjunction of F[0,tau) P / G[0,tau) P, one tau "
    "for all, each P a state formula false at the start (specs/cfer/)"
)


def check_flag_config(config: ExperimentConfig) -> None:
    """Refuse, naming the file and key, a config the flag state cannot run (the world and the
    problem; the formula's shape is checked when it is loaded, stlc.experiments.flag_run)."""
    _check_flag_world(config.path, config.world)
    if config.problem != "1A":
        raise ConfigError(
            f"{config.path}: task.problem: the flag state learns Problem 1 (the authors' TRB "
            f"reward), got {config.problem!r}",
            hint=FLAG_SUPPORTS,
        )


def _check_flag_world(path: Path, world: Any) -> None:
    if not isinstance(world, dict) or world.get("kind") != "cfer":
        kind = world.get("kind") if isinstance(world, dict) else None
        raise ConfigError(
            f"{path}: learning.state: 'flag' needs the follow-up's world ([world] "
            f'kind = "cfer"), got kind = {kind!r}',
            hint=FLAG_SUPPORTS,
        )


def _check_world(config: ExperimentConfig) -> None:
    """Validate [world] fully (types and unknown keys) without building it."""
    section = Section(config.world, f"{config.path}: world")
    kind = section.get("kind", _one_of(KINDS), KIND_TEXT)
    if kind == "cfer":
        section.get("size", lambda v: is_int(v) and v in CFER_SIZES, "5 or 10")
        section.get(
            "slip_probability", lambda v: is_number(v) and 0 <= v <= 1, "a number in [0, 1]", None
        )
        section.done()
        return
    section.get("slip", _one_of(SLIP_MODELS), f"one of {', '.join(SLIP_MODELS)}", None)
    probability = "a number in [0, 1]"
    section.get("slip_probability", lambda v: is_number(v) and 0 <= v <= 1, probability, None)
    if kind == "grid":
        size = section.get("size", lambda v: is_int(v) and v >= 1, "an integer >= 1")
        inside = f"[column, row] of integers in [0, {size - 1}]"
        start = section.get("start", lambda v: _cell(v) and max(v) < size, inside)
        obstacles = section.get("obstacles", lambda v: isinstance(v, list), "a list", [])
        for c in obstacles:
            if not _cell(c) or max(c) >= size:
                raise ConfigError(f"{section.where}.obstacles: expected {inside}, got {c!r}")
            if c == start:
                raise ConfigError(f"{section.where}.obstacles: {c!r} is the start cell")
    else:
        section.get("start", _str, "a node name")
        section.get("actions", _actions, "a list of distinct action names")
        nodes = section.get("nodes", lambda v: isinstance(v, dict) and bool(v), "a table of nodes")
        for node, labels in nodes.items():
            if (
                not isinstance(labels, dict)
                or not labels
                or not all(is_number(v) for v in labels.values())
            ):
                raise ConfigError(f"{section.where}.nodes.{node}: expected signal = number")
        edges = section.get("edges", lambda v: isinstance(v, list), "a list of tables", [])
        for i, e in enumerate(edges):
            if not isinstance(e, dict) or set(e) != {"from", "to", "action"}:
                raise ConfigError(f"{section.where}.edges[{i}]: expected from, to and action")
    section.done()


def _spec_path(config: Path, spec: str) -> Path:
    """The config's spec file: a `.stl` file in the config's directory or below it, so that a
    config cannot make stlc read (and quote in its errors) a file elsewhere."""
    where = f"{config}: task.spec"
    if not spec.endswith(".stl"):
        raise ConfigError(f"{where} must name a .stl spec file, got {spec!r:.80}")
    path = config.parent / spec
    try:
        inside = path.resolve().is_relative_to(config.parent.resolve())
    except (OSError, ValueError, RuntimeError) as exc:
        raise ConfigError(f"{where}: cannot resolve {spec!r:.80} ({exc})") from None
    if Path(spec).is_absolute() or not inside:
        raise ConfigError(
            f"{where} must be a path inside the config's directory, got {spec!r:.80}",
            hint="put the spec beside the config (or below it) and name it relatively",
        )
    return path


def _actions(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(map(_str, v)) and len(set(v)) == len(v)


def build_world(config: ExperimentConfig) -> World:
    w, where = config.world, f"{config.path}: world"
    slip_kind = w.get("slip", "paper" if w["kind"] == "grid" else "none")
    p = w.get("slip_probability")
    if w["kind"] == "cfer":
        return cfer_world(w["size"]) if p is None else cfer_world(w["size"], p)
    if w["kind"] == "grid":
        cells = [(c[0], c[1]) for c in w.get("obstacles", [])]
        slip = slip_from_config(slip_kind, p, COMPASS)
        return grid_world(w["size"], (w["start"][0], w["start"][1]), slip, cells)
    g = nx.MultiDiGraph()
    for name, labels in w["nodes"].items():
        g.add_node(name, labels={k: float(v) for k, v in labels.items()})
    for i, e in enumerate(w.get("edges", [])):
        for end in ("from", "to"):
            if e[end] not in g:
                raise ConfigError(f"{where}.edges[{i}].{end}: unknown node {e[end]!r}")
        g.add_edge(e["from"], e["to"], action=e["action"])
    actions = w["actions"]
    check_world_size(len(w["nodes"]), len(actions))  # before the slip matrix is built
    return world_from_graph(g, w["start"], actions, slip_from_config(slip_kind, p, actions))


def load_formula(config: ExperimentConfig) -> SpecFormula:
    """The config's formula, in the fragment and with episodes stlc can run: the horizon is
    checked here, before any table is built for it."""
    f = load_spec(config.spec_path).select(config.spec_name)
    check_steps(f"'{f.name}'", f.exact_fragment().last)
    return f
