"""A predicate whose arithmetic overflows float64 (or divides by zero) on finite signals is an
error that names the predicate, the sample and the sub-expression, at every surface: the offline
semantics, the online monitor, the CLI, compiled rewards, plug-ins, the Gymnasium wrapper; and
compile-time bounds that overflow are refused (docs/limits.md)."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import stlc
from stlc import Monitor
from stlc.compiler.bounds import rho_bounds
from stlc.compiler.plugin import write_plugin
from stlc.compiler.reward import compile_reward
from stlc.errors import SpecError, StlcError, TraceError
from stlc.gym import TemporalRobustReward
from tests.cli_helpers import run

OVER = r"'x \* 1e\+308 \* 10 > 0' overflows float64 \('x \* 1e\+308 \* 10' is inf\) at sample 1"


@pytest.mark.parametrize(
    "function",
    [stlc.robustness_signal, stlc.satisfied_signal, stlc.temporal_robustness_signal],
)
def test_an_overflow_offline_names_the_predicate_the_sample_and_the_sub_expression(function):
    with pytest.raises(TraceError, match=OVER):
        function("x * 1e308 * 10 > 0", {"x": [0.0, 1.0, 0.0]})


@pytest.mark.parametrize(
    ("formula", "trace", "message"),
    [
        ("x > -1e308", {"x": [1e308]}, r"its margin 1e\+308 - \(-1e\+308\) is inf\) at sample 0"),
        ("x / y > 0", {"x": [1.0], "y": [0.0]}, r"divides by zero \('x / y' has the divisor 0\)"),
        ("1 / x > 0", {"x": [1e-320]}, r"'1 / x > 0' overflows float64 \('1 / x' is inf\)"),
        # another link of the chain (min) or another operand (and) would hide it
        ("x * 1e308 * 10 > 0 > -1", {"x": [1.0]}, "overflows"),
        ("0 < x * 1e308 * 10 < 5", {"x": [1.0]}, "overflows"),
        ("F[0,2) (x * 1e308 * 10 > 0 & false)", {"x": [1.0, 1.0]}, "overflows"),
        ("O[0,3) x * 1e308 * 10 > 0", {"x": [0.0, 0.0, 1.0]}, "at sample 2"),
        ("0 / x > 1", {"x": [0.0]}, r"'0 / x > 1' is undefined \(NaN\) at sample 0"),
    ],
)
def test_every_non_finite_comparison_is_refused(formula, trace, message):
    for function in (stlc.robustness_signal, stlc.satisfied_signal):
        with pytest.raises(TraceError, match=message):
            function(formula, trace)


def test_values_near_the_limit_that_do_not_overflow_are_read_exactly():
    assert stlc.robustness("x * 1e308 > 0", {"x": [1.5]}) == 1.5e308
    assert stlc.robustness("min(x * 1e308 * 10, 1) > 0", {"x": [0.0]}) == 0.0
    assert stlc.robustness("x > -1e308", {"x": [7e307]}) == pytest.approx(1.7e308)


@pytest.mark.parametrize("fast", [True, False])
def test_the_monitor_refuses_the_sample_and_keeps_its_state(fast):
    phi = "F[0,2) x > -1e308" if fast else "F[0,2) x * 1e308 * 10 > 0"
    big = 1e308 if fast else 1.0
    monitor = Monitor(phi)
    monitor.push({"x": 0.0})
    with pytest.raises(TraceError, match=r"overflows float64 .* at sample 1"):
        monitor.push({"x": big})
    with pytest.raises(TraceError, match=r"overflows float64 .* at sample 1"):
        monitor.push_many({"x": np.array([big, 0.0])})
    assert monitor.samples == 1
    rest = monitor.push_many({"x": np.array([0.0, 0.0])})
    tail = monitor.finish()
    got = np.concatenate([rest.robustness, tail.robustness])
    np.testing.assert_array_equal(got, stlc.robustness_signal(phi, {"x": np.zeros(3)}))


def test_the_monitor_refuses_a_division_by_zero_as_offline():
    with pytest.raises(TraceError, match=r"'x / y > 0' divides by zero .* at sample 0"):
        Monitor("x / y > 0").push({"x": 1.0, "y": 0.0})


def test_the_cli_exits_1_on_an_overflow_in_every_mode(capsys, tmp_path):
    (tmp_path / "m.stl").write_text("signal x\nspec s := F[0,2) x * 10 > 0\n")
    (tmp_path / "t.csv").write_text("x\n1\n2e307\n3\n")
    for extra in ([], ["--all"]):
        code, out, err = run(capsys, "monitor", tmp_path / "m.stl", tmp_path / "t.csv", *extra)
        assert code == 1 and out == ""
        assert "'x * 10 > 0' overflows float64 ('x * 10' is inf) at sample 1" in err


def test_compiled_rewards_and_plug_ins_refuse_an_overflowing_window(tmp_path):
    spec = stlc.loads_spec("signal x in [1, 2]\nspec s := F[0,2) 1 / x > 0\n")
    reward = compile_reward(spec["s"], "2A", 1)
    path = write_plugin(reward, tmp_path / "r.py")
    module_spec = importlib.util.spec_from_file_location("r_plugin", path)
    assert module_spec is not None and module_spec.loader is not None
    plugin = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(plugin)
    assert reward.tau == 2
    good = np.array([[1.0], [2.0]])
    assert plugin.reward(good) == reward.reward(good)
    for bad in (np.array([[1.0], [0.0]]), np.array([[1e-320], [1.0]])):
        with pytest.raises(TraceError, match=r"'1 / x > 0' (divides by zero|overflows)"):
            reward.reward(bad)
        with pytest.raises(ValueError, match="overflows float64 or divides by zero"):
            plugin.reward(bad)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "signal x in [0, 1]\nspec s := F[0,2) x * 1e308 * 10 > 0",
            r"'x \* 1e\+308 \* 10' overflows float64 for signals in their declared ranges "
            r"\(x in \[0, 1\]\)",
        ),
        ("signal x in [0, 1]\nspec s := F[0,2) x / 1e-310 > 0", r"'x / 1e-310' overflows"),
        (
            "signal x in [-1e308, 1e308], y in [-1e308, 1e308]\nspec s := F[0,2) x - y > 0",
            r"'x - y' overflows",
        ),
        (
            "signal x in [1, 2], y in [1, 1e308]\nspec s := F[0,2) x * y * 10 > 0",
            r"'x \* y' overflows",
        ),
        ("signal x in [1e-320, 1]\nspec s := F[0,2) 1 / x > 0", r"'1 / x' overflows"),
    ],
)
def test_bounds_that_overflow_are_refused_at_compile_time(text, message):
    spec = stlc.loads_spec(text)
    with pytest.raises(SpecError, match=message):
        compile_reward(spec["s"], "2A", 1)
    with pytest.raises(SpecError, match=message):
        Monitor(spec["s"], eager=True)


def test_bounds_that_are_merely_unbounded_or_wide_are_not_an_overflow():
    x = stlc.parse("x / y > 0")
    assert rho_bounds(x, {"x": (0.0, 1.0), "y": (-1.0, 1.0)}) == (-np.inf, np.inf)
    assert rho_bounds(stlc.parse("x > 0"), {"x": (-1e308, 1e308)}) == (-1e308, 1e308)
    assert rho_bounds(stlc.parse("x * 2 > 0"), {}) == (-np.inf, np.inf)
    assert rho_bounds(stlc.parse("x * 1e308 > 0"), {"x": (0.0, 1.0)}) == (0.0, 1e308)


class _Big(gym.Env):  # type: ignore[type-arg]
    """x = 1e10 from the first step on."""

    observation_space = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):  # type: ignore[no-untyped-def]
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1), {"labels": {"x": 0.0}}

    def step(self, action):  # type: ignore[no-untyped-def]
        self.t += 1
        x = 1e10
        return np.array([x]), 0.0, False, self.t >= 20, {"labels": {"x": x}}


@pytest.mark.parametrize("problem", ["1A", "2A", "rho"])
def test_the_wrapper_refuses_an_overflow_instead_of_paying_an_infinite_reward(problem):
    spec = "signal x in [-1, 1]\nspec s := F[0,10) x * 1e300 > 0"
    env = TemporalRobustReward(_Big(), spec, problem=problem, delta=0, rho_bounds=(-1.0, 1.0))
    env.reset(seed=0)
    with pytest.raises(StlcError, match=r"'x \* 1e\+300 > 0' overflows float64"):
        for _ in range(20):  # 1A/2A at the first step, "rho" at the episode's end
            env.step(0)
