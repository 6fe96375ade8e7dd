"""Learning: tables, the exact optimum against brute force, exact evaluation, Q-learning runs."""

import fcntl
import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import stlc
from stlc.cli import main
from stlc.errors import ConfigError
from stlc.experiments.config import load_config
from stlc.experiments.reproduce import labels, reproduce
from stlc.experiments.run import prepare, run_experiment
from stlc.fileio import LOCK_NAME
from stlc.learn.checkpoint import load_checkpoint, read_meta
from stlc.learn.config import QLearningConfig
from stlc.learn.evaluate import evaluate, exact_value, rollouts
from stlc.learn.optimum import optimum, optimum_value
from stlc.learn.protocols import PROTOCOLS
from stlc.learn.qlearning import train
from stlc.mdp.tables import build_mdp
from stlc.mdp.windows import digits, encode, phi_windows
from stlc.worlds.grid import grid_world
from stlc.worlds.slip import no_slip, uniform_slip
from tests.reference_learning import reachable_windows as reachable

TINY = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 3]\npred Goal := 2 < x < 3 & 2 < y < 3\n"
    "spec reach := F[0,3) G[0,2) Goal\nspec stay := G[0,3) F[0,2) !Goal\n"
)


def histories(world, length):
    """Every history of `length` nodes from the start, (N, length); per shorter length l, the
    last node of each history of l nodes and the row of its first one-node extension among
    those of l + 1 (its extensions are contiguous, by ascending node); and whether one action
    of node s can reach node j."""
    reach = np.zeros((world.n_nodes, world.n_nodes), dtype=bool)
    for s in range(world.n_nodes):
        reach[s, world.successors[s][world.successors[s] >= 0]] = True
    steps = [np.flatnonzero(row) for row in reach]
    paths, levels = np.array([[world.start]], dtype=np.int64), []
    for _ in range(length - 1):
        counts = np.array([steps[s].size for s in paths[:, -1]], dtype=np.int64)
        levels.append((paths[:, -1], np.concatenate([[0], np.cumsum(counts)[:-1]])))
        nxt = np.concatenate([steps[s] for s in paths[:, -1]])
        paths = np.column_stack([np.repeat(paths, counts, axis=0), nxt])
    return paths, levels, reach


def brute_force(world, f, problem, delta, memo=None):
    """Expectimax over whole histories: the objective is computed from the full trajectory by
    stlc's semantics (every history at once, as one batch of traces), with no product state at
    all. `memo` ({d: satisfied per history}) may carry problem 1's verdicts over from another
    delta on the same world and formula."""
    T = f.hrz - 1
    memo = {} if memo is None else memo
    paths, levels, reach = histories(world, T + 1)
    trace = {s: world.labels[paths, j] for j, s in enumerate(world.signals)}
    if problem == "2":
        value = np.asarray(stlc.delayed_robustness(f, trace, delta), dtype=float)
    else:
        for d in range(delta + 1):
            if d not in memo:
                shifted = {s: np.concatenate([v[:, :1]] * d + [v[:, : v.shape[1] - d]], 1)
                           for s, v in trace.items()}  # fmt: skip
                memo[d] = np.asarray(stlc.satisfied(f, shifted), dtype=bool)
        value = np.all([memo[d] for d in range(delta + 1)], axis=0).astype(float)
    rank = np.cumsum(reach, axis=1) - 1  # rank[s, j]: j's place among s's one-step nodes
    for last, first in reversed(levels):  # the values of the histories one node shorter
        best = np.full(last.size, -np.inf)
        for a in range(world.n_actions):
            total = np.zeros(last.size)
            for k in range(world.successors.shape[2]):
                j, p = world.successors[last, a, k], world.probabilities[last, a, k]
                child = first + rank[last, np.maximum(j, 0)]
                total = np.where(j >= 0, total + p * value[child], total)
            best = np.maximum(best, total)
        value = best
    return float(value[0])


@pytest.mark.parametrize("name", ["reach", "stay"])
@pytest.mark.parametrize(("problem", "delta"), [("1", 1), ("2", 1), ("1", 0), ("2", 2)])
def test_dp_optimum_equals_brute_force_expectimax(name, problem, delta):
    world = grid_world(3, (0, 0), uniform_slip(0.3))
    f = TINY[name]
    assert np.isclose(
        optimum_value(world, f, problem, delta), brute_force(world, f, problem, delta)
    )


