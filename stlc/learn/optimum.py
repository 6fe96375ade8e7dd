"""The exact optimum by dynamic programming over the product state, with the known model.

max Pr[theta-(Phi) >= delta] (Problem 1), max E[rho_delta(Phi)] (Problem 2) and max Pr[sat],
each over all history-dependent policies: the product state (k, last hrz(phi) nodes, M) is a
sufficient statistic, so backward induction over it is exact.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from stlc.spec import SpecFormula
from stlc.compiler.exact import compile_exact
from stlc.learn.product import optimal_values, product_tables
from stlc.learn.tables import build_window_tables
from stlc.worlds.world import World


@dataclass(frozen=True)
class Optimum:
    pr_robust: float
    rho_delta: float
    pr_sat: float

    def to_json(self) -> dict[str, float]:
        return asdict(self)


def optimum_value(world: World, f: SpecFormula, problem: str, delta: int) -> float:
    """The optimal value of the exact Problem 1 or 2 from the start."""
    objective = compile_exact(f, problem, delta)
    base = build_window_tables(world, objective.hrz_inner, objective.last, timed=True)
    values, _ = optimal_values(product_tables(base, world, objective))
    return float(values[0])


def optimum(world: World, f: SpecFormula, delta: int) -> Optimum:
    return Optimum(
        pr_robust=optimum_value(world, f, "1", delta),
        rho_delta=optimum_value(world, f, "2", delta),
        pr_sat=optimum_value(world, f, "1", 0),
    )
