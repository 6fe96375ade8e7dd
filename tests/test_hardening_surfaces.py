"""The surfaces added last: messages that name the real cause (monitor budgets with past-time
windows and delta; deep-RL configs given to the tabular commands)."""

from __future__ import annotations

from pathlib import Path

import pytest

import stlc
from stlc.errors import StlcError
from tests.cli_helpers import run
from tests.sweep_helpers import SPECS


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


def _gym_config(folder: Path) -> Path:
    text = (SPECS / "sweeps" / "deep-rl" / "reach.toml").read_text()
    (folder / "reach.stl").write_text((SPECS / "reach.stl").read_text())
    config = folder / "rl.toml"
    config.write_text(text.replace('"../../reach.stl"', '"reach.stl"'))
    return config


def test_a_deep_rl_config_given_to_train_says_how_it_runs(capsys, tmp_path):
    config = _gym_config(tmp_path)
    for argv in (["train", config, "--dry-run"], ["optimum", config]):
        code, out, err = run(capsys, *argv)
        assert code == 1 and out == ""
        assert 'a deep-RL config ([world] kind = "gym") is run by `stlc sweep`' in err


def test_a_flag_config_whose_predicate_overflows_gets_the_overflow_hint(capsys, tmp_path):
    text = (SPECS / "cfer" / "flag-charging.toml").read_text()
    (tmp_path / "c.toml").write_text(text.replace('name = "tau5"', 'name = "s"'))
    (tmp_path / "charging.stl").write_text(
        "signal x in [0, 1], y in [0, 1]\nspec s := F[0,10) G[0,3) x * 1e308 * 10 > 0\n"
    )
    code, _, err = run(capsys, "train", tmp_path / "c.toml", "--dry-run")
    assert code == 1
    assert "'x * 1e+308 * 10 > 0' overflows float64" in err
    assert "hint: keep the predicate's arithmetic within float64" in err
    assert "the flag state runs the follow-up's tasks" not in err
