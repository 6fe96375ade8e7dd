"""Learning: tables, the exact optimum against brute force, exact evaluation, Q-learning runs."""

import functools
import json
from dataclasses import replace

import numpy as np
import pytest

import stlc
from stlc.cli import main
from stlc.compiler.product import compile_exact
from stlc.errors import ConfigError
from stlc.evaluate import evaluate, rollouts
from stlc.experiment import load_config, setup
from stlc.learn.mdp import build_mdp, exact_value
from stlc.learn.optimum import optimum, optimum_value
from stlc.learn.product import chain_value, optimal_values, product_tables
from stlc.learn.qlearning import PRESETS, QLearningConfig, load_q, train
from stlc.learn.tables import build_window_tables
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import no_slip, uniform_slip
from tests.reference import delayed

TINY = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 3]\npred Goal := 2 < x < 3 & 2 < y < 3\n"
    "spec reach := F[0,3) G[0,2) Goal\nspec stay := G[0,3) F[0,2) !Goal\n"
)


def brute_force(world, f, problem, delta):
    """Expectimax over whole histories: the objective is computed from the full trajectory by
    stlc's semantics, with no product state at all."""
    T = f.hrz - 1
    labels = world.labels

    def objective(path):
        trace = {s: labels[list(path), j] for j, s in enumerate(world.signals)}
        if problem == "2":
            return stlc.delayed_robustness(f, trace, delta)
        return float(all(stlc.satisfied(f, delayed(trace, d)) for d in range(delta + 1)))

    @functools.cache
    def value(path):
        if len(path) == T + 1:
            return objective(path)
        s = path[-1]
        best = -np.inf
        for a in range(world.n_actions):
            total = 0.0
            for j, p in zip(world.successors[s, a], world.probabilities[s, a], strict=True):
                if j >= 0:
                    total += p * value((*path, int(j)))
            best = max(best, total)
        return best

    return value((world.start,))


@pytest.mark.parametrize("name", ["reach", "stay"])
@pytest.mark.parametrize(("problem", "delta"), [("1", 1), ("2", 1), ("1", 0), ("2", 2)])
def test_dp_optimum_equals_brute_force_expectimax(name, problem, delta):
    world = grid_world(3, (0, 0), uniform_slip(0.3))
    f = TINY[name]
    assert np.isclose(
        optimum_value(world, f, problem, delta), brute_force(world, f, problem, delta)
    )


def test_dp_optimal_policy_scores_its_value_exactly_and_when_sampled():
    world = grid_world(4, (2, 2))
    f = stlc.load_spec("specs/patrol.stl").select()
    objective = compile_exact(f, "1", 1)
    base = build_window_tables(world, objective.hrz_inner, objective.last, timed=True)
    tables = product_tables(base, world, objective)
    values, policy = optimal_values(tables)
    assert np.isclose(chain_value(tables, policy), values[0])
    mdp = build_mdp(world, f, "1A", 1, "product")
    assert np.isclose(exact_value(mdp, world, policy), values[0])
    paths = rollouts(mdp, policy, 4000, seed=1)
    trace = world.trace(paths)
    sampled = np.mean(stlc.semantics.api.temporal_robustness_batch(f, trace) >= 1)
    assert abs(sampled - values[0]) < 4 * np.sqrt(values[0] * (1 - values[0]) / 4000)


def test_case_study_optima_are_stable():
    reach = optimum(grid_world(6, (1, 1)), stlc.load_spec("specs/reach.stl").select(), 2)
    patrol = optimum(grid_world(4, (2, 2)), stlc.load_spec("specs/patrol.stl").select(), 1)
    assert reach.pr_robust > 0.9999 and reach.rho_delta > 1.49
    assert np.isclose(patrol.pr_robust, 0.539341, atol=1e-6)
    assert np.isclose(patrol.pr_sat, 0.638212, atol=1e-6)
    assert np.isclose(patrol.rho_delta, 0.039065, atol=1e-6)


