"""The `stlc` command line: argparse subcommands that call the library and print its answers.

`main(argv)` returns the exit code: 0 on success, 1 on a spec or data error (a diagnostic on
stderr, nothing on stdout), 2 on a usage error. No traceback reaches the user for bad input.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from stlc._version import __version__
from stlc.errors import StlcError
from stlc.learn.config import STATE_OPTIONS
from stlc.learn.protocols import PROTOCOLS


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would sys.exit(2) itself
        raise _UsageError(f"{self.prog}: error: {message}")


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    from stlc.report import json_text

    print(json_text(payload) if args.json else text)


def _number(kind: type, low: float, strict: bool) -> Callable[[str], Any]:
    """An argparse type: a finite number of `kind` (int or float) >= low (> low if strict)."""
    noun = "an integer" if kind is int else "a finite number"
    words = f"{noun} {'>' if strict else '>='} {low:g}"

    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {words}, got {text!r}") from None
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise argparse.ArgumentTypeError(f"expected {words}, got {text}")
        return value

    return convert


_nonneg_int = _number(int, 0, False)
_positive_int = _number(int, 1, False)
_positive_float = _number(float, 0, True)


# ---------------------------------------------------------------- stlc check


def _cmd_check(args: argparse.Namespace) -> int:
    from stlc.compiler.bounds import reward_ranges
    from stlc.report import check_report
    from stlc.spec import load_spec

    spec = load_spec(args.file)
    ranges = {}
    if args.delta is not None:
        ranges = {
            f.name: reward_ranges(f, args.delta, args.beta, f.signal_ranges())
            for f in spec
            if f.fragment is not None
        }
    payload, text = check_report(spec, args.delta, ranges)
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
    from stlc.report import monitor_report
    from stlc.semantics.api import measures
    from stlc.semantics.trace import load_csv
    from stlc.spec import load_spec

    spec = load_spec(args.file)
    if args.follow:
        return _follow(args, spec)
    if args.trace == "-":
        raise _UsageError("stlc monitor: error: TRACE '-' (standard input) needs --follow")
    formulas = [spec.select(args.spec)] if args.spec is not None else list(spec)
    trace = load_csv(args.trace, {s for f in formulas for s in f.signals})
    results = [measures(f, trace, args.at, args.delta) for f in formulas]
    payload, text = monitor_report(results, args.delta)
    _emit(args, payload, text)
    return 0


def _follow(args: argparse.Namespace, spec: Any) -> int:
    """`stlc monitor SPEC TRACE --follow`: online, each verdict printed as soon as it is final."""
    from stlc.semantics.stream import follow

    if args.at != 0:
        raise _UsageError("stlc monitor: error: --at does not apply with --follow")
    from stlc.report import verdict_lines

    formulas = {args.spec: spec.select(args.spec)} if args.spec else dict(spec.formulas)

    def write(name: str, verdicts: Any) -> None:
        for line in verdict_lines(name, verdicts, args.json):
            print(line, flush=True)

    try:
        if args.trace == "-":
            follow(formulas, args.delta, sys.stdin, write)
        else:
            with open(args.trace, newline="", encoding="utf-8") as fh:
                follow(formulas, args.delta, fh, write, source=args.trace)
    except BrokenPipeError:  # main() handles it
        raise
    except OSError as exc:
        raise StlcError(f"cannot read trace {args.trace}: {exc.strerror or exc}") from None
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
    p.add_argument(
        "--follow",
        action="store_true",
        help="online: read CSV rows from TRACE ('-' = stdin) as they arrive and print each "
        "verdict the moment it is final, one line per sample (JSON lines with --json)",
    )
    p.set_defaults(run=_cmd_monitor)


# ---------------------------------------------------------------- stlc compile


def _cmd_compile(args: argparse.Namespace) -> int:
    from stlc.compiler.plugin import write_plugin
    from stlc.compiler.reward import compile_reward
    from stlc.report import compile_report
    from stlc.spec import load_spec

    if _same_file(args.output, args.file):
        raise StlcError(f"cannot write {args.output}: it is the spec file being compiled")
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


def _same_file(a: str, b: str) -> bool:
    """Whether two paths name one file (through links too)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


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


