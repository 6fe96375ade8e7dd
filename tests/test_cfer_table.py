"""Table II (`stlc reproduce --table cfer`) and its reference data."""

from __future__ import annotations

import json

import pytest

from stlc.cli import main
from stlc.errors import StlcError
from stlc.experiments.cfer_reference import OPTIMA, SAVED
from stlc.experiments.cfer_table import authors_runs, cell_paths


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


def test_reproduce_table_cfer_json(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["reproduce", "--table", "cfer", "--cells", "charging-grid5-tau5-delta1"]
    code = main([*argv, "--seeds", "2", "--episodes", "300", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    result = json.loads(out)
    rows = result["rows"]
    assert [r["algorithm"] for r in rows] == ["naive", "naiveER", "cfer"]
    for r in rows:
        assert r["state"] == "flag" and r["protocol"] == "authors" and r["grid"] == 5
        assert r["optimum_pr_robust"] == pytest.approx(0.999999, abs=5e-7)
        assert 0 <= r["exact_value"] <= r["optimum_pr_robust"] + 1e-12
        assert r["authors"]["0420"]["pr_robust"] <= 1
    assert main(["reproduce", "--table", "cfer", "--cells", "nope"]) == 1


def test_table_options_are_checked(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--cells", "charging-grid5-tau5-delta1"]) == 2
    assert main(["reproduce", "--table", "cfer", "--ablations"]) == 2
    assert "Table I's" in capsys.readouterr().err
