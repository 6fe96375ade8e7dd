"""A cell as an experiment config: its document and spec written to a private temporary
directory and read back by `stlc.experiments.config.load_config`, so that a cell passes every
check a config file passes, and a worker on another machine needs no file of the sweep.

Errors name the cell and the user's own files, never the temporary copies.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path, PurePath

from stlc.errors import ConfigError, Location, StlcError
from stlc.experiments.config import ExperimentConfig, load_config
from stlc.sweep.document import dumps, with_value
from stlc.sweep.sweepfile import Cell


@contextmanager
def materialized(cell: Cell) -> Iterator[ExperimentConfig]:
    """The cell's validated config, whose files exist while the context is open; an error
    from anything run inside names the cell."""
    base = Path(cell.base)
    with tempfile.TemporaryDirectory(prefix="stlc-cell-") as tmp:
        spec_name = PurePath(cell.spec_path).name or "spec.stl"
        (Path(tmp) / "spec").mkdir()
        spec_copy = Path(tmp) / "spec" / spec_name
        spec_copy.write_text(cell.spec_text, encoding="utf-8")
        config_copy = Path(tmp) / base.name
        document = with_value(cell.document, "task.spec", f"spec/{spec_name}")
        config_copy.write_text(dumps(document), encoding="utf-8")
        real = {str(config_copy): str(base), str(spec_copy): str(base.parent / cell.spec_path)}
        try:
            yield load_config(config_copy)
        except StlcError as exc:
            raise _named(exc, cell.key, real) from None


def _named(exc: StlcError, key: str, real: dict[str, str]) -> StlcError:
    def back(text: str) -> str:
        for tmp, user in real.items():
            text = text.replace(tmp, user)
        return text

    loc = exc.location
    if loc is not None:
        loc = Location(back(loc.filename), loc.line, loc.column, loc.source_line)
    message = back(exc.message)
    if not message.startswith("cell "):
        message = f"cell {key}: {message}"
    return ConfigError(message, loc, back(exc.hint))
