"""The exact optimum by dynamic programming over the product state, with the known model.

max Pr[theta-(Phi) >= delta] (Problem 1), max E[rho_delta(Phi)] (Problem 2) and max Pr[sat],
each over all history-dependent policies: the product state (k, last hrz(phi) - 1 nodes,
M_0..M_delta) is a sufficient statistic, so backward induction over it is exact.

The layers are built by the compiled kernels of stlc.learn.optimum_kernel: a forward pass keeps only
the states reachable from the start under some action (two int64 codes each), a backward pass
computes the values from the last layer down. `plan` runs the forward pass alone and reports
the sizes, which is what `stlc optimum --dry-run` prints.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Protocol

from tqdm import tqdm

from stlc._arrays import IntArray
from stlc.compiler.exact import compile_exact
from stlc.errors import StlcError
from stlc.learn import optimum_kernel as D
from stlc.learn.config import QLearningConfig
from stlc.limits import memory_limit
from stlc.mdp.machine import FormulaMachine, MachineTooLarge
from stlc.mdp.staged import optimum_machine
from stlc.mdp.tables import LearningMDP, build_mdp
from stlc.spec import SpecFormula
from stlc.worlds.world import World

#: Bytes per state while a layer is built: its codes, the growing hash and its index.
BUILD_BYTES = 16 + 16 + 16
#: Bytes per state kept between the passes (codes) and per value (two layers at a time).
KEEP_BYTES = 16
VALUE_BYTES = 8 + 16


@dataclass(frozen=True)
class Optimum:
    """The three optima of a row over all history-dependent policies, under the known model."""

    pr_robust: float
    """max Pr[theta-(Phi) >= delta], Problem 1."""
    rho_delta: float | None
    """max E[rho_delta(Phi)], Problem 2; None where Problem 2's window machine (rho's values
    remembered over phi's windows) is larger than stlc builds, `rho_delta_issue` says why."""
    pr_sat: float
    """max Pr[s |= Phi] (Problem 1 with delta = 0)."""
    rho_delta_issue: str | None = None
    """Why `rho_delta` is None."""

    def to_json(self) -> dict[str, float | str | None]:
        """The JSON fields of `stlc optimum --json` (rho_delta_issue only when it is set)."""
        out = asdict(self)
        if out["rho_delta_issue"] is None:
            del out["rho_delta_issue"]
        return out


@dataclass(frozen=True)
class Plan:
    """The sizes of one dynamic program: states per layer (after pruning) and memory."""

    name: str
    world_nodes: int
    phi_windows: int
    phi_values: int
    horizon: int
    delays: int
    layer_states: tuple[int, ...]
    layered: bool = False  # phi_windows counts the layered machine's (sample, state, node) triples

    @property
    def states(self) -> int:
        return sum(self.layer_states)

    @property
    def peak_bytes(self) -> int:
        widest = max(self.layer_states)
        return KEEP_BYTES * self.states + (BUILD_BYTES + 2 * VALUE_BYTES) * widest


class Bar(Protocol):
    """What a progress callback returns: tqdm's interface."""

    def update(self, n: int) -> object: ...

    def close(self) -> None: ...


#: Called with a description and a number of layers, returns a Bar.
Progress = Callable[[str, int], Bar]


class _Silent:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _no_progress(desc: str, total: int) -> Bar:
    return _Silent()


def tqdm_progress(desc: str, total: int) -> Bar:
    """A tqdm bar on stderr that disappears when done."""
    bar: Bar = tqdm(total=total, desc=desc, unit="layer", leave=False)
    return bar


@contextmanager
def _bar(progress: Progress | None, desc: str, total: int) -> Iterator[Bar]:
    bar = (progress or _no_progress)(desc, total)
    try:
        yield bar
    finally:
        bar.close()


def _mdp(
    world: World, f: SpecFormula, problem: str, delta: int, prebuilt: FormulaMachine | None = None
) -> LearningMDP:
    # Problem 2's rho values are remembered over long windows: where phi's time-free machine is
    # large, its machine is layered by sample (stlc.mdp.staged)
    row = "1A" if problem == "1" else "2A"
    return build_mdp(
        world, f, row, delta, "product", staged=problem == "2", prebuilt=prebuilt, prior=False
    )


def _forward(mdp: LearningMDP, label: str, progress: Progress | None) -> list[IntArray]:
    """Every layer's unsettled reachable states, within the memory budget."""
    tables = mdp.tables(QLearningConfig())  # the tables alone: any config
    layers = [D.initial_state(tables)]
    kept = KEEP_BYTES
    with _bar(progress, f"{label}: layers", mdp.last) as bar:
        for k in range(mdp.last):
            room = (memory_limit() - kept) // BUILD_BYTES
            nxt, fits = D.forward_layer(tables, layers[-1], k, max(room, 0))
            if not fits:
                raise StlcError(
                    f"the dynamic program of '{mdp.formula.name}' outgrows the memory limit at "
                    f"layer {k + 1} of {mdp.last} ({sum(map(len, layers))} states so far)",
                    hint="use a smaller world, delta or horizon, or raise the limit, e.g. "
                    "STLC_MAX_MEMORY=16G",
                )
            layers.append(nxt)
            kept += KEEP_BYTES * len(nxt)
            bar.update(1)
    return layers