DELIVER = stlc.loads_spec(
    "signal x in [0, 3], y in [0, 2]\npred A := 0 < x < 1 & 1 < y < 2\n"
    "pred B := 2 < x < 3 & 0 < y < 1\nspec d := F[0,4) (A & F[0,3) B)\n"
)["d"]


@pytest.fixture(scope="module")
def merged():
    """The world of the merged-windows checks, and problem 1's verdicts shared by its deltas."""
    world = grid_world(3, (1, 0), uniform_slip(0.2), obstacles=[(0, 2), (1, 2), (2, 2)])
    return world, {}


@pytest.mark.parametrize(("problem", "delta"), [("1", 1), ("2", 1), ("1", 0)])
def test_dp_over_merged_windows_equals_brute_force(merged, problem, delta):
    world, memo = merged
    want = brute_force(world, DELIVER, problem, delta, memo)
    assert np.isclose(optimum_value(world, DELIVER, problem, delta), want)


@pytest.mark.parametrize("problem", ["1A", "2A"])
def test_the_window_quotient_moves_like_the_windows(problem):
    world = grid_world(5, (2, 0), obstacles=[(1, 2), (3, 2)])
    f = stlc.loads_spec(
        "signal x in [0, 5], y in [0, 5]\npred A := 0 < x < 1 & 4 < y < 5\n"
        "pred B := 4 < x < 5 & 0 < y < 1\nspec d := F[0,16) (A & F[0,5) B)\n"
    )["d"]
    mdp = build_mdp(world, f, problem, 2, "product")
    q = mdp.quotient
    assert q.n_classes < q.n_windows / 8  # it merges: 5173 windows of 4 nodes
    h = mdp.hrz_inner
    w = phi_windows(world, mdp.inner, mdp.objective.signals, h, problem == "1A")
    rng = np.random.default_rng(0)
    bits = q.code_bits - (q.n_classes - 1).bit_length()
    for _ in range(200):
        nodes, code = [world.start] * h, q.start
        for _ in range(12):
            u = nodes[-1]
            x = int(rng.choice(world.successors[u][world.successors[u] >= 0]))
            j = q.position[u, x]
            mid, code = q.mids[code >> bits, j], q.trans[code >> bits, j]
            nodes.append(x)
            window = np.searchsorted(w.codes, encode(np.array([nodes[-h:]]), world.n_nodes))
            assert mid == w.ids[window[0]] + 1
            assert code & ((1 << bits) - 1) == x


def test_dp_over_classes_equals_dp_over_raw_windows(monkeypatch):
    world = grid_world(4, (0, 0), obstacles=[(1, 1)])
    f = stlc.loads_spec(
        "signal x in [0, 4], y in [0, 4]\npred A := 0 < x < 1 & 3 < y < 4\n"
        "pred B := 3 < x < 4 & 0 < y < 1\nspec d := F[0,6) (A & F[0,3) B)\n"
    )["d"]
    merged = [optimum_value(world, f, p, 1) for p in ("1", "2")]
    import stlc.mdp.quotient as Q

    monkeypatch.setattr(Q, "_refine", lambda node, mids, nxt: np.arange(len(node)))
    raw = [optimum_value(world, f, p, 1) for p in ("1", "2")]
    assert np.allclose(merged, raw)
    assert build_mdp(world, f, "2A", 1, "product").quotient.n_classes > 50  # no merging


def test_case_study_optima_are_stable():
    reach = optimum(grid_world(6, (1, 1)), stlc.load_spec("specs/reach.stl").select(), 2)
    patrol = optimum(grid_world(4, (2, 2)), stlc.load_spec("specs/patrol.stl").select(), 1)
    assert reach.pr_robust > 0.9999 and reach.rho_delta > 1.49
    assert np.isclose(patrol.pr_robust, 0.539341, atol=1e-6)
    assert np.isclose(patrol.pr_sat, 0.638212, atol=1e-6)
    assert np.isclose(patrol.rho_delta, 0.039065, atol=1e-6)


