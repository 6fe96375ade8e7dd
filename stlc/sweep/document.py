"""Config documents as data: a dotted key set in a parsed TOML document, and the document written
back as TOML text that `tomllib` reads as the same document.

A sweep changes a config by setting keys of its parsed document ("task.delta", "world.size")
before `stlc.experiments.config.load_config` validates it, so that every check of a config
applies to every cell. `load_config` reads a file, so a cell's document is written out as TOML:
each top-level table as one inline table, which TOML reads exactly as the `[section]` it came
from.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any

from stlc.errors import ConfigError


def with_value(document: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """A copy of `document` with the dotted `key` set to `value`; the tables on the way are
    created when missing (the config's own checks then name what does not belong)."""
    parts = key.split(".")
    if not all(parts):
        raise ConfigError(f"axis {key!r}: expected a dotted config key such as 'task.delta'")
    out = copy.deepcopy(document)
    table = out
    for i, part in enumerate(parts[:-1]):
        inner = table.setdefault(part, {})
        if not isinstance(inner, dict):
            where = ".".join(parts[: i + 1])
            raise ConfigError(f"axis {key!r}: {where} is {inner!r}, not a table")
        table = inner
    table[parts[-1]] = copy.deepcopy(value)
    return out


def dumps(document: dict[str, Any]) -> str:
    """TOML text of a document of tables, arrays, strings, numbers and booleans."""
    lines = []
    for name, value in document.items():
        if not isinstance(value, dict):
            raise ConfigError(f"config key {name!r}: expected a table, got {value!r}")
        lines.append(f"{_key(name)} = {_value(value)}")
    return "\n".join(lines) + "\n"


def _key(name: str) -> str:
    return json.dumps(name)  # a TOML basic string: JSON's escapes are a subset of TOML's


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise ConfigError(f"a config value must be a TOML string, number, array or table: {value!r}")
