"""Deep-RL runs through `stlc sweep`: the config of a PPO run, its checks, a tiny sweep whose
stored rows render the benchmark's table, and a run that is a function of its cell and seed."""

import dataclasses
import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from stlc.errors import ConfigError
from stlc.gym import ppo
from tests.cli_helpers import run
from tests.sweep_helpers import stable

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "specs" / "sweeps" / "deep-rl"
TINY = {"learning.steps": [32], "learning.n_envs": [2], "learning.n_steps": [16]}
TINY |= {"learning.batch_size": [16], "learning.n_epochs": [1], "evaluation.episodes": [2]}


def document(name: str = "reach") -> dict:
    return tomllib.loads((CONFIGS / f"{name}.toml").read_text(encoding="utf-8"))


def test_every_bundled_deep_rl_config_parses_and_builds_its_env():
    for path in sorted(CONFIGS.glob("*.toml")):
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        run = ppo.parse(doc, path.name)
        env = ppo.check(run, (path.parent / doc["task"]["spec"]).read_text(encoding="utf-8"))
        assert env.delta == run.delta and run.ppo["n_envs"] == 8 and run.episodes == 200


def test_a_run_reads_its_reward_beta_and_ppo_settings():
    doc = document("patrol")
    doc["task"]["reward"] = "2A@50"
    doc["learning"]["gamma"] = 0.9
    run = ppo.parse(doc)
    assert run.beta == 50.0 and run.rho_bounds == (-3.0, 0.5)
    assert run.wrapper_args() == {
        "labels": None,
        "delta": 1,
        "rho_bounds": (-3.0, 0.5),
        "beta": 50.0,
        "shaping_gamma": 0.9,
        "problem": "2A",
    }
    doc["task"]["reward"] = "1A+flag"
    assert ppo.parse(doc).wrapper_args()["observe"] == "flag"
    doc["task"]["reward"] = "2A+tau"  # the observation without the time left
    assert ppo.parse(doc).wrapper_args()["observe"] == "tau"
    shape = ppo.check(ppo.parse(doc), "G[0,3) x > 1").observation_space.shape
    assert shape == (2 + 2,)  # the position, the tau = 2 samples of x, no time left


def test_the_ppo_defaults_are_the_documented_ones():
    """docs/deep-rl.md's PPO settings, every row of its tables ran with them: a change of one
    must show here."""
    assert ppo.PPO_DEFAULTS == {
        "steps": 30_000,
        "n_envs": 8,
        "n_steps": 256,
        "batch_size": 256,
        "n_epochs": 10,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "log_std_init": 0.0,  # SB3's own: the initial action std is 1
    }
    assert ppo.parse(document("reach")).ppo["log_std_init"] == 0.0
    doc = document("patrol")  # the patrol's config sets std e^-0.5 = 0.61 (docs/deep-rl.md)
    assert ppo.parse(doc).ppo["log_std_init"] == -0.5
    doc["learning"]["log_std_init"] = 1  # any sign is a setting
    assert ppo.parse(doc).ppo["log_std_init"] == 1


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        ("task", "reward", "3B", "task.reward: expected one of"),
        ("task", "reward", "2A@fast", "bad beta"),
        ("task", "delta", -1, r"task.delta: expected an integer in \[0, 10000\]"),
        ("task", "delta", 10**6, r"task.delta: expected an integer in \[0, 10000\]"),
        ("task", "reward", "2A@nan", "beta must be a number > 0"),
        ("task", "reward", "2A@-1", "beta must be a number > 0"),
        ("learning", "steps", 10**11, r"learning.steps: expected at most 1000000000, got"),
        ("learning", "n_envs", 10**5, "learning.n_envs: expected at most 256"),
        ("evaluation", "episodes", 10**9, r"evaluation.episodes: expected an integer in"),
        ("task", "rho_bounds", [1], "task.rho_bounds: expected"),
        ("task", "deltaa", 1, r"task: unknown keys deltaa \(known: delta, reward, rho_bounds, sp"),
        ("world", "env", "stlc/Nowhere-v0", "world.env: expected a registered"),
        ("world", "labels", {"x": -1}, "world.labels"),
        ("learning", "steps", 0, "learning.steps: expected a number > 0"),
        ("learning", "learning_rate", True, "learning.learning_rate"),
        ("learning", "log_std_init", 21.0, r"learning.log_std_init: expected a number in \[-20"),
        ("learning", "log_std_init", "-1", "learning.log_std_init: expected a number"),
        ("learning", "log_std_init", True, "learning.log_std_init: expected a number"),
        pytest.param(
            "learning",
            "log_std_init",
            10**400,
            "learning.log_std_init: expected a number",
            id="huge-int-log-std",
        ),
        pytest.param(
            "learning",
            "learning_rate",
            10**400,
            "learning.learning_rate: expected a number",
            id="huge-int-rate",
        ),
        pytest.param(
            "task", "rho_bounds", [-(10**400), 1], "task.rho_bounds: expected", id="huge-int-bound"
        ),
        ("learning", "gamma", 9.9, r"learning.gamma: expected a number in \(0, 1\], got 9.9"),
        ("learning", "algorithm", "dqn", "learning.algorithm: expected 'ppo'"),
        ("evaluation", "episodes", 0, "evaluation.episodes"),
        ("paper", "pr_sat", 1.0, r"unknown sections paper \(known: world, task, learning, eval"),
    ],
)
def test_a_bad_deep_rl_config_is_a_config_error_that_names_the_key(section, key, value, message):
    doc = document()
    doc.setdefault(section, {})[key] = value
    with pytest.raises(ConfigError, match=message):
        ppo.parse(doc, "reach.toml")


