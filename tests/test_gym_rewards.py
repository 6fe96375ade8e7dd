"""Rewards deep RL can learn: beta='auto', float32 warnings, scaling and shaping that keep the
optimal policies (an exact dynamic program over the tau-window MDP of a tiny grid)."""

import functools
import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from stlc.compiler import degeneracy
from stlc.compiler.degeneracy import TINY32
from stlc.compiler.exact import compile_exact
from stlc.compiler.normalize import EPS32
from stlc.compiler.reward import compile_reward
from stlc.errors import ConfigError, StlcError, StlcWarning
from stlc.gym import CASE_STUDIES, TemporalRobustReward
from stlc.gym.world_env import WorldEnv
from stlc.monitor.product import ProductTracker
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import uniform_slip

REACH = CASE_STUDIES["stlc/PointReach-v0"]
PATROL = CASE_STUDIES["stlc/GridPatrol-v0"]


def wrap(env_id: str, **kwargs: Any) -> TemporalRobustReward:
    case = CASE_STUDIES[env_id]
    kwargs.setdefault("delta", case.delta)
    kwargs.setdefault("rho_bounds", case.rho_bounds)
    return TemporalRobustReward(gym.make(env_id), case.spec, **kwargs)


def episode(env: gym.Env, seed: int, actions: list[Any] | None = None) -> tuple[list, list]:
    """One episode from `seed` (random actions seeded by it, or `actions`): rewards, infos."""
    _, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    rewards, infos, done, k = [], [info], False, 0
    while not done:
        a = actions[k] if actions is not None else env.action_space.sample()
        _, r, terminated, truncated, info = env.step(a)
        rewards.append(float(r))
        infos.append(info)
        done, k = terminated or truncated, k + 1
    return rewards, infos


# ---------------------------------------------------------------- beta = "auto"


def down3(x: float) -> float:
    """x rounded down to 3 significant digits."""
    step = 10.0 ** (math.floor(math.log10(x)) - 2)
    return float(f"{math.floor(x / step) * step:.3g}")


def next_beta(beta: float) -> float:
    """The next 3-significant-digit value above beta."""
    step = 10.0 ** (math.floor(math.log10(beta)) - 2)
    return (round(beta / step) + 1) * step


@pytest.mark.parametrize("spec", ["F[0,3) x > 1", "G[0,3) x > 1"])
@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize(
    "bounds", [(-3.0, 1.5), (-3.0, 0.5), (-0.001, 0.002), (-400.0, 600.0), (0.5, 2.0)]
)
def test_auto_beta_is_the_largest_beta_whose_float32_rewards_stay_distinct(spec, problem, bounds):
    text = f"signal x in [0, 1]\nspec s := {spec}"
    r = compile_reward(text, problem, 1, "auto", rho_bounds=bounds)
    steps = 2  # T = H + h - 2 rewards per episode
    width = 1.0 if problem == "1A" else bounds[1] - bounds[0]
    limits = [-math.log(EPS32 * steps) / width]  # 15.25 / width
    lo, hi = (0.0, 1.0) if problem == "1A" else bounds
    boundary = problem == "2A" and lo < 0 < hi
    if boundary:  # the satisfaction boundary's reward is >= 1/100 of the largest magnitude
        limits.append(math.log(100.0) / (hi if spec[0] == "F" else -lo))
    assert r.beta == down3(min(limits))
    xs = np.array([0.0, 1.0]) if problem == "1A" else np.linspace(lo, hi, 4097)
    r32 = r.reward_of(xs).astype(np.float32)
    assert np.all(np.isfinite(r32)) and np.all(np.abs(r32) >= TINY32)
    assert np.all(np.diff(r32) > 0)  # distinct, in the order of the argument
    top = np.max(np.abs(r32))
    sums = np.float32(steps - 1) * np.float32(np.sign(r32[0]) * top) + r32  # a return of T
    assert len(set(sums.tolist())) > 1 and sums[0] != sums[-1]
    assert np.min(np.abs(r32)) >= EPS32 * steps * top  # the smallest still counts in it
    assert degeneracy.findings32(r.shape(), steps) == []
    at0 = abs(float(r.reward_of(np.array([0.0]))[0]))
    assert not boundary or at0 >= top / 100
    larger = compile_reward(text, problem, 1, next_beta(r.beta), rho_bounds=bounds)
    ends = np.abs(larger.reward_of(np.array([lo, hi])))
    lost = np.min(ends) < EPS32 * steps * np.max(ends)
    assert lost == (degeneracy.findings32(larger.shape(), steps) != [])
    faint = boundary and abs(float(larger.reward_of(np.array([0.0]))[0])) < np.max(ends) / 100
    assert lost or faint  # a larger beta breaks one of the rules


