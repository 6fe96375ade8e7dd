"""The results store of a sweep: `DIR/runs.jsonl`, one JSON object per finished run.

Rows are only ever appended, each as one whole line in one `write` on a file opened for
appending, then fsync'ed: a sweep stopped at any point (Ctrl-C, a killed process, a lost node)
leaves every row it reported complete. The one exception, a machine that dies inside a write,
leaves a last line without its newline: the next sweep into the directory drops it (with a
warning) before appending. Any other line that is not a row is an error naming its line.

A run is (cell key, seed index); a store holds each run at most once, and a sweep run again
into the same directory skips the runs it holds (failed ones too: an error is a result).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from stlc.errors import StlcError
from stlc.fileio import run_directory
from stlc.jsontext import json_text

RUNS = "runs.jsonl"
REQUIRED = ("cell", "seed_index", "seed", "timing")

Run = tuple[str, int]


def read_rows(directory: Path, repair: bool = False) -> list[dict[str, Any]]:
    """The rows of DIR/runs.jsonl (none if it does not exist); with `repair`, a torn last line
    is cut off the file."""
    path = directory / RUNS
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return []
    except OSError as exc:
        raise StlcError(f"cannot read {path}: {exc.strerror or exc}") from None
    if data and not data.endswith(b"\n"):
        keep = data.rfind(b"\n") + 1
        print(f"warning: {path}: dropping an incomplete last line", file=sys.stderr)
        if repair:
            os.truncate(path, keep)
        data = data[:keep]
    rows, seen = [], set()
    for number, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
        row = _row(path, number, line)
        run = (row["cell"], row["seed_index"])
        if run in seen:
            raise StlcError(f"{path}:{number}: run {run[1]} of cell {run[0]} is stored twice")
        seen.add(run)
        rows.append(row)
    return rows


def _row(path: Path, number: int, line: str) -> dict[str, Any]:
    try:
        row = json.loads(line)
    except json.JSONDecodeError as exc:
        raise StlcError(
            f"{path}:{number}: not a row of a sweep store ({exc.msg})",
            hint="the store is written one whole line at a time; remove or fix this line",
        ) from None
    if not isinstance(row, dict) or any(k not in row for k in REQUIRED):
        raise StlcError(f"{path}:{number}: not a row of a sweep store (expected {list(REQUIRED)})")
    if not isinstance(row["cell"], str) or not isinstance(row["seed_index"], int):
        raise StlcError(f"{path}:{number}: not a row of a sweep store (bad cell or seed_index)")
    return row


class Store:
    """An open store: the directory locked, the rows read, appends fsync'ed."""

    def __init__(self, directory: Path, fd: int, rows: list[dict[str, Any]]) -> None:
        self.directory, self._fd = directory, fd
        self.rows = rows
        self.done: set[Run] = {(r["cell"], r["seed_index"]) for r in rows}

    def append(self, rows: list[dict[str, Any]]) -> None:
        """Append the rows of runs not stored yet, as whole lines, and fsync."""
        fresh = [r for r in rows if (r["cell"], r["seed_index"]) not in self.done]
        if not fresh:
            return
        data = "".join(json_text(r) + "\n" for r in fresh).encode("utf-8")
        try:
            written = os.write(self._fd, data)
            if written != len(data):  # a short write to a regular file: the disk is full
                raise OSError(28, "short write (is the disk full?)")
            os.fsync(self._fd)
        except OSError as exc:
            path = self.directory / RUNS
            raise StlcError(f"cannot write {path}: {exc.strerror or exc}") from None
        self.rows += fresh
        self.done |= {(r["cell"], r["seed_index"]) for r in fresh}


@contextmanager
def open_store(directory: Path) -> Iterator[Store]:
    """The store in `directory`, created if needed and locked against a second sweep (the lock
    of stlc run directories)."""
    with run_directory(directory, resume=True):
        rows = read_rows(directory, repair=True)
        path = directory / RUNS
        try:
            fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        except OSError as exc:
            raise StlcError(f"cannot write {path}: {exc.strerror or exc}") from None
        try:
            yield Store(directory, fd, rows)
        finally:
            os.close(fd)
