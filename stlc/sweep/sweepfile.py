"""Sweep files and their cells.

    [sweep]
    configs = ["../reach-1A.toml", "../patrol-1A.toml"]   # relative to the sweep file
    seeds = 10

    [sweep.axes]
    "task.delta" = [0, 1, 2]
    "learning.state" = ["tau", "product"]

A cell is one config with one value of every axis. Its key is the config's label followed by
`axis=value` for each axis in the file's order, values as JSON (`reach-1A task.delta=0
learning.state="tau"`); the key names the cell everywhere (errors, the store, the summary) and
seeds its runs (stlc.sweep.seeds).

Axes name config keys, and also spec parameters: an axis "spec.NAME" replaces every `{{NAME}}`
in the text of the cell's spec file (a templated spec such as `F[0,{{tau}}) G[0,2) Goal`); a
spec without that placeholder is an error of the cell.

A grid that is not a product of axes adds `variants`: a list of tables of axis values, each
one value per key (`{ "learning.state" = "flag", "learning.protocol" = "cfer" }`). Every
config and combination of axis values then makes one cell per variant, its key the axes'
values followed by the variant's. A config entry with a glob character (`*`, `?`, `[`) stands
for the files it matches, in sorted order.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any

from stlc.errors import ConfigError, StlcError, require_int
from stlc.experiments.config import SECTIONS, Section, _spec_path, read_toml
from stlc.experiments.reproduce import labels
from stlc.fileio import read_limited
from stlc.learn.config import is_int
from stlc.limits import MAX_CONFIG_BYTES, MAX_SEEDS
from stlc.sweep.document import with_value

#: Cells per sweep at most.
MAX_CELLS = 100_000
SWEEP_KEYS = ("configs", "seeds", "axes", "variants")
#: Characters that make a config entry a glob pattern.
GLOB = frozenset("*?[")
#: The section of spec parameters: "spec.tau" fills `{{tau}}` in the spec text.
SPEC_AXIS = "spec"


@dataclass(frozen=True)
class Cell:
    """One config with one value per axis: everything a worker needs to run it, files included
    (so that the nodes of a cluster need no shared file system)."""

    key: str
    label: str
    """The base config's label (its file stem, or more of its path when two share a stem)."""
    base: str
    """The base config's path, as the sweep file resolves it."""
    values: tuple[tuple[str, Any], ...]
    """(axis, value) in the sweep file's order."""
    document: dict[str, Any]
    """The base config's parsed TOML with the axis values set."""
    spec_path: str
    """The spec file the cell's task.spec names, relative to the base config (as the config
    resolves it)."""
    spec_text: str

    def __hash__(self) -> int:
        return hash(self.key)


