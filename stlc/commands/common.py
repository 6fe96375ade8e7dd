"""What the subcommands share: usage errors, the output emitter, number types for argparse."""

from __future__ import annotations

import argparse
import functools
import importlib
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, overload

from stlc.learn.config import MAX_EPISODES
from stlc.limits import MAX_JOBS, MAX_SEEDS


class UsageError(Exception):
    """A usage error found after parsing: exit code 2, like argparse's own."""


def emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    """Print the payload as one line of JSON with --json, else the text."""
    from stlc.report import json_text

    print(json_text(payload) if args.json else text)


def number(kind: type, low: float, strict: bool, high: float = math.inf) -> Callable[[str], Any]:
    """An argparse type: a finite number of `kind` (int or float) >= low (> low if strict), and
    at most `high`."""
    noun = "an integer" if kind is int else "a finite number"
    words = f"{noun} {'>' if strict else '>='} {low:g}"
    if high < math.inf:
        top = str(int(high)) if kind is int else f"{high:g}"
        words = f"{noun} in [{low:g}, {top}]"

    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {words}, got {text!r}") from None
        if not math.isfinite(value) or value < low or (strict and value == low) or value > high:
            raise argparse.ArgumentTypeError(f"expected {words}, got {text:.40}")
        return value

    return convert


nonneg_int = number(int, 0, False)
positive_int = number(int, 1, False)
positive_float = number(float, 0, True)
#: Counts of seeds, worker processes and episodes, which a typo must not turn into 10^30.
seeds_int = number(int, 1, False, MAX_SEEDS)
jobs_int = number(int, 1, False, MAX_JOBS)
episodes_int = number(int, 1, False, MAX_EPISODES)


def check_backend(args: argparse.Namespace, command: str) -> None:
    """--address names a Ray cluster: with the local backend it would be silently unused."""
    if args.address is not None and args.backend != "ray":
        raise UsageError(f"stlc {command}: error: --address needs --backend ray")


def same_file(a: str, b: str) -> bool:
    """Whether two paths name one file (through links too)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


class TableChoices(Sequence[str]):
    """The keys of a table in another module as an argparse `choices`, read on first use: the
    CLI takes its choices from the table they name without importing that module (the learning
    stack, Ray's driver) until a command line uses the option or shows its help. Give the option
    a `metavar`: without one argparse formats the choices as it adds the option."""

    def __init__(self, module: str, table: str) -> None:
        self.module, self.table = module, table

    @functools.cached_property
    def _names(self) -> tuple[str, ...]:
        return tuple(getattr(importlib.import_module(self.module), self.table))

    @overload
    def __getitem__(self, index: int) -> str: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[str]: ...
    def __getitem__(self, index: int | slice) -> str | Sequence[str]:
        return self._names[index]

    def __len__(self) -> int:
        return len(self._names)


def add_backend_options(p: argparse.ArgumentParser) -> None:
    """--backend (the sweep driver's BACKENDS) and --address, as every command that runs
    experiments takes them."""
    p.add_argument(
        "--backend",
        choices=TableChoices("stlc.sweep.backends", "BACKENDS"),
        metavar="BACKEND",  # argparse would list the choices, importing the sweeps, at build time
        default="local",
        help="where runs go: %(choices)s (default %(default)s)",
    )
    p.add_argument(
        "--address", help="the Ray cluster (default RAY_ADDRESS, else a local Ray instance)"
    )
