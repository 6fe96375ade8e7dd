"""The `stlc` command line: argparse subcommands that call the library and print its answers.

`main(argv)` returns the exit code: 0 on success, 1 on a spec or data error (a diagnostic on
stderr, nothing on stdout), 2 on a usage error. No traceback reaches the user for bad input.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from stlc._version import __version__
from stlc.commands.common import UsageError
from stlc.commands.learning import add_eval, add_optimum, add_reproduce, add_train
from stlc.commands.monitor import add_monitor
from stlc.commands.spec import add_check, add_compile
from stlc.commands.sweep import add_sweep
from stlc.errors import StlcError
from stlc.monitor.csvfile import parses_as_number


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would sys.exit(2) itself
        # the usage of the (sub)command that failed, then the error
        raise UsageError(f"{self.format_usage().rstrip()}\n{self.prog}: error: {message}")

    def _parse_optional(self, arg_string: str) -> Any:
        """A token that is a negative number (-1e3, -inf, -.5) is a value, never an option:
        argparse's own test knows only -1 and -1.5, and no option of stlc looks like a number
        (`--rho-bounds -inf 5`)."""
        if arg_string[:1] == "-" and parses_as_number(arg_string):
            return None
        return super()._parse_optional(arg_string)


_COMMANDS: list[Callable[[Any], None]] = [
    add_check,
    add_monitor,
    add_compile,
    add_train,
    add_eval,
    add_optimum,
    add_reproduce,
    add_sweep,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stlc", description="Signal Temporal Logic toolkit")
    parser.add_argument("--version", action="version", version=f"stlc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        code: int = args.run(args)
        sys.stdout.flush()  # a write that fails fails here, not at the interpreter's exit
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except StlcError as exc:
        print(exc.format(), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("stlc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader left (| head): stop quietly, as a pipeline expects
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # the output could not be written (a full disk, /dev/full)
        if exc.errno not in _WRITE_ERRORS:
            raise
        print(f"stlc: cannot write the output: {exc.strerror or exc}", file=sys.stderr)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return code


_WRITE_ERRORS = {errno.ENOSPC, errno.EIO, errno.EFBIG, errno.EDQUOT}


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