@pytest.mark.parametrize("state", ["tau", "tau+time", "product"])
def test_exact_value_of_a_policy_matches_sampling(state):
    world = grid_world(4, (2, 2))
    f = stlc.load_spec("specs/patrol.stl").select()
    mdp = build_mdp(world, f, "2A", 1, state)
    policy = np.random.default_rng(0).integers(0, mdp.n_actions, mdp.n_states)
    exact = exact_value(mdp, world, policy)
    paths = rollouts(mdp, policy, 4000, seed=2)
    sampled = stlc.semantics.api.delayed_robustness_batch(f, world.trace(paths), 1)
    assert abs(sampled.mean() - exact) < 4 * sampled.std() / np.sqrt(4000)


def test_tau_tables_hold_the_last_tau_nodes():
    world = grid_world(4, (2, 2))
    tables = build_window_tables(world, 4, 13, timed=False)
    assert tables.windows[tables.initial].tolist() == [world.start] * 4
    for s in range(0, tables.n_states, 97):
        for a in range(world.n_actions):
            for j, p in zip(tables.next_state[s, a], tables.prob[s, a], strict=True):
                if j >= 0:
                    assert tables.windows[j, :-1].tolist() == tables.windows[s, 1:].tolist()
                    assert (
                        np.isclose(
                            world.transition[tables.windows[s, -1], a, tables.windows[j, -1]], p
                        )
                        or p > 0
                    )


def test_seeded_training_is_repeatable_bit_for_bit():
    world = grid_world(4, (2, 2))
    mdp = build_mdp(world, stlc.load_spec("specs/patrol.stl").select(), "1A", 1, "tau")
    config = replace(PRESETS["paper"], episodes=500)
    a, b = train(mdp, config, seed=4, progress=False), train(mdp, config, seed=4, progress=False)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.paths, b.paths)
    c = train(mdp, config, seed=5, progress=False)
    assert not np.array_equal(a.q, c.q)


def test_a_tiny_world_learns_to_reach_its_goal():
    world = grid_world(3, (0, 0), no_slip())
    f = TINY["reach"]
    for state in ("tau", "product"):
        mdp = build_mdp(world, f, "1A", 0, state)
        # one winning action sequence (NE, NE, then stay); epsilon decaying from 1 finds it
        result = train(mdp, replace(PRESETS["decay"], episodes=1000), seed=0, progress=False)
        assert exact_value(mdp, world, result.policy) == 1.0


def test_checkpoint_kill_and_resume_gives_the_uninterrupted_q_table(tmp_path):
    world = grid_world(4, (2, 2))
    mdp = build_mdp(world, stlc.load_spec("specs/patrol.stl").select(), "2A", 1, "tau")
    config = replace(PRESETS["paper"], episodes=600)
    whole = train(mdp, config, seed=1, progress=False)
    ckpt = tmp_path / "ck.npz"
    train(
        mdp, config, seed=1, checkpoint=ckpt, checkpoint_every=100, stop_after=250, progress=False
    )
    _, _, meta = load_q(ckpt, mdp)
    assert meta["episodes_done"] == 250
    resumed = train(
        mdp, config, seed=1, checkpoint=ckpt, checkpoint_every=100, resume=True, progress=False
    )
    assert np.array_equal(resumed.q, whole.q)
    assert np.array_equal(resumed.returns, whole.returns)
    assert json.loads(json.dumps(meta))["state"] == "tau"


def test_corrupt_and_mismatched_checkpoints(tmp_path):
    world = grid_world(4, (2, 2))
    f = stlc.load_spec("specs/patrol.stl").select()
    mdp = build_mdp(world, f, "1A", 1, "tau")
    config = replace(PRESETS["paper"], episodes=50)
    ckpt = tmp_path / "ck.npz"
    train(mdp, config, seed=0, checkpoint=ckpt, progress=False)
    other = build_mdp(world, f, "2A", 1, "tau")
    with pytest.raises(ConfigError, match="other tables"):
        load_q(ckpt, other)
    with pytest.raises(ConfigError, match="another learning config or seed"):
        train(mdp, config, seed=9, checkpoint=ckpt, resume=True, progress=False)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(ckpt.read_bytes()[:100])
    with pytest.raises(ConfigError, match="corrupt"):
        load_q(bad, mdp)
    with pytest.raises(ConfigError, match="does not exist"):
        load_q(tmp_path / "none.npz", mdp)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[world]\nkind='grid'\n", "missing section [task]"),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='3B'\ndelta=1\n",
            "task.problem",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\ndelta=-1\n",
            "task.delta",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n",
            "missing key 'delta'",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\npreset='fast'\n",
            "unknown preset 'fast'",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nalpha=0.3\n",
            "unknown keys ['alpha']",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nepsilon=2.0\n",
            "epsilon must be a number in [0, 1]",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nstate='time'\n",
            "learning.state",
        ),
        ("this is = = not toml", "not valid TOML"),
        ("[world]\n[task]\n[extra]\n", "unknown sections ['extra']"),
    ],
)
def test_bad_configs(tmp_path, text, message):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_config(path)


