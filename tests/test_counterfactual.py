"""The product state's counterfactual learner (QLearningConfig.counterfactual, protocol `cfer`).

- off, the learner is what it was: the tables of a few runs on every state option hash to the
  values the kernel gave before counterfactual updates existed, and the exact checks of a run
  (which split its kernel calls) change nothing;
- on, the compiled kernel equals tests/reference_counterfactual.py (a dict learner drawing the
  same random numbers), Q values and visit counts bit for bit, backward and forward;
- it learns faster: on patrolling tau 10 delta 2 its greedy policy after 10^4 episodes is at
  0.95 of the optimum in every seed, where `long`'s is below 0.9 of it on average;
- the state options without machine states refuse it;
- a sweep's product-state rows carry the exact curve (the greedy policy's exact value at each
  check), whose first check at 0.95 of the optimum is Table II's ep95 on both states.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stlc.errors import ConfigError
from stlc.experiments.config import load_config
from stlc.experiments.run import prepare
from stlc.learn import checkpoint
from stlc.learn.config import QLearningConfig
from stlc.learn.evaluate import exact_value
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import TrainResult, next_check, train
from stlc.mdp import layout as L
from stlc.mdp import product_kernel as P
from stlc.paper.cfer_table import _aggregate, render
from stlc.sweep import load_sweep
from stlc.sweep.worker import Chunk, run_chunk
from tests.reference_counterfactual import reference_product_train
from tests.sweep_helpers import SPECS, write_sweep

CELLS = "specs/cfer/"

#: sha256 (first 16 hex digits) of keys, q, visits, acted and returns after 3000 / 2000
#: episodes with seed 3, from the kernel before counterfactual updates were added.
BEFORE = {
    (CELLS + "charging-grid5-tau5-delta1.toml", "product", "long", 3000): "591cd313a6794cd7",
    (CELLS + "patrolling-T5-grid5-tau5-delta0.toml", "product", "long", 3000): "9f33746253a8d36a",
    ("specs/patrol-1A.toml", "tau", "authors", 2000): "4cd868f4a1f873b0",
    ("specs/reach-2A.toml", "tau+time", "decay", 2000): "aa81e1ffba08136d",
}


def _digest(result: TrainResult) -> str:
    t, n = result.table, result.table.n
    h = hashlib.sha256()
    for a in (t.keys[:n], t.q[:n], t.visits[:n], t.acted[:n], result.returns):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize(("path", "state", "protocol", "episodes"), list(BEFORE))
def test_off_is_the_learner_as_it_was(path: str, state: str, protocol: str, episodes: int) -> None:
    e = prepare(load_config(path), state, protocol, episodes)
    assert not e.learning.counterfactual
    plain = train(e.mdp, e.learning, seed=3, progress=False, curve=False)
    assert _digest(plain) == BEFORE[(path, state, protocol, episodes)]
    checked: list[int] = []
    split = train(
        e.mdp,
        e.learning,
        seed=3,
        progress=False,
        curve=False,
        on_check=lambda done, _: checked.append(done),
    )
    assert _digest(split) == _digest(plain)
    assert checked == [*range(100, episodes + 1, 100)]


def test_check_grid() -> None:
    assert [next_check(e) for e in (0, 99, 100, 9900, 10_000, 10_999, 99_000, 100_000)] == [
        100,
        100,
        200,
        10_000,
        11_000,
        11_000,
        100_000,
        110_000,
    ]


def _as_states(result: TrainResult, mdp, config):
    """The kernel's table as the reference's dicts: (k, class code, M) -> Q row and visits."""
    t = mdp.tables(config)
    shift = int(t.ip[L.SHIFT_K])
    m = np.empty(mdp.delta + 1, dtype=np.int64)
    q, visits = {}, {}
    for r in range(result.table.n):
        a, b = (int(x) for x in result.table.keys[r])
        P.decode(t, b, m)
        state = (a >> shift, a & ((1 << shift) - 1), tuple(int(x) for x in m))
        q[state] = result.table.q[r].tolist()
        for action in range(mdp.world.n_actions):
            if result.table.visits[r, action] > 0:
                visits[(state, action)] = int(result.table.visits[r, action])
    return q, visits


@pytest.mark.parametrize(
    ("cell", "episodes", "forward"),
    [
        ("patrolling-T5-grid5-tau5-delta0", 80, False),  # G outer, delta 0, T 5
        ("charging-grid5-tau5-delta1", 300, False),  # F outer, delta 1, T 10
        ("charging-grid5-tau5-delta1", 300, True),  # forward updates, the alpha schedule
    ],
)
def test_kernel_is_the_reference(cell: str, episodes: int, forward: bool) -> None:
    e = prepare(load_config(CELLS + cell + ".toml"), "product", "cfer", episodes)
    config = e.learning
    if forward:
        config = replace(config, backward=False, alpha_visits_power=None, alpha0=0.5)
    assert config.counterfactual
    result = train(e.mdp, config, seed=7, progress=False, curve=False)
    q, visits, returns = reference_product_train(e.mdp, config, 7)
    got_q, got_visits = _as_states(result, e.mdp, config)
    assert got_q == q
    assert got_visits == visits
    assert result.returns.tolist() == returns
    # one update per step, and counterfactual ones on top
    assert result.table.visits.sum() > episodes * e.mdp.steps(config)


def _trained(e, seed: int) -> TrainResult:
    return train(e.mdp, e.learning, seed=seed, progress=False, curve=False)


def test_it_learns_faster_than_long() -> None:
    config = load_config(CELLS + "patrolling-grid5-tau10-delta2.toml")
    best = 0.999398  # max Pr[theta- >= 2] (docs/cfer.md)
    values = {}
    for protocol in ("long", "cfer"):
        e = prepare(config, "product", protocol, 10_000)
        values[protocol] = [exact_value(e.mdp, _trained(e, s).table, e.learning) for s in range(4)]
    # after 10^4 episodes every cfer seed is at 0.95 of the optimum, long on average below 0.9
    assert min(values["cfer"]) >= 0.95 * best
    assert np.mean(values["long"]) < 0.9 * best


def test_only_the_product_state_has_counterfactuals() -> None:
    config = load_config("specs/patrol-1A.toml")
    for state in ("tau", "tau+time"):
        e = prepare(config, state, "long", 10)
        with pytest.raises(ConfigError, match="counterfactual updates replay a step"):
            train(e.mdp, replace(e.learning, counterfactual=True), progress=False)
        with pytest.raises(ConfigError, match=re.escape(f"state {state!r} has none")):
            prepare(config, state, "cfer", 10)
    cfer = PROTOCOLS["cfer"]
    assert cfer == replace(
        PROTOCOLS["long"], counterfactual=True, episodes=100_000, episodes_per_state=4.0
    )


def test_product_rows_carry_the_exact_curve_that_table_ii_reads(tmp_path: Path) -> None:
    axes = {"learning.state": ["product"], "learning.protocol": ["long", "cfer"]}
    cell = "cfer/charging-grid5-tau5-delta1.toml"
    sweep = load_sweep(write_sweep(tmp_path, axes, seeds=1, configs=(cell,), episodes=300))
    rows = [run_chunk(Chunk(c, ((0, 11),)))[0] for c in sweep.cells]  # in this process
    assert [r["protocol"] for r in rows] == ["long", "cfer"]
    for row in rows:
        curve = row["exact_curve"]
        assert curve["episode"] == [100, 200, 300]
        assert curve["exact_value"][-1] == row["exact_value"]
        level = 0.95 * row["optimum_pr_robust"]
        hits = [
            e for e, v in zip(curve["episode"], curve["exact_value"], strict=True) if v >= level
        ]
        assert row["exact_episodes_to_095"] == (hits[0] if hits else None)
    path = Path(SPECS / cell)
    table = [
        _aggregate(r["cell"], path, r["protocol"], "product", [{**r, "exact_episodes_to_095": 200}])
        for r in rows
    ]
    assert [r["episodes_to_95"] for r in table] == [200, 200]
    result = {"seeds": 1, "cells": [], "rows": table, "ran": 1, "store": "s", "seconds": 0.0}
    text = render(result)
    assert text.startswith("Table II (1 seed per row,") and "(0 s, 1 new run, store s)" in text


def test_a_resumed_counterfactual_run_is_the_whole_run(tmp_path: Path) -> None:
    e = prepare(load_config(CELLS + "charging-grid5-tau5-delta1.toml"), "product", "cfer", 400)
    whole = train(e.mdp, e.learning, seed=2, progress=False)
    every = {"checkpoint": tmp_path / "ck.npz", "checkpoint_every": 100, "checkpoint_seconds": 0}
    train(e.mdp, e.learning, seed=2, stop_after=300, progress=False, **every)
    resumed = train(e.mdp, e.learning, seed=2, resume=True, progress=False, **every)
    assert _digest(resumed) == _digest(whole)  # the lists are rebuilt from the keys alike


def test_a_checkpoint_from_before_the_field_resumes(tmp_path: Path, monkeypatch) -> None:
    e = prepare(load_config(CELLS + "charging-grid5-tau5-delta1.toml"), "product", "long", 300)
    whole = train(e.mdp, e.learning, seed=2, progress=False)
    every = {"checkpoint": tmp_path / "ck.npz", "checkpoint_every": 100, "checkpoint_seconds": 0}
    written = checkpoint.asdict

    def before(config: QLearningConfig) -> dict:  # the config as it was written before the field
        return {k: v for k, v in written(config).items() if k != "counterfactual"}

    monkeypatch.setattr(checkpoint, "asdict", before)
    train(e.mdp, e.learning, seed=2, stop_after=200, progress=False, **every)
    monkeypatch.undo()
    assert "counterfactual" not in checkpoint.read_meta(every["checkpoint"])["config"]
    resumed = train(e.mdp, e.learning, seed=2, resume=True, progress=False, **every)
    assert _digest(resumed) == _digest(whole)