@pytest.mark.parametrize(
    ("section", "key", "message", "hint"),
    [
        ("learning", "step", "learning: unknown keys step (known: algorithm, batch_", "steps"),
        ("evalution", "episodes", "unknown sections evalution (known: world, ", "evaluation"),
    ],
)
def test_an_unknown_deep_rl_key_reads_as_a_tabular_one_with_the_likely_key(
    section, key, message, hint
):
    doc = document()
    doc.setdefault(section, {})[key] = 1
    with pytest.raises(ConfigError) as caught:
        ppo.parse(doc, "reach.toml")
    assert caught.value.message.startswith(f"reach.toml: {message}")
    assert caught.value.hint == f"did you mean '{hint}'?"


def test_a_deep_rl_section_that_is_not_a_table_is_named():
    doc = {**document(), "evaluation": 3}
    with pytest.raises(ConfigError) as caught:
        ppo.parse(doc, "reach.toml")
    assert caught.value.message == "reach.toml: evaluation: expected a table, got 3"


def tiny_sweep(tmp_path: Path, rewards: list[str], seeds: int = 1) -> Path:
    axes = {"task.reward": rewards, **TINY}
    lines = ["[sweep]", f"configs = {json.dumps([str(CONFIGS / 'reach.toml')])}"]
    lines += [f"seeds = {seeds}", "[sweep.axes]"]
    lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in axes.items()]
    path = tmp_path / "sweep.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_bad_cell_stops_the_sweep_before_anything_runs(tmp_path, capsys):
    code, _out, err = run(capsys, "sweep", tiny_sweep(tmp_path, ["2A", "3B"]), "--dry-run")
    assert code == 1
    assert 'cell reach task.reward="3B"' in err and "task.reward: expected one of" in err


class TowardTheGoal:
    """A stand-in for a trained PPO model: full speed towards reach's goal (4.5, 4.5), which
    satisfies reach under every delay (the observation starts with the position)."""

    def predict(self, obs, deterministic=False):
        assert deterministic
        return np.clip(4.5 - obs[:, :2], -1.0, 1.0), None


def test_the_benchmark_table_is_rendered_from_a_sweeps_stored_ppo_runs(
    tmp_path, capsys, monkeypatch
):
    sys.path.insert(0, str(ROOT))
    from benchmarks import deep_rl

    trained = []

    def train(run_, spec, seed):
        trained.append(seed)
        return TowardTheGoal()

    monkeypatch.setattr(ppo, "train", train)
    monkeypatch.setattr(ppo, "check_available", lambda: None)  # the stand-in needs no torch
    sweep, out = tiny_sweep(tmp_path, ["2A"]), tmp_path / "store"
    code, _out, err = run(capsys, "sweep", sweep, "--out", out, "--jobs", "1")
    assert code == 0, err
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    (two_a,) = rows
    assert "error" not in two_a and two_a["reward"] == "2A" and len(trained) == 1
    assert two_a["beta"] == 2.99 and two_a["steps"] == 32 and two_a["episodes"] == 2
    assert two_a["pr_sat"] == two_a["pr_robust"] == two_a["sat_d1"] == two_a["sat_d2"] == 1.0
    assert two_a["mean_rho_delta"] > 0 and two_a["timing"]["wall_seconds"] > 0
    assert deep_rl.main(["--sweep", str(sweep), "--out", str(out), "--table-only"]) == 0
    table = capsys.readouterr().out
    assert "reach  2A      2.99     32" in table and "sat|d=2" in table
    # the same cell and seed again gives the same row: a run is a function of its cell and seed
    again = tmp_path / "again"
    assert run(capsys, "sweep", sweep, "--out", again, "--jobs", "1")[0] == 0
    rerun = [json.loads(line) for line in (again / "runs.jsonl").read_text().splitlines()]
    assert stable(rerun) == stable(rows) and trained[0] == trained[1]