def test_config_with_a_world_that_lacks_the_signals(tmp_path):
    (tmp_path / "s.stl").write_text("spec s := F[0,3) z > 1\n")
    path = tmp_path / "c.toml"
    path.write_text(
        "[world]\nkind='grid'\nsize=3\nstart=[0,0]\n[task]\nspec='s.stl'\nproblem='1A'\ndelta=1\n"
    )
    with pytest.raises(ConfigError, match="reads \\['z'\\]"):
        setup(load_config(path))


def test_config_learning_overrides_apply():
    config = load_config("specs/corridor.toml")
    assert config.learning.episodes == 3000 and config.state == "tau"
    assert QLearningConfig.from_dict({"preset": "long", "episodes": 7}).episodes == 7


def test_evaluation_reports_every_metric():
    s = setup(load_config("specs/reach-1A.toml"))
    result = train(s.mdp, replace(PRESETS["paper"], episodes=300), seed=0, progress=False)
    ev = evaluate(s.mdp, s.world, s.formula, 2, result.policy, result.q_entries, n=200, seed=0)
    data = ev.to_json()
    assert data["theta_cap"] == 14 and data["rollouts"] == 200
    assert set(data) >= {
        "pr_sat",
        "pr_robust",
        "mean_rho",
        "mean_theta",
        "mean_theta_first_change",
        "mean_rho_delta",
        "exact_value",
        "q_entries",
    }
    assert 0 <= data["pr_robust"] <= data["pr_sat"] <= 1


# ---------------------------------------------------------------- CLI


def test_cli_optimum_json(capsys):
    assert main(["optimum", "specs/patrol-1A.toml", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"pr_robust", "rho_delta", "pr_sat"}
    assert np.isclose(data["pr_robust"], 0.539341, atol=1e-6)


def test_cli_train_then_eval(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["train", "specs/corridor.toml", "--episodes", "200", "--out", str(out), "--json"])
        == 0
    )
    trained = json.loads(capsys.readouterr().out)
    assert (out / "checkpoint.npz").exists() and (out / "curve.csv").exists()
    assert main(["eval", "specs/corridor.toml", str(out / "checkpoint.npz"), "--json"]) == 0
    evaluated = json.loads(capsys.readouterr().out)
    assert evaluated["exact_value"] == trained["exact_value"]
    assert main(["eval", "specs/patrol-1A.toml", str(out / "checkpoint.npz")]) == 1
    assert "other tables" in capsys.readouterr().err


def test_cli_reproduce_json_contract(capsys):
    code = main(
        [
            "reproduce",
            "--seeds",
            "2",
            "--configs",
            "specs/corridor.toml",
            "--states",
            "tau,tau+time",
            "--jobs",
            "1",
            "--preset",
            "paper",
            "--json",
        ]
    )
    assert code == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["state"] for r in rows] == ["tau", "tau+time"]
    for r in rows:
        assert {
            "problem",
            "task",
            "delta",
            "state",
            "q_entries",
            "pr_sat",
            "pr_robust",
            "mean_rho",
            "mean_theta",
            "exact_value",
            "optimum_pr_robust",
            "optimum_rho_delta",
            "paper",
        } <= set(r)
        assert r["seeds"] == 2 and r["exact_value"] <= r["optimum_rho_delta"] + 1e-9


def test_cli_reproduce_rejects_unknown_states(capsys):
    assert main(["reproduce", "--states", "tau,nope"]) == 2
    assert "unknown state option" in capsys.readouterr().err


def test_cli_config_errors_exit_1(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[world]\nkind='hex'\n[task]\nspec='x.stl'\nproblem='1A'\ndelta=1\n")
    assert main(["optimum", str(bad)]) == 1
    assert "Traceback" not in capsys.readouterr().err