def test_auto_beta_under_normalize_none_keeps_both_ends_in_float32():
    r = compile_reward("spec s := F[0,3) x > 1", "2A", 1, "auto", "s", "none", (-5.0, 1.0))
    # exp(beta * x) for x in [-5, 1]: beta * 6 <= ln(1 / (eps32 * 2)) = 15.25 binds (the
    # boundary's beta * (1 - 0) <= ln 100 does not)
    assert r.beta == 2.54
    ends = r.reward_of(np.array([-5.0, 1.0])).astype(np.float32)
    assert np.all(np.isfinite(ends)) and ends[0] >= TINY32


def test_auto_beta_needs_finite_bounds_and_other_betas_are_refused():
    with pytest.raises(StlcError, match=r"needs finite bounds|unbounded"):
        compile_reward("spec s := F[0,3) x > 1", "2A", 1, "auto")
    for bad in ("fast", 0, -1.0, math.inf, True):
        with pytest.raises(StlcError, match="beta must be a finite number > 0 or 'auto'"):
            compile_reward("spec s := F[0,3) x > 1", "1A", 1, bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="beta must be"):
        wrap("stlc/PointReach-v0", beta="fast")


def test_auto_beta_on_ranges_at_float64s_ends_is_a_number_or_an_error():
    from stlc.compiler.normalize import auto_beta

    for outer in ("F", "G"):  # x - c overflows: no beta > 0 (was a math domain error)
        with pytest.raises(StlcError, match=r"finds no beta > 0.*x - c .* overflows float64"):
            auto_beta("2A", outer, -1e308, 1e308, 1e308 if outer == "F" else -1e308, 2)
    # unshifted ('none'), the width 2e308 passes float64's largest but betas remain: the
    # distinctness rule's 7.62e-308 is computed without overflow, the boundary's binds
    assert auto_beta("2A", "F", -1e308, 1e308, 0.0, 2) == 4.6e-308
    # so narrow that every limit is infinite (was an OverflowError): the largest float, rounded
    with pytest.warns(StlcWarning, match="map to the same float64 reward"):  # as lo = hi does
        r = compile_reward("spec s := F[0,3) x > 1", "2A", 1, "auto", rho_bounds=(-1e-320, 1e-320))
    assert r.beta == 1.79e308


def test_the_wrapper_defaults_to_auto_beta_and_reports_it_in_info():
    env = wrap("stlc/PointReach-v0", problem="2A")
    assert env.beta == 2.99 == env.reward_fn.beta  # (15.94 - ln 12) / (1.5 - -3)
    _rewards, infos = episode(env, 0)
    assert all(info["beta"] == 2.99 for info in infos)
    assert "beta" not in wrap("stlc/PointReach-v0", problem="rho").reset(seed=0)[1]


def test_the_default_betas_of_the_point_tasks_are_the_documented_ones():
    """docs/deep-rl.md states these: a change of the rule or of a case study's bounds must
    show here, not only in the learning curves."""
    betas = {
        (env_id, problem): wrap(env_id, problem=problem).beta
        for env_id in ("stlc/PointReach-v0", "stlc/PointPatrol-v0")
        for problem in ("1A", "2A")
    }
    assert betas == {
        ("stlc/PointReach-v0", "1A"): 13.4,  # 15.94 - ln 12: float32 binds
        ("stlc/PointReach-v0", "2A"): 2.99,  # (15.94 - ln 12) / 4.5 < ln 100 / 1.5 = 3.07
        ("stlc/PointPatrol-v0", "1A"): 13.3,  # 15.94 - ln 13
        ("stlc/PointPatrol-v0", "2A"): 1.53,  # ln 100 / (0 - -3) < (15.94 - ln 13) / 3.5 = 3.82
    }
    patrol = wrap("stlc/PointPatrol-v0", problem="2A").reward_fn
    assert patrol is not None
    worst, boundary = patrol.reward_of(np.array([-3.0, 0.0]))
    assert worst == -1.0 and boundary == pytest.approx(-math.exp(-1.53 * 3))
    assert abs(boundary) >= 0.01 > math.exp(-next_beta(1.53) * 3)


def test_float32_degeneracy_is_warned_where_the_wrapper_consumes_the_rewards():
    with pytest.warns(StlcWarning, match="degenerate in float32.*below float32's smallest"):
        env = wrap("stlc/PointReach-v0", problem="2A", beta=50.0)
    assert env.beta == 50.0
    with pytest.warns(StlcWarning, match="too small to change a float32 return of 12 rewards"):
        wrap("stlc/PointReach-v0", problem="2A", beta=19.4)  # normal float32s, lost in sums
    with warnings.catch_warnings():
        warnings.simplefilter("error", StlcWarning)
        wrap("stlc/PointReach-v0", problem="2A")
        compile_reward(REACH.spec, "2A", 2, 50.0, rho_bounds=REACH.rho_bounds)  # float64: fine