def test_a_policy_that_stays_put_fails_reach_in_every_evaluation_episode(monkeypatch):
    monkeypatch.setattr(ppo, "EVAL_BATCH", 4)  # episodes reuse the envs
    run_ = dataclasses.replace(ppo.parse(document()), episodes=3)
    spec = (CONFIGS / document()["task"]["spec"]).read_text(encoding="utf-8")

    class Still:
        def predict(self, obs, deterministic=False):
            return np.zeros((len(obs), 2)), None

    verdicts = ppo.rollouts(Still(), ppo.env_maker(run_, spec), 10, seed=5)
    assert len(verdicts) == 10 and not any(v["satisfied"] for v in verdicts)
    metrics = ppo.evaluate(TowardTheGoal(), run_, spec, seed=5)
    assert metrics["pr_sat"] == metrics["sat_d2"] == 1.0


def test_the_table_shows_each_cell_over_its_seeds():
    sys.path.insert(0, str(ROOT))
    from benchmarks import deep_rl

    base = {"env": "stlc/PointReach-v0", "reward": "2A", "beta": 2.99, "steps": 10}
    rows = [
        {**base, "cell": "c", "pr_sat": p, "pr_robust": p, "sat_d1": 0.5, "mean_rho_delta": 0.1}
        | {"timing": {"wall_seconds": 2.0}}
        for p in (0.0, 1.0, 1.0)
    ]
    rows.append({"cell": "c", "error": "boom"})
    (entry,) = deep_rl.table_rows(["c"], rows)
    assert entry["seeds"] == 3 and entry["failed"] == 1
    assert entry["pr_sat"]["median"] == 1.0 and entry["pr_sat"]["low"] <= entry["pr_sat"]["iqm"]
    text = deep_rl.table([entry])
    assert "reach  2A" in text and "3 (1 failed)" in text and "sat|d=1" in text


def test_a_wrapper_error_of_a_sweep_cell_names_the_cell(tmp_path):
    """CartPole's phi has no flag form: the wrapper's refusal is named by the sweep cell."""
    from stlc.sweep.plan import check_cell
    from stlc.sweep.sweepfile import load_sweep

    sweep = tmp_path / "s.toml"
    configs = f'configs = ["{CONFIGS / "cartpole.toml"}"]'
    sweep.write_text(f'[sweep]\n{configs}\nseeds = 1\n[sweep.axes]\n"task.reward" = ["1A+flag"]\n')
    (cell,) = load_sweep(sweep).cells
    with pytest.raises(ConfigError, match=r'cell cartpole task.reward="1A\+flag": .*flag state'):
        check_cell(cell)


def test_the_flag_rows_are_every_deep_rl_task_whose_phi_has_a_flag_form():
    from stlc.sweep.plan import check_cells
    from stlc.sweep.sweepfile import load_sweep

    sweeps = ROOT / "specs" / "sweeps"
    flag = load_sweep(sweeps / "deep-rl-flag.toml")
    infos = check_cells(flag)  # every flag cell builds its wrapper
    assert {i.cell.label for i in infos} | {"cartpole"} == {
        c.label for c in load_sweep(sweeps / "deep-rl.toml").cells
    }
    assert {i.cell.document["task"]["reward"] for i in infos} == {"1A+flag", "2A+flag"}


def test_a_deep_rl_sweep_without_stable_baselines3_stops_before_anything_runs(
    tmp_path, capsys, monkeypatch
):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda m, *a: None if m == "torch" else real(m, *a)
    )
    sweep, out = tiny_sweep(tmp_path, ["2A"]), tmp_path / "store"
    code, _out, err = run(capsys, "sweep", sweep, "--out", out, "--jobs", "1")
    assert code == 1 and "torch cannot be imported here" in err and "stlc[rl]" in err
    assert not (out / "runs.jsonl").exists()
