"""The formula's window machine (stlc.mdp.machine) against the window construction it replaces.

The window construction (every reachable window of hrz(phi) - 1 nodes, minimised) is kept as
the oracle: on every world and formula where both fit, the two minimal machines have the same
classes and give bit-identical optima. A formula outside the F/G[0,H) fragment is checked
against brute-force expectimax over whole histories.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.compiler.exact import compile_exact
from stlc.experiments.config import build_world, load_config, load_formula
from stlc.learn.optimum import optimum_value
from stlc.mdp import tables
from stlc.mdp.machine import FormulaMachine, formula_machine
from stlc.mdp.quotient import minimise
from stlc.mdp.staged import optimum_machine, staged_machine
from stlc.mdp.windows import phi_windows
from stlc.spec import SpecFormula
from stlc.syntax import ast as A
from stlc.syntax.horizon import hrz
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import uniform_slip
from tests.test_learn import brute_force

BUNDLED = ["reach-1A", "reach-2A", "patrol-1A", "patrol-2A", "deliver", "corridor"]


def window_machine(world, phi, boolean) -> FormulaMachine:
    """The oracle: phi on every reachable window, then Moore's minimisation of the windows."""
    atoms, variables = A.names(phi)
    signals = tuple(s for s in world.signals if s in atoms | variables)
    windows = phi_windows(world, phi, signals, hrz(phi), boolean)
    q = minimise(world, windows)
    return FormulaMachine(q, windows.values, q.n_windows, q.n_windows)


def _optima(world, f, delta, monkeypatch, oracle, staged=True):
    """The three optima, by the window oracle, or by the machines (Problem 2's layered by
    sample, stlc.mdp.staged, unless not `staged`)."""
    if oracle:
        monkeypatch.setattr(tables, "formula_machine", window_machine)
        monkeypatch.setattr(
            tables, "optimum_machine", lambda w, o, b: window_machine(w, o.inner, b)
        )
    else:
        monkeypatch.setattr(tables, "formula_machine", formula_machine)
        monkeypatch.setattr(
            tables, "optimum_machine", staged_machine if staged else optimum_machine
        )
    return [optimum_value(world, f, p, d) for p, d in (("1", delta), ("2", delta), ("1", 0))]


@pytest.mark.parametrize("name", BUNDLED)
def test_the_machine_has_the_classes_of_the_minimised_windows(name):
    config = load_config(f"specs/{name}.toml")
    world, f = build_world(config), load_formula(config)
    phi = compile_exact(f, "1", config.delta).inner
    for boolean in (True, False):
        new, old = formula_machine(world, phi, boolean), window_machine(world, phi, boolean)
        assert new.quotient.n_classes == old.quotient.n_classes
        assert np.array_equal(new.values, old.values)
        assert new.quotient.start_mid == old.quotient.start_mid


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_optima_are_bit_identical_to_the_window_construction(name, monkeypatch):
    config = load_config(f"specs/{name}.toml")
    world, f = build_world(config), load_formula(config)
    # deliver's machine layered by sample has 164915 triples (its time-free one 7542 pairs)
    new = _optima(world, f, config.delta, monkeypatch, oracle=False, staged=name != "deliver")
    old = _optima(world, f, config.delta, monkeypatch, oracle=True)
    assert new == old


def test_table_i_optima_are_the_published_ones():
    """The four optima of Table I's rows, as stlc reported them before the machine existed."""
    expected = {
        "reach-1A": (0.9999998415880589, 1.4999602438831265),
        "patrol-1A": (0.5393408387812788, 0.039064536037417774),
    }
    for name, (robust, rho) in expected.items():
        config = load_config(f"specs/{name}.toml")
        world, f = build_world(config), load_formula(config)
        assert optimum_value(world, f, "1", config.delta) == pytest.approx(robust, abs=1e-12)
        assert optimum_value(world, f, "2", config.delta) == pytest.approx(rho, abs=1e-12)


def _spec(phi: A.Formula) -> SpecFormula:
    return stlc.loads_spec(f"signal x in [-4, 4], y in [-4, 4]\nspec s := {stlc.to_text(phi)}")["s"]


