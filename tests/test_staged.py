"""phi's machine layered by sample (stlc.mdp.staged), built and minimised by compiled kernels,
against the numpy construction it replaced (tests/reference_staged.py: the same machine, class
for class, and bit-identical optima) and a literal dynamic program of E[rho_delta]
(tests/reference_rho_dp.py: no machine at all)."""

from __future__ import annotations

import dataclasses
import json
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.compiler.exact import compile_exact
from stlc.experiments.config import build_world, load_config, load_formula
from stlc.learn.optimum import optimum_value
from stlc.mdp import staged, tables
from stlc.mdp.machine import FormulaMachine, MachineTooLarge
from stlc.mdp.quotient import WindowQuotient
from stlc.mdp.staged import staged_machine, triple_limit
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import uniform_slip
from tests.reference_rho_dp import literal_rho_delta
from tests.reference_staged import reference_staged_machine
from tests.test_learn import brute_force
from tests.test_machine import _random_world, _spec


def isomorphic(a: WindowQuotient, b: WindowQuotient, bits: int) -> bool:
    """Whether two minimal machines are one up to the numbering of their classes: from the
    starts, every move has the same output and leads to paired classes of the same node."""
    if (
        a.n_classes != b.n_classes
        or a.start_mid != b.start_mid
        or a.start & ~(-1 << bits) != (b.start & ~(-1 << bits))
    ):
        return False
    pair = {a.start >> bits: b.start >> bits}
    todo = deque([a.start >> bits])
    while todo:
        x = todo.popleft()
        y = pair[x]
        if not np.array_equal(a.mids[x], b.mids[y]):
            return False
        ta, tb = a.trans[x], b.trans[y]
        if not np.array_equal(ta < 0, tb < 0) or not np.array_equal(
            ta % (1 << bits), tb % (1 << bits)
        ):
            return False
        for u, v in zip(ta[ta >= 0] >> bits, tb[tb >= 0] >> bits, strict=True):
            if int(u) not in pair:
                pair[int(u)] = int(v)
                todo.append(int(u))
            elif pair[int(u)] != int(v):
                return False
    return len(set(pair.values())) == len(pair)


def _same(world, objective, boolean) -> None:
    new = staged_machine(world, objective, boolean)
    old: FormulaMachine = reference_staged_machine(world, objective, boolean)
    bits = new.quotient.code_bits - max(1, (new.quotient.n_classes - 1).bit_length())
    assert new.pairs == old.pairs
    assert np.array_equal(new.values, old.values)
    assert isomorphic(new.quotient, old.quotient, bits)


CELLS = [
    "reach-2A",
    "patrol-2A",
    "cfer/patrolling-grid5-tau10-delta4",
    "cfer/charging-grid5-tau10-delta4",
    "cfer/patrolling-grid10-tau5-delta4",
]


@pytest.mark.parametrize("name", CELLS)
def test_the_compiled_machine_is_the_numpy_one(name, monkeypatch):
    """The same classes (up to numbering) and E[rho_delta] bit for bit (benchmarks/staged.py
    checks every bundled cell where the numpy construction fits)."""
    config = load_config(f"specs/{name}.toml")
    world, f = build_world(config), load_formula(config)
    objective = compile_exact(f, "2", config.delta)
    _same(world, objective, False)
    monkeypatch.setattr(tables, "optimum_machine", staged_machine)
    new = optimum_value(world, f, "2", config.delta)
    monkeypatch.setattr(tables, "optimum_machine", reference_staged_machine)
    assert new == optimum_value(world, f, "2", config.delta)


@settings(max_examples=25, deadline=None)
@given(
    sst.fragment_formulas(max_horizon=3, max_leaves=4),
    st.integers(2, 3),
    st.integers(0, 2**16),
    st.integers(0, 2),
)
def test_random_formulas_build_the_numpy_machine(phi, n, seed, delta):
    f = _spec(phi)
    world = _random_world(n, seed)
    for problem, boolean in (("1", True), ("2", False)):
        _same(world, compile_exact(f, problem, delta), boolean)


SPECS = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 3]\n"
    "spec patrol := G[0,3) (F[0,3) x > 2 & F[0,3) y > 2)\n"
    "spec uneven := G[0,2) (F[0,4) x > 2 & F[0,2) y > 2)\n"
    "spec charge := F[0,3) G[0,3) x > 1\n"
    "spec reach := F[0,3) F[0,4) y > 2\n"
)


def _labelled(seed: int):
    """A 3 x 3 grid whose x and y labels are random: rho takes many distinct values."""
    base = grid_world(3, (0, 0), uniform_slip(0.3))
    rng = np.random.default_rng(seed)
    return dataclasses.replace(base, labels=np.round(rng.random(base.labels.shape) * 3, 2))


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize(
    ("name", "delta"), [("patrol", 2), ("uneven", 3), ("charge", 2), ("reach", 2)]
)
def test_problem_2_over_the_layered_machine_is_the_literal_dynamic_program(
    name, delta, seed, monkeypatch
):
    """The follow-up's three task shapes, with rho of many values; e.g. merging a staircase's
    entries one sample early changes patrol's optimum by 0.03 (seed 0) and 0.11 (seed 1)."""
    world = _labelled(seed)
    monkeypatch.setattr(tables, "optimum_machine", staged_machine)
    got = optimum_value(world, SPECS[name], "2", delta)
    assert got == pytest.approx(literal_rho_delta(world, SPECS[name], delta), abs=1e-12)