@pytest.mark.parametrize(
    ("state", "protocol", "problem"),
    [
        ("tau", "authors", "2A"),
        ("tau", "normalized", "1A"),
        ("tau+time", "long", "2A"),
        ("product", "long", "1A"),
        ("product", "long", "2A"),
    ],
)
def test_exact_value_of_a_learned_policy_matches_sampling(state, protocol, problem):
    world = grid_world(4, (2, 2))
    f = stlc.load_spec("specs/patrol.stl").select()
    config = replace(PROTOCOLS[protocol], episodes=300)
    mdp = build_mdp(world, f, problem, 1, state, rewards=config.rewards)
    result = train(mdp, config, seed=0, progress=False, curve=False)
    exact = exact_value(mdp, result.table, config)
    paths = rollouts(mdp, result.table, config, 6000, seed=2)[:, : f.hrz]
    trace = world.trace(paths)
    if problem == "2A":
        sampled = stlc.semantics.api.delayed_robustness_batch(f, trace, 1)
    else:
        sampled = stlc.semantics.api.temporal_robustness_batch(f, trace) >= 1
    se = max(float(np.std(sampled)), 1e-3) / np.sqrt(len(sampled))
    assert abs(float(np.mean(sampled)) - exact) < 4.5 * se


def test_phi_windows_are_the_reachable_windows_with_their_values():
    world = grid_world(4, (2, 2), obstacles=[(0, 0)])
    f = stlc.load_spec("specs/patrol.stl").select()
    frag = f.require_fragment()
    windows = phi_windows(world, frag.inner_expanded, f.signals, frag.hrz_inner, boolean=False)
    expected = reachable(world, f.require_fragment().hrz_inner)
    assert windows.count == len(expected)
    nodes = digits(windows.codes, world.n_nodes, f.require_fragment().hrz_inner)
    assert {tuple(w) for w in nodes.tolist()} == expected
    for w, i in zip(nodes[::37].tolist(), windows.ids[::37], strict=True):
        trace = {s: world.labels[w, j] for j, s in enumerate(world.signals)}
        assert windows.values[i] == stlc.robustness(f.require_fragment().inner_expanded, trace)


def test_seeded_training_is_repeatable_bit_for_bit():
    world = grid_world(4, (2, 2))
    patrol = stlc.load_spec("specs/patrol.stl").select()
    mdp = build_mdp(world, patrol, "1A", 1, "tau", rewards="authors")
    config = replace(PROTOCOLS["authors"], episodes=500)
    a, b = train(mdp, config, seed=4, progress=False), train(mdp, config, seed=4, progress=False)
    n = a.table.n
    assert n == b.table.n
    assert np.array_equal(a.table.q[:n], b.table.q[:n])
    assert np.array_equal(a.table.keys[:n], b.table.keys[:n])
    assert np.array_equal(a.returns, b.returns) and np.array_equal(a.satisfied, b.satisfied)
    c = train(mdp, config, seed=5, progress=False)
    assert not np.array_equal(a.returns, c.returns)


def test_a_tiny_world_learns_to_reach_its_goal():
    world = grid_world(3, (0, 0), no_slip())
    f = TINY["reach"]
    for state in ("tau", "product"):
        mdp = build_mdp(world, f, "1A", 0, state)
        # one winning action sequence (NE, NE, then stay); epsilon decaying from 1 finds it
        config = replace(PROTOCOLS["decay"], episodes=3000)
        result = train(mdp, config, seed=0, progress=False)
        assert exact_value(mdp, result.table, config) == 1.0


@pytest.mark.parametrize("state", ["tau", "product"])
def test_checkpoint_kill_and_resume_gives_the_uninterrupted_run(tmp_path, state):
    world = grid_world(4, (2, 2))
    protocol = "authors" if state == "tau" else "long"
    config = replace(PROTOCOLS[protocol], episodes=600)
    patrol = stlc.load_spec("specs/patrol.stl").select()
    mdp = build_mdp(world, patrol, "2A", 1, state, rewards=config.rewards)
    whole = train(mdp, config, seed=1, progress=False)
    ckpt = tmp_path / "ck.npz"
    every = {
        "checkpoint": ckpt,
        "checkpoint_every": 100,
        "checkpoint_seconds": 0,
        "progress": False,
    }
    train(mdp, config, seed=1, stop_after=250, **every)
    assert read_meta(ckpt)["episodes_done"] == 250
    resumed = train(mdp, config, seed=1, resume=True, **every)
    n = whole.table.n
    assert resumed.table.n == n
    assert np.array_equal(resumed.table.q[:n], whole.table.q[:n])
    assert np.array_equal(resumed.table.keys[:n], whole.table.keys[:n])
    assert np.array_equal(resumed.returns, whole.returns)
    assert np.array_equal(resumed.satisfied, whole.satisfied)


