"""`stlc check` and `stlc compile`: a spec file checked, and its rewards compiled to plug-ins."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from stlc.commands.common import (
    emit,
    nonneg_int,
    positive_float,
    same_file,
)
from stlc.compiler.normalize import NORMALIZATIONS
from stlc.compiler.reward import PROBLEMS
from stlc.errors import StlcError

# ---------------------------------------------------------------- stlc check


def _cmd_check(args: argparse.Namespace) -> int:
    from stlc.compiler.reward import check_rewards
    from stlc.errors import collected
    from stlc.report import check_report
    from stlc.spec import load_spec

    spec = load_spec(args.file)
    ranges = {}
    with collected() as degenerate:  # rewards that degenerate in float64
        if args.delta is not None:
            ranges = {
                f.name: {
                    problem: _reward_range(reward)
                    for problem, reward in check_rewards(f, args.delta, args.beta).items()
                }
                for f in spec
                if f.fragment is not None
            }
    payload, text = check_report(spec, args.delta, ranges, degenerate)
    for warning in spec.warnings:
        print(warning.format("warning"), file=sys.stderr)
    for degeneracy in degenerate:
        print(degeneracy.format("warning"), file=sys.stderr)
    emit(args, payload, text)
    return 0


def _reward_range(reward: Any) -> dict[str, Any]:
    """What `stlc check --delta` reports of a reward: its range and its normalisation."""
    low, high = reward.reward_range()
    return {
        "low": low,
        "high": high,
        "rho_low": reward.rho_low,
        "rho_high": reward.rho_high,
        "normalization": reward.normalization,
    }


def add_check(sub: Any) -> None:
    p = sub.add_parser("check", help="parse and check a spec file; show horizons and tau")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("--delta", type=nonneg_int, help="delay bound delta: also report tau")
    p.add_argument("--beta", type=positive_float, default=50.0, help="beta for the reward range")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_check)


# ---------------------------------------------------------------- stlc compile


def _cmd_compile(args: argparse.Namespace) -> int:
    from stlc.compiler.plugin import write_plugin
    from stlc.compiler.reward import compile_reward
    from stlc.errors import collected
    from stlc.report import compile_report
    from stlc.spec import load_spec

    if same_file(args.output, args.file):
        raise StlcError(f"cannot write {args.output}: it is the spec file being compiled")
    spec = load_spec(args.file)
    spec.select(args.spec, "--spec NAME")
    bounds = tuple(args.rho_bounds) if args.rho_bounds else None
    if bounds is not None and not bounds[0] <= bounds[1]:
        low, high = bounds
        need = "numbers" if math.isnan(low) or math.isnan(high) else "LOW <= HIGH"
        raise StlcError(f"--rho-bounds needs {need}, got {low} {high}")
    with collected() as degenerate:
        reward = compile_reward(
            spec,
            args.problem,
            args.delta,
            beta=args.beta,
            name=args.spec,
            normalize=args.normalize,
            rho_bounds=bounds,
        )
    for warning in degenerate:
        print(warning.format("warning"), file=sys.stderr)
    path = write_plugin(reward, args.output)
    payload, text = compile_report(reward, str(path))
    emit(args, payload, text)
    return 0


def _beta(text: str) -> float | str:
    try:
        return "auto" if text == "auto" else positive_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected a finite number > 0 or auto, got {text!r}"
        ) from None


def add_compile(sub: Any) -> None:
    p = sub.add_parser("compile", help="emit the reward of Problem 1A or 2A as a plug-in module")
    p.add_argument("file", help="spec file (.stl)")
    p.add_argument("--problem", required=True, choices=PROBLEMS, help="the paper's problem")
    p.add_argument("--delta", required=True, type=nonneg_int, help="delay bound delta")
    p.add_argument(
        "--beta",
        type=_beta,
        default=50.0,
        help="beta (default 50), or auto: the largest beta whose rewards are normal float32",
    )
    p.add_argument("--spec", help="the formula to compile (when the file has several)")
    p.add_argument(
        "--normalize",
        choices=NORMALIZATIONS,
        default="auto",
        help="reward normalisation (default auto: shift; for 2A it needs bounded rho, "
        "else it is refused; none: the paper's raw rewards, possibly infinite)",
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