def test_the_literal_dynamic_program_is_expectimax_over_histories():
    world = _labelled(0)
    f = stlc.loads_spec(
        "signal x in [0, 3], y in [0, 3]\nspec p := G[0,2) (F[0,2) x > 2 & F[0,3) y > 2)\n"
    )["p"]
    for delta in (0, 2):
        assert literal_rho_delta(world, f, delta) == pytest.approx(
            brute_force(world, f, "2", delta), abs=1e-12
        )


def test_the_triples_budget_follows_the_memory_limit(monkeypatch):
    """deliver's layered machine: 164915 triples over nodes of 8 successors at most."""
    config = load_config("specs/deliver.toml")
    world, f = build_world(config), load_formula(config)
    objective = compile_exact(f, "2", config.delta)
    monkeypatch.setenv("STLC_MAX_MEMORY", "64M")
    per_triple = staged.TRIPLE_BYTES + staged.MOVE_BYTES * 8
    assert triple_limit(8) == (32 << 20) // per_triple < 164915
    with pytest.raises(MachineTooLarge, match="half of STLC_MAX_MEMORY"):
        staged_machine(world, objective, False)
    monkeypatch.setenv("STLC_MAX_MEMORY", "128M")
    assert staged_machine(world, objective, False).pairs == 164915


def test_the_layered_machines_refusals_name_the_limit_they_passed(monkeypatch):
    """deliver: at 2M the memory's share caps one sample's states (not MAX_STATES); at 16G
    MAX_TRIPLES caps the triples (not the memory, which a larger STLC_MAX_MEMORY would not
    lift)."""
    config = load_config("specs/deliver.toml")
    world, f = build_world(config), load_formula(config)
    objective = compile_exact(f, "2", config.delta)
    monkeypatch.setenv("STLC_MAX_MEMORY", "2M")
    with pytest.raises(MachineTooLarge, match=r"states at sample \d+ \(1/8 of STLC_MAX_MEMORY\)"):
        staged_machine(world, objective, False)
    monkeypatch.setenv("STLC_MAX_MEMORY", "16G")
    monkeypatch.setattr(staged, "MAX_TRIPLES", 1000)
    with pytest.raises(MachineTooLarge, match=r"1000 reachable .* \(stlc.mdp.staged.MAX_TRIPLES\)"):
        staged_machine(world, objective, False)
    try:
        staged_machine(world, objective, False)
    except MachineTooLarge as exc:
        assert "STLC_MAX_MEMORY" not in exc.hint


