"""Batched evaluation: a mapping of (N, T) arrays, or an (N, T, d) array with signals=, gives
(N,) values from the point functions and (N, T) from the `_signal` forms, equal to a loop of
single-trace calls; a single trace still gives Python scalars."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import stlc
from stlc import strategies as sst
from stlc.errors import TraceError
from stlc.semantics.api import satisfied_signal
from stlc.syntax.horizon import hrz

PHI = "G[0,10) (F[0,3) x > 0.5 & y < 0.8)"


def _rows(batch, i):
    return {k: v[i] for k, v in batch.items()}


def test_point_functions_give_one_value_per_trace():
    rng = np.random.default_rng(3)
    batch = {"x": rng.random((7, 30)), "y": rng.random((7, 30))}
    for t in (0, 5, 30 - stlc.hrz(PHI)):
        rho = stlc.robustness(PHI, batch, t)
        sat = stlc.satisfied(PHI, batch, t)
        theta = stlc.temporal_robustness(PHI, batch, t, side="right")
        delayed = stlc.delayed_robustness(PHI, batch, 3, t)
        assert rho.shape == sat.shape == theta.shape == delayed.shape == (7,)
        for i in range(7):
            one = _rows(batch, i)
            assert rho[i] == stlc.robustness(PHI, one, t)
            assert sat[i] == stlc.satisfied(PHI, one, t)
            assert theta[i] == stlc.temporal_robustness(PHI, one, t, side="right")
            assert delayed[i] == stlc.delayed_robustness(PHI, one, 3, t)
    single = _rows(batch, 0)
    assert type(stlc.robustness(PHI, single)) is float
    assert type(stlc.satisfied(PHI, single)) is bool
    assert type(stlc.temporal_robustness(PHI, single)) is float
    assert type(stlc.delayed_robustness(PHI, single, 2)) is float


def test_signal_forms_and_arrays_with_signals():
    rng = np.random.default_rng(4)
    stacked = rng.random((5, 25, 2))  # (N, T, d): rows of samples, columns x and y
    batch = {"x": stacked[..., 0], "y": stacked[..., 1]}
    rho = stlc.robustness_signal(PHI, stacked, signals=["x", "y"])
    assert rho.shape == (5, 25)
    assert np.array_equal(rho, stlc.robustness_signal(PHI, batch))
    assert np.array_equal(stlc.robustness(PHI, stacked, 2, signals=["x", "y"]), rho[:, 2])
    assert satisfied_signal(PHI, batch).shape == (5, 25)
    assert stlc.temporal_robustness_signal(PHI, batch).shape == (5, 25)
    assert stlc.delayed_robustness_signal(PHI, batch, 2).shape == (5, 25)
    # a 2-D array with signals= is one trace, as before
    assert type(stlc.robustness(PHI, stacked[0], signals=["x", "y"])) is float


@given(
    sst.formulas(("x", "y"), max_leaves=4, max_bound=3, past=True, functions=True),
    st.integers(1, 4),
    st.data(),
)
def test_batch_equals_a_loop_of_single_traces(phi, n, data):
    length = data.draw(st.integers(hrz(phi), hrz(phi) + 6))
    traces = [data.draw(sst.traces(("x", "y"), length, length)) for _ in range(n)]
    batch = {k: np.stack([tr[k] for tr in traces]) for k in ("x", "y")}
    t = data.draw(st.integers(0, length - hrz(phi)))
    assert stlc.robustness(phi, batch, t).tolist() == [stlc.robustness(phi, tr, t) for tr in traces]
    delayed = stlc.delayed_robustness(phi, batch, 2, t).tolist()
    assert delayed == [stlc.delayed_robustness(phi, tr, 2, t) for tr in traces]
    signal = stlc.robustness_signal(phi, batch)
    assert signal.tolist() == [stlc.robustness_signal(phi, tr).tolist() for tr in traces]


def test_bad_batches():
    with pytest.raises(TraceError, match="unequal lengths"):
        stlc.robustness(PHI, {"x": np.zeros((3, 20)), "y": np.zeros((3, 19))})
    with pytest.raises(TraceError, match="unequal shapes"):
        stlc.robustness(PHI, {"x": np.zeros((3, 20)), "y": np.zeros((2, 20))})
    with pytest.raises(TraceError, match="too short"):
        stlc.robustness(PHI, {"x": np.zeros((3, 5)), "y": np.zeros((3, 5))})
