"""The CLI through main([...]): success, spec and data errors (exit 1), usage errors (exit 2)."""

import json

import pytest

from stlc.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_check_patrol_json(capsys):
    code, out, err = run(capsys, "check", "specs/patrol.stl", "--delta", "1", "--json")
    assert code == 0, err
    payload = json.loads(out)
    (entry,) = payload["specs"]
    assert payload["file"] == "specs/patrol.stl"
    assert (entry["outer"], entry["H"], entry["hrz_inner"], entry["hrz"], entry["tau"]) == (
        "G",
        12,
        3,
        14,
        4,
    )
    assert entry["inner"] == "F[0,3) A & F[0,3) B"
    assert entry["signals"] == ["x", "y"] and entry["predicates"] == ["A", "B"]
    assert payload["warnings"] == []


def test_check_reach_text(capsys):
    code, out, _ = run(capsys, "check", "specs/reach.stl", "--delta", "2")
    assert code == 0
    assert "reach := F[0,12) G[0,2) Goal" in out
    assert "tau         4 = hrz(phi) + delta, delta = 2" in out
    assert "hrz(Phi)    13 samples" in out


def test_check_without_delta_has_null_tau(capsys):
    code, out, _ = run(capsys, "check", "specs/reach.stl", "--json")
    assert code == 0 and json.loads(out)["specs"][0]["tau"] is None


def test_check_spec_error_exit_1(capsys, tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_text("signal x\nspec s := F[0,3) (z > 1)\n")
    code, out, err = run(capsys, "check", str(bad))
    assert code == 1 and out == ""
    assert f"{bad}:2:19: error: unknown signal 'z'" in err
    assert "Traceback" not in err


def test_check_syntax_error_exit_1(capsys, tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_text("spec s := G[0,12)(F[0,3) A & \n")
    code, out, err = run(capsys, "check", str(bad), "--json")
    assert code == 1 and out == ""
    assert ":1:29: error: unexpected end of input" in err


def test_check_warnings_go_to_stderr(capsys, tmp_path):
    f = tmp_path / "w.stl"
    f.write_text("signal x, y\nspec s := F[0,3) x > 1\n")
    code, out, err = run(capsys, "check", str(f), "--json")
    assert code == 0
    assert "warning: signal 'y' is declared but never used" in err
    assert json.loads(out)["warnings"][0].endswith("signal 'y' is declared but never used")


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["nope"],
        ["check"],
        ["check", "specs/reach.stl", "--delta", "-1"],
        ["check", "specs/reach.stl", "--delta", "x"],
        ["check", "specs/reach.stl", "--bogus"],
    ],
)
def test_usage_errors_exit_2(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert "usage:" in err


def test_help_exits_0(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "check" in out


def test_missing_file_exit_1(capsys):
    code, _, err = run(capsys, "check", "missing.stl")
    assert code == 1 and "cannot read spec file" in err


# ---------------------------------------------------------------- stlc monitor


def test_monitor_json(capsys):
    code, out, err = run(
        capsys, "monitor", "specs/patrol.stl", "examples/patrol_trace.csv", "--delta", "1", "--json"
    )
    assert code == 0, err
    (row,) = json.loads(out)["specs"]
    assert row == {
        "name": "patrol",
        "t": 0,
        "satisfied": True,
        "robustness": 0.5,
        "temporal_robustness": 1.0,
        "temporal_robustness_right": 1.0,
        "delayed_robustness": 0.5,
    }


def test_monitor_infinities_are_strings(capsys, tmp_path):
    trace = tmp_path / "t.csv"
    trace.write_text("x\n1\n1\n1\n")
    spec = tmp_path / "s.stl"
    spec.write_text("spec s := F[0,2) x > 0\n")
    code, out, _ = run(capsys, "monitor", str(spec), str(trace), "--json")
    assert code == 0
    assert json.loads(out)["specs"][0]["temporal_robustness"] == "inf"


@pytest.mark.parametrize(
    ("csv", "extra", "message"),
    [
        ("x,y\n1,2\n", [], "too short"),
        ("x,z\n" + "1,2\n" * 14, [], "no signal 'y'"),
        ("x,y\n" + "1,nan\n" * 14, [], "NaN or infinite"),
        ("x,y\n" + "1,a\n" * 14, [], "not a number"),
        ("x,y\n1,2,3\n", [], "expected 2 values, got 3"),
        ("", [], "empty"),
        ("x,y\n" + "1,2\n" * 14, ["--at", "20"], "outside the trace"),
        ("x,y\n" + "1,2\n" * 14, ["--spec", "patrl"], "did you mean 'patrol'"),
    ],
)
def test_monitor_bad_input_exit_1_nothing_on_stdout(capsys, tmp_path, csv, extra, message):
    trace = tmp_path / "trace.csv"
    trace.write_text(csv)
    code, out, err = run(capsys, "monitor", "specs/patrol.stl", str(trace), *extra)
    assert code == 1 and out == ""
    assert message in err
    assert "Traceback" not in err


def _choices(parser, command, option):
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    return next(a for a in sub._actions if option in a.option_strings).choices


def test_cli_choices_are_the_tables_they_name():
    from stlc.cli import build_parser
    from stlc.commands.learning import _TABLES
    from stlc.compiler.normalize import NORMALIZATIONS
    from stlc.compiler.reward import PROBLEMS
    from stlc.learn.flag_learn import COUNTERFACTUALS
    from stlc.sweep.backends import BACKENDS

    parser = build_parser()
    assert _choices(parser, "compile", "--problem") is PROBLEMS
    assert _choices(parser, "compile", "--normalize") is NORMALIZATIONS
    for command in ("reproduce", "sweep"):
        assert list(_choices(parser, command, "--backend")) == list(BACKENDS)
    assert list(_choices(parser, "reproduce", "--counterfactuals")) == list(COUNTERFACTUALS)
    assert list(_choices(parser, "reproduce", "--table")) == list(_TABLES)


def test_a_table_choice_imports_its_module_only_when_it_is_read(tmp_path, monkeypatch):
    import sys

    from stlc.commands.common import TableChoices

    (tmp_path / "choices_table.py").write_text('KINDS = {"a": 1, "b": 2}\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "choices_table", raising=False)
    choices = TableChoices("choices_table", "KINDS")
    assert "choices_table" not in sys.modules
    assert "b" in choices and "c" not in choices and list(choices) == ["a", "b"]
    assert "choices_table" in sys.modules


def test_building_the_parser_imports_no_table_behind_a_choice():
    """argparse formats an option's choices as it adds it, unless the option has a metavar:
    without one, `stlc --help` imported the sweeps, Gymnasium and numba (0.85 s against 0.25)."""
    import subprocess
    import sys

    code = (
        "import sys; from stlc.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('stlc.sweep', 'gymnasium', 'numba') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
