"""The header of a compiled step reward: one frozen value, and the plug-in constants derived
from its fields.

A `RewardHeader` is what defines a step reward of Problem 1A or 2A: the problem, the formula,
its fragment's numbers, delta, beta, the signals and the normalisation. `Reward` (in process)
and a loaded `Plugin` are headers with window functions. Each field is one constant of the
plug-in module, named in upper case (`hrz_inner` -> `HRZ_INNER`), in the order of the fields;
`constants` writes them and `decoded` reads one back, by the field's type, so a new field is a
new constant without a list to keep in step.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Any

from stlc.compiler import degeneracy, runtime
from stlc.compiler.bounds import Bounds
from stlc.errors import StlcError
from stlc.syntax import ast as A
from stlc.syntax.parser import parse
from stlc.syntax.printer import to_text


@dataclass(frozen=True)
class RewardHeader:
    """What defines a compiled step reward: the constants of a plug-in, the fields of a Reward."""

    problem: str  # "1A" or "2A"
    name: str  # the formula's name in its spec
    formula: str  # Phi as written
    inner: A.Formula  # phi, its predicates inlined (in a plug-in: as text)
    outer: str  # "F" or "G"
    H: int
    hrz_inner: int  # hrz(phi)
    tau: int  # hrz(phi) + delta: the samples of a window
    delta: int
    beta: float
    signals: tuple[str, ...]  # the window's columns, in order
    rho_low: float  # the bounds of the argument: rb (1A) or min_d rho (2A)
    rho_high: float
    normalization: str  # "shift" or "none"
    offset: float  # c of exp(beta (x - c))

    @property
    def last(self) -> int:
        """T = H + hrz(phi) - 2: the index of the last sample, the actions of an episode."""
        return self.H + self.hrz_inner - 2

    def metadata(self) -> dict[str, Any]:
        """The constants of the plug-in module, one per field."""
        return constants(self)

    def reward_range(self) -> Bounds:
        """[low, high] of the step reward."""
        return runtime.reward_range(
            self.problem, self.outer, self.beta, self.rho_low, self.rho_high, self.offset
        )

    def shape(self) -> degeneracy.RewardShape:
        """What fixes the float64 values of the reward (for stlc.compiler.degeneracy)."""
        return degeneracy.RewardShape(
            self.name,
            self.problem,
            self.outer,
            self.beta,
            self.rho_low,
            self.rho_high,
            self.offset,
            self.normalization,
        )


#: The header's fields by the name of their plug-in constant, in order.
FIELDS: dict[str, dataclasses.Field[Any]] = {
    f.name.upper(): f for f in dataclasses.fields(RewardHeader)
}
_TYPES = typing.get_type_hints(RewardHeader)


def header_of(value: RewardHeader) -> RewardHeader:
    """The header of a `Reward` or `Plugin`, as a plain header value."""
    return RewardHeader(**{f.name: getattr(value, f.name) for f in FIELDS.values()})


def constants(header: RewardHeader) -> dict[str, Any]:
    """The plug-in constants of a header: each field, upper case, a formula as its text."""
    out: dict[str, Any] = {}
    for constant, field in FIELDS.items():
        value = getattr(header, field.name)
        out[constant] = to_text(value) if _TYPES[field.name] == A.Formula else value
    return out


def decoded(constant: str, value: object) -> Any:
    """A plug-in constant's literal value as its field holds it, or a `ValueError` that says
    what is wrong: the type its field declares (an int where a float is declared is taken, a
    bool never), a tuple of strings, or the text of a formula (parsed)."""
    kind = _TYPES[FIELDS[constant].name]
    if kind == A.Formula:
        if not isinstance(value, str):
            raise ValueError(f"{constant} has the wrong type {type(value).__name__}")
        try:
            return parse(value)
        except StlcError as exc:
            raise ValueError(f"{constant} is not a formula ({exc.message})") from None
    if kind == tuple[str, ...]:
        if not isinstance(value, tuple):
            raise ValueError(f"{constant} has the wrong type {type(value).__name__}")
        if not all(isinstance(s, str) for s in value):
            raise ValueError(f"{constant} is malformed: it must hold strings")
        return value
    accepted = (int, float) if kind is float else kind
    if isinstance(value, bool) or not isinstance(value, accepted):
        raise ValueError(f"{constant} has the wrong type {type(value).__name__}")
    return float(value) if kind is float else value
