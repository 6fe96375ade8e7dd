"""`stlc train`, `eval`, `optimum` and `reproduce`: experiments run, scored and tabulated."""

from __future__ import annotations

import argparse
import contextlib
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from stlc.commands.common import (
    UsageError,
    add_backend_options,
    check_backend,
    emit,
    episodes_int,
    jobs_int,
    nonneg_int,
    positive_int,
    seeds_int,
)
from stlc.errors import StlcError
from stlc.learn.config import MDP_STATES, STATE_OPTIONS
from stlc.learn.flag_protocol import COUNTERFACTUALS, FLAG_PROTOCOLS
from stlc.learn.protocols import PROTOCOLS

#: The state options `stlc reproduce` runs Table I with by default.
STATES = "tau,product"

# ---------------------------------------------------------------- learning commands


def _add_run_options(p: Any) -> None:
    p.add_argument("config", help="experiment config (.toml), e.g. specs/patrol-1A.toml")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _cmd_train(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from stlc.experiments.config import load_config
    from stlc.experiments.run import (
        learning_curve,
        prepare,
        run_experiment,
        train_plan,
        write_curve,
    )
    from stlc.fileio import run_directory, write_atomic
    from stlc.limits import check_rollouts
    from stlc.report import json_text, run_report, train_plan_text
    from stlc.syntax.structure import size_and_depth

    config = load_config(args.config)
    state = args.state or config.state
    _check_protocol(args.protocol, state)
    seed = config.seed if args.seed is None else args.seed
    out = Path(args.out or f"runs/{config.label}-{state.replace('+', '_')}-seed{seed}")
    if state == "flag":
        return _train_flag(args, config, seed, out)
    experiment = prepare(config, state, args.protocol, args.episodes)
    mdp = experiment.mdp  # the rollouts after training are refused now, not after it
    nodes = size_and_depth(mdp.formula.expanded)[0]
    check_rollouts(config.rollouts, mdp.steps(experiment.learning), len(mdp.world.signals), nodes)
    plan = train_plan(experiment)
    if args.dry_run:
        emit(args, asdict(plan), train_plan_text(plan))
        return 0
    with run_directory(out, resume=args.resume, force=args.force):
        if args.resume and not (out / "checkpoint.npz").exists():
            raise StlcError(
                f"--resume: {out} holds no checkpoint.npz to continue",
                hint="train without --resume to start at episode 0, or pass the --out of the "
                "run to continue",
            )
        print(train_plan_text(plan), file=sys.stderr)
        result = run_experiment(
            experiment, seed, checkpoint=out / "checkpoint.npz", resume=args.resume
        )
        write_curve(out / "curve.csv", learning_curve(result.training))
        payload, text = run_report(result, out)
        write_atomic(out / "eval.json", json_text(payload) + "\n")
    emit(args, payload, text)
    return 0


def _check_protocol(protocol: str | None, state: str) -> None:
    """Refuse a --protocol the state does not run, naming the option (not the config)."""
    known = FLAG_PROTOCOLS if state == "flag" else PROTOCOLS
    if protocol is not None and protocol not in known:
        raise StlcError(
            f"--protocol {protocol} is not a protocol of state '{state}' "
            f"(known: {', '.join(known)})"
        )


def _train_flag(args: argparse.Namespace, config: Any, seed: int, out: Path) -> int:
    """`stlc train` on the follow-up's flag state (stlc.experiments.flag_train)."""
    from dataclasses import asdict

    from stlc.experiments.flag_run import flag_plan, flag_plan_text, prepare_flag
    from stlc.experiments.flag_train import train_flag_command

    experiment = prepare_flag(config, args.protocol, args.episodes)
    if args.dry_run:
        plan = flag_plan(experiment)
        emit(args, asdict(plan), flag_plan_text(plan))
        return 0
    emit(args, *train_flag_command(experiment, seed, out, args.resume, args.force))
    return 0


def add_train(sub: Any) -> None:
    p = sub.add_parser("train", help="train a Q-learning policy for an experiment config")
    _add_run_options(p)
    p.add_argument("--seed", type=nonneg_int, help="random seed (default: the config's)")
    p.add_argument("--state", choices=STATE_OPTIONS, help="state option")
    p.add_argument("--protocol", choices=[*PROTOCOLS, *FLAG_PROTOCOLS], help="learning protocol")
    p.add_argument("--episodes", type=positive_int, help="override the number of episodes")
    p.add_argument("--out", help="output directory (default runs/CONFIG-STATE-seedS)")
    again = p.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.npz")
    again.add_argument("--force", action="store_true", help="replace a run already in OUT")
    p.add_argument(
        "--dry-run", action="store_true", help="print what would be built and run, and stop"
    )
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
    emit(args, payload, text)
    return 0


def learning_of_checkpoint(meta: dict[str, Any], path: str) -> Any:
    from stlc.learn.config import QLearningConfig

    try:
        return QLearningConfig(**meta["config"])
    except (TypeError, StlcError) as exc:
        raise StlcError(f"checkpoint {path}: its learning config is malformed ({exc})") from None


def add_eval(sub: Any) -> None:
    p = sub.add_parser("eval", help="evaluate a trained checkpoint: metrics and exact value")
    _add_run_options(p)
    p.add_argument("checkpoint", help="checkpoint.npz written by stlc train")
    p.add_argument("--rollouts", type=positive_int, help="rollouts (default: the config's)")
    p.add_argument(
        "--seed", type=nonneg_int, help="rollout seed (default: the config's [evaluation] seed)"
    )
    p.set_defaults(run=_cmd_eval)


def _cmd_optimum(args: argparse.Namespace) -> int:
    from stlc.experiments.config import build_world, load_config, load_formula
    from stlc.learn.optimum import Plan, optimum, plan, programs, tqdm_progress
    from stlc.report import optimum_report, plan_text, plans_report

    config = load_config(args.config)
    world, f = build_world(config), load_formula(config)
    progress = tqdm_progress if sys.stderr.isatty() else None
    if args.dry_run:
        from stlc.mdp.machine import MachineTooLarge
        from stlc.mdp.staged import NotBuilt

        plans, skipped, unsized = [], [], []
        for p, d in programs(config.delta):
            try:
                plans.append(plan(world, f, p, d, progress))
            except NotBuilt as exc:  # Problem 2's layered machine: the run builds it
                unsized.append((f"{f.name} problem {p}, delta {d}", exc.message))
            except MachineTooLarge as exc:  # Problem 2's machine: reported, the rest go on
                skipped.append((f"{f.name} problem {p}, delta {d}", exc.message))
        emit(args, *plans_report(plans, skipped, unsized))
        return 0

    def report(p: Plan) -> None:  # on stderr, also with --json: stdout holds only the JSON
        print(plan_text(p), file=sys.stderr)

    best = optimum(world, f, config.delta, progress, report)
    emit(args, *optimum_report(config, best))
    return 0


def add_optimum(sub: Any) -> None:
    p = sub.add_parser("optimum", help="the exact optimum of Problems 1 and 2 and of Pr[sat]")
    _add_run_options(p)
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="only build the reachable product states and print their sizes and memory",
    )
    p.set_defaults(run=_cmd_optimum)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    return _TABLES[args.table](args)


