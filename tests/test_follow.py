"""`stlc monitor SPEC - --follow` as a process on a pipe: verdicts leave while stdin is open."""

import json
import os
import selectors
import subprocess
import sys
import time
from pathlib import Path

SPEC = "signal x\nspec p := F[0,2) x > 0\n"  # hrz 2: the verdict for t is final with sample t + 1


def _start(tmp_path: Path, *extra: str) -> subprocess.Popen[str]:
    spec = tmp_path / "p.stl"
    spec.write_text(SPEC)
    entry = "from stlc.cli import entry; entry()"
    cmd = [sys.executable, "-c", entry, "monitor", str(spec), "-", "--follow", *extra]
    return subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def _line_within(proc: subprocess.Popen[str], seconds: float) -> str | None:
    """The next stdout line, or None if none arrives in time (the process keeps running)."""
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        if not sel.select(timeout=seconds):
            return None
    return proc.stdout.readline()


def _send(proc: subprocess.Popen[str], text: str) -> None:
    assert proc.stdin is not None
    proc.stdin.write(text)
    proc.stdin.flush()


def test_each_verdict_is_printed_the_moment_it_is_final(tmp_path):
    proc = _start(tmp_path, "--json")
    try:
        _send(proc, "x\n1\n")
        # a verdict is returned with sample t + hrz - 1, whatever its value: not with sample 0
        assert _line_within(proc, 1.0) is None
        _send(proc, "-1\n")
        first = _line_within(proc, 30.0)  # the first call compiles or loads the kernels
        assert first is not None
        row = json.loads(first)
        assert row["t"] == 0 and row["satisfied"] is True and row["robustness"] == 1.0
        _send(proc, "-2\n")
        second = _line_within(proc, 10.0)
        assert second is not None and json.loads(second)["t"] == 1
        assert json.loads(second)["satisfied"] is False
        assert proc.poll() is None  # still reading: nothing waited for the end of the input
    finally:
        out, err = proc.communicate(timeout=30)  # closes stdin: the end of the stream
    rows = [json.loads(line) for line in out.splitlines()]
    assert [r["t"] for r in rows] == [2]  # finish(): the held last sample decides t = 2
    assert proc.returncode == 0, err


def test_a_malformed_row_is_an_error_that_keeps_the_verdicts_printed(tmp_path):
    proc = _start(tmp_path)
    start = time.monotonic()
    out, err = proc.communicate("x\n1\n-1\n-2\nzz\n", timeout=60)
    assert time.monotonic() - start < 60
    assert proc.returncode == 1
    assert "Traceback" not in err and "<stdin>:5:" in err and "zz" in err, err
    assert len([line for line in out.splitlines() if line.strip()]) >= 2, out