# ---------------------------------------------------------------- learning commands


def _add_run_options(p: Any) -> None:
    p.add_argument("config", help="experiment config (.toml), e.g. specs/patrol-1A.toml")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _cmd_train(args: argparse.Namespace) -> int:
    from stlc.experiments.config import load_config
    from stlc.experiments.run import learning_curve, prepare, run_experiment, write_curve
    from stlc.fileio import run_directory, write_atomic
    from stlc.report import json_text, run_report

    config = load_config(args.config)
    state = args.state or config.state
    seed = config.seed if args.seed is None else args.seed
    out = Path(args.out or f"runs/{config.label}-{state.replace('+', '_')}-seed{seed}")
    experiment = prepare(config, state, args.protocol, args.episodes)
    with run_directory(out, resume=args.resume, force=args.force):
        result = run_experiment(
            experiment, seed, checkpoint=out / "checkpoint.npz", resume=args.resume
        )
        write_curve(out / "curve.csv", learning_curve(result.training))
        payload, text = run_report(result, out)
        write_atomic(out / "eval.json", json_text(payload) + "\n")
    _emit(args, payload, text)
    return 0


def _add_train(sub: Any) -> None:
    p = sub.add_parser("train", help="train a Q-learning policy for an experiment config")
    _add_run_options(p)
    p.add_argument("--seed", type=_nonneg_int, help="random seed (default: the config's)")
    p.add_argument("--state", choices=STATE_OPTIONS, help="state option")
    p.add_argument("--protocol", choices=list(PROTOCOLS), help="learning protocol")
    p.add_argument("--episodes", type=_positive_int, help="override the number of episodes")
    p.add_argument("--out", help="output directory (default runs/CONFIG-STATE-seedS)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.npz")
    p.add_argument("--force", action="store_true", help="replace a run already in OUT")
    p.set_defaults(run=_cmd_train)


def _cmd_eval(args: argparse.Namespace) -> int:
    from stlc.experiments.config import load_config
    from stlc.experiments.run import evaluation_seed, prepare
    from stlc.learn.checkpoint import load_checkpoint, read_meta
    from stlc.learn.evaluate import evaluate
    from stlc.learn.qlearning import QTable
    from stlc.report import eval_report

    config = load_config(args.config)
    meta = read_meta(args.checkpoint)
    learning = learning_of_checkpoint(meta, args.checkpoint)
    experiment = prepare(config, meta["state"], learning=learning)
    mdp = experiment.mdp
    state = load_checkpoint(args.checkpoint, mdp.world.n_actions, mdp.fingerprint())
    table = QTable.from_rows(state.keys, state.q, state.acted, state.visits)
    if args.seed is not None:
        config = replace(config, eval_seed=args.seed)
    seed = evaluation_seed(config, meta["seed"])
    ev = evaluate(mdp, table, learning, n=args.rollouts or config.rollouts, seed=seed)
    payload, text = eval_report(config, meta["state"], meta, ev)
    _emit(args, payload, text)
    return 0


def learning_of_checkpoint(meta: dict[str, Any], path: str) -> Any:
    from stlc.learn.config import QLearningConfig

    try:
        return QLearningConfig(**meta["config"])
    except (TypeError, StlcError) as exc:
        raise StlcError(f"checkpoint {path}: its learning config is malformed ({exc})") from None


