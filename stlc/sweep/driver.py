"""Running a sweep: validate every cell, open (and lock) the store, run the runs it does not hold
on a backend, and append each chunk's rows as they arrive."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from stlc.errors import StlcError
from stlc.gym import ppo
from stlc.jsontext import json_text
from stlc.sweep.backends import check_backend, run_chunks
from stlc.sweep.plan import check_cells, chunks
from stlc.sweep.store import RUNS, open_store
from stlc.sweep.sweepfile import Sweep
from stlc.sweep.worker import spec_digest


@dataclass(frozen=True)
class Outcome:
    rows: list[dict[str, Any]]
    """Every row of the store (of this sweep's cells and any other)."""
    ran: int
    """Runs this call ran (the others were in the store already)."""


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
    chunk: int | None = None,
    progress: bool | None = None,
) -> Outcome:
    """Run the sweep's runs that `out`/runs.jsonl does not hold yet; every cell is validated
    first, so that a bad cell stops the sweep before anything runs."""
    infos = check_cells(sweep)
    if backend == "local" and any(ppo.is_gym(cell.document) for cell in sweep.cells):
        ppo.check_available()  # else every PPO run would fail in turn, each stored as an error
    check_backend(backend)
    with open_store(Path(out)) as store:
        check_same(sweep, store.rows, Path(out))
        todo = chunks(infos, sweep.seeds, store.done, chunk)
        total = sum(len(c.runs) for c in todo)
        bar = _bar(total, progress)
        ran = 0
        try:
            for rows in run_chunks(todo, backend, jobs, address):
                store.append(rows)
                ran += len(rows)
                if bar is not None:
                    bar.update(len(rows))
        finally:
            if bar is not None:
                bar.close()
        return Outcome(rows=list(store.rows), ran=ran)


def check_same(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> None:
    """Refuse a store whose runs of a cell were made with another config or spec than the
    cell's now (an edited config file): resuming would mix two experiments under one key."""
    cells = {c.key: c for c in sweep.cells}
    for row in rows:
        cell = cells.get(row["cell"])
        if cell is None:
            continue
        document = json.loads(json_text(cell.document))
        if row.get("document") != document or row.get("spec_sha256") != spec_digest(cell):
            raise StlcError(
                f"{out / RUNS}: the runs of cell {cell.key} were made with another config or "
                "spec than the cell's now",
                hint="sweep into another --out, or remove that cell's rows to rerun it",
            )


def _bar(total: int, progress: bool | None) -> Any:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress or total == 0:
        return None
    return tqdm(total=total, unit="run", desc="sweep", leave=False)