def test_corrupt_and_mismatched_checkpoints(tmp_path):
    world = grid_world(4, (2, 2))
    f = stlc.load_spec("specs/patrol.stl").select()
    mdp = build_mdp(world, f, "1A", 1, "tau")
    config = replace(PROTOCOLS["normalized"], episodes=50)
    ckpt = tmp_path / "ck.npz"
    train(mdp, config, seed=0, checkpoint=ckpt, progress=False)
    other = build_mdp(world, f, "2A", 1, "tau")
    with pytest.raises(ConfigError, match="other tables: another world, spec, problem or delta"):
        load_checkpoint(ckpt, 9, other.fingerprint())
    product = build_mdp(world, f, "1A", 1, "product")
    with pytest.raises(ConfigError, match="state 'tau', these are state 'product'"):
        load_checkpoint(ckpt, 9, product.fingerprint())
    with pytest.raises(ConfigError, match="another learning config or seed: seed 0 -> 9"):
        train(mdp, config, seed=9, checkpoint=ckpt, resume=True, progress=False)
    longer = replace(config, episodes=60)
    with pytest.raises(ConfigError, match="episodes 50 -> 60"):
        train(mdp, longer, seed=0, checkpoint=ckpt, resume=True, progress=False)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(ckpt.read_bytes()[:100])
    with pytest.raises(ConfigError, match="corrupt"):
        load_checkpoint(bad, 9, mdp.fingerprint())
    with pytest.raises(ConfigError, match="does not exist"):
        load_checkpoint(tmp_path / "none.npz", 9, mdp.fingerprint())


def _seal(meta):
    from stlc.learn.checkpoint import _seal as seal

    return seal(meta)


def _crafted(tmp_path, source, **changes):
    with np.load(source) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"][()]))
    meta.update(changes.pop("meta", {}))
    meta["seal"] = _seal(meta)  # a consistent edit: the checks behind the seal are tested
    arrays["meta"] = np.array(json.dumps(meta))
    arrays.update(changes)
    path = tmp_path / "crafted.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: {"keys": np.where(a["keys"] == 0, -1, a["keys"])}, "non-negative"),
        (lambda a: {"q": np.full_like(a["q"], np.nan)}, "NaN or infinite"),
        (lambda a: {"q": a["q"].astype(np.complex128)}, "'q' must be float64"),
        (lambda a: {"q": a["q"][:, :3]}, "'q' must be float64 of shape"),
        (lambda a: {"keys": np.concatenate([a["keys"], a["keys"][:1]])}, "must be"),
        (lambda a: {"meta": {"episodes_done": "ten"}}, "'episodes_done' must be an integer"),
        (lambda a: {"meta": {"episodes_done": 10**9}}, "must be"),
        (lambda a: {"meta": {"rng": {"bit_generator": "nope"}}}, "generator state"),
        (lambda a: {"meta": {"schedule": [0.5, float("nan")]}}, "schedule"),
        (lambda a: {"meta": {"format": 1}}, "has format 1"),
        (lambda a: {"visits": -a["visits"] - 1}, "counts"),
    ],
)
def test_crafted_checkpoints_are_refused(tmp_path, change, message):
    world = grid_world(4, (2, 2))
    mdp = build_mdp(world, stlc.load_spec("specs/patrol.stl").select(), "1A", 1, "tau")
    config = replace(PROTOCOLS["normalized"], episodes=20)
    ckpt = tmp_path / "ck.npz"
    train(mdp, config, seed=0, checkpoint=ckpt, progress=False)
    with np.load(ckpt) as data:
        arrays = {k: data[k] for k in data.files}
    path = _crafted(tmp_path, ckpt, **change(arrays))
    with pytest.raises(ConfigError, match=message):
        load_checkpoint(path, 9, mdp.fingerprint(), config, 0)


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
            "delta=1\n[learning]\nprotocol='fast'\n",
            "learning.protocol: expected one of",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nalpha=0.3\n",
            "unknown keys alpha (known: alpha0, ",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nepsilon=2.0\n",
            "learning.epsilon: expected a number in [0, 1], got 2.0",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "delta=1\n[learning]\nstate='time'\n",
            "learning.state",
        ),
        ("this is = = not toml", "not valid TOML"),
        ("[world]\n[task]\n[extra]\n", "unknown sections extra (known: world, task, "),
    ],
)
def test_bad_configs(tmp_path, text, message):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(path)


GRID_TASK = "[task]\nspec='patrol.stl'\nproblem='1A'\ndelta=1\n"