def test_past_the_first_tries_the_layered_machine_is_built_within_its_budget(monkeypatch, capsys):
    """deliver (its layered machine 164915 triples, its time-free one 7542 pairs) with the first
    tries made too small: the run builds the layered machine, the dry run says it does not;
    where the budget is no larger than the first try, the optimum is not computed."""
    from stlc.cli import main

    config = load_config("specs/deliver.toml")
    world, f = build_world(config), load_formula(config)
    monkeypatch.setattr(tables, "optimum_machine", staged_machine)
    expected = optimum_value(world, f, "2", config.delta)
    monkeypatch.undo()
    monkeypatch.setattr(staged, "FREE_PAIRS", 1000)
    monkeypatch.setattr(staged, "FIRST_TRIPLES", 1000)
    monkeypatch.setattr(staged, "FALLBACK_PAIRS", 1000)
    assert optimum_value(world, f, "2", config.delta) == expected
    assert main(["optimum", "specs/deliver.toml", "--dry-run", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in out["programs"]] == [
        "deliver problem 1, delta 2",
        "deliver problem 1, delta 0",
    ]
    (unsized,) = out["not_sized"]
    assert unsized["name"] == "deliver problem 2, delta 2"
    assert "more than 1000 (sample, state, node) triples by sample" in unsized["reason"]
    assert main(["optimum", "specs/deliver.toml", "--dry-run"]) == 0
    assert "problem 2, delta 2: not sized by --dry-run: phi's" in capsys.readouterr().out
    monkeypatch.setattr(staged, "MAX_TRIPLES", 1000)
    assert main(["optimum", "specs/deliver.toml", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rho_delta"] is None


def test_the_plan_names_the_layered_machines_triples(monkeypatch, capsys):
    """The dry run's line for a program over the layered machine counts triples, not pairs."""
    from stlc.cli import main

    monkeypatch.setattr(staged, "FREE_PAIRS", 1000)  # deliver's Problem 2 takes the layered one
    assert main(["optimum", "specs/deliver.toml", "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    (two,) = [line for line in lines if "problem 2" in line]
    assert "164915 (sample, state, node) triples of phi's machine layered by sample" in two
    assert all("(state, node) pairs of phi's machine with" in line for line in lines if line != two)


def test_problem_2a_past_the_time_free_budget_trains_over_the_layered_machine(monkeypatch):
    """deliver's Problem 2 machine is 7542 pairs time-free: with the budget at 1000 the learner
    takes the layered machine (164915 triples), its plan says so, and the learned policy's
    exact value is at most the optimum and agrees with its sampled rollouts."""
    from stlc.experiments.run import prepare, run_experiment, train_plan
    from stlc.mdp import machine
    from stlc.report import train_plan_text

    monkeypatch.setattr(machine, "MAX_PAIRS", 1000)
    config = load_config("specs/deliver.toml")
    experiment = prepare(config, state="product", episodes=30_000)
    assert experiment.mdp.quotient is not None and experiment.mdp.quotient.layered
    text = train_plan_text(train_plan(experiment))
    assert "164915 (sample, state, node) triples of phi's machine layered by sample" in text
    result = run_experiment(experiment, seed=0, progress=False, curve=False)
    best = optimum_value(build_world(config), load_formula(config), "2", config.delta)
    value = result.evaluation.exact_value
    assert value is not None and value <= best + 1e-12
    assert abs(value - result.evaluation.metrics.mean_rho_delta) < 0.05
    monkeypatch.undo()  # within the time-free budget, the time-free machine as before
    assert not prepare(config, state="product", episodes=10).mdp.quotient.layered
    with pytest.raises(MachineTooLarge, match="layered by sample has more than 10 "):
        monkeypatch.setattr(machine, "MAX_PAIRS", 1000)
        monkeypatch.setattr(staged, "MAX_TRIPLES", 10)
        prepare(config, state="product", episodes=10)


def test_when_neither_machine_fits_the_learners_hint_names_the_memory_where_it_binds(
    monkeypatch,
):
    """deliver past the time-free budget at 2M: one sample's states fill 1/8 of the memory, so
    the hint says to raise STLC_MAX_MEMORY (it gave the time-free machine's hint alone)."""
    from stlc.experiments.run import prepare
    from stlc.mdp import machine

    monkeypatch.setattr(machine, "MAX_PAIRS", 1000)
    monkeypatch.setenv("STLC_MAX_MEMORY", "2M")
    with pytest.raises(MachineTooLarge, match="1/8 of STLC_MAX_MEMORY") as caught:
        prepare(load_config("specs/deliver.toml"), state="product", episodes=10)
    assert "raise STLC_MAX_MEMORY" in caught.value.hint
    assert caught.value.hint.startswith("Problem 1 (Boolean values) keeps the machine small")


def test_a_checkpoint_over_the_layered_machine_read_over_the_time_free_one_says_so(
    monkeypatch, tmp_path, capsys
):
    """Trained past the time-free budget (the layered machine), evaluated within it: refused,
    and the error names phi's machine among what differs (it named only the world, spec,
    problem or delta, all the same)."""
    from stlc.cli import main
    from stlc.mdp import machine

    out = tmp_path / "run"
    monkeypatch.setattr(machine, "MAX_PAIRS", 1000)
    assert main(["train", "specs/deliver.toml", "--episodes", "20", "--out", str(out)]) == 0
    monkeypatch.undo()
    capsys.readouterr()
    assert main(["eval", "specs/deliver.toml", str(out / "checkpoint.npz")]) == 1
    assert "or phi's machine (Problem 2A reads the time-free one" in capsys.readouterr().err


def test_where_neither_machine_fits_the_optimum_gives_both_refusals(monkeypatch, capsys):
    """deliver at 5M: the layered machine fills 1/8 of the memory at one sample and the
    time-free one (7542 pairs at 4G) its own share: the reason names both (it named only the
    layered one, as if the time-free machine had not been tried)."""
    from stlc.cli import main

    monkeypatch.setenv("STLC_MAX_MEMORY", "5M")
    config = load_config("specs/deliver.toml")
    world, f = build_world(config), load_formula(config)
    with pytest.raises(MachineTooLarge) as caught:
        staged.optimum_machine(world, compile_exact(f, "2", config.delta), False)
    message = caught.value.message
    assert "layered by sample has more than" in message and "(1/8 of STLC_MAX_MEMORY)" in message
    assert "; phi's window machine on this world has more than" in message
    # the time-free machine's store filled its memory share (it said "more than 100000 pairs")
    assert message.endswith(
        "machine states (1/4 of STLC_MAX_MEMORY; rho values over 23 distinct labellings)"
    )
    assert "raise STLC_MAX_MEMORY" in caught.value.hint
    assert main(["optimum", "specs/deliver.toml", "--dry-run", "--json"]) == 0
    (skipped,) = json.loads(capsys.readouterr().out)["not_computed"]
    assert skipped["reason"] == message
