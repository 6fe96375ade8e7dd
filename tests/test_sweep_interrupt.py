"""A sweep stopped by Ctrl-C or killed outright leaves a store of whole rows, and running it again
finishes it: every run exactly once, rows identical to an uninterrupted sweep."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stlc.sweep import load_sweep, run_sweep
from tests.sweep_helpers import stable, store_lines, write_sweep

ROOT = Path(__file__).resolve().parents[1]


def _start(path: Path, out: Path, jobs: int) -> subprocess.Popen[bytes]:
    argv = [sys.executable, "-m", "stlc.cli", "sweep", str(path), "--out", str(out)]
    argv += ["--jobs", str(jobs), "--chunk", "1"]
    return subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_rows(out: Path, proc: subprocess.Popen[bytes], n: int) -> None:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        store = out / "runs.jsonl"
        if store.exists() and store.read_bytes().count(b"\n") >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended first: {proc.communicate()[1].decode()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no rows appeared")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    directory = tmp_path_factory.mktemp("reference")
    path = write_sweep(directory, {"task.delta": [0, 1]}, seeds=8, episodes=400)
    outcome = run_sweep(load_sweep(path), directory / "out", jobs=1)
    return path, stable(outcome.rows)


@pytest.mark.parametrize(("sig", "jobs"), [(signal.SIGINT, 2), (signal.SIGKILL, 1)])
def test_interrupted_sweep_resumes_to_the_same_store(tmp_path, reference, sig, jobs):
    path, expected = reference
    out = tmp_path / "out"
    proc = _start(path, out, jobs)
    _wait_for_rows(out, proc, 2)
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=120)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert "stlc: interrupted" in err.decode() and "Traceback" not in err.decode()
    partial = store_lines(out)  # every line is a whole row
    assert 2 <= len(partial) <= len(expected)
    outcome = run_sweep(load_sweep(path), out, jobs=1)
    assert outcome.ran == len(expected) - len(partial)
    assert stable(store_lines(out)) == expected
