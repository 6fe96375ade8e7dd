"""Size limits: what a computation will allocate is estimated before it is allocated.

Every allocation that grows with user input (world sizes, horizons, window codes, learning
tables, episodes, rollouts, dynamic-programming layers, files read) is checked against one
budget first, and refused with a message that names the estimate, the limit and how to raise
it. The budget is STLC_MAX_MEMORY bytes (suffixes K, M, G, T, an optional B; default 4G): a
finite size of at least one byte, else an StlcError.
"""

from __future__ import annotations

import itertools
import math
import os
import re

from stlc.errors import StlcError

DEFAULT_MEMORY = 4 << 30
#: The most steps an episode (learning, rollouts, dynamic programming) may have.
MAX_STEPS = 10_000
#: The largest spec file, experiment config and trace file read.
MAX_SPEC_BYTES = 16 << 20
MAX_CONFIG_BYTES = 16 << 20
MAX_TRACE_BYTES = 2 << 30
#: The largest formula, counted as a tree (after inlining predicates, or of an AST built by
#: hand that shares sub-formulas): every pass that reads a formula as a tree is linear in it.
MAX_NODES = 100_000
#: The most tokens (names, numbers, operators; comments not counted) a spec text may have,
#: counted before it is parsed: a formula of MAX_NODES nodes is written in fewer, and parsing
#: takes time and memory in proportion to them.
MAX_TOKENS = 2 * MAX_NODES
#: The largest delay bound delta: a time bound, as the interval bounds of a formula are
#: (stlc.syntax.parser.MAX_BOUND). An experiment's delta is at most MAX_STEPS.
MAX_DELTA = 10**9

#: Seeds of a row or a sweep's cell at most (a typo such as 10000000 is refused, not planned).
MAX_SEEDS = 100_000
#: Worker processes at most.
MAX_JOBS = 1024

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def memory_limit() -> int:
    """The budget in bytes: STLC_MAX_MEMORY (a size such as 512M, 8G or 1.5G), else 4 GiB."""
    raw = os.environ.get("STLC_MAX_MEMORY", "")
    if not raw.strip():
        return DEFAULT_MEMORY
    text = raw.strip().upper()
    number = text.removesuffix("B")  # "B" alone is no size, not the default
    unit = number[-1] if number and number[-1] in _UNITS else ""
    digits = number[: len(number) - len(unit)]
    try:
        value = float(digits) * _UNITS[unit]
    except ValueError:
        value = math.nan
    if not digits or not math.isfinite(value):
        raise StlcError(
            f"STLC_MAX_MEMORY must be a size such as 512M or 8G, got {raw.strip()!r:.40}",
            hint="a number of bytes with an optional suffix K, M, G or T (B is optional)",
        )
    if value < 1:
        raise StlcError(f"STLC_MAX_MEMORY must be at least 1 byte, got {raw.strip()!r:.40}")
    return int(value)


def size_text(n: float) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n:.0f} B"


def check_memory(what: str, nbytes: float, advice: str = "") -> None:
    """Refuse `what` when it would need more than the budget."""
    limit = memory_limit()
    if nbytes > limit:
        raise StlcError(
            f"{what} would need about {size_text(nbytes)}, more than the limit of "
            f"{size_text(limit)}",
            hint=(advice + "; or " if advice else "")
            + f"raise the limit, e.g. STLC_MAX_MEMORY={enough(nbytes)}",
        )


def enough(nbytes: float) -> str:
    """A budget of at least `nbytes`, as STLC_MAX_MEMORY reads it: 16G, or the power of two
    of gibibytes (tebibytes past 1024G) that holds `nbytes`."""
    gib = max(16, 1 << max(0, math.ceil(math.log2(max(nbytes, 1) / (1 << 30)))))
    return f"{gib}G" if gib < 1024 else f"{math.ceil(gib / 1024)}T"


def check_steps(what: str, steps: int) -> None:
    """Refuse episodes longer than MAX_STEPS."""
    if steps > MAX_STEPS:
        raise StlcError(
            f"{what} has {steps} steps per episode, more than the {MAX_STEPS} stlc handles",
            hint="shorten the formula's horizon (the H of F[0,H) / G[0,H) and its windows)",
        )


#: Float copies per sample of a rollout that the metrics make besides those of its signals and
#: formula nodes (measured with tracemalloc on the bundled configs; the estimate is within 10 %).
ROLLOUT_COPIES = 22


def rollouts_bytes(n: int, steps: int, n_signals: int, formula_nodes: int = 0) -> int:
    """The bytes of `n` rollouts of `steps` steps and of their metrics: the paths, the traces,
    and a few float arrays of the trace's shape per node of the formula (the batch semantics
    keep each node's signal, and theta's passes several)."""
    copies = ROLLOUT_COPIES + 2 * n_signals + 6 * formula_nodes
    return n * (steps + 1) * 8 * copies


def check_rollouts(n: int, steps: int, n_signals: int, formula_nodes: int = 0) -> None:
    """Refuse `n` evaluation rollouts of `steps` steps over `n_signals` signals, scored by a
    formula of `formula_nodes` nodes, when they would not fit: the one estimate, so that
    `stlc train` refuses a run before it trains, not after."""
    need = rollouts_bytes(n, steps, n_signals, formula_nodes)
    check_memory(f"{n} rollouts", need, "evaluate with fewer rollouts")


_TOKEN = re.compile(r"#[^\n]*|[A-Za-z_0-9.]+|[^\sA-Za-z_0-9.#]")


def check_tokens(text: str, where: str) -> str:
    """`text`, if it has at most MAX_TOKENS tokens: checked before the parser sees it; the
    count stops at the limit, so a text of any size is refused in time linear in the limit."""
    tokens = (m for m in _TOKEN.finditer(text) if m.group()[0] != "#")
    if next(itertools.islice(tokens, MAX_TOKENS, None), None) is not None:
        raise StlcError(
            f"{where} has more than {MAX_TOKENS} tokens ({len(text)} characters): too large "
            "to parse (stlc.limits.MAX_TOKENS)",
            hint="split the spec, or name repeated parts with pred definitions",
        )
    return text