def _cmd_table_i(args: argparse.Namespace) -> int:
    if (
        args.cells
        or args.episodes
        or args.counterfactuals != "faithful"
        or args.out
        or args.no_product
    ):
        raise UsageError(
            "stlc reproduce: error: --cells, --episodes, --counterfactuals, --out and "
            "--no-product need --table cfer"
        )
    from stlc.bundled import table_i_configs
    from stlc.experiments.reproduce import reproduce
    from stlc.fileio import output_directory
    from stlc.report import ablation_report, reproduce_report

    check_backend(args, "reproduce")
    states = tuple(s.strip() for s in args.states.split(","))
    for s in states:
        if s not in MDP_STATES:  # the flag state is Table II's
            raise UsageError(
                f"stlc reproduce: error: unknown state option {s!r} of Table I"
                + (" (the flag state is Table II's: --table cfer)" if s == "flag" else "")
            )
    if args.protocol == "cfer" and states != ("product",):  # its replay needs machine states
        raise UsageError(
            "stlc reproduce: error: --protocol cfer runs on the product state only "
            "(its counterfactual updates replay a step for the other machine states): "
            "add --states product"
        )
    configs = [Path(c) for c in args.configs] if args.configs else table_i_configs()
    if args.plots is not None:  # a directory that cannot be written is refused before any run
        output_directory(Path(args.plots))
    result = reproduce(
        seeds=args.seeds,
        states=states,
        configs=configs,
        jobs=args.jobs,
        protocol=args.protocol,
        keep_plots=args.plots is not None,
        ablations=args.ablations,
        backend=args.backend,
        address=args.address,
    )
    rows = [{k: v for k, v in row.items() if not k.startswith("_")} for row in result["rows"]]
    shown = {**result, "rows": rows}  # without the arrays kept for the figures
    text = [reproduce_report(shown)]
    if args.ablations:
        text += ["", ablation_report(shown)]
    emit(args, shown, "\n".join(text))  # the results first: a figure that fails loses nothing
    if args.plots is not None:
        from stlc.experiments.plots import write_plots

        written = write_plots(result, Path(args.plots))
        print(f"plots: {', '.join(str(p) for p in written)}", file=sys.stderr)
    return 0