def _add_eval(sub: Any) -> None:
    p = sub.add_parser("eval", help="evaluate a trained checkpoint: metrics and exact value")
    _add_run_options(p)
    p.add_argument("checkpoint", help="checkpoint.npz written by stlc train")
    p.add_argument("--rollouts", type=_positive_int, help="rollouts (default: the config's)")
    p.add_argument(
        "--seed", type=_nonneg_int, help="rollout seed (default: the config's [evaluation] seed)"
    )
    p.set_defaults(run=_cmd_eval)


def _cmd_optimum(args: argparse.Namespace) -> int:
    from stlc.experiments.config import build_world, load_config, load_formula
    from stlc.learn.optimum import Plan, optimum, plan, programs, tqdm_progress
    from stlc.report import optimum_report, plans_report

    config = load_config(args.config)
    world, f = build_world(config), load_formula(config)
    progress = tqdm_progress if sys.stderr.isatty() else None
    if args.dry_run:
        plans = [plan(world, f, p, d, progress) for p, d in programs(config.delta)]
        _emit(args, *plans_report(plans))
        return 0

    def report(p: Plan) -> None:
        if not args.json:
            print(p.text(), file=sys.stderr)

    best = optimum(world, f, config.delta, progress, report)
    _emit(args, *optimum_report(config, best))
    return 0


def _add_optimum(sub: Any) -> None:
    p = sub.add_parser("optimum", help="the exact optimum of Problems 1 and 2 and of Pr[sat]")
    _add_run_options(p)
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="only build the reachable product states and print their sizes and memory",
    )
    p.set_defaults(run=_cmd_optimum)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from stlc.bundled import table_i_configs
    from stlc.experiments.reproduce import reproduce
    from stlc.report import ablation_report, reproduce_report

    states = tuple(s.strip() for s in args.states.split(","))
    for s in states:
        if s not in STATE_OPTIONS:
            raise _UsageError(f"stlc reproduce: error: unknown state option {s!r}")
    configs = [Path(c) for c in args.configs] if args.configs else table_i_configs()
    result = reproduce(
        seeds=args.seeds,
        states=states,
        configs=configs,
        jobs=args.jobs,
        protocol=args.protocol,
        keep_plots=args.plots is not None,
        ablations=args.ablations,
    )
    notes = []
    if args.plots is not None:
        from stlc.experiments.plots import write_plots

        written = write_plots(result, Path(args.plots))
        notes.append(f"plots: {', '.join(str(p) for p in written)}")
    for row in result["rows"]:
        row.pop("_curve", None)
        row.pop("_paths", None)
    text = [reproduce_report(result)]
    if args.ablations:
        text += ["", ablation_report(result)]
    _emit(args, result, "\n".join([*text, *notes]))
    return 0


def _add_reproduce(sub: Any) -> None:
    p = sub.add_parser("reproduce", help="the paper's Table I beside the paper and the optimum")
    p.add_argument("--seeds", type=_positive_int, default=20, help="seeds per row (default 20)")
    p.add_argument(
        "--states",
        default="tau,product",
        help="state options, comma-separated (tau, tau+time, product)",
    )
    p.add_argument(
        "--protocol",
        choices=list(PROTOCOLS),
        help="one learning protocol for every row (default: authors for tau, long else)",
    )
    p.add_argument("--jobs", type=_positive_int, help="worker processes (default: all cores)")
    p.add_argument(
        "--plots", metavar="DIR", help="write figures (trajectories, curves, histograms)"
    )
    p.add_argument("--configs", nargs="+", help="other experiment configs instead of Table I")
    p.add_argument(
        "--ablations",
        action="store_true",
        help="also the authors' protocol with one choice changed at a time (tau state)",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_reproduce)


_COMMANDS: list[Callable[[Any], None]] = [
    _add_check,
    _add_monitor,
    _add_compile,
    _add_train,
    _add_eval,
    _add_optimum,
    _add_reproduce,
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
    except _UsageError as exc:
        print(parser.format_usage().rstrip(), file=sys.stderr)
        print(exc, file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    try:
        code: int = args.run(args)
    except _UsageError as exc:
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
    return code


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