def _backward(
    mdp: LearningMDP, layers: list[IntArray], label: str, progress: Progress | None
) -> float:
    tables = mdp.tables(QLearningConfig())  # the tables alone: any config
    values = D.terminal_values(tables, layers[-1])
    with _bar(progress, f"{label}: values", mdp.last) as bar:
        for k in range(mdp.last - 1, -1, -1):
            values = D.backward_layer(tables, layers[k], k, layers[k + 1], values)
            layers[k + 1] = layers[k + 1][:0]  # the codes are no longer needed
            bar.update(1)
    return float(values[0])


def reachable_states(mdp: LearningMDP) -> int:
    """The states of a product-state MDP that the optimum's forward pass reaches unsettled: what
    a learner of that MDP must tell apart (within the memory budget)."""
    return sum(map(len, _forward(mdp, _label(mdp.formula, mdp.problem[0], mdp.delta), None)))


def plan_of(mdp: LearningMDP, layers: list[IntArray], name: str) -> Plan:
    return Plan(
        name=name,
        world_nodes=mdp.world.n_nodes,
        phi_windows=mdp.quotient.n_windows if mdp.quotient is not None else mdp.windows.count,
        phi_values=int(mdp.windows.values.shape[0]),
        horizon=mdp.last,
        delays=mdp.delta + 1,
        layer_states=tuple(len(x) for x in layers),
        layered=mdp.quotient is not None and mdp.quotient.layered,
    )


def _label(f: SpecFormula, problem: str, delta: int) -> str:
    return f"{f.name} problem {problem}, delta {delta}"


def plan(
    world: World, f: SpecFormula, problem: str, delta: int, progress: Progress | None = None
) -> Plan:
    """The sizes of the dynamic program of Problem 1 or 2 (the forward pass alone). Problem 2's
    machine is the run's, but for a layered machine past FIRST_TRIPLES triples and a time-free
    one past FALLBACK_PAIRS (stlc.mdp.staged.NotBuilt: the run builds the layered one)."""
    machine = None
    if problem == "2":
        objective = compile_exact(f, "2", delta)
        machine = optimum_machine(world, objective, False, dry_run=True)
    mdp = _mdp(world, f, problem, delta, machine)
    label = _label(f, problem, delta)
    return plan_of(mdp, _forward(mdp, label, progress), label)


def optimum_value(
    world: World,
    f: SpecFormula,
    problem: str,
    delta: int,
    progress: Progress | None = None,
    report: Callable[[Plan], None] | None = None,
) -> float:
    """The optimal value of the exact Problem 1 or 2 from the start; `report` sees the sizes
    after the forward pass, before the values are computed."""
    return _value(_mdp(world, f, problem, delta), progress, report)


def _value(
    mdp: LearningMDP, progress: Progress | None, report: Callable[[Plan], None] | None
) -> float:
    label = _label(mdp.formula, mdp.problem[0], mdp.delta)
    layers = _forward(mdp, label, progress)
    if report is not None:
        report(plan_of(mdp, layers, label))
    return _backward(mdp, layers, label, progress)


def _machine(mdp: LearningMDP) -> FormulaMachine | None:
    """The time-free machine an MDP of Problem 1 reads, for another delta's MDP."""
    if mdp.quotient is None:
        return None
    return FormulaMachine(mdp.quotient, mdp.windows.values, mdp.quotient.n_windows, 0)


def programs(delta: int) -> list[tuple[str, int]]:
    """The (problem, delta) of the three optima: Problem 1, Problem 2, and Pr[sat] (Problem 1
    with delta 0)."""
    return [("1", delta), ("2", delta), ("1", 0)]


def optimum(
    world: World,
    f: SpecFormula,
    delta: int,
    progress: Progress | None = None,
    report: Callable[[Plan], None] | None = None,
) -> Optimum:
    """The three optima; `progress` makes a bar per pass (see `tqdm_progress`), `report` sees
    each program's sizes before its values are computed."""
    boolean = _mdp(world, f, "1", delta)  # its machine serves Pr[sat] too: built once
    robust = _value(boolean, progress, report)
    rho: float | None = None
    issue = None
    try:
        rho = optimum_value(world, f, "2", delta, progress, report)
    except MachineTooLarge as exc:
        issue = exc.message
    sat = _value(_mdp(world, f, "1", 0, _machine(boolean)), progress, report)
    return Optimum(pr_robust=robust, rho_delta=rho, pr_sat=sat, rho_delta_issue=issue)
