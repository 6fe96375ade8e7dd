"""Tiny sweeps for the sweep tests: a few dozen episodes per run, so a sweep takes seconds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

SPECS = Path(__file__).resolve().parents[1] / "specs"


def write_sweep(
    directory: Path,
    axes: dict[str, list[Any]] | None = None,
    seeds: int = 2,
    configs: tuple[str, ...] = ("reach-1A.toml",),
    episodes: int = 60,
    extra: str = "",
) -> Path:
    """A sweep file in `directory` over the bundled configs with `axes` (plus few episodes and
    rollouts)."""
    axes = {"learning.episodes": [episodes], "evaluation.rollouts": [20], **(axes or {})}
    lines = [
        "[sweep]",
        f"configs = {json.dumps([str(SPECS / c) for c in configs])}",
        f"seeds = {seeds}",
        extra,
        "[sweep.axes]",
        *(f"{json.dumps(k)} = {json.dumps(v)}" for k, v in axes.items()),
    ]
    path = directory / "sweep.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows without their timing, in (cell, seed index) order: what must be bit-identical."""
    out = [{k: v for k, v in r.items() if k != "timing"} for r in rows]
    return sorted(out, key=lambda r: (r["cell"], r["seed_index"]))


def store_lines(directory: Path) -> list[dict[str, Any]]:
    text = (directory / "runs.jsonl").read_text(encoding="utf-8")
    return [json.loads(line) for line in text.splitlines()]


def processes_with(text: str) -> list[int]:
    """The ids of this machine's processes whose command line contains `text` (Linux)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmdline:
            out.append(int(entry.name))
    return out