def test_float32_findings_name_overflow_and_collapse():
    shape = degeneracy.RewardShape("s", "2A", "F", 100.0, 0.0, 1.0, 0.0, "none")
    (found,) = degeneracy.findings32(shape)
    assert "which is inf in float32" in found.message
    tight = degeneracy.RewardShape("s", "2A", "F", 1e-9, 0.0, 1.0, 1.0, "shift")
    (found,) = degeneracy.findings32(tight)
    assert "the same float32 reward" in found.message
    assert degeneracy.findings32(degeneracy.RewardShape("s", "1A", "F", 5, 0, 1, 1, "shift")) == []


# ---------------------------------------------------------------- scaling


def test_a_scale_multiplies_every_reward_and_the_offset_is_paid_once_on_the_first_step():
    plain = wrap("stlc/PointPatrol-v0", problem="1A")
    scaled = wrap("stlc/PointPatrol-v0", problem="1A", reward_scale=2.5, episode_offset=13.0)
    for seed in range(3):
        r, _ = episode(plain, seed)
        s, _ = episode(scaled, seed)
        expected = [2.5 * x for x in r]
        expected[0] += 13.0
        assert s == pytest.approx(expected, rel=1e-12, abs=0)
    for bad in ({"reward_scale": 0.0}, {"reward_scale": -1}, {"episode_offset": math.nan}):
        with pytest.raises(ConfigError, match=r"reward_scale must be|episode_offset must be"):
            wrap("stlc/PointPatrol-v0", **bad)


# ---------------------------------------------------------------- shaping telescopes


@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize("env_id", ["stlc/PointReach-v0", "stlc/GridPatrol-v0"])
def test_rho_shaping_is_gamma_p_next_minus_p_and_telescopes_to_minus_p0(problem, env_id):
    gamma = 0.9
    plain = wrap(env_id, problem=problem)
    shaped = wrap(env_id, problem=problem, shaping="rho", shaping_gamma=gamma)
    p0 = None
    for seed in range(4):
        r, _ = episode(plain, seed)
        s, _ = episode(shaped, seed)
        window0 = np.repeat(shaped._trace[0][None], shaped.tau, axis=0)
        p0 = shaped.potential(window0)
        assert p0 != 0
        windows = [
            np.concatenate([np.repeat(shaped._trace[:1], shaped.tau - 1, axis=0), shaped._trace])[
                k : k + shaped.tau
            ]
            for k in range(len(shaped._trace))
        ]
        p = [shaped.potential(w) for w in windows[:-1]] + [0.0]  # 0 after the last step
        shaping = np.array(s) - np.array(r)
        assert shaping == pytest.approx([gamma * p[k + 1] - p[k] for k in range(len(r))], abs=1e-9)
        discounted = sum(gamma**k * f for k, f in enumerate(shaping))
        assert discounted == pytest.approx(-p0, abs=1e-9)


@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize("env_id", ["stlc/PointReach-v0", "stlc/GridPatrol-v0"])
def test_the_exact_objectives_shaping_telescopes_under_discounting(problem, env_id):
    gamma = 0.8
    env = wrap(env_id, problem=problem, observe="product", shaping_gamma=gamma)
    case = CASE_STUDIES[env_id]
    tracker = ProductTracker(compile_exact(case.spec, "1" if problem == "1A" else "2", case.delta))
    for seed in range(4):
        r, infos = episode(env, seed)
        stl = infos[-1]["stl"]
        value = stl["delayed_robustness"] if problem == "2A" else float(stl["theta"] >= case.delta)
        if seed == 0:
            tracker.push(env._trace[0])
            bounds = case.rho_bounds if problem == "2A" else (-1.0, 1.0)
            p0 = float(np.mean(np.clip(tracker.m, *bounds)))
        discounted = sum(gamma**k * x for k, x in enumerate(r)) - gamma ** (len(r) - 1) * value
        assert discounted == pytest.approx(-p0, abs=1e-9)


def test_rho_shaping_is_refused_where_it_does_not_apply():
    with pytest.raises(ConfigError, match="shaping='rho' shapes the step rewards"):
        wrap("stlc/PointReach-v0", problem="rho", shaping="rho")
    with pytest.raises(ConfigError, match="shaping must be one of none, rho"):
        wrap("stlc/PointReach-v0", shaping="potential")


# ---------------------------------------------------------------- policy invariance (exact DP)