def _random_world(n: int, seed: int):
    rng = np.random.default_rng(seed)
    blocked = [
        (i, j) for i in range(n) for j in range(n) if (i, j) != (0, 0) and rng.random() < 0.2
    ]
    return grid_world(n, (0, 0), uniform_slip(0.25), obstacles=blocked)


@settings(max_examples=25)
@given(
    sst.fragment_formulas(max_horizon=3, max_leaves=4),
    st.integers(2, 3),
    st.integers(0, 2**16),
    st.integers(0, 2),
)
def test_random_fragment_formulas_agree_with_the_window_construction(phi, n, seed, delta):
    f = _spec(phi)
    if f.hrz > 9:  # keep the window oracle small
        return
    world = _random_world(n, seed)
    inner = compile_exact(f, "1", delta).inner
    for boolean in (True, False):
        new, old = formula_machine(world, inner, boolean), window_machine(world, inner, boolean)
        assert new.quotient.n_classes == old.quotient.n_classes
        assert np.array_equal(new.values, old.values)
    with pytest.MonkeyPatch.context() as mp:
        assert _optima(world, f, delta, mp, False) == _optima(world, f, delta, mp, True)


COMBOS = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 3]\npred Goal := 2 < x < 3 & 2 < y < 3\n"
    "pred Home := 0 < x < 1 & 0 < y < 1\n"
    "spec both := F[0,3) Goal & G[0,4) !(x > 1 & y < 1)\n"
    "spec guard := !Goal U[0,4) (Goal & F[1,3) Home)\n"
    "spec late := F[1,4) G[0,2) Goal | G[0,2) Home\n"
    "spec lately := F[0,5) (Goal & !(x > 1) S[1,4) Home)\n"
    "spec recall := G[0,4) (O[0,3) Home | H Goal) & F[2,5) (Goal & O Home)\n"
    "spec ever := F[0,5) (Goal & (y < 2) S Home) | F[0,3) H[1,3) Home\n"
)


@pytest.mark.parametrize("name", ["both", "guard", "late", "lately", "recall", "ever"])
@pytest.mark.parametrize(("problem", "delta"), [("1", 1), ("2", 1), ("1", 0)])
def test_any_bounded_formula_is_optimised_exactly(name, problem, delta):
    """Beyond the fragment: a Boolean combination, an outer until, an outer F[1,4)."""
    world = grid_world(3, (0, 0), uniform_slip(0.3))
    f = COMBOS[name]
    assert f.fragment is None
    assert np.isclose(
        optimum_value(world, f, problem, delta), brute_force(world, f, problem, delta)
    )


def test_formulas_outside_the_fragment_train_in_the_product_state():
    from stlc.learn.evaluate import evaluate
    from stlc.learn.protocols import PROTOCOLS
    from stlc.learn.qlearning import train

    world = grid_world(3, (0, 0), uniform_slip(0.1))
    mdp = tables.build_mdp(world, COMBOS["both"], "1A", 1, "product")
    config = PROTOCOLS["long"]
    result = train(mdp, replace(config, episodes=3000), seed=0)
    report = evaluate(mdp, result.table, config, n=200, seed=0)
    best = optimum_value(world, COMBOS["both"], "1", 1)
    assert report.exact_value >= 0.9 * best


def test_the_tau_states_still_need_the_fragment():
    world = grid_world(3, (0, 0), uniform_slip(0.3))
    with pytest.raises(stlc.StlcError, match="product state takes any bounded formula"):
        tables.build_mdp(world, COMBOS["both"], "1A", 1, "tau")


def test_tau_twenty_on_a_ten_by_ten_grid_is_built_without_windows():
    """`F[0,20) A` needs only how long ago A held: the windows of 20 nodes over 100 nodes would
    need 133-bit codes, the machine has 21 states."""
    world = grid_world(10, (3, 1), uniform_slip(0.1))
    f = stlc.loads_spec(
        "signal x in [0, 10], y in [0, 10]\npred A := 6 < x < 10 & 0 < y < 4\n"
        "spec r := F[0,10) F[0,20) A\n"
    )["r"]
    machine = formula_machine(world, compile_exact(f, "1", 4).inner, True)
    assert machine.states == 21
    assert optimum_value(world, f, "1", 4) == pytest.approx(1.0)