@pytest.mark.parametrize(
    ("text", "message", "hint"),
    [
        (
            "[world]\nkind='grid'\nsise=4\nstart=[0,0]\n" + GRID_TASK,
            "world: unknown key 'sise'",
            "did you mean 'size'?",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstrat=[0,0]\n" + GRID_TASK,
            "world: unknown key 'strat'",
            "did you mean 'start'?",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n[task]\nspec='patrol.stl'\nproblem='1A'\n"
            "beta=2\n",
            "task: missing key 'delta'",
            "",
        ),  # beta is a key, not a typo of delta
        (
            "[world]\nkind='cfr'\nsize=5\n" + GRID_TASK + "[learning]\nstate='flag'\n",
            "world.kind: expected 'grid', 'graph' or 'cfer', got 'cfr'",
            "",
        ),
        (
            "[world]\nkind='grid'\nsize=4\nstart=[0,0]\n"
            + GRID_TASK
            + "[learning]\nepisodes='1000'\n",
            "learning.episodes: expected an integer in [1, ",
            "",
        ),
    ],
)
def test_config_typos_are_named_first(tmp_path, text, message, hint):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        load_config(path)
    assert info.value.hint == hint


def test_config_with_a_world_that_lacks_the_signals(tmp_path):
    (tmp_path / "s.stl").write_text("spec s := F[0,3) z > 1\n")
    path = tmp_path / "c.toml"
    path.write_text(
        "[world]\nkind='grid'\nsize=3\nstart=[0,0]\n[task]\nspec='s.stl'\nproblem='1A'\ndelta=1\n"
    )
    with pytest.raises(ConfigError, match="reads \\['z'\\]"):
        prepare(load_config(path))


def test_config_learning_overrides_apply():
    config = load_config("specs/corridor.toml")
    assert config.learning.episodes == 3000 and config.state == "tau"
    long = PROTOCOLS["long"]
    assert QLearningConfig.from_dict({"episodes": 7}, long).episodes == 7


def test_evaluation_reports_every_metric():
    experiment = prepare(load_config("specs/reach-1A.toml"), episodes=300)
    ev = run_experiment(experiment, 0, progress=False).evaluation
    table = train(experiment.mdp, experiment.learning, seed=0, progress=False).table
    again = evaluate(experiment.mdp, table, experiment.learning, n=1000, seed=[12345, 0])
    assert again.to_json() == ev.to_json()  # a run is its training and evaluation, no more
    data = ev.to_json()
    assert data["theta_cap"] == 14 and data["rollouts"] == 1000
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
            "--protocol",
            "normalized",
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


def test_reproduce_rows_do_not_depend_on_the_number_of_jobs():
    configs = [Path("specs/corridor.toml")]
    one = reproduce(seeds=3, states=("tau",), configs=configs, jobs=1, progress=False)
    two = reproduce(seeds=3, states=("tau",), configs=configs, jobs=2, progress=False)
    assert one == two
    assert one["rows"][0]["seeds"] == 3 and one["rows"][0]["protocol"] == "normalized"


def test_reproduce_refuses_the_same_config_twice_and_labels_clashing_stems(tmp_path):
    with pytest.raises(ConfigError, match="twice"):
        labels([Path("specs/corridor.toml"), Path("specs/corridor.toml")])
    other = tmp_path / "corridor.toml"
    assert labels([Path("specs/corridor.toml"), other]) == {
        "specs/corridor.toml": "specs/corridor",
        str(other): f"{tmp_path.name}/corridor",
    }


def test_cli_train_refuses_a_used_run_directory_and_a_locked_one(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "specs/corridor.toml", "--episodes", "50", "--out", str(out)]
    assert main(args) == 0
    assert json.loads((out / "eval.json").read_text())["episodes"] == 50
    capsys.readouterr()
    assert main(args) == 1
    assert "already holds a run" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0
    with open(out / LOCK_NAME) as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert main([*args, "--resume"]) == 1
        assert "in use by another" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main([*args[:-1], str(tmp_path / "file")]) == 1
    assert "not a directory" in capsys.readouterr().err


def test_cli_reproduce_refuses_the_counterfactual_protocol_off_the_product_state(capsys):
    assert main(["reproduce", "--protocol", "cfer", "--states", "tau,product"]) == 2
    err = capsys.readouterr().err
    assert "--protocol cfer runs on the product state only" in err and "Traceback" not in err