TINY = "signal x in [0, 3], y in [0, 3]\nspec s := F[0,4) G[0,2) (x > 2 & y > 1)"


@functools.cache
def tiny_world():
    return grid_world(3, (0, 0), uniform_slip(0.2))


def window_layers(env: TemporalRobustReward) -> list[set[tuple[int, ...]]]:
    """The windows of tau nodes reachable at t = 0..horizon from the start."""
    world = tiny_world()
    layers = [{(world.start,) * env.tau}]
    for _ in range(env.horizon):
        layers.append(
            {
                (*w[1:], int(n))
                for w in layers[-1]
                for n in world.successors[w[-1]].ravel()
                if n >= 0
            }
        )
    return layers


def window_values(env: TemporalRobustReward, layers: list) -> tuple[dict, dict]:
    """The wrapper's step reward and potential of every reachable window, in one batch each
    (a window's reward and potential depend on the window alone)."""
    world = tiny_world()
    labels = world.labels[:, [world.signals.index(s) for s in env.signals]]
    windows = sorted(set().union(*layers))
    batch = labels[np.array(windows)]
    rewards = env.reward_fn.reward_batch(batch)
    potentials = np.clip(env._rho.rho_delayed_batch(batch), *env.rho_bounds)
    for i in range(0, len(windows), max(1, len(windows) // 8)):  # the batch is the wrapper's
        assert env.reward_fn.reward(batch[i]) == rewards[i]
        assert env.potential(batch[i]) == potentials[i]
    reward = dict(zip(windows, rewards.tolist(), strict=True))
    return reward, dict(zip(windows, potentials.tolist(), strict=True))


def q_tables(env: TemporalRobustReward, gamma: float, shaped: bool, values: tuple) -> dict:
    """Backward induction over (t, window of tau nodes): Q[t][window] = Q-values per action,
    with the wrapper's step reward and (if `shaped`) its potential."""
    world = tiny_world()
    steps = env.horizon
    layers, (reward, window_potential) = values

    def potential(w: tuple[int, ...], t: int) -> float:
        return 0.0 if (not shaped or t == steps) else window_potential[w]

    q: dict[int, dict[tuple[int, ...], np.ndarray]] = {}
    value: dict[tuple[int, ...], float] = {}
    for t in range(steps - 1, -1, -1):
        q[t], new_value = {}, {}
        for w in layers[t]:
            qa = np.zeros(world.n_actions)
            for a in range(world.n_actions):
                for n, p in zip(
                    world.successors[w[-1], a], world.probabilities[w[-1], a], strict=True
                ):
                    if n < 0 or p == 0:
                        continue
                    w2 = (*w[1:], int(n))
                    f = gamma * potential(w2, t + 1) - potential(w, t)
                    qa[a] += p * (reward[w2] + f + gamma * value.get(w2, 0.0))
            q[t][w] = qa
            new_value[w] = float(qa.max())
        value = new_value
    return q


@pytest.mark.parametrize("problem", ["1A", "2A"])
@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_rho_shaping_keeps_the_optimal_policy_of_the_tau_window_mdp(problem, gamma):
    env = TemporalRobustReward(
        WorldEnv(tiny_world(), 4),
        TINY,
        problem=problem,
        delta=1,
        shaping="rho",
        shaping_gamma=gamma,
        rho_bounds=(-3.0, 1.0),
    )
    layers = window_layers(env)
    values = (layers, window_values(env, layers))
    plain, shaped = q_tables(env, gamma, False, values), q_tables(env, gamma, True, values)
    world = tiny_world()
    potentials = values[1][1]
    distinct = 0
    for t in plain:
        for w, qa in plain[t].items():
            best = set(np.flatnonzero(qa >= qa.max() - 1e-9))
            qs = shaped[t][w]
            assert best == set(np.flatnonzero(qs >= qs.max() - 1e-9))
            assert qs == pytest.approx(qa - potentials[w], abs=1e-9)
            distinct += len(best) < world.n_actions
    assert distinct > 0  # the optimal policy is not trivially "anything"


def test_stlc_compile_takes_beta_auto(tmp_path, capsys):
    from stlc.cli import main

    out = str(tmp_path / "reach2a.py")
    args = ["compile", "specs/reach.stl", "--problem", "2A", "--delta", "2", "-o", out]
    assert main([*args, "--beta", "auto"]) == 0
    # the declared ranges give rho in [-3, 3]: ln 100 / 3 binds (13.45 / 6 = 2.24 would not)
    assert "beta = 1.53" in capsys.readouterr().out
    assert main([*args, "--beta", "fast"]) == 2
    assert "expected a finite number > 0 or auto, got 'fast'" in capsys.readouterr().err
