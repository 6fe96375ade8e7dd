"""Hostile command lines for sweeps, reproduce and the Table II command: every option is used or
refused (never silently ignored), counts are bounded, cells stay in the bundled folder, and a
FIFO without a writer is refused at once."""

import os
import threading

import pytest

from stlc.cli import main
from stlc.paper import cfer_table
from tests.cli_helpers import run

CELL = "charging-grid10-tau10-delta0"


def usage(capsys, *argv):  # type: ignore[no-untyped-def]
    """A usage error: exit code 2, one error line last (after argparse's usage), no traceback."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and ": error: " in err.splitlines()[-1], err
    return err.splitlines()[-1]


@pytest.mark.parametrize("command", ["check", "sweep", "optimum"])
def test_a_fifo_without_a_writer_is_refused_at_once(command, capsys, tmp_path):
    fifo = tmp_path / "input"
    os.mkfifo(fifo)
    code, _, err = run(capsys, command, fifo)
    assert code == 1 and "is a FIFO that no process writes to" in err


def test_a_fifo_with_a_writer_is_read(capsys, tmp_path):
    """bash's <(...) is a pipe with a writer: it is read as a file is."""
    fifo = tmp_path / "spec"
    os.mkfifo(fifo)
    opened = threading.Event()

    def write():
        with open(fifo, "w") as f:
            opened.set()
            f.write("spec s := F[0,2) x > 0\n")

    writer = threading.Thread(target=write)
    writer.start()
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # let the writer's open return
    opened.wait(5)
    try:
        code, out, _ = run(capsys, "check", fifo)
    finally:
        os.close(fd)
        writer.join(5)
    assert code == 0 and "1 formula" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "specs/sweeps/small.toml", "--address", "10.0.0.1:6379"],
        ["reproduce", "--address", "10.0.0.1:6379"],
    ],
)
def test_an_address_without_the_ray_backend_is_a_usage_error(argv, capsys):
    assert usage(capsys, *argv).endswith("error: --address needs --backend ray")


@pytest.mark.parametrize("flags", [["--states", "tau"], ["--protocol", "long"]])
def test_table_i_options_are_refused_by_table_ii(flags, capsys):
    assert "are Table I's" in usage(capsys, "reproduce", "--table", "cfer", "--cells", CELL, *flags)


def test_table_ii_needs_the_ray_backend_for_an_address(capsys):
    argv = ["reproduce", "--table", "cfer", "--cells", CELL, "--address", "x:1"]
    assert usage(capsys, *argv).endswith("error: --address needs --backend ray")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["reproduce", "--seeds", "1" + "0" * 30], "--seeds: expected an integer in [1, 100000]"),
        (["reproduce", "--jobs", "1" + "0" * 30], "--jobs: expected an integer in [1, 1024]"),
        (
            ["reproduce", "--table", "cfer", "--episodes", "1" + "0" * 30],
            "--episodes: expected an integer in [1, 100000000], got 1" + "0" * 30,
        ),
        (["sweep", "x.toml", "--chunk", "1000001"], "--chunk: expected an integer in [1, 100000]"),
        (["sweep", "x.toml", "--jobs", "0"], "--jobs: expected an integer in [1, 1024], got 0"),
    ],
)
def test_counts_are_bounded_on_the_command_line(argv, message, capsys):
    assert message in usage(capsys, *argv)


@pytest.mark.parametrize("name", ["../*", "../reach-1A", "/etc/*", "**/*", "", "sub/x"])
def test_a_table_ii_cell_is_a_stem_in_the_bundled_folder(name, capsys):
    code, _, err = run(capsys, "reproduce", "--table", "cfer", "--cells", name)
    assert code == 1 and "a bundled cell is named by its file stem or a glob of stems" in err


def test_table_ii_runs_the_episodes_it_is_given(capsys, monkeypatch):
    seen = {}

    def fake(cells, out, seeds, counterfactuals, episodes=None, **options):
        seen.update(cells=[c.stem for c in cells], seeds=seeds, episodes=episodes)
        return {
            "table": "cfer",
            "seeds": seeds,
            "counterfactuals": counterfactuals,
            "rows": [],
            "cells": [],
            "seconds": 0,
            "ran": 0,
            "store": str(out),
        }

    monkeypatch.setattr(cfer_table, "cfer_table", fake)
    argv = ["reproduce", "--table", "cfer", "--cells", CELL, "--episodes", "10", "--seeds", "2"]
    assert run(capsys, *argv)[0] == 0
    assert seen == {"cells": [CELL], "seeds": 2, "episodes": 10}


def test_a_second_flag_run_is_not_offered_resume(capsys, tmp_path):
    """A flag-state run keeps no checkpoint, so the hint for an occupied --out names --force."""
    argv = ["train", "specs/cfer/flag-charging.toml", "--episodes", "100", "--out", str(tmp_path)]
    assert run(capsys, *argv)[0] == 0
    code, _, err = run(capsys, *argv)
    assert code == 1 and "already holds a run" in err and "Traceback" not in err
    assert "--force" in err and "--resume" not in err
