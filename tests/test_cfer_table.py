"""Table II (`stlc reproduce --table cfer`) and its reference data."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from stlc.cli import main
from stlc.errors import StlcError
from stlc.experiments.cfer_reference import OPTIMA, SAVED
from stlc.paper.cfer_table import authors_runs, cell_paths, table_sweep
from stlc.sweep import read_rows


def test_reference_data_covers_every_cell() -> None:
    assert set(OPTIMA) == {p.stem for p in cell_paths()}
    assert len(SAVED) == 68
    runs = authors_runs("charging-grid10-tau5-delta4", "cfer")
    assert runs == {"0420": {"pr_sat": 0.0561, "pr_robust": 0.0012, "test_p_sat": None}}
    assert set(authors_runs("reaching-grid5-tau5-delta0", "naive")) == {"0420", "0905"}
    assert set(authors_runs("patrolling-T5-grid5-tau5-delta0", "cfer")) == {"0905"}


def test_unknown_cell_is_an_error() -> None:
    with pytest.raises(StlcError, match="no bundled cell"):
        cell_paths(["charging-grid7-*"])
    with pytest.raises(StlcError) as typo:
        cell_paths(["chargin-grid5-tau5-delta4"])
    assert typo.value.hint.startswith("did you mean charging-grid5-tau5-delta4")


def test_reproduce_table_cfer_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["reproduce", "--table", "cfer", "--cells", "charging-grid5-tau5-delta1"]
    argv += ["--seeds", "2", "--episodes", "150", "--no-product", "--jobs", "1"]
    code = main([*argv, "--out", str(tmp_path / "store"), "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    result = json.loads(out)
    rows = result["rows"]
    assert result["ran"] == 6 and len(read_rows(tmp_path / "store")) == 6
    assert [r["algorithm"] for r in rows] == ["naive", "naiveER", "cfer"]
    for r in rows:
        assert r["state"] == "flag" and r["grid"] == 5 and r["seeds"] == 2
        assert r["optimum_pr_robust"] == pytest.approx(0.999999, abs=5e-7)
        assert 0 <= r["exact_value"] <= r["optimum_pr_robust"] + 1e-12
        low, high = r["ratio_iqm_interval"]
        assert low <= r["ratio_iqm"] <= high
        assert r["authors"]["0420"]["pr_robust"] <= 1
    assert [r["protocol"] for r in rows] == ["naive", "naiveER", "cfer"]
    assert result["cells"][0]["optimum_pr_flag"] == pytest.approx(0.999999, abs=5e-7)
    # run again: every run is in the store, nothing is trained, the table is the same
    assert main([*argv, "--out", str(tmp_path / "store"), "--json"]) == 0
    again = json.loads(capsys.readouterr()[0])
    assert again["ran"] == 0 and again["rows"] == rows
    assert main(["reproduce", "--table", "cfer", "--cells", "nope"]) == 1


def test_table_sweep_cells() -> None:
    cells = cell_paths(["charging-grid5-tau5-delta1", "reaching-grid5-tau5-delta0"])
    sweep, meaning = table_sweep(cells, 3, "corrected")
    assert [(p.stem, learner, state) for p, learner, state in meaning][:5] == [
        ("charging-grid5-tau5-delta1", "naive", "flag"),
        ("charging-grid5-tau5-delta1", "naiveER", "flag"),
        ("charging-grid5-tau5-delta1", "cfer", "flag"),
        ("charging-grid5-tau5-delta1", "long", "product"),
        ("charging-grid5-tau5-delta1", "cfer", "product"),
    ]
    assert sweep.cells[2].key == (
        'charging-grid5-tau5-delta1 learning.state="flag" learning.protocol="cfer-corrected"'
    )
    assert sweep.runs == 10 * 3
    assert "flag-charging" not in {p.stem for p in cell_paths()}  # the example is not a cell


def test_table_options_are_checked(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--cells", "charging-grid5-tau5-delta1"]) == 2
    assert main(["reproduce", "--table", "cfer", "--ablations"]) == 2
    assert "Table I's" in capsys.readouterr().err


def test_sweep_of_refuses_empty_and_repeated_cells() -> None:
    from stlc.errors import ConfigError
    from stlc.sweep import sweep_of

    path = cell_paths(["charging-grid5-tau5-delta1"])[0]
    with pytest.raises(ConfigError, match="at least one cell"):
        sweep_of(Path("t"), [], 2)
    once = (path, (("learning.state", "flag"),))
    with pytest.raises(ConfigError, match="given twice"):
        sweep_of(Path("t"), [once, once], 2)
    with pytest.raises(ConfigError, match="seeds"):
        sweep_of(Path("t"), [once], 0)


def test_bundled_sweep_file_is_the_default_table() -> None:
    from stlc.bundled import specs_dir
    from stlc.paper.cfer_table import TABLE_SWEEP
    from stlc.sweep import load_sweep

    bundled = load_sweep(specs_dir() / "sweeps" / TABLE_SWEEP)
    sweep, meaning = table_sweep(cell_paths(), 20)
    assert len(bundled.cells) == len(sweep.cells) == 5 * 69 and bundled.seeds == sweep.seeds
    for a, b in zip(bundled.cells, sweep.cells, strict=True):
        assert (a.key, a.document, a.spec_text) == (b.key, b.document, b.spec_text)
    assert {(learner, state) for _, learner, state in meaning} == {
        ("naive", "flag"),
        ("naiveER", "flag"),
        ("cfer", "flag"),
        ("long", "product"),
        ("cfer", "product"),
    }