@dataclass(frozen=True)
class Sweep:
    path: Path
    configs: tuple[Path, ...]
    seeds: int
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    cells: tuple[Cell, ...]

    @property
    def runs(self) -> int:
        return len(self.cells) * self.seeds


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and build its cells; errors name the file and the key (a cell's
    config is validated later, by stlc.sweep.materialize)."""
    p = Path(path)
    data = read_toml(p, "sweep file")
    where = f"{p}: sweep"
    if set(data) != {"sweep"}:
        raise ConfigError(f"{p}: expected one section [sweep], got {sorted(data)}")
    table = Section(data["sweep"], where)
    table.done(SWEEP_KEYS)  # an unknown key first: a typo is the likeliest cause of the rest
    configs = table.get("configs", _paths, "a non-empty list of paths")
    seeds = table.get("seeds", _seeds, f"an integer in [1, {MAX_SEEDS}]")
    axes = _axes(table.get("axes", _table, "a table of axes", {}), f"{where}.axes")
    given = table.get("variants", _tables, "a non-empty list of tables", None)
    variants: list[tuple[tuple[str, Any], ...]] = [()]  # none: each cell is the axes' alone
    if given is not None:
        variants = _variants(given, [a for a, _ in axes], f"{where}.variants")
    paths = tuple(q for c in configs for q in _config_paths(p.parent, c, f"{where}.configs", p))
    try:
        names = labels(list(paths))
    except ConfigError as exc:  # a config given twice (by a glob and by name, say)
        raise ConfigError(f"{where}.configs: {exc.message}") from None
    documents = {str(c): read_toml(c, "config") for c in paths}
    for c in paths:
        if "sweep" in documents[str(c)]:
            raise ConfigError(f"{where}.configs: {c} is a sweep file, not an experiment config")
    count = len(paths) * len(variants)
    for _, values in axes:
        count *= len(values)
    if count > MAX_CELLS:
        raise ConfigError(f"{p}: {count} cells; a sweep has at most {MAX_CELLS}")
    cells = tuple(
        _cell(
            c,
            names[str(c)],
            documents[str(c)],
            tuple(zip([a for a, _ in axes], combo, strict=True)) + variant,
        )
        for c in paths
        for combo in product(*(v for _, v in axes))
        for variant in variants
    )
    shown = _shown(axes, variants)
    return Sweep(path=p, configs=paths, seeds=seeds, axes=shown, cells=cells)


def _paths(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(c, str) and c.strip() for c in v)


def _is_gym(document: dict[str, Any]) -> bool:
    world = document.get("world")
    return isinstance(world, dict) and world.get("kind") == "gym"


def _seeds(v: Any) -> bool:
    return is_int(v) and 1 <= v <= MAX_SEEDS


def _table(v: Any) -> bool:
    return isinstance(v, dict)


def _tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(map(_table, v))


def _axes(table: dict[str, Any], where: str) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    out = []
    for key, values in table.items():
        if isinstance(values, dict):  # an unquoted dotted key: task.delta = [...] nests
            raise ConfigError(
                f'{where}: axis {key!r} is a table; quote dotted keys: "{key}.…" = [...]'
            )
        section = key.split(".")[0]
        if section == SPEC_AXIS and key.count(".") == 1 and key.split(".")[1].isidentifier():
            pass
        elif "." not in key or section not in SECTIONS or section == "paper":
            known = [s for s in SECTIONS if s != "paper"] + [f"{SPEC_AXIS} (spec.NAME)"]
            raise ConfigError(
                f"{where}: axis {key!r}: expected a dotted config key SECTION.KEY, "
                f"SECTION one of {known}"
            )
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.{key}: expected a non-empty list of values, got {values!r}")
        shown = [_json(v) for v in values]
        if len(set(shown)) != len(shown):
            raise ConfigError(f"{where}.{key}: a value is given twice: {values!r}")
        out.append((key, tuple(values)))
    return tuple(out)


def _config_paths(folder: Path, entry: str, where: str, sweep: Path) -> list[Path]:
    """The config paths of one `configs` entry: itself, or the regular files its glob matches
    (relative to the sweep file's folder, whose own name is no pattern), but the sweep file."""
    if not GLOB & set(entry):
        return [folder / entry]
    pattern = Path(entry)
    if pattern.is_absolute():
        base, pattern = Path(pattern.anchor), pattern.relative_to(pattern.anchor)
    else:
        base = folder
    try:
        found = sorted(q for q in base.glob(str(pattern)) if q.is_file() and not _same(q, sweep))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{where}: cannot match {entry!r}: {exc}") from None
    if not found:
        raise ConfigError(f"{where}: {entry!r} matches no file in {folder}")
    return found


def _same(a: Path, b: Path) -> bool:
    try:
        return a.samefile(b)
    except OSError:
        return False


def _variants(
    table: list[dict[str, Any]], axes: list[str], where: str
) -> list[tuple[tuple[str, Any], ...]]:
    """The variants of a sweep file: (axis, value) tuples, each key an axis key not swept by
    `axes`."""
    out = []
    for n, variant in enumerate(table):
        if not variant:
            raise ConfigError(f"{where}[{n}]: a variant sets no key (leave it out instead)")
        lists = _axes({k: [v] for k, v in variant.items()}, f"{where}[{n}]")
        both = sorted(set(axes) & set(variant))
        if both:
            raise ConfigError(f"{where}[{n}]: {both} are axes already")
        out.append(tuple((k, v[0]) for k, v in lists))
    shown = [_json(dict(v)) for v in out]
    if len(set(shown)) != len(shown):
        raise ConfigError(f"{where}: a variant is given twice")
    return out


def _shown(
    axes: tuple[tuple[str, tuple[Any, ...]], ...], variants: list[tuple[tuple[str, Any], ...]]
) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """Every axis key with the values its cells take, axes first, then the variants' keys."""
    values: dict[str, list[Any]] = {a: list(v) for a, v in axes}
    for variant in variants:
        for axis, value in variant:
            seen = values.setdefault(axis, [])
            if _json(value) not in map(_json, seen):
                seen.append(value)
    return tuple((a, tuple(v)) for a, v in values.items())


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def cell_key(label: str, values: tuple[tuple[str, Any], ...]) -> str:
    return " ".join([label, *(f"{k}={_json(v)}" for k, v in values)])


def _cell(
    base: Path, label: str, document: dict[str, Any], values: tuple[tuple[str, Any], ...]
) -> Cell:
    key = cell_key(label, values)
    doc = document
    for axis, value in values:
        if axis.startswith(f"{SPEC_AXIS}."):
            continue
        try:
            doc = with_value(doc, axis, value)
        except ConfigError as exc:
            raise ConfigError(f"cell {key}: {exc.message}") from None
    task = doc.get("task")
    spec = task.get("spec") if isinstance(task, dict) else None
    if not isinstance(spec, str):
        raise ConfigError(f"cell {key}: {base}: task.spec: expected a path, got {spec!r}")
    spec_file = base.parent / spec
    try:  # a tabular config's spec lies in its directory: checked before it is read
        if not _is_gym(doc):
            spec_file = _spec_path(base, spec)
        elif not spec.endswith(".stl"):  # a deep-RL config may share a spec above it
            raise ConfigError(f"{base}: task.spec must name a .stl spec file, got {spec!r:.80}")
    except ConfigError as exc:
        raise ConfigError(f"cell {key}: {exc.message}", hint=exc.hint) from None
    try:
        text = read_limited(spec_file, MAX_CONFIG_BYTES, "spec").decode("utf-8")
    except StlcError as exc:
        raise ConfigError(f"cell {key}: {exc.message}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"cell {key}: spec {spec_file} is not UTF-8 text") from None
    for axis, value in values:
        if axis.startswith(f"{SPEC_AXIS}."):
            hole = "{{" + axis.split(".")[1] + "}}"
            if hole not in text:
                raise ConfigError(f"cell {key}: axis {axis!r}: {spec_file} has no {hole}")
            text = text.replace(hole, value if isinstance(value, str) else _json(value))
    return Cell(key, label, str(base), values, doc, spec, text)


def sweep_of(
    path: Path,
    runs: list[tuple[Path, tuple[tuple[str, Any], ...]]],
    seeds: int,
) -> Sweep:
    """A sweep built in code, not read from a sweep file: one cell per (config, axis values)
    pair, made as a sweep file makes its cells (the same keys, seeds and checks). For tables
    whose cells are not a product of axes (`stlc reproduce --table cfer`); `path` names the
    sweep in its summary."""
    if not runs:
        raise ConfigError(f"{path}: a sweep needs at least one cell")
    seeds = require_int(seeds, f"{path}: seeds", 1, ConfigError, high=MAX_SEEDS)
    configs = tuple(dict.fromkeys(c for c, _ in runs))
    names = labels(list(configs))
    documents = {str(c): read_toml(c, "config") for c in configs}
    cells = tuple(_cell(c, names[str(c)], documents[str(c)], values) for c, values in runs)
    keys = [c.key for c in cells]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"{path}: a cell is given twice")
    shown = _shown((), [values for _, values in runs])
    return Sweep(path=path, configs=configs, seeds=seeds, axes=shown, cells=cells)
