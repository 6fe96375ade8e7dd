"""Sweeps: sweep files and cells, documents, seeds, the store, the local backend, the summary."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from stlc.cli import main
from stlc.errors import StlcError
from stlc.sweep import load_sweep, read_rows, run_sweep, summarize, summary_text
from stlc.sweep.document import dumps, with_value
from stlc.sweep.plan import check_cells
from stlc.sweep.seeds import run_seed, run_seeds
from stlc.sweep.stats import estimate, iqm, mean
from stlc.sweep.store import open_store
from tests.sweep_helpers import stable, store_lines, write_sweep


def test_document_round_trips_through_toml():
    doc = {
        "world": {
            "kind": "graph",
            "nodes": {"a b": {"x": 1.5, "y": -2}, 'q"uote': {"x": float("inf")}},
            "edges": [{"from": "a b", "to": 'q"uote', "action": "go"}],
            "actions": ["go", "stay"],
        },
        "task": {"spec": "ü/s\\t\n.stl", "delta": 0, "ok": True},
    }
    assert tomllib.loads(dumps(doc)) == doc


def test_with_value_sets_dotted_keys_on_a_copy():
    doc = {"task": {"delta": 1}}
    assert with_value(doc, "task.delta", 3) == {"task": {"delta": 3}}
    assert with_value(doc, "world.size", 5) == {"task": {"delta": 1}, "world": {"size": 5}}
    assert doc == {"task": {"delta": 1}}
    with pytest.raises(StlcError, match=r"task\.delta is 1, not a table"):
        with_value(doc, "task.delta.x", 3)


def test_seeds_are_the_documented_seed_sequence():
    key = "reach-1A task.delta=0"
    assert run_seeds(key, 4) == tuple(run_seed(key, i) for i in range(4))
    assert len(set(run_seeds(key, 50))) == 50
    assert all(0 <= s < 2**63 for s in run_seeds(key, 50))
    # pinned: a change of the scheme would silently change every stored sweep
    assert run_seed(key, 0) == run_seed("reach-1A task.delta=0", 0) != run_seed(key, 1)
    assert run_seed("a", 0) == 3067575369850259694


def test_cells_are_every_config_and_axis_value(tmp_path):
    path = write_sweep(
        tmp_path,
        {"task.delta": [0, 2], "learning.state": ["tau", "product"]},
        seeds=3,
        configs=("reach-1A.toml", "patrol-1A.toml"),
    )
    sweep = load_sweep(path)
    assert len(sweep.cells) == 8 and sweep.runs == 24
    first = sweep.cells[0]
    assert first.key == (
        'reach-1A learning.episodes=60 evaluation.rollouts=20 task.delta=0 learning.state="tau"'
    )
    assert first.document["task"]["delta"] == 0
    assert first.document["learning"]["state"] == "tau"
    assert {c.label for c in sweep.cells} == {"reach-1A", "patrol-1A"}


@pytest.mark.parametrize(
    ("axes", "extra", "message"),
    [
        (
            {"task.deltaa": [1]},
            "",
            r"cell reach-1A .*task.deltaa=1: .*unknown keys deltaa \(known: beta, delta,",
        ),
        ({"learning.state": ["tau", "bogus"]}, "", r'learning.state="bogus": .*learning.state'),
        ({"world.size": [0]}, "", r"cell reach-1A .*world.size=0: .*world.size"),
        ({"task.delta": []}, "", r"task.delta: expected a non-empty list"),
        ({"delta": [1]}, "", r"axis 'delta': expected a dotted config key"),
        ({"paper.pr_sat": [1]}, "", r"axis 'paper.pr_sat'"),
        ({"task.delta": [1, 1]}, "", r"a value is given twice"),
        ({}, "jobs = 3", r"unknown keys jobs \(known: "),
        ({"task.spec": ["missing.stl"]}, "", r'task.spec="missing.stl": cannot read spec'),
    ],
)
def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, axes, extra, message):
    path = write_sweep(tmp_path, axes, extra=extra)
    out = tmp_path / "out"
    with pytest.raises(StlcError, match=message):
        run_sweep(load_sweep(path), out)
    assert not (out / "runs.jsonl").exists()


def test_unquoted_dotted_axis_is_explained(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[sweep]\nconfigs = ["x.toml"]\nseeds = 1\n[sweep.axes]\ntask.delta = [1]\n')
    with pytest.raises(StlcError, match="quote dotted keys"):
        load_sweep(path)


def test_local_rows_are_identical_whatever_jobs_and_chunking(tmp_path):
    path = write_sweep(tmp_path, {"task.delta": [0, 1]}, seeds=3)
    sweep = load_sweep(path)
    one = run_sweep(sweep, tmp_path / "one", jobs=1, chunk=3)
    two = run_sweep(sweep, tmp_path / "two", jobs=2, chunk=1)
    assert one.ran == two.ran == 6
    assert stable(one.rows) == stable(two.rows)
    assert stable(store_lines(tmp_path / "one")) == stable(one.rows)
    row = one.rows[0]
    for key in ("cell", "seed", "exact_value", "optimum_pr_robust", "value_over_optimum"):
        assert key in row
    assert set(row["timing"]) >= {"wall_seconds", "worker_peak_rss_bytes", "host"}
    assert row["seed"] == run_seed(row["cell"], row["seed_index"])
    again = run_sweep(sweep, tmp_path / "one", jobs=1)  # resume: nothing left to run
    assert again.ran == 0 and len(store_lines(tmp_path / "one")) == 6


def test_a_failed_run_is_recorded_and_the_rest_go_on(tmp_path):
    # a billion rollouts pass the config's checks but are refused when the run evaluates
    path = write_sweep(tmp_path, {"evaluation.rollouts": [20, 10**9]}, seeds=2)
    sweep = load_sweep(path)
    outcome = run_sweep(sweep, tmp_path / "out", jobs=1)
    failed = [r for r in outcome.rows if "error" in r]
    assert len(failed) == 2 and len(outcome.rows) == 4
    assert all("rollouts" in r["error"] for r in failed)
    assert all("exact_value" not in r for r in failed)
    summary = summarize(sweep, outcome.rows)
    assert summary["failed"] == 2
    assert "2 (2 failed)" in summary_text(summary)
    assert run_sweep(sweep, tmp_path / "out").ran == 0  # an error is a result: not rerun


def test_corrupt_store_line_is_an_error_naming_it(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.jsonl").write_text(
        '{"cell": "a", "seed_index": 0, "seed": 1, "timing": {}}\nnot json\n'
    )
    with pytest.raises(StlcError, match=r"runs.jsonl:2: not a row of a sweep store"):
        read_rows(out)
    (out / "runs.jsonl").write_text('{"cell": "a", "seed_index": 0}\n')
    with pytest.raises(StlcError, match=r"runs.jsonl:1: .*expected"):
        read_rows(out)


def test_torn_last_line_is_dropped_on_resume(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    whole = '{"cell": "a", "seed_index": 0, "seed": 1, "timing": {}}\n'
    (out / "runs.jsonl").write_text(whole + '{"cell": "a", "seed_')
    with open_store(out) as store:
        assert [r["cell"] for r in store.rows] == ["a"]
    assert (out / "runs.jsonl").read_text() == whole
    assert "incomplete last line" in capsys.readouterr().err


def test_two_sweeps_into_one_directory_are_refused(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path))
    with open_store(tmp_path / "out"), pytest.raises(StlcError, match="in use"):
        run_sweep(sweep, tmp_path / "out")


def test_ray_backend_without_ray_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    sweep = load_sweep(write_sweep(tmp_path, seeds=1))
    with pytest.raises(StlcError) as info:
        run_sweep(sweep, tmp_path / "out", backend="ray")
    assert "pip install 'stlc[ray]'" in info.value.format()
    assert not (tmp_path / "out").exists()  # refused before the store is opened
    with pytest.raises(StlcError, match=r"unknown backend 'dask' \(known: local, ray\)"):
        run_sweep(sweep, tmp_path / "out", backend="dask")
    assert not (tmp_path / "out").exists()


def test_iqm_is_the_trimmed_mean():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    for n in (1, 4, 7, 20):
        x = rng.normal(size=n)
        assert iqm(x[None, :])[0] == pytest.approx(scipy_stats.trim_mean(x, 0.25))


def test_stratified_bootstrap_is_seeded_and_brackets_the_estimate():
    strata = [np.array([0.0, 0.1, 0.2]), np.array([0.9, 1.0])]
    a = estimate(strata, mean, np.random.default_rng(1))
    b = estimate(strata, mean, np.random.default_rng(1))
    assert a == b and a.low <= a.value <= a.high
    assert a.value == pytest.approx(0.44)
    # every replicate keeps three values of the first cell and two of the second
    assert a.low >= (0 + 0 + 0 + 0.9 + 0.9) / 5 and a.high <= (0.2 * 3 + 2) / 5


def test_cli_dry_run_summary_json_and_plots(tmp_path, capsys):
    path = write_sweep(
        tmp_path,
        {
            "task.delta": [0, 1],
            "learning.state": ["tau", "product"],
            "learning.episode_length": ["horizon"],
        },
        seeds=2,
    )
    out = str(tmp_path / "out")
    assert main(["sweep", str(path), "--out", out, "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "4 cells, 8 runs, 8 to run" in text and "largest cell: reach-1A" in text
    plots = tmp_path / "plots"
    assert main(["sweep", str(path), "--out", out, "--jobs", "2", "--plot", str(plots)]) == 0
    text = capsys.readouterr().out
    assert "8 of 8 runs (4 cells x 2 seeds), 0 failed" in text and "IQM" in text
    assert sorted(p.name for p in plots.iterdir()) == [
        "curves-reach-1A.png",
        "heatmap-reach-1A.png",
    ]
    assert main(["sweep", str(path), "--out", out, "--summary", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["finished"] == 8 and payload["ran"] == 0
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved["groups"] == payload["groups"]
    (group,) = payload["groups"]
    assert set(group["all"]["value_over_optimum"]) == {"mean", "median", "iqm"}


def test_cli_errors_exit_1_and_usage_2(tmp_path, capsys):
    path = write_sweep(tmp_path, {"task.deltaa": [1]})
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 1
    assert "cell reach-1A" in capsys.readouterr().err
    assert main(["sweep", str(path), "--backend", "spark"]) == 2
    assert main(["sweep", str(tmp_path / "none.toml")]) == 1
    assert "none.toml" in capsys.readouterr().err


EXAMPLES = Path(__file__).resolve().parents[1] / "specs" / "sweeps"


def test_a_spec_axis_fills_the_templated_spec(tmp_path):
    sweep = load_sweep(EXAMPLES / "hold.toml")
    assert [c.spec_text.count("G[0,2) Goal") for c in sweep.cells] == [0, 1, 0]
    assert "{{hold}}" not in sweep.cells[0].spec_text
    infos = check_cells(sweep)
    assert [i.cell.key.split()[2] for i in infos] == ["spec.hold=1", "spec.hold=2", "spec.hold=3"]
    with pytest.raises(StlcError, match=r"spec\.hold=1: axis 'spec\.hold': .*reach\.stl has no"):
        load_sweep(write_sweep(tmp_path, {"spec.hold": [1]}))


def test_the_example_sweeps_are_valid():
    counts = {p.name: len(load_sweep(p).cells) for p in sorted(EXAMPLES.glob("*.toml"))}
    tabular = {"grid.toml": 36, "hold.toml": 3, "small.toml": 4, "table-cfer.toml": 345}
    deep_rl = {"deep-rl.toml": 30, "deep-rl-flag.toml": 10, "deep-rl-quick.toml": 3}
    assert counts == {**tabular, **deep_rl}
    check_cells(load_sweep(EXAMPLES / "small.toml"))


def test_the_dry_run_in_the_docs_is_exact(capsys):
    docs = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    block = docs.split("```console\n$ stlc sweep specs/sweeps/small.toml --dry-run")[1]
    argv, expected = block.split("```")[0].split("\n", 1)
    root = Path(__file__).resolve().parents[1]
    args = ["sweep", str(root / "specs/sweeps/small.toml"), "--dry-run", "--out", "/nonexistent"]
    assert argv == " --out runs/small"
    assert main(args) == 0
    shown = capsys.readouterr().out.replace(str(root / "specs/sweeps/small.toml"), "")
    assert shown == expected


def test_an_unreachable_ray_address_is_refused_at_once():
    from stlc.raycluster import check_reachable

    with pytest.raises(StlcError, match=r"cannot reach the Ray cluster at 127\.0\.0\.1:1"):
        check_reachable("127.0.0.1:1")
    check_reachable("ray://head:10001")  # Ray client addresses are left to Ray


def test_a_store_made_with_another_config_is_refused(tmp_path):
    from tests.sweep_helpers import SPECS

    config = tmp_path / "reach-1A.toml"
    text = (SPECS / "reach-1A.toml").read_text()
    config.write_text(text)
    (tmp_path / "reach.stl").write_text((SPECS / "reach.stl").read_text())
    path = tmp_path / "s.toml"
    path.write_text(
        '[sweep]\nconfigs = ["reach-1A.toml"]\nseeds = 1\n[sweep.axes]\n'
        '"learning.episodes" = [30]\n"evaluation.rollouts" = [10]\n'
    )
    assert run_sweep(load_sweep(path), tmp_path / "out").ran == 1
    config.write_text(config.read_text().replace('slip = "paper"', 'slip = "none"'))
    with pytest.raises(StlcError, match="were made with another config or spec"):
        run_sweep(load_sweep(path), tmp_path / "out")
