"""The CLI as the tests drive it: one command, its exit code and its output, never a traceback."""

from __future__ import annotations

from stlc.cli import main


def run(capsys, *argv):  # type: ignore[no-untyped-def]
    """Run `stlc ARGV`: (exit code, stdout, stderr); an error is one diagnostic, no traceback."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code:
        assert err.startswith("error: ") or ": error: " in err.splitlines()[0], err
    return code, out, err
