"""What stlc prints: JSON on stdout stays machine-readable while the plan and the progress of
a long computation still go to stderr; the public API names every per-sample function."""

import json
from pathlib import Path

import stlc
from stlc.cli import main

SPECS = Path(__file__).resolve().parents[1] / "specs"


def test_optimum_json_still_prints_its_plans_on_stderr(capsys):
    assert main(["optimum", str(SPECS / "reach-1A.toml"), "--json"]) == 0
    out, err = capsys.readouterr()
    assert isinstance(json.loads(out), dict)
    assert "reach problem 1, delta 2:" in err and "product states" in err


def test_satisfied_signal_is_public():
    assert "satisfied_signal" in stlc.__all__
    assert stlc.satisfied_signal("F[0,2) x > 0", {"x": [-1.0, 1.0, -1.0]}).tolist() == [
        True,
        True,
        False,
    ]


def _row(config, task="corridor"):
    keys = ("q_entries", "pr_sat", "pr_robust", "mean_rho", "mean_theta_first_change")
    return {
        "problem": "1A",
        "task": task,
        "config": config,
        "delta": 1,
        "state": "tau",
        "protocol": "authors",
        **dict.fromkeys(keys, 0.5),
        "spread": dict.fromkeys((*keys, "exact_value"), 0.1),
        "paper_beside": {},
        "exact_value": 0.4,
        "optimum_pr_robust": 0.5,
        "optimum_rho_delta": 0.1,
        "value_over_optimum": 0.8,
        "theta_cap": 9,
    }


def test_two_configs_with_one_task_name_get_distinct_row_labels():
    from stlc.report import ablation_report, reproduce_report

    rows = [_row("a/exp"), _row("b/exp"), _row("reach", "reach")]
    lines = reproduce_report({"rows": rows, "seeds": 2}).splitlines()[2:5]
    assert [line.split()[1] for line in lines] == ["a/exp", "b/exp", "reach"]
    ablations = [{**r, "protocol": "authors, no decay"} for r in rows]
    table = ablation_report({"rows": rows, "ablations": ablations, "seeds": 2}).splitlines()
    assert [line.split()[1] for line in table[2:]] == ["a/exp", "b/exp", "reach"]


def test_the_monitor_plot_draws_extreme_values_and_refuses_too_many_formulas(
    capsys, tmp_path, monkeypatch
):
    import stlc.monitor.plot

    (tmp_path / "big.csv").write_text("x\n1e308\n-1.7e308\n1.7976931348623157e308\n")
    (tmp_path / "big.stl").write_text("signal x\nspec s := x > 0\nspec t := G[0,2) true\n")
    titles = []
    real = stlc.monitor.plot.save

    def save(fig, path):
        titles.extend(ax.get_title() for ax in fig.axes)
        return real(fig, path)

    monkeypatch.setattr(stlc.monitor.plot, "save", save)
    argv = ["monitor", tmp_path / "big.stl", tmp_path / "big.csv", "--plot", tmp_path / "p.png"]
    assert main([str(a) for a in argv]) == 0
    assert (tmp_path / "p.png").stat().st_size > 0
    assert any("theta- = +inf everywhere, not drawn" in t for t in titles)
    monkeypatch.setattr(stlc.monitor.plot, "MAX_PLOT_FORMULAS", 1)
    (tmp_path / "p.png").unlink()
    assert main([str(a) for a in argv]) == 1
    err = capsys.readouterr().err
    assert "--plot draws at most 1 formulas, and 2 were scored" in err and "--spec" in err
    assert not (tmp_path / "p.png").exists()
