"""`state = "flag"` from configs and `stlc train`: the follow-up's learners as protocols, their
rows, and the errors of configs the flag state cannot run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from stlc.errors import ConfigError
from stlc.experiments.config import load_config
from stlc.experiments.flag_run import FlagExperiment, flag_plan, run_flag
from stlc.experiments.run import prepare, prepare_any
from stlc.learn.flag_learn import train_flag
from stlc.learn.flag_optimum import flag_optimum
from stlc.learn.flag_protocol import FLAG_PROTOCOLS, FlagProtocol, named_protocol
from tests.cli_helpers import run

ROOT = Path(__file__).resolve().parents[1]
CFER = ROOT / "specs" / "cfer"
EXAMPLE = CFER / "flag-charging.toml"


def flag_config(tmp_path: Path, learning: str = "", world: str = "", task: str = "") -> Path:
    """The bundled example with [learning] (and optionally [world] / [task]) replaced."""
    for spec in ("charging.stl", "patrolling.stl"):
        shutil.copy(CFER / spec, tmp_path / spec)
    world = world or 'kind = "cfer"\nsize = 5'
    task = task or 'spec = "charging.stl"\nname = "tau5"\nproblem = "1A"\ndelta = 1'
    learning = learning or 'state = "flag"\nprotocol = "naiveER"\nepisodes = 120'
    path = tmp_path / "flag.toml"
    path.write_text(
        f"[world]\n{world}\n[task]\n{task}\n[learning]\n{learning}\n[evaluation]\nrollouts = 50\n"
    )
    return path


def test_protocols_carry_the_authors_values() -> None:
    assert FLAG_PROTOCOLS["cfer-corrected"] == FlagProtocol("cfer", counterfactuals="corrected")
    grid10 = named_protocol("cfer-corrected", "charging", 10)
    assert (grid10.episodes, grid10.eps_decay, grid10.counterfactuals) == (10000, 1000, "corrected")
    assert named_protocol("naive", "patrolling", 10) == FlagProtocol("naive")


def test_config_prepares_the_named_protocol_with_overrides(tmp_path: Path) -> None:
    learning = 'state = "flag"\nprotocol = "cfer-corrected"\nepisodes = 70\nbatch = 8'
    experiment = prepare_any(load_config(flag_config(tmp_path, learning)))
    assert isinstance(experiment, FlagExperiment)
    assert experiment.task == "charging" and experiment.protocol == "cfer-corrected"
    p = experiment.learning
    assert (p.algorithm, p.counterfactuals, p.episodes, p.batch, p.lr) == (
        "cfer",
        "corrected",
        70,
        8,
        0.01,
    )
    plan = flag_plan(experiment)
    assert plan.counterfactuals_per_step == 5 + 2  # f < 5: g = -1; f = 5 (G holds): g = 0, 1
    assert plan.table_states == 18 * experiment.machine.n_combos
    # --state flag on the product config of a bundled cell: the default protocol, cfer
    cell = prepare_any(load_config(CFER / "charging-grid5-tau5-delta1.toml"), "flag")
    assert isinstance(cell, FlagExperiment) and cell.protocol == "cfer"


def test_a_run_is_its_seed_and_values_its_policy_exactly(tmp_path: Path) -> None:
    experiment = prepare_any(load_config(flag_config(tmp_path)))
    assert isinstance(experiment, FlagExperiment)
    result = run_flag(experiment, seed=3)
    row = result.row()
    direct = train_flag(experiment.machine, experiment.world, experiment.learning, 3, 100)
    assert row["exact_value"] == direct.final.pr_robust
    assert row["q_entries"] == direct.q_entries
    best = flag_optimum(experiment.machine, experiment.world)
    assert 0 <= row["exact_value"] <= best.pr_robust + 1e-12
    assert row["exact_pr_flag"] <= row["exact_pr_sat"] + 1e-12
    for key in ("pr_sat", "pr_robust", "mean_rho", "mean_theta", "rollouts"):
        assert key in row
    assert run_flag(experiment, seed=3).row() == row


def test_stlc_train_flag_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config, out = flag_config(tmp_path), tmp_path / "run"
    code, text, err = run(capsys, "train", config, "--out", out, "--json")
    assert code == 0, err
    payload = json.loads(text)
    assert payload["state"] == "flag" and payload["protocol"] == "naiveER"
    assert payload["episodes"] == 120 and payload["rollouts"] == 50
    assert json.loads((out / "eval.json").read_text())["exact_value"] == payload["exact_value"]
    curve = (out / "curve.csv").read_text().splitlines()
    assert curve[0] == "episode,exact_value" and curve[-1].startswith("120,")
    code, text, err = run(capsys, "train", config, "--out", out, "--resume")
    assert code == 1 and "keeps no checkpoint" in err
    code, text, _ = run(capsys, "train", config, "--dry-run", "--protocol", "cfer")
    assert code == 0 and "protocol 'cfer'" in text and "counterfactual experiences" in text


@pytest.mark.parametrize(
    ("world", "task", "learning", "message"),
    [
        ('kind = "grid"\nsize = 3\nstart = [0, 0]', "", "", 'kind = "cfer"'),
        ("", 'spec = "charging.stl"\nname = "tau5"\nproblem = "2A"\ndelta = 1', "", "Problem 1"),
        ("", "", 'state = "flag"\nprotocol = "authors"', "protocols of state 'flag'"),
        (
            "",
            "",
            'state = "flag"\nalpha0 = 0.5',
            "unknown keys alpha0 for state 'flag' (known: batch, ",
        ),
        ("", "", 'state = "flag"\nlr = 2', "lr must be a number in [0, 1]"),
        ("", "", 'state = "tau"\nprotocol = "cfer"', "state 'tau' has none"),
        ("", "", 'state = "tau"\nprotocol = "naiveER"', "expected one of authors, normalized, "),
    ],
)
def test_configs_the_flag_state_cannot_run(
    tmp_path: Path, world: str, task: str, learning: str, message: str
) -> None:
    with pytest.raises(ConfigError, match=r"flag\.toml") as info:
        load_config(flag_config(tmp_path, learning, world, task))
    assert message in info.value.message


def test_formulas_outside_the_flags_shapes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "odd.stl").write_text(
        "signal x in [0, 1], y in [0, 1]\npred A := 0.6 < x < 1 & y < 0.4\n"
        "pred B := x < 0.4 & 0.6 < y < 1\n"
        "spec unequal := G[0,10) (F[0,3) A & F[0,5) B)\n"
        "spec nested := F[0,10) F[0,5) F[0,2) A\n"
    )
    for name, says in (("unequal", "equal inner intervals"), ("nested", "state formula")):
        task = f'spec = "odd.stl"\nname = "{name}"\nproblem = "1A"\ndelta = 0'
        config = flag_config(tmp_path, task=task)
        code, _, err = run(capsys, "train", config, "--dry-run")
        assert code == 1 and "odd.stl" in err and says in err, err
        assert "the flag state runs the follow-up's tasks" in err


def test_state_protocol_mismatch_from_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = load_config(CFER / "charging-grid5-tau5-delta1.toml")
    with pytest.raises(
        ConfigError,
        match="protocol 'naive' is a protocol of state 'flag'; state 'product' takes one of "
        "authors, ",
    ):
        prepare(config, "product", "naive")
    code, _, err = run(capsys, "train", flag_config(tmp_path), "--protocol", "long", "--dry-run")
    assert code == 1 and "error: --protocol long is not a protocol of state 'flag' (known: " in err
    assert f"(known: {', '.join(FLAG_PROTOCOLS)})" in err and ".toml" not in err, err
    tau = CFER / "charging-grid5-tau5-delta1.toml"
    code, _, err = run(
        capsys, "train", tau, "--state", "product", "--protocol", "naive", "--dry-run"
    )
    assert code == 1 and "error: --protocol naive is not a protocol of state 'product'" in err


def test_a_flag_state_on_another_world_blames_the_world_before_the_protocol(tmp_path):
    """A sweep axis learning.state = "flag" on a paper config keeps its protocol ('authors'):
    the error names the world, the real fault, not the protocol."""
    specs = Path(__file__).resolve().parents[1] / "specs"
    text = (specs / "patrol-1A.toml").read_text().replace('state = "tau"', 'state = "flag"')
    text = text.replace('spec = "', f'spec = "{specs}/')
    (tmp_path / "x.toml").write_text(text)
    with pytest.raises(ConfigError, match=r"learning.state: 'flag' needs the follow-up's world"):
        load_config(tmp_path / "x.toml")
