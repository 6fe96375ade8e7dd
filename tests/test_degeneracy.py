"""Rewards that degenerate in float64 say so: warnings, the refusal of unbounded 2A plug-ins,
the --normalize none escape, and the bundled specs staying quiet."""

import json
import math
import re
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.cli import main
from stlc.compiler.emit import emit_plugin
from stlc.compiler.plugin import load_plugin, write_plugin
from stlc.compiler.reward import compile_reward
from stlc.errors import PluginError, StlcError, StlcWarning

REACH = stlc.load_spec("specs/reach.stl")
UNRANGED_G = "spec s := G[0,3) x > 0"
UNRANGED_F = "spec s := F[0,3) x > 0"
SPECS = sorted(Path("specs").glob("*.stl"))
CONFIGS = sorted(Path("specs").glob("*.toml"))


def compiled(*args, **kwargs):
    """compile_reward, and the StlcWarnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reward = compile_reward(*args, **kwargs)
    found = [w.message for w in caught if issubclass(w.category, StlcWarning)]
    return reward, found


def messages(found, text):
    return [str(w) for w in found if text in str(w)]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------- the warnings


def test_collapse_warns_where_distinct_rho_give_one_reward():
    reward, found = compiled(REACH, "2A", 2, rho_bounds=(-20, 0))
    (text,) = messages(found, "map to the same float64 reward")
    start = float(re.search(r"at and below min_d rho = (-?[\d.]+)", text).group(1))
    assert start == pytest.approx(-745.13 / 50, abs=0.05)  # where exp(50 rho) reaches 0
    below = reward.reward_of(np.array([start - 0.05, start - 0.5, -20.0]))
    assert below[0] == below[1] == below[2]  # distinct rho, one float64 reward
    above = reward.reward_of(np.array([start + 0.2, start + 0.4]))
    assert 0 < above[0] < above[1]
    assert "rho-bounds" in text and "smaller beta" in text
    assert isinstance(found[0], UserWarning)


def test_collapse_warns_for_rb_when_beta_is_too_small():
    reward, found = compiled(REACH, "1A", 2, beta=1e-17)
    (text,) = messages(found, "distinct values of rb map to the same float64 reward")
    assert reward.reward_of(np.array([0.0]))[0] == reward.reward_of(np.array([1.0]))[0]
    assert "use a larger beta" in text
    _, quiet = compiled(REACH, "1A", 2, beta=1e-3)
    assert quiet == []


def test_range_warns_when_beta_times_width_exceeds_float64():
    _, found = compiled(REACH, "2A", 2, rho_bounds=(-10, 10))
    (text,) = messages(found, "exceeds float64's exponent range")
    assert "beta x (high - low) = 50 x 20 = 1000" in text
    beta = float(re.search(r"use beta <= ([\d.]+)", text).group(1))
    assert "--rho-bounds" in text and "signal ranges" in text
    _, quiet = compiled(REACH, "2A", 2, beta=beta, rho_bounds=(-10, 10))
    assert quiet == []  # the advice is right: that beta is quiet
    _, found_1a = compiled(REACH, "1A", 2, beta=800)
    assert [str(w) for w in found_1a] == messages(found_1a, "800 x 1 = 800")


def test_infinite_rewards_warn():
    reward, found = compiled(REACH, "2A", 2, normalize="none", rho_bounds=(0, 20))
    (text,) = messages(found, "rewards can be infinite")
    at = float(re.search(r"\+inf for min_d rho above ([\d.]+)", text).group(1))
    assert at == pytest.approx(math.log(np.finfo(float).max) / 50, abs=0.01)
    assert reward.reward_of(np.array([at + 0.01]))[0] == math.inf
    assert np.isfinite(reward.reward_of(np.array([at - 0.01]))[0])
    assert "--normalize shift" in text and "smaller beta" in text
    raw_1a, found_1a = compiled(REACH, "1A", 2, beta=800, normalize="none")
    assert messages(found_1a, "+inf for rb = 1") and raw_1a.reward_range()[1] == math.inf


def test_unbounded_rho_warns_with_none_and_says_what_to_do():
    _, found = compiled(UNRANGED_G, "2A", 1, normalize="none")
    (text,) = messages(found, "rho of phi is unbounded")
    assert "no range declared for x" in text and "-inf for min_d rho below" in text
    assert "signal x in [LOW, HIGH]" in text and "--rho-bounds" in text


# ---------------------------------------------------------------- refusal and escape


def test_auto_refuses_unbounded_2a_instead_of_falling_back_to_none(tmp_path, capsys):
    for text in (UNRANGED_F, UNRANGED_G):
        with pytest.raises(StlcError, match="cannot normalise the Problem 2A reward") as info:
            compile_reward(text, "2A", 1)
        assert "--rho-bounds" in info.value.hint and "normalize='none'" in info.value.hint
    spec, out = tmp_path / "u.stl", tmp_path / "u.py"
    spec.write_text(UNRANGED_G + "\n")
    code, stdout, err = run(capsys, "compile", spec, "--problem", "2A", "--delta", 1, "-o", out)
    assert (code, stdout) == (1, "")
    assert "error: cannot normalise" in err and "hint: " in err
    assert not out.exists()
    assert compile_reward(UNRANGED_G, "1A", 1).normalization == "shift"  # rb is bounded


def test_emit_refuses_a_plugin_that_can_return_inf():
    reward = compile_reward(UNRANGED_G, "2A", 1, rho_bounds=(-2, 2))
    unbounded = replace(reward, rho_low=-math.inf)  # shift with an infinite bound
    with pytest.raises(PluginError, match=r"can return \+-inf"):
        emit_plugin(unbounded)
    emit_plugin(reward)


def test_normalize_none_gives_the_raw_possibly_infinite_rewards(tmp_path, capsys):
    reward, found = compiled(UNRANGED_G, "2A", 1, normalize="none")
    assert reward.normalization == "none" and found
    plugin = load_plugin(write_plugin(reward, tmp_path / "raw.py"))
    assert plugin.reward(np.array([[-20.0], [-20.0]])) == -math.inf
    assert plugin.reward(np.array([[1.0], [1.0]])) == -math.exp(-50.0)
    spec, out = tmp_path / "u.stl", tmp_path / "u.py"
    spec.write_text(UNRANGED_G + "\n")
    argv = ("compile", spec, "--problem", "2A", "--delta", 1, "--normalize", "none", "-o", out)
    code, stdout, err = run(capsys, *argv)
    assert code == 0 and out.exists() and "wrote" in stdout
    assert re.search(r"u\.stl:1:11: warning: Problem 2A reward of 's' .* unbounded", err)
    assert "  hint: declare signal ranges" in err


# ---------------------------------------------------------------- the CLI


def test_check_and_compile_print_the_warnings(tmp_path, capsys):
    spec = tmp_path / "wide.stl"
    spec.write_text("signal x in [-100, 100]\nspec s := F[0,3) x > 0\n")
    code, out, err = run(capsys, "check", spec, "--delta", 1)
    assert code == 0 and "reward 2A" in out
    assert err.count(": warning: Problem 2A reward of 's' (beta = 50)") == 2
    assert "exceeds float64's exponent range" in err and "map to the same float64" in err
    code, out, err = run(capsys, "check", spec, "--delta", 1, "--beta", 3)
    assert (code, err) == (0, "")
    code, _, err = run(
        capsys, "compile", spec, "--problem", "2A", "--delta", 1, "-o", tmp_path / "w.py"
    )
    assert code == 0 and "warning: Problem 2A" in err
    spec.write_text(UNRANGED_G + "\n")
    code, _, err = run(capsys, "check", spec, "--delta", 1)
    assert code == 0 and "`stlc compile` refuses it unless --normalize none" in err


def test_check_reports_the_ranges_compile_gives(tmp_path, capsys):
    """`stlc check --delta` normalises as `stlc compile` does: the same reward ranges, and the
    raw ones (normalization 'none') where 'auto' refuses."""
    spec = tmp_path / "s.stl"
    for text in ("signal x in [-1, 3]\nspec s := F[0,3) x > 0\n", UNRANGED_G + "\n"):
        spec.write_text(text)
        code, out, _ = run(capsys, "check", spec, "--delta", 1, "--beta", 2, "--json")
        assert code == 0
        reported = json.loads(out)["specs"][0]["reward_range"]
        for problem in ("1A", "2A"):
            try:
                reward, _ = compiled(stlc.load_spec(spec), problem, 1, 2.0)
            except StlcError:  # refused: check reports the raw rewards
                reward, _ = compiled(stlc.load_spec(spec), problem, 1, 2.0, normalize="none")
            low, high = reward.reward_range()
            assert reported[problem]["normalization"] == reward.normalization
            shown = (float(reported[problem]["low"]), float(reported[problem]["high"]))
            assert shown == (low, high)  # JSON writes an infinity as the string "-inf"


def test_stlc_warning_is_one_class_under_its_public_names():
    from stlc import errors

    assert stlc.StlcWarning is errors.StlcWarning
    assert issubclass(StlcWarning, UserWarning)


# ---------------------------------------------------------------- the bundled specs


def _fragment_formulas():
    return [(p, f) for p in SPECS for f in stlc.load_spec(p) if f.fragment is not None]


@pytest.mark.parametrize(("path", "formula"), _fragment_formulas(), ids=lambda x: str(x))
def test_bundled_specs_stay_quiet(path, formula, tmp_path, capsys):
    code, _, err = run(capsys, "check", path, "--delta", 2)
    assert (code, err) == (0, "")
    for problem in ("1A", "2A"):
        argv = ("compile", path, "--problem", problem, "--delta", 2, "--spec", formula.name)
        code, _, err = run(capsys, *argv, "-o", tmp_path / f"{problem}.py")
        assert (code, err) == (0, "")


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_bundled_configs_stay_quiet(config, tmp_path, capsys):
    task = tomllib.loads(config.read_text())["task"]
    spec = config.parent / task["spec"]
    argv = ["compile", spec, "--problem", task["problem"], "--delta", task["delta"]]
    code, _, err = run(capsys, *argv, "--beta", task.get("beta", 50), "-o", tmp_path / "r.py")
    assert (code, err) == (0, "")
    with warnings.catch_warnings():
        warnings.simplefilter("error", StlcWarning)
        compile_reward(stlc.load_spec(spec), task["problem"], task["delta"], task.get("beta", 50))