def _cmd_cfer_table(args: argparse.Namespace) -> int:
    from stlc.paper.cfer_table import DEFAULT_STORE, cell_paths, cfer_table, render

    table_i = args.configs or args.ablations or args.plots is not None or args.protocol
    if table_i or args.states != STATES:
        raise UsageError(
            "stlc reproduce: error: --configs, --ablations, --plots, --protocol and --states "
            "are Table I's"
        )
    check_backend(args, "reproduce")
    cells = cell_paths(args.cells)
    with contextlib.redirect_stdout(sys.stderr):  # stdout is the table's (Ray prints)
        result = cfer_table(
            cells,
            Path(args.out or DEFAULT_STORE),
            args.seeds,
            args.counterfactuals,
            args.episodes,
            product=not args.no_product,
            backend=args.backend,
            jobs=args.jobs,
            address=args.address,
        )
    emit(args, result, render(result))
    return 0


#: The tables `stlc reproduce --table` makes: the paper's Table I, the follow-up's Table II.
_TABLES = {"I": _cmd_table_i, "cfer": _cmd_cfer_table}


def add_reproduce(sub: Any) -> None:
    p = sub.add_parser("reproduce", help="the paper's Table I beside the paper and the optimum")
    p.add_argument("--seeds", type=seeds_int, default=20, help="seeds per row (default 20)")
    p.add_argument(
        "--states",
        default=STATES,
        help=f"state options, comma-separated ({', '.join(MDP_STATES)})",
    )
    p.add_argument(
        "--protocol",
        choices=list(PROTOCOLS),
        help="one learning protocol for every row (default: authors for tau, long else)",
    )
    p.add_argument("--jobs", type=jobs_int, help="worker processes (default: all cores)")
    add_backend_options(p)
    p.add_argument(
        "--plots", metavar="DIR", help="write figures (trajectories, curves, histograms)"
    )
    p.add_argument("--configs", nargs="+", help="other experiment configs instead of Table I")
    p.add_argument(
        "--ablations",
        action="store_true",
        help="also the authors' protocol with one choice changed at a time (tau state)",
    )
    p.add_argument(
        "--table", choices=list(_TABLES), default="I", help="the paper's Table I or Table II (cfer)"
    )
    p.add_argument("--cells", nargs="+", help="Table II: bundled cells (names or globs)")
    p.add_argument(
        "--episodes",
        type=episodes_int,
        help="Table II: the flag-state learners' episodes instead of the authors' counts "
        "(the product state's long and cfer rows keep theirs: --no-product for a quick table)",
    )
    p.add_argument(
        "--counterfactuals",
        choices=COUNTERFACTUALS,
        default="faithful",
        help="Table II: CFER's flag combinations as coded or corrected",
    )
    p.add_argument(
        "--out",
        help="Table II: the store of its runs (default runs/sweep-table-cfer, the store of "
        "`stlc sweep specs/sweeps/table-cfer.toml`; reused)",
    )
    p.add_argument(
        "--no-product",
        action="store_true",
        help="Table II: only the flag-state learners (not stlc's product-state ones)",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_cmd_reproduce)
