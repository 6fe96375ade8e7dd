"""The follow-up's learners as named protocols of the flag state, with their hyper-parameters.

A `FlagProtocol` holds every hyper-parameter of the authors' configs (docs/cfer.md): learning
rate 0.01 (constant: its decay goes from 0.01 to 0.01), gamma 0.999, epsilon 0.99 -> 0.01 with
decay 400 episodes (1000 in the `02` configs), 4000 episodes (10000 in `02`), buffer 1000,
batch 64, replay every 4 steps, episodes of H = T + tau steps. `counterfactuals` chooses the
flag combinations CFER replays: "faithful" as coded (every inner flag in 0..tau-1, so the
value tau is skipped, times every g in -1..delta, reachable or not) or "corrected" (flags in
0..tau and only the g values the flags allow: g >= 0 where phi holds, g = -1 where it fails).

The named protocols of `state = "flag"` (`FLAG_PROTOCOLS`): `naive`, `naiveER` and `cfer` as
the authors ran them, and `cfer-corrected`, CFER with the corrected counterfactuals. A config's
[learning] may override any field; `authors_protocol` gives the config a script ran (charging
on the 10 x 10 grid ran `charging02`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from stlc.errors import ConfigError, StlcError

#: The learners, as the kernel numbers them (stlc.learn.flag_learn_kernel).
LEARNERS = ("naive", "naiveER", "cfer")
COUNTERFACTUALS = ("faithful", "corrected")
#: Episodes at most (each check of the exact curve is a dynamic program).
MAX_FLAG_EPISODES = 10**7


@dataclass(frozen=True)
class FlagProtocol:
    """One learner of the follow-up with its hyper-parameters."""

    algorithm: str = "cfer"
    """naive, naiveER or cfer."""
    episodes: int = 4000
    lr: float = 0.01
    gamma: float = 0.999
    eps_start: float = 0.99
    eps_end: float = 0.01
    eps_decay: float = 400.0
    """Episodes of the exponential decay eps_end + (eps_start - eps_end) exp(-i / eps_decay)."""
    buffer_size: int = 1000
    batch: int = 64
    period: int = 4
    """Replay at steps 0, period, 2 period, ... of every episode."""
    counterfactuals: str = "faithful"
    """Which flag combinations CFER replays: 'faithful' or 'corrected' (module docstring)."""
    check_every: int = 100
    """Episodes between exact values of the greedy policy (the learning curve; not the
    authors': they never evaluate during training); 0 for none."""

    def __post_init__(self) -> None:
        if self.algorithm not in LEARNERS:
            raise StlcError(f"unknown learner {self.algorithm!r} (expected {list(LEARNERS)})")
        if self.counterfactuals not in COUNTERFACTUALS:
            raise StlcError(f"counterfactuals must be one of {list(COUNTERFACTUALS)}")
        for name in ("episodes", "buffer_size", "batch", "period", "check_every"):
            value = getattr(self, name)
            least = 0 if name == "check_every" else 1
            if not _int(value) or not least <= value <= MAX_FLAG_EPISODES:
                raise StlcError(
                    f"{name} must be an integer in [{least}, {MAX_FLAG_EPISODES}], got {value!r}"
                )
        for name in ("lr", "gamma", "eps_start", "eps_end"):
            value = getattr(self, name)
            if not _number(value) or not 0 <= value <= 1:
                raise StlcError(f"{name} must be a number in [0, 1], got {value!r}")
        if not _number(self.eps_decay) or not self.eps_decay > 0:
            raise StlcError(f"eps_decay must be a number > 0, got {self.eps_decay!r}")


def _int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


FLAG_PROTOCOLS: dict[str, FlagProtocol] = {
    "naive": FlagProtocol("naive"),
    "naiveER": FlagProtocol("naiveER"),
    "cfer": FlagProtocol("cfer"),
    "cfer-corrected": FlagProtocol("cfer", counterfactuals="corrected"),
}
#: The protocol of `state = "flag"` when a config names none.
DEFAULT_FLAG_PROTOCOL = "cfer"


def authors_protocol(algorithm: str, task: str, grid: int) -> FlagProtocol:
    """The config the authors' scripts ran: charging on grid 10 used `charging02` (10000
    episodes, epsilon decay 1000); every other T = 10 cell the `01` values."""
    base = FlagProtocol(algorithm=algorithm)
    if task == "charging" and grid == 10:
        return replace(base, episodes=10000, eps_decay=1000.0)
    return base


def named_protocol(name: str, task: str, grid: int) -> FlagProtocol:
    """A named flag protocol with the values the authors' script of `task` on `grid` ran."""
    chosen = FLAG_PROTOCOLS[name]
    base = authors_protocol(chosen.algorithm, task, grid)
    return replace(base, counterfactuals=chosen.counterfactuals)


def check_overrides(values: dict[str, Any], where: str) -> dict[str, Any]:
    """[learning] overrides of a flag protocol: known fields of valid values, else a
    ConfigError naming `where` and the key."""
    known = [f.name for f in fields(FlagProtocol) if f.name != "algorithm"]
    extra = sorted(set(values) - set(known))
    if extra:
        raise ConfigError(
            f"{where}: unknown keys {', '.join(extra)} for state 'flag' "
            f"(known: {', '.join(sorted(known))})",
            hint="the flag state's learners take the follow-up's hyper-parameters "
            "(docs/cfer.md); the tau and product states' keys do not apply",
        )
    try:
        replace(FlagProtocol(), **values)
    except StlcError as exc:
        raise ConfigError(f"{where}: {exc.message}") from None
    return dict(values)
