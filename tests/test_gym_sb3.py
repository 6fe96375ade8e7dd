"""The real Stable-Baselines3 path of a deep-RL run (`stlc.gym.ppo`): torch, PPO's training
on the wrapped env and the evaluation under delays, on a tiny budget. Importing torch and
building PPO take about 15 s, so these tests are marked `sb3` and run only when selected:
`pytest -m sb3 tests/test_gym_sb3.py` (the rl extra, `pip install '.[rl]'`; docs/development.md)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from stlc.gym import ppo

CONFIGS = Path(__file__).resolve().parents[1] / "specs" / "sweeps" / "deep-rl"
TINY = {"steps": 64, "n_envs": 2, "n_steps": 32, "batch_size": 32, "n_epochs": 1}


@pytest.fixture
def selected(request):
    if "sb3" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a Stable-Baselines3 test: select it with -m sb3")
    pytest.importorskip("stable_baselines3")


def tiny(name: str, reward: str) -> tuple[dict, str]:
    doc = tomllib.loads((CONFIGS / f"{name}.toml").read_text(encoding="utf-8"))
    doc["task"]["reward"] = reward
    doc["learning"].update(TINY)
    doc["evaluation"]["episodes"] = 3
    return doc, (CONFIGS / doc["task"]["spec"]).read_text(encoding="utf-8")


def parameters(model) -> np.ndarray:
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


@pytest.mark.sb3
def test_ppo_trains_on_the_wrapped_env_and_a_run_is_a_function_of_its_seed(selected):
    import torch

    doc, spec = tiny("patrol", "2A")
    run = ppo.parse(doc)
    model = ppo.train(run, spec, seed=3)
    assert torch.get_num_threads() == 1
    assert model.num_timesteps >= TINY["steps"] and model.n_envs == 2
    # the policy reads the wrapper's observation: position, then the tau-window (and the time)
    assert model.observation_space == ppo.check(run, spec).observation_space
    # the Gaussian policy starts at std e^-0.5 (patrol.toml's log_std_init), not SB3's 1;
    # one tiny update moves it by at most about the learning rate per step
    log_std = model.policy.log_std.detach().numpy()
    assert log_std.shape == (2,) and np.allclose(log_std, -0.5, atol=0.01)
    again, other = ppo.train(run, spec, seed=3), ppo.train(run, spec, seed=4)
    assert np.array_equal(parameters(model), parameters(again))
    assert not np.array_equal(parameters(model), parameters(other))
    metrics = ppo.evaluate(model, run, spec, seed=5)
    assert set(metrics) == {"pr_sat", "pr_robust", "mean_rho_delta", "sat_d1"}
    assert all(0.0 <= metrics[k] <= 1.0 for k in ("pr_sat", "pr_robust", "sat_d1"))
    assert metrics == ppo.evaluate(again, run, spec, seed=5)


@pytest.mark.sb3
@pytest.mark.parametrize(("name", "reward"), [("reach", "product"), ("cartpole", "1A")])
def test_a_sweep_rows_metrics_come_from_a_real_ppo_run(selected, name, reward):
    doc, spec = tiny(name, reward)
    row = ppo.run_metrics(doc, spec, seed=0)
    assert row["reward"] == reward and row["steps"] == TINY["steps"] and row["episodes"] == 3
    assert (row["beta"] is None) == (reward == "product")
    delays = {f"sat_d{d}" for d in range(1, row["delta"] + 1)}
    assert delays <= set(row) and np.isfinite(row["mean_rho_delta"])
