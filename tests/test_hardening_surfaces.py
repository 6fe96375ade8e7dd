"""The surfaces added last: messages that name the real cause (monitor budgets with past-time
windows and delta)."""

from __future__ import annotations

import pytest

import stlc
from stlc.errors import StlcError


@pytest.mark.parametrize(
    ("formula", "delta", "blamed"),
    [
        ("O[0,1000000000) x > 0", 5, "an online monitor of 'O[0,1000000000) x > 0'"),
        ("x > 0 S[0,1000000000) y > 0", 2, "an online monitor of 'x > 0 S[0,1000000000) y > 0'"),
        ("x > 0", 100_000_000, "a monitor with delta = 100000000"),
    ],
)
def test_a_monitor_too_large_blames_its_windows_or_its_delta_whichever_it_is(
    monkeypatch, formula, delta, blamed
):
    monkeypatch.setenv("STLC_MAX_MEMORY", "256M")
    with pytest.raises(StlcError, match="would need about") as info:
        stlc.Monitor(formula, delta)
    assert info.value.message.startswith(blamed)
    assert ("smaller delta" in info.value.hint) == blamed.startswith("a monitor with delta")
