"""Beyond the paper's sizes: the bundled 5 x 5 delivery task, tau = 7 (specs/deliver.toml)."""

import json
import math
from pathlib import Path

import pytest

from stlc.cli import main
from stlc.experiments.config import load_config
from stlc.experiments.run import prepare, run_experiment, train_plan
from stlc.learn.optimum import optimum, reachable_states

ROOT = Path(__file__).resolve().parents[1]
DELIVER = ROOT / "specs" / "deliver.toml"


@pytest.fixture(scope="module")
def product():
    """The delivery task prepared with the product state (shared: it takes a second to build)."""
    return prepare(load_config(DELIVER), state="product")


@pytest.fixture(scope="module")
def best(product):
    return optimum(product.world, product.formula, product.config.delta)


def test_the_optimum_of_the_delivery_task(best):
    assert math.isclose(best.pr_robust, 0.766763, abs_tol=1e-6)
    assert math.isclose(best.rho_delta, 0.255705, abs_tol=1e-6)
    assert math.isclose(best.pr_sat, 0.820221, abs_tol=1e-6)


def test_long_scales_its_episodes_with_the_reachable_product_states(product):
    config = load_config(DELIVER)
    states = reachable_states(product.mdp)
    assert states == 31593
    assert product.learning.episodes == math.ceil(40 * states) > 1_000_000
    assert prepare(config, state="product", episodes=5000).learning.episodes == 5000
    small = prepare(load_config(ROOT / "specs" / "patrol-1A.toml"), state="product")
    assert small.learning.episodes == 1_000_000  # the floor: the paper's rows are unchanged


def test_the_product_learner_reaches_nine_tenths_of_the_optimum_by_default(best):
    experiment = prepare(load_config(DELIVER))  # the config's own state and protocol
    assert experiment.state == "product" and experiment.protocol == "long"
    result = run_experiment(experiment, seed=1, progress=False, curve=False)
    assert result.evaluation.exact_value is not None
    assert result.evaluation.exact_value >= 0.9 * best.rho_delta


def test_train_dry_run_prints_the_plan_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", str(DELIVER), "--out", str(out), "--dry-run", "--json"]
    assert main(argv) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["state"] == "product" and plan["reachable_states"] == 31593
    assert plan["classes"] == 572 and plan["steps"] == 19
    assert not out.exists()
    assert main(["train", str(DELIVER), "--state", "tau", "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "state 'tau', protocol 'authors', 10000 episodes of 21 steps" in text


def test_the_plan_of_every_state_option_is_known_before_training(product):
    config = load_config(DELIVER)
    for state in ("tau", "tau+time", "product"):
        plan = train_plan(product if state == "product" else prepare(config, state=state))
        # the tau states enumerate phi's windows; the product state builds phi's window
        # machine instead: 7542 (machine state, node) pairs, never the 32353 windows
        assert plan.bytes_per_state == 133
        assert plan.phi_windows == (7542 if state == "product" else 32353)
        assert (plan.classes is None) == (state != "product")


def test_a_capped_episode_count_is_said_in_the_plan_and_warned(monkeypatch, capsys, product):
    """The automatic count (episodes per reachable product state) has a cap; hitting it is
    never silent: the plan says "capped" and preparing the run warns."""
    import stlc.experiments.run as run
    from stlc import StlcWarning
    from stlc.report import train_plan_text

    monkeypatch.setattr(run, "MAX_AUTO_EPISODES", 1_100_000)  # 40 per state: 1263720
    with pytest.warns(StlcWarning, match="capped at 1100000"):
        experiment = prepare(load_config(DELIVER), state="product")
    plan = train_plan(experiment)
    assert plan.episodes == 1_100_000 and plan.capped_from == 40 * plan.reachable_states
    assert f"1100000 episodes (capped: {plan.capped_from} asked for)" in train_plan_text(plan)
    monkeypatch.undo()
    plan = train_plan(product)  # prepared with the real cap
    assert plan.capped_from is None and "capped" not in train_plan_text(plan)
