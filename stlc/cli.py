"""The `stlc` command line: argparse subcommands that call the library and print its answers.

`main(argv)` returns the exit code: 0 on success, 1 on a spec or data error (a diagnostic on
stderr, nothing on stdout), 2 on a usage error. No traceback reaches the user for bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from stlc.errors import StlcError


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would sys.exit(2) itself
        raise _UsageError(f"{self.prog}: error: {message}")


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, allow_nan=False, default=_json_default))
    else:
        print(text)


def _json_default(value: Any) -> Any:
    raise TypeError(f"not JSON serialisable: {value!r}")


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _positive_int(text: str) -> int:
    value = _nonneg_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("expected an integer >= 1, got 0")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


# ---------------------------------------------------------------- stlc check


def _cmd_check(args: argparse.Namespace) -> int:
    from stlc.check import load_spec
    from stlc.report import check_report

    spec = load_spec(args.file)
    payload, text = check_report(spec, args.delta, args.beta)
    for warning in spec.warnings:
        print(warning.format("warning"), file=sys.stderr)
    _emit(args, payload, text)
    return 0


def _add_check(sub: Any) -> None:
    p = sub.add_parser("check", help="parse and check a spec file; show horizons and tau")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("--delta", type=_nonneg_int, help="delay bound delta: also report tau")
    p.add_argument("--beta", type=_positive_float, default=50.0, help="beta for the reward range")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_check)


# ---------------------------------------------------------------- stlc monitor


def _cmd_monitor(args: argparse.Namespace) -> int:
    from stlc.check import load_spec
    from stlc.report import monitor_report
    from stlc.trace import load_csv

    spec = load_spec(args.file)
    trace = load_csv(args.trace)
    payload, text = monitor_report(spec, trace, args.spec, args.delta, args.at)
    _emit(args, payload, text)
    return 0


def _add_monitor(sub: Any) -> None:
    p = sub.add_parser("monitor", help="score a recorded trace: sat, rho, theta-/theta+, rho_delta")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("trace", help="CSV with a header row of signal names (a time column is ignored)")
    p.add_argument("--spec", help="only the formula with this name")
    p.add_argument("--delta", type=_nonneg_int, help="also report rho_delta for delays 0..delta")
    p.add_argument(
        "--at", type=_nonneg_int, default=0, help="time index to evaluate at (default 0)"
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_monitor)


# ---------------------------------------------------------------- stlc compile


def _cmd_compile(args: argparse.Namespace) -> int:
    from stlc.check import load_spec
    from stlc.compiler.plugin import write_plugin
    from stlc.compiler.reward import compile_reward
    from stlc.report import compile_report

    spec = load_spec(args.file)
    bounds = tuple(args.rho_bounds) if args.rho_bounds else None
    reward = compile_reward(
        spec,
        args.problem,
        args.delta,
        beta=args.beta,
        name=args.spec,
        normalize=args.normalize,
        rho_bounds=bounds,
    )
    path = write_plugin(reward, args.output)
    payload, text = compile_report(reward, str(path))
    _emit(args, payload, text)
    return 0


def _add_compile(sub: Any) -> None:
    p = sub.add_parser("compile", help="emit the reward of Problem 1A or 2A as a plug-in module")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("--problem", required=True, choices=["1A", "2A"], help="the paper's problem")
    p.add_argument("--delta", required=True, type=_nonneg_int, help="delay bound delta")
    p.add_argument("--beta", type=_positive_float, default=50.0, help="beta (default 50)")
    p.add_argument("--spec", help="the formula to compile (when the file has several)")
    p.add_argument(
        "--normalize",
        choices=["auto", "shift", "none"],
        default="auto",
        help="reward normalisation (default auto: shift when rho is bounded)",
    )
    p.add_argument(
        "--rho-bounds",
        nargs=2,
        type=float,
        metavar=("LOW", "HIGH"),
        help="bounds of phi's rho for 2A (default: from the declared signal ranges)",
    )
    p.add_argument("-o", "--output", required=True, help="the plug-in file to write (.py)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_compile)


_COMMANDS: list[Callable[[Any], None]] = [_add_check, _add_monitor, _add_compile]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stlc", description="Signal Temporal Logic toolkit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        print(parser.format_usage().rstrip(), file=sys.stderr)
        print(exc, file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        code: int = args.run(args)
    except StlcError as exc:
        print(exc.format(), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("stlc: interrupted", file=sys.stderr)
        return 130
    return code


def entry() -> None:
    sys.exit(main())