def test_an_optimum_whose_problem_2_machine_is_too_large_reports_why(monkeypatch, capsys):
    """Problem 1 and Pr[sat] still come out; rho_delta is null with the reason, never a hang."""
    from stlc.cli import main
    from stlc.mdp import machine, staged

    monkeypatch.setattr(machine, "MAX_PAIRS", 1000)  # Problem 1: 526 pairs, 2: 7542
    monkeypatch.setattr(staged, "MAX_TRIPLES", 1000)  # Problem 2 layered by sample: 164915
    assert main(["optimum", "specs/deliver.toml", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rho_delta"] is None and "(sample, state, node) triples" in out["rho_delta_issue"]
    assert out["pr_robust"] == pytest.approx(0.7667633719821708, abs=1e-12)
    assert main(["optimum", "specs/deliver.toml"]) == 0
    assert "max E[rho_delta]       not computed: phi's window machine" in capsys.readouterr().out
    assert main(["optimum", "specs/deliver.toml", "--dry-run", "--json"]) == 0
    plans = json.loads(capsys.readouterr().out)
    assert len(plans["programs"]) == 2 and plans["not_computed"][0]["name"].endswith(
        "problem 2, delta 2"
    )


def test_problem_2_falls_back_to_the_time_free_machine_past_the_layered_budget(monkeypatch):
    """Where the layered machine passes its budget but the time-free one fits, the optimum is
    still computed (deliver: 164915 triples layered, 7542 pairs time-free)."""
    from stlc.mdp import staged

    config = load_config("specs/deliver.toml")
    world, f = build_world(config), load_formula(config)
    expected = optimum_value(world, f, "2", config.delta)
    monkeypatch.setattr(staged, "FREE_PAIRS", 1000)
    monkeypatch.setattr(staged, "MAX_TRIPLES", 1000)
    assert optimum_value(world, f, "2", config.delta) == expected


@pytest.mark.parametrize(("text", "word"), [("F[0,3) x > 9", "fails"), ("G[0,3) x > -1", "holds")])
def test_a_task_phi_cannot_change_on_the_world_is_warned(text, word):
    """phi with one value on every window the world can produce: nothing to learn, said aloud."""
    world = grid_world(3, (0, 0), uniform_slip(0.3))
    f = stlc.loads_spec(f"signal x in [0, 3], y in [0, 3]\nspec s := {text}")["s"]
    for state in ("product", "tau"):
        with pytest.warns(stlc.StlcWarning, match=f"phi {word} on every window"):
            tables.build_mdp(world, f, "1A", 1, state)


PRIORS = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 3]\npred Goal := 2 < x < 3 & 2 < y < 3\n"
    "spec reach := F[0,3) G[0,2) Goal\nspec stay := G[0,3) F[0,2) !Goal\n"
    "spec far := F[0,3) x > 2\n"  # only the last window (two moves away) can hold
    "spec climb := G[0,3) F[0,2) x > 1\n"  # the first window binds: at most 0.5
)


@pytest.mark.parametrize("name", ["reach", "stay", "far", "climb"])
@pytest.mark.parametrize("delta", [0, 1, 2])
def test_the_optimistic_prior_is_the_optimum_when_nothing_slips(name, delta):
    """The product learner's prior (stlc.mdp.quotient.best_case: the best value of phi's counted
    windows still reachable in the graph) bounds the value from above; with no slip and no delay,
    where the graph is the whole model and one window sequence counts, it is the optimum itself
    (with delays it is looser: one best case serves every delay)."""
    from stlc.worlds.slip import no_slip

    f = PRIORS[name]
    for slip, tight in ((no_slip(), True), (uniform_slip(0.3), False)):
        world = grid_world(3, (0, 0), slip)
        mdp = tables.build_mdp(world, f, "2A", delta, "product")
        q = mdp.quotient
        bits = q.code_bits - max(1, (q.n_classes - 1).bit_length())
        best = int(mdp.best[0, q.start >> bits])
        maximum = mdp.objective.outer == "F"
        identity = 0 if maximum else mdp.windows.values.shape[0] + 1
        m = [q.start_mid if mdp.active[0, d] else identity for d in range(delta + 1)]
        bound = min((max(x, best) if maximum else min(x, best)) for x in m)
        prior = float(mdp.terminal_by_mid[bound])
        value = optimum_value(world, f, "2", delta)
        assert prior >= value - 1e-12
        if tight and delta == 0:
            assert prior == value
