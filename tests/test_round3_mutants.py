"""Tests that kill realistic one-point bugs in the code added last round, which the suite let
through: the window machine's value bound, the layered machine's summary of M_d, the online
monitor's delayed past-time windows."""

from __future__ import annotations

import numpy as np
import pytest

import stlc
from stlc.mdp.bounds import value_range
from stlc.worlds.grid import grid_world


def _values_on_random_windows(phi: str, windows: int = 300) -> np.ndarray:
    world = grid_world(4, (1, 1))
    rng = np.random.default_rng(0)
    paths = rng.integers(0, world.n_nodes, size=(windows, 8))
    return stlc.robustness_signal(phi, world.trace(paths)).ravel()


@pytest.mark.parametrize(
    "phi",
    [
        "(x > 3) U[1,3) (y > 0)",  # l lower than r: the until's low is l's
        "(x > 3) S[1,3) (y > 0)",
        # time-free sub-formulas are one leaf: the connectives' rules meet temporal operands
        "(F[0,2) x > 2) -> (G[0,2) y < 1)",  # max(-a, b): its low is max(-a_high, b_low)
        "!(F[0,2) x > 2) | (O[0,2) y < 1)",
        "(G[0,2) x > 1) <-> (F[0,3) y < 2)",
    ],
)
def test_the_value_range_holds_every_window(phi):
    world = grid_world(4, (1, 1))
    low, high = value_range(world, stlc.parse(phi))
    v = _values_on_random_windows(phi)
    assert low <= v.min() and v.max() <= high


def test_problem_2_layered_by_sample_updates_only_the_delays_that_count_the_window(
    monkeypatch,
):
    """A window some delay does not count must not raise that delay's M_d: the layered
    machine's optimum equals the window construction's (found by a wider search than the
    random property's)."""
    from tests.test_machine import _optima, _random_world, _spec

    f = _spec(stlc.parse("F[0,1) ((x < 0) U[1,2) (x < 0))"))
    world = _random_world(2, 0)
    new = _optima(world, f, 1, monkeypatch, oracle=False)
    assert new == _optima(world, f, 1, monkeypatch, oracle=True)
    assert new[1] == pytest.approx(-0.5277777777777777, abs=1e-12)


@pytest.mark.parametrize(
    ("phi", "x"),
    [
        ("O[1,3) x > 0", [1.0, -1, -1, -1, -1]),  # x(0) is in the windows of t = 1 and 2
        ("H[1,3) x > 0", [-1.0, 1, 1, 1, 1]),
        ("O[2,5) x > 0", [1.0, -1, -1, -1, -1, -1, -1]),
    ],
)
def test_a_purely_past_monitor_keeps_the_first_sample_in_its_delayed_window(phi, x):
    """With no delta a purely past formula has no padding steps: the monitor's window starts at
    sample 0 itself, which the offline semantics hold before the start."""
    from stlc.monitor.verdicts import Verdicts

    trace = {"x": np.array(x)}
    expected = stlc.robustness_signal(phi, trace)
    monitor = stlc.Monitor(phi)
    pushed = [monitor.push({"x": float(v)}) for v in x] + [monitor.finish()]
    np.testing.assert_array_equal(Verdicts.concat(pushed).robustness, expected)
    monitor = stlc.Monitor(phi)
    chunk = Verdicts.concat([monitor.push_many(trace), monitor.finish()])
    np.testing.assert_array_equal(chunk.robustness, expected)


def test_the_clamp_level_reads_only_the_delays_with_a_window_still_to_count():
    """Problem 2 layered by sample clamps under F to l, the least M_d of the delays whose last
    counted window (ends[d] = T - d) comes after sample t; after the last sample T none is left
    and nothing is clamped. A delay whose last window is t itself is out: counting it (`>=`)
    changes no l before T (its M_d is at least every smaller delay's) but clamps the states
    after T, which the optimum never reads, so only this direct check sees it."""
    from stlc.mdp.machine_kernel import level

    ends = np.array([5, 4, 3], dtype=np.int64)  # T = 5, delays 0..2
    row = np.array([0.5, 1.0, 2.0])  # M_d: a larger delay has counted more windows so far
    for t in range(6):
        still = [row[d] for d in range(3) if ends[d] > t]
        assert level(row, 0, 3, t, False, ends) == (min(still) if still else -np.inf)
    assert level(row, 0, 3, 5, False, ends) == -np.inf
    assert level(row, 0, 1, 5, True, ends) == 0.5  # under G: m, the min so far
